//! Memory mapping: each memory of the Plan onto block RAM (the cheapest RAMB36E2 or
//! RAMB18E2 aspect ratio), URAM288 or LUTRAM, with the fabric it needs around it.

use crate::arch::{ceil_div, Memory};
use crate::config::Storage;
use crate::device::Family;
use crate::resources::Resources;
use serde::Serialize;

/// One aspect ratio of a memory primitive in simple-dual-port mode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Shape {
    pub primitive: &'static str,
    pub depth: u64,
    pub width: u32,
    /// Block-RAM tiles one primitive counts for (RAMB36 = 1, RAMB18 = 0.5, URAM = 0).
    pub tiles: f64,
}

/// RAMB36E2 and RAMB18E2 aspect ratios (UG573): the 9/18/36/72-bit modes use the parity bits as data.
pub const BRAM_SHAPES: [Shape; 13] = [
    Shape {
        primitive: "RAMB36E2",
        depth: 32768,
        width: 1,
        tiles: 1.0,
    },
    Shape {
        primitive: "RAMB36E2",
        depth: 16384,
        width: 2,
        tiles: 1.0,
    },
    Shape {
        primitive: "RAMB36E2",
        depth: 8192,
        width: 4,
        tiles: 1.0,
    },
    Shape {
        primitive: "RAMB36E2",
        depth: 4096,
        width: 9,
        tiles: 1.0,
    },
    Shape {
        primitive: "RAMB36E2",
        depth: 2048,
        width: 18,
        tiles: 1.0,
    },
    Shape {
        primitive: "RAMB36E2",
        depth: 1024,
        width: 36,
        tiles: 1.0,
    },
    Shape {
        primitive: "RAMB36E2",
        depth: 512,
        width: 72,
        tiles: 1.0,
    },
    Shape {
        primitive: "RAMB18E2",
        depth: 16384,
        width: 1,
        tiles: 0.5,
    },
    Shape {
        primitive: "RAMB18E2",
        depth: 8192,
        width: 2,
        tiles: 0.5,
    },
    Shape {
        primitive: "RAMB18E2",
        depth: 4096,
        width: 4,
        tiles: 0.5,
    },
    Shape {
        primitive: "RAMB18E2",
        depth: 2048,
        width: 9,
        tiles: 0.5,
    },
    Shape {
        primitive: "RAMB18E2",
        depth: 1024,
        width: 18,
        tiles: 0.5,
    },
    Shape {
        primitive: "RAMB18E2",
        depth: 512,
        width: 36,
        tiles: 0.5,
    },
];

/// URAM288: 4K × 72, one fixed aspect ratio (UG573).
pub const URAM_SHAPE: Shape = Shape {
    primitive: "URAM288",
    depth: 4096,
    width: 72,
    tiles: 0.0,
};

/// How one instance of a memory maps onto primitives.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Mapping {
    pub shape: Shape,
    /// ceil(W / w): primitives side by side.
    pub columns: u64,
    /// ceil(D / d): primitives stacked in depth (a read mux picks one).
    pub banks: u64,
    /// Fabric and hard resources of one instance.
    pub per_instance: Resources,
}

impl Mapping {
    /// Primitives in one instance.
    pub fn primitives(&self) -> u64 {
        self.columns * self.banks
    }
}

/// The cheapest block-RAM shape for depth × width: fewest tiles, then fewest banks
/// (less read mux), then fewest primitives.
pub fn best_bram_shape(depth: u64, width: u32) -> (Shape, u64, u64) {
    // The hot path of a sweep: every shape depth is a power of two (a shift) and the seven
    // distinct widths are divided once; tiles are compared in half tiles (RAMB18 = 1).
    let w = width as u64;
    let cols_for = |sw: u32| -> u64 {
        match sw {
            1 => w,
            2 => w.div_ceil(2),
            4 => w.div_ceil(4),
            9 => w.div_ceil(9),
            18 => w.div_ceil(18),
            36 => w.div_ceil(36),
            _ => w.div_ceil(sw as u64),
        }
    };
    let by_width = [
        cols_for(1),
        cols_for(2),
        cols_for(4),
        cols_for(9),
        cols_for(18),
        cols_for(36),
        cols_for(72),
    ];
    let width_index = |sw: u32| match sw {
        1 => 0,
        2 => 1,
        4 => 2,
        9 => 3,
        18 => 4,
        36 => 5,
        _ => 6,
    };
    let mut best: Option<(usize, u64, u64, u64)> = None; // (shape, cols, banks, half tiles)
    for (i, s) in BRAM_SHAPES.iter().enumerate() {
        debug_assert!(s.depth.is_power_of_two());
        let cols = by_width[width_index(s.width)];
        let sh = s.depth.trailing_zeros();
        let banks = (depth + s.depth - 1) >> sh;
        let halves = cols * banks * if s.tiles == 1.0 { 2 } else { 1 };
        let better = match best {
            None => true,
            Some((_, bc, bb, bt)) => {
                halves < bt
                    || (halves == bt && (banks < bb || (banks == bb && cols * banks < bc * bb)))
            }
        };
        if better {
            best = Some((i, cols, banks, halves));
        }
    }
    let (i, c, b, _) = best.expect("shape table is not empty");
    (BRAM_SHAPES[i], c, b)
}

/// LUTs of a `banks`-to-1 read mux per output bit: a LUT6 is a 4:1 mux, so a tree of them
/// needs about (banks − 1) / 3 per bit.
pub fn mux_luts_per_bit(banks: u64) -> u64 {
    if banks <= 1 {
        0
    } else {
        ceil_div(banks - 1, 3)
    }
}

/// Maps one memory instance onto its storage primitive.
pub fn map_memory(m: &Memory, family: Family) -> Mapping {
    let w = m.width as u64;
    match m.storage {
        Storage::Bram => {
            let (shape, columns, banks) = best_bram_shape(m.depth, m.width);
            let prims = columns * banks;
            Mapping {
                shape,
                columns,
                banks,
                per_instance: Resources {
                    bram36: prims as f64 * shape.tiles,
                    // Read mux over the banks and a write-enable decode LUT per bank.
                    lut: (w * mux_luts_per_bit(banks) + if banks > 1 { banks } else { 0 }) as f64,
                    // A pipeline register after the mux; the primitive's own output register otherwise.
                    ff: if banks > 1 { w as f64 } else { 0.0 },
                    ..Resources::default()
                },
            }
        }
        Storage::Uram => {
            let columns = ceil_div(w, URAM_SHAPE.width as u64);
            // URAM288 cascades in depth through its dedicated cascade ports: no fabric mux.
            let banks = ceil_div(m.depth, URAM_SHAPE.depth);
            Mapping {
                shape: URAM_SHAPE,
                columns,
                banks,
                per_instance: Resources {
                    uram: (columns * banks) as f64,
                    ..Resources::default()
                },
            }
        }
        Storage::Lutram => {
            // UltraScale: RAM64M8 = 8 LUTs of a SLICEM give 64 × 7 simple dual port.
            // 7 series: RAM64M = 4 LUTs give 64 × 3.
            let (shape, luts_per_prim) = match family {
                Family::Zynq7000 | Family::Virtex7 => (
                    Shape {
                        primitive: "RAM64M",
                        depth: 64,
                        width: 3,
                        tiles: 0.0,
                    },
                    4,
                ),
                _ => (
                    Shape {
                        primitive: "RAM64M8",
                        depth: 64,
                        width: 7,
                        tiles: 0.0,
                    },
                    8,
                ),
            };
            let columns = ceil_div(w, shape.width as u64);
            let banks = ceil_div(m.depth, shape.depth);
            Mapping {
                shape,
                columns,
                banks,
                per_instance: Resources {
                    lut: (columns * banks * luts_per_prim + w * mux_luts_per_bit(banks)) as f64,
                    // Registered read data (FDRE).
                    ff: w as f64,
                    ..Resources::default()
                },
            }
        }
        Storage::Ddr4 => Mapping {
            shape: Shape {
                primitive: "DDR4",
                depth: m.depth,
                width: m.width,
                tiles: 0.0,
            },
            columns: 0,
            banks: 0,
            per_instance: Resources::default(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arch::MemoryRole;

    fn mem(depth: u64, width: u32, storage: Storage) -> Memory {
        Memory {
            role: MemoryRole::FeatureMap,
            count: 1,
            depth,
            width,
            storage,
            read_latency: crate::arch::read_latency(storage),
        }
    }

    #[test]
    fn feature_map_256kbit_is_8_tiles() {
        let m = map_memory(&mem(16384, 16, Storage::Bram), Family::KintexUltrascale);
        assert_eq!(m.per_instance.bram36, 8.0);
        assert_eq!(m.banks, 1, "16K x 2 needs no read mux");
        assert_eq!(m.shape.width, 2);
    }

    #[test]
    fn padding_ram_17680x16_is_9_tiles() {
        let m = map_memory(&mem(68 * 260, 16, Storage::Bram), Family::KintexUltrascale);
        assert_eq!(m.per_instance.bram36, 9.0);
        assert_eq!((m.shape.depth, m.shape.width), (2048, 18));
    }

    #[test]
    fn small_memories_use_half_tiles() {
        // 1K x 18 fits one RAMB18E2.
        let m = map_memory(&mem(1000, 16, Storage::Bram), Family::KintexUltrascale);
        assert_eq!(m.per_instance.bram36, 0.5);
        assert_eq!(m.shape.primitive, "RAMB18E2");
    }

    #[test]
    fn shape_count_is_ceil_w_times_ceil_d() {
        for (d, w) in [
            (1u64, 1u32),
            (100, 100),
            (5000, 40),
            (70000, 3),
            (512, 72),
            (513, 73),
        ] {
            let (s, c, b) = best_bram_shape(d, w);
            assert_eq!(c, ceil_div(w as u64, s.width as u64));
            assert_eq!(b, ceil_div(d, s.depth));
            // Cheapest: no shape is strictly cheaper.
            let t = (c * b) as f64 * s.tiles;
            for o in BRAM_SHAPES {
                let ot =
                    (ceil_div(w as u64, o.width as u64) * ceil_div(d, o.depth)) as f64 * o.tiles;
                assert!(t <= ot, "{d}x{w}: {s:?} vs {o:?}");
            }
        }
    }

    /// The original search, in floating-point tiles with divisions, for the fast one to match.
    fn reference_shape(depth: u64, width: u32) -> (Shape, u64, u64) {
        let mut best: Option<(Shape, u64, u64, f64)> = None;
        for s in BRAM_SHAPES {
            let cols = ceil_div(width as u64, s.width as u64);
            let banks = ceil_div(depth, s.depth);
            let tiles = (cols * banks) as f64 * s.tiles;
            let better = match best {
                None => true,
                Some((_, bc, bb, bt)) => {
                    tiles < bt
                        || (tiles == bt && (banks < bb || (banks == bb && cols * banks < bc * bb)))
                }
            };
            if better {
                best = Some((s, cols, banks, tiles));
            }
        }
        let (s, c, b, _) = best.unwrap();
        (s, c, b)
    }

    #[test]
    fn fast_shape_search_matches_the_reference() {
        for d in (1..5000u64)
            .step_by(7)
            .chain([16384, 17680, 70720, 1 << 20, 65537])
        {
            for w in [
                1u32, 2, 3, 8, 9, 16, 17, 18, 32, 36, 37, 48, 64, 72, 73, 128, 512, 2000,
            ] {
                let (a, ac, ab) = best_bram_shape(d, w);
                let (b, bc, bb) = reference_shape(d, w);
                assert_eq!(
                    (a.depth, a.width, a.primitive, ac, ab),
                    (b.depth, b.width, b.primitive, bc, bb),
                    "{d}x{w}"
                );
            }
        }
    }

    #[test]
    fn uram_is_4k_by_72() {
        let m = map_memory(&mem(16384, 16, Storage::Uram), Family::VirtexUltrascalePlus);
        assert_eq!(m.per_instance.uram, 4.0);
        let m = map_memory(&mem(4096, 144, Storage::Uram), Family::VirtexUltrascalePlus);
        assert_eq!(m.per_instance.uram, 2.0);
    }

    #[test]
    fn lutram_counts_luts() {
        let m = map_memory(&mem(642, 32, Storage::Lutram), Family::KintexUltrascale);
        // ceil(32/7) = 5 columns × ceil(642/64) = 11 banks × 8 LUTs + 32 bits × ceil(10/3) mux.
        assert_eq!(m.per_instance.lut, (5 * 11 * 8 + 32 * 4) as f64);
        assert_eq!(m.per_instance.bram36, 0.0);
    }
}
