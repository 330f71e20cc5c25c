//! Exact group sums on Intel AMX (`AMX-INT8` tile multiplies, x86-64 Linux), chosen at
//! run time when the CPU and the kernel allow it.
//!
//! A ≤16-bit word splits into an 8-bit signed high limb and an 8-bit unsigned low limb,
//! x = 256·xh + xl, so w·x = 65536·wh·xh + 256·(wh·xl + wl·xh) + wl·xl: four int8 tile
//! multiplies (`tdpbssd`, `tdpbsud`, `tdpbusd`, `tdpbuud`, one per signedness pair) into
//! four i32 accumulator tiles, combined in i64. Every limb product is at most 255² and
//! a tile step adds 64 of them, so the i32 tiles are flushed into i64 every
//! [`FLUSH_STEPS`] steps and can never overflow: the sums are exact, in any order.
//!
//! The input is never copied into an im2col matrix: with the image stored padded,
//! height × width × channel, the K taps of one kernel row at one pixel are K·C
//! contiguous bytes, so a tile row (64 bytes of one pixel's window row) is a strided
//! load straight from the limb plane, and 16 tile rows are 16 neighbouring pixels.
//! Weights are packed once per layer into the tiles' VNNI layout (zeros where a 64-byte
//! chunk runs past the window, so the bytes read there are multiplied by 0).

use super::QTensor;
use std::arch::asm;
use std::sync::OnceLock;

/// Tile steps between flushes: a step adds 64 limb products of at most 255² to a lane,
/// so ⌊(2³¹ − 1) / (64 · 255²)⌋ = 516 steps cannot overflow an i32 tile.
const FLUSH_STEPS: usize = 512;

/// Whether AMX-INT8 can be used here (CPU, OS state and the Linux permission), checked
/// once. `ROADSEG_NO_AMX=1` turns it off (to measure or test the other engines).
pub fn available() -> bool {
    static A: OnceLock<bool> = OnceLock::new();
    *A.get_or_init(|| std::env::var_os("ROADSEG_NO_AMX").is_none() && detect())
}

fn detect() -> bool {
    use std::arch::x86_64::{__cpuid, __cpuid_count};
    let (l1, l7) = (__cpuid(1), __cpuid_count(7, 0));
    let osxsave = (l1.ecx >> 27) & 1 == 1;
    let tile = (l7.edx >> 24) & 1 == 1;
    let int8 = (l7.edx >> 25) & 1 == 1;
    if !(osxsave && tile && int8) {
        return false;
    }
    let (lo, _hi): (u32, u32);
    // SAFETY: xgetbv with ecx = 0 is valid when OSXSAVE is set (checked above).
    unsafe {
        asm!("xgetbv", in("ecx") 0u32, out("eax") lo, out("edx") _hi, options(nostack, nomem));
    }
    // XCR0 bits 17 (XTILECFG) and 18 (XTILEDATA): the OS saves tile state.
    if lo & (3 << 17) != 3 << 17 {
        return false;
    }
    // arch_prctl(ARCH_REQ_XCOMP_PERM, XFEATURE_XTILEDATA): Linux ≥ 5.16 grants tile data.
    let ret: i64;
    // SAFETY: a plain system call with integer arguments; it only changes this process's
    // permission to use AMX state.
    unsafe {
        asm!("syscall", inlateout("rax") 158i64 => ret, in("rdi") 0x1023i64, in("rsi") 18i64,
             lateout("rcx") _, lateout("r11") _, options(nostack));
    }
    ret == 0
}

#[repr(C, align(64))]
struct TileConfig([u8; 64]);

/// Palette 1; all 8 tiles are 16 rows × 64 bytes: C (i32 sums) 0–3, A (pixels) 4–5,
/// B (weights) 6–7. Each limb pair has its own C tile, so the four multiplies of a step
/// are independent and the tile unit pipelines them instead of waiting on one chain.
static CONFIG: TileConfig = {
    let mut c = [0u8; 64];
    c[0] = 1;
    let mut t = 0;
    while t < 8 {
        c[16 + 2 * t] = 64;
        c[48 + t] = 16;
        t += 1;
    }
    TileConfig(c)
};

/// Runs `f` with the tile configuration loaded on this thread, releasing it after.
pub fn with_tiles<R>(f: impl FnOnce() -> R) -> R {
    assert!(available(), "AMX used without being available");
    // SAFETY: AMX is available and permitted; CONFIG is a valid 64-byte-aligned palette-1 config.
    unsafe { asm!("ldtilecfg [{}]", in(reg) CONFIG.0.as_ptr(), options(nostack)) };
    let r = f();
    // SAFETY: as above.
    unsafe { asm!("tilerelease", options(nostack)) };
    r
}

/// How many limbs each operand has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Limbs {
    /// ≤ 8-bit data and weights.
    One,
    /// Two-limb data, one-limb weights.
    TwoByOne,
    /// One-limb data, two-limb weights.
    OneByTwo,
    /// Two limbs each.
    Two,
}

/// One input group's limb planes: padded rows × padded cols × cg bytes, plus tail slack.
struct Planes {
    hi: Vec<i8>,
    lo: Vec<u8>,
}

/// One input group's weights packed as tiles [filter tile][ky][chunk][16 × 64 bytes].
struct GroupWeights {
    /// Channels of this group (the last may have fewer than conv_units).
    c0: usize,
    cg: usize,
    /// 64-byte chunks per kernel row: ⌈K·cg / 64⌉.
    chunks: usize,
    wh: Vec<i8>,
    wl: Vec<u8>,
}

/// A layer's weights packed for AMX; built once per network and reused for every scan.
pub struct Packed {
    k: usize,
    c: usize,
    f: usize,
    limbs: Limbs,
    x_two: bool,
    groups: Vec<GroupWeights>,
}

#[inline]
fn split(v: i64, two: bool) -> (i8, u8) {
    if two {
        ((v >> 8) as i8, (v & 0xff) as u8)
    } else {
        (v as i8, 0)
    }
}

impl Packed {
    /// Packs `weights` [F][C][K][K] of `weight_bits` words, `units` channels per group.
    pub fn new(
        weights: &[i64],
        c: usize,
        f: usize,
        k: usize,
        units: usize,
        data_bits: u32,
        weight_bits: u32,
    ) -> Packed {
        assert!(super::amx_supports(data_bits, weight_bits));
        assert_eq!(weights.len(), f * c * k * k);
        let limbs = match (data_bits > 8, weight_bits > 8) {
            (false, false) => Limbs::One,
            (true, false) => Limbs::TwoByOne,
            (false, true) => Limbs::OneByTwo,
            (true, true) => Limbs::Two,
        };
        let w_two = weight_bits > 8;
        let ntf = f.div_ceil(16);
        let tile = 16 * 64;
        let groups = (0..c.div_ceil(units))
            .map(|g| {
                let c0 = g * units;
                let cg = units.min(c - c0);
                let chunks = (k * cg).div_ceil(64);
                let mut wh = vec![0i8; ntf * k * chunks * tile];
                let mut wl = vec![0u8; ntf * k * chunks * tile];
                for fi in 0..f {
                    let (nt, n) = (fi / 16, fi % 16);
                    for ky in 0..k {
                        for kk in 0..k * cg {
                            let (kx, ci) = (kk / cg, kk % cg);
                            let (j, r, i) = (kk / 64, (kk % 64) / 4, kk % 4);
                            let at = ((nt * k + ky) * chunks + j) * tile + r * 64 + 4 * n + i;
                            let (a, b) =
                                split(weights[((fi * c + c0 + ci) * k + ky) * k + kx], w_two);
                            wh[at] = a;
                            wl[at] = b;
                        }
                    }
                }
                GroupWeights {
                    c0,
                    cg,
                    chunks,
                    wh,
                    wl,
                }
            })
            .collect();
        Packed {
            k,
            c,
            f,
            limbs,
            x_two: data_bits > 8,
            groups,
        }
    }

    pub fn groups(&self) -> usize {
        self.groups.len()
    }
}

/// A layer's input split into limb planes per group, ready for [`Packed::row_sums`].
pub struct Input {
    h: usize,
    w: usize,
    wp: usize,
    planes: Vec<Planes>,
}

impl Input {
    /// Splits `x` (H × W × C words) into padded limb planes, one pair per input group.
    pub fn new(x: &QTensor, p: &Packed) -> Input {
        use rayon::prelude::*;
        assert_eq!(x.c, p.c);
        let (h, w, c, k) = (x.h, x.w, x.c, p.k);
        let pad = (k - 1) / 2;
        let (hp, wp) = (h + k - 1, w + k - 1);
        let ntx = w.div_ceil(16);
        let planes = p
            .groups
            .iter()
            .map(|gw| {
                let (c0, cg) = (gw.c0, gw.cg);
                // Largest byte a tile row reads: last padded row, last pixel tile, last chunk.
                let len = ((hp - 1) * wp + (ntx - 1) * 16 + 15) * cg + gw.chunks * 64;
                let mut hi = vec![0i8; len];
                let mut lo = vec![0u8; len];
                let row = wp * cg;
                let body = hp * row;
                hi[..body]
                    .par_chunks_mut(row)
                    .zip(lo[..body].par_chunks_mut(row))
                    .enumerate()
                    .for_each(|(py, (hr, lr))| {
                        if py < pad || py >= h + pad {
                            return;
                        }
                        let y = py - pad;
                        for xx in 0..w {
                            let src = &x.data[(y * w + xx) * c + c0..(y * w + xx) * c + c0 + cg];
                            let dst = (xx + pad) * cg;
                            for (ci, v) in src.iter().enumerate() {
                                let (a, b) = split(*v as i64, p.x_two);
                                hr[dst + ci] = a;
                                lr[dst + ci] = b;
                            }
                        }
                    });
                Planes { hi, lo }
            })
            .collect();
        Input { h, w, wp, planes }
    }
}

impl Packed {
    /// Exact sums of group `g` for every pixel of output row `y`: `out` is W × F.
    /// Must run inside [`with_tiles`].
    pub fn row_sums(&self, x: &Input, g: usize, y: usize, out: &mut [i64]) {
        let gw = &self.groups[g];
        let pl = &x.planes[g];
        let (k, w, f, cg) = (self.k, x.w, self.f, gw.cg);
        assert!(y < x.h && out.len() == w * f);
        let ntf = f.div_ceil(16);
        let tile = 16 * 64;
        // Shifts of the four limb-pair sums: hh, hl (x high · w low), lh, ll.
        let sh: [u32; 4] = match self.limbs {
            Limbs::One => [0, 0, 0, 0],
            Limbs::TwoByOne | Limbs::OneByTwo => [8, 0, 0, 0],
            Limbs::Two => [16, 8, 8, 0],
        };
        let mut c = [[0i32; 256]; 4];
        let mut wide = [[0i64; 256]; 4];
        for xt in 0..w.div_ceil(16) {
            let x0 = xt * 16;
            for nt in 0..ntf {
                let mut flushed = false;
                // SAFETY: tiles are configured (with_tiles); every A load reads rows
                // x0..x0+15 of padded rows y..y+K−1 up to the chunk end, inside the planes by
                // construction of their length; B loads read one packed 1 KiB tile.
                unsafe {
                    asm!(
                        "tilezero tmm0",
                        "tilezero tmm1",
                        "tilezero tmm2",
                        "tilezero tmm3",
                        options(nostack)
                    );
                    let mut steps = 0;
                    for ky in 0..k {
                        let arow = ((y + ky) * x.wp + x0) * cg;
                        for j in 0..gw.chunks {
                            let a_off = arow + j * 64;
                            debug_assert!(a_off + 15 * cg + 64 <= pl.hi.len());
                            let b_off = ((nt * k + ky) * gw.chunks + j) * tile;
                            let ah = pl.hi.as_ptr().add(a_off);
                            let al = pl.lo.as_ptr().add(a_off);
                            let bh = gw.wh.as_ptr().add(b_off);
                            let bl = gw.wl.as_ptr().add(b_off);
                            asm!("tileloadd tmm4, [{p} + {s}*1]", p = in(reg) ah, s = in(reg) cg, options(nostack));
                            asm!("tileloadd tmm6, [{p} + {s}*1]", p = in(reg) bh, s = in(reg) 64usize, options(nostack));
                            match self.limbs {
                                Limbs::One => asm!("tdpbssd tmm0, tmm4, tmm6", options(nostack)),
                                Limbs::TwoByOne => {
                                    asm!("tileloadd tmm5, [{p} + {s}*1]", p = in(reg) al, s = in(reg) cg, options(nostack));
                                    asm!(
                                        "tdpbssd tmm0, tmm4, tmm6",
                                        "tdpbusd tmm1, tmm5, tmm6",
                                        options(nostack)
                                    );
                                }
                                Limbs::OneByTwo => {
                                    asm!("tileloadd tmm7, [{p} + {s}*1]", p = in(reg) bl, s = in(reg) 64usize, options(nostack));
                                    asm!(
                                        "tdpbssd tmm0, tmm4, tmm6",
                                        "tdpbsud tmm1, tmm4, tmm7",
                                        options(nostack)
                                    );
                                }
                                Limbs::Two => {
                                    asm!("tileloadd tmm5, [{p} + {s}*1]", p = in(reg) al, s = in(reg) cg, options(nostack));
                                    asm!("tileloadd tmm7, [{p} + {s}*1]", p = in(reg) bl, s = in(reg) 64usize, options(nostack));
                                    asm!(
                                        "tdpbssd tmm0, tmm4, tmm6",
                                        "tdpbsud tmm1, tmm4, tmm7",
                                        "tdpbusd tmm2, tmm5, tmm6",
                                        "tdpbuud tmm3, tmm5, tmm7",
                                        options(nostack)
                                    );
                                }
                            }
                            steps += 1;
                            if steps == FLUSH_STEPS {
                                steps = 0;
                                if !flushed {
                                    for a in wide.iter_mut() {
                                        a.fill(0);
                                    }
                                    flushed = true;
                                }
                                store(&mut c);
                                for (wa, ca) in wide.iter_mut().zip(&c) {
                                    for (a, b) in wa.iter_mut().zip(ca) {
                                        *a += *b as i64;
                                    }
                                }
                                asm!(
                                    "tilezero tmm0",
                                    "tilezero tmm1",
                                    "tilezero tmm2",
                                    "tilezero tmm3",
                                    options(nostack)
                                );
                            }
                        }
                    }
                    store(&mut c);
                }
                let fv = 16.min(f - nt * 16);
                for m in 0..16.min(w - x0) {
                    let o = &mut out[(x0 + m) * f + nt * 16..(x0 + m) * f + nt * 16 + fv];
                    let i0 = m * 16;
                    if flushed {
                        for (n, ov) in o.iter_mut().enumerate() {
                            let i = i0 + n;
                            let mut v = 0i64;
                            for t in 0..4 {
                                v += (wide[t][i] + c[t][i] as i64) << sh[t];
                            }
                            *ov = v;
                        }
                    } else {
                        let (c0, c1, c2, c3) = (
                            &c[0][i0..i0 + fv],
                            &c[1][i0..i0 + fv],
                            &c[2][i0..i0 + fv],
                            &c[3][i0..i0 + fv],
                        );
                        for n in 0..fv {
                            o[n] = ((c0[n] as i64) << sh[0])
                                + ((c1[n] as i64) << sh[1])
                                + ((c2[n] as i64) << sh[2])
                                + c3[n] as i64;
                        }
                    }
                }
            }
        }
    }
}

/// Stores the four accumulator tiles (16 × 16 i32 each).
///
/// # Safety
/// Tiles are configured.
#[inline(always)]
unsafe fn store(c: &mut [[i32; 256]; 4]) {
    asm!("tilestored [{p} + {s}*1], tmm0", p = in(reg) c[0].as_mut_ptr(), s = in(reg) 64usize, options(nostack));
    asm!("tilestored [{p} + {s}*1], tmm1", p = in(reg) c[1].as_mut_ptr(), s = in(reg) 64usize, options(nostack));
    asm!("tilestored [{p} + {s}*1], tmm2", p = in(reg) c[2].as_mut_ptr(), s = in(reg) 64usize, options(nostack));
    asm!("tilestored [{p} + {s}*1], tmm3", p = in(reg) c[3].as_mut_ptr(), s = in(reg) 64usize, options(nostack));
}
