//! `Plan`: the one description of the hardware for a design point. It is derived once
//! from the `DesignPoint`; the estimator, the simulator and the datapath read it and
//! never re-derive the hardware from raw parameters.
//!
//! The engine is the paper's: `conv_units` parallel 2D convolution units, one per input
//! channel of the current group, each with a line buffer of K−1 lines, a K×K window,
//! `filters_per_unit × K² × pixels_per_cycle` multipliers and one adder tree per filter
//! and pixel lane; a cross-unit adder tree per filter and lane sums the units; an
//! accumulator adds partial sums across input-channel groups; requantization and ReLU
//! write the result to the feature-map memories. A pass computes `filters_per_unit`
//! output maps from `conv_units` input channels; passes run output-group-major
//! (for each output group, every input group), so partial sums need only
//! `filters_per_unit` maps.

mod dram;
mod memory;
mod schedule;
mod tree;

pub use dram::{DramLink, BURST_BYTES, RATE_FRAC_BITS, UI_DATA_BITS};
pub use memory::{read_latency, Memory, MemoryRole};
pub use schedule::{Schedule, LAYER_STATES, LOOP_STATES};
pub use tree::{AdderTree, TreeStage};

use crate::config::{AdderMapping, Ddr4, DesignPoint, Overflow, Rounding, Storage};
use serde::Serialize;

/// One convolution layer as the engine runs it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LayerPlan {
    /// 1-based layer number.
    pub index: u32,
    pub in_channels: u32,
    pub out_channels: u32,
    /// ceil(in_channels / conv_units): input-channel groups.
    pub in_groups: u32,
    /// ceil(out_channels / filters_per_unit): output groups (the paper's "loops").
    pub out_groups: u32,
    /// in_groups × out_groups.
    pub passes: u32,
    /// ReLU after this layer (every layer but the score layer).
    pub relu: bool,
    /// Useful multiply-accumulates: rows · cols · C_in · C_out · K².
    pub macs: u64,
}

/// A bank of identical registers (FDRE flip-flops unless a primitive absorbs them).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RegisterBank {
    /// Instances (one per conv unit, per lane, …).
    pub count: u64,
    /// Bits in one instance.
    pub bits: u64,
}

impl RegisterBank {
    pub fn total_bits(&self) -> u64 {
        self.count * self.bits
    }
}

/// The multipliers: `count` signed `a_bits × b_bits` products, full precision.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Multipliers {
    pub count: u64,
    /// Activation operand width (data_bits).
    pub a_bits: u32,
    /// Weight operand width (weight_bits).
    pub b_bits: u32,
    /// a_bits + b_bits: a signed product never needs more.
    pub product_bits: u32,
    /// Pipeline registers from operands to product (DSP48 A/B, M and P registers).
    pub latency: u32,
    /// Products that share their activation operand (the filters of a unit): ≥ 2 allows
    /// two narrow products to pack into one DSP48E2 (WP486).
    pub shared_operand_group: u32,
}

/// The arithmetic the datapath follows bit for bit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Arithmetic {
    pub data_bits: u32,
    pub weight_bits: u32,
    pub product_bits: u32,
    pub accumulator_bits: u32,
    pub rounding: Rounding,
    pub overflow: Overflow,
}

/// The convolution engine.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Engine {
    pub conv_units: u32,
    pub filters_per_unit: u32,
    pub pixels_per_cycle: u32,
    pub kernel: u32,
    pub mult: Multipliers,
    /// Adds the K² products of one filter and lane inside a unit; `instances` = units × filters × lanes.
    pub unit_tree: AdderTree,
    /// Adds the unit results of one filter and lane across units; `instances` = filters × lanes.
    pub cross_tree: AdderTree,
    /// Accumulators (partial sum + bias + tree), one per filter and lane, `accumulator_bits` wide.
    pub accumulators: RegisterBank,
    /// The K × (K + lanes − 1) window of each unit, shared by its filters.
    pub window: RegisterBank,
    /// The weights a unit uses in a pass (filters × K²), with a shadow copy loaded during
    /// the previous pass; held in the DSP48 B1/B2 registers when multipliers map to DSPs.
    pub weight_regs: RegisterBank,
    /// Requantization lanes (round, shift, saturate, ReLU), one per filter and lane.
    pub requant_lanes: u32,
    /// Pipeline registers of one requantization lane (round-add, then saturate/ReLU).
    pub requant_latency: u32,
    pub adder_mapping: AdderMapping,
}

impl Engine {
    /// Output pixels the engine completes per cycle across all filters.
    pub fn outputs_per_cycle(&self) -> u64 {
        self.filters_per_unit as u64 * self.pixels_per_cycle as u64
    }

    /// Register stages from a window entering the multipliers to the accumulator input.
    pub fn pipeline_depth(&self) -> u32 {
        self.mult.latency + self.unit_tree.depth() + self.cross_tree.depth() + 1
    }
}

/// A counter in a control FSM (LUT6 + CARRY8 incrementer and an FDRE register).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Counter {
    pub name: &'static str,
    /// Counts 0 … limit − 1.
    pub limit: u64,
    pub bits: u32,
}

impl Counter {
    pub fn new(name: &'static str, limit: u64) -> Self {
        Counter {
            name,
            limit,
            bits: bits_for(limit),
        }
    }
}

/// A control state machine.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fsm {
    pub name: &'static str,
    pub states: u32,
    pub counters: Vec<Counter>,
}

/// Sizes of the image as the engine sees it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Geometry {
    pub rows: u32,
    pub cols: u32,
    pub kernel: u32,
    /// (K − 1) / 2 zeros on every side.
    pub pad: u32,
    pub padded_rows: u32,
    pub padded_cols: u32,
    pub input_channels: u32,
    pub filters: u32,
    pub classes: u32,
}

impl Geometry {
    pub fn pixels(&self) -> u64 {
        self.rows as u64 * self.cols as u64
    }
    pub fn padded_pixels(&self) -> u64 {
        self.padded_rows as u64 * self.padded_cols as u64
    }
}

/// The whole hardware of one design point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Plan {
    pub geometry: Geometry,
    pub layers: Vec<LayerPlan>,
    pub engine: Engine,
    pub memories: Vec<Memory>,
    pub fsms: Vec<Fsm>,
    pub arith: Arithmetic,
    pub clock_mhz: f64,
    /// The DDR4 channel feature maps use, when they are off chip.
    pub ddr4: Option<Ddr4>,
    /// The scan geometry in words and every stage's latency and control cycles.
    pub schedule: Schedule,
    /// The DDR4 link as the engine sees it (rate per cycle, staging, controller), when
    /// feature maps are off chip.
    pub dram: Option<DramLink>,
}

/// Bits to hold 0 … n−1 (at least 1).
pub fn bits_for(n: u64) -> u32 {
    if n <= 2 {
        1
    } else {
        64 - (n - 1).leading_zeros()
    }
}

/// ceil(a / b) for positive integers.
pub fn ceil_div(a: u64, b: u64) -> u64 {
    a.div_ceil(b)
}

impl Plan {
    /// Derives the hardware of a validated design point.
    pub fn new(dp: &DesignPoint) -> Plan {
        let n = &dp.network;
        let a = &dp.accelerator;
        let k = n.kernel;
        let pad = (k - 1) / 2;
        let geometry = Geometry {
            rows: n.rows,
            cols: n.cols,
            kernel: k,
            pad,
            padded_rows: n.rows + k - 1,
            padded_cols: n.cols + k - 1,
            input_channels: n.input_channels,
            filters: n.filters,
            classes: n.classes,
        };
        let units = a.conv_units as u64;
        let fpu = a.filters_per_unit as u64;
        let lanes = a.pixels_per_cycle as u64;
        let k2 = (k * k) as u64;

        // Only two input and two output channel counts occur: divide once for each.
        let groups_in = |c: u32| ceil_div(c as u64, units) as u32;
        let groups_out = |c: u32| ceil_div(c as u64, fpu) as u32;
        let (ig_first, ig_hidden) = (groups_in(n.input_channels), groups_in(n.filters));
        let (og_hidden, og_last) = (groups_out(n.filters), groups_out(n.classes));
        let layers: Vec<LayerPlan> = (1..=n.layers)
            .map(|i| {
                let (cin, ig) = if i == 1 {
                    (n.input_channels, ig_first)
                } else {
                    (n.filters, ig_hidden)
                };
                let (cout, og) = if i == n.layers {
                    (n.classes, og_last)
                } else {
                    (n.filters, og_hidden)
                };
                LayerPlan {
                    index: i,
                    in_channels: cin,
                    out_channels: cout,
                    in_groups: ig,
                    out_groups: og,
                    passes: ig * og,
                    relu: i != n.layers,
                    macs: geometry.pixels() * cin as u64 * cout as u64 * k2,
                }
            })
            .collect();

        let product_bits = a.data_bits + a.weight_bits;
        let arith = Arithmetic {
            data_bits: a.data_bits,
            weight_bits: a.weight_bits,
            product_bits,
            accumulator_bits: a.accumulator_bits,
            rounding: a.rounding,
            overflow: a.overflow,
        };
        let unit_tree = AdderTree::new(
            k2 as u32,
            units * fpu * lanes,
            product_bits,
            a.accumulator_bits,
        );
        let cross_tree = AdderTree::new(
            a.conv_units,
            fpu * lanes,
            unit_tree.output_width(),
            a.accumulator_bits,
        );
        let engine = Engine {
            conv_units: a.conv_units,
            filters_per_unit: a.filters_per_unit,
            pixels_per_cycle: a.pixels_per_cycle,
            kernel: k,
            mult: Multipliers {
                count: units * fpu * k2 * lanes,
                a_bits: a.data_bits,
                b_bits: a.weight_bits,
                product_bits,
                // DSP48 A2/B2, M and P registers: the configuration its fmax is quoted for.
                latency: 3,
                shared_operand_group: a.filters_per_unit,
            },
            unit_tree,
            cross_tree,
            accumulators: RegisterBank {
                count: fpu * lanes,
                bits: a.accumulator_bits as u64,
            },
            window: RegisterBank {
                count: units,
                bits: (k as u64) * (k as u64 + lanes - 1) * a.data_bits as u64,
            },
            weight_regs: RegisterBank {
                count: units,
                bits: 2 * fpu * k2 * a.weight_bits as u64,
            },
            requant_lanes: (fpu * lanes) as u32,
            requant_latency: 2,
            adder_mapping: a.adder_mapping,
        };

        let on_chip = |s: Storage| if s == Storage::Ddr4 { Storage::Bram } else { s };
        let ddr = a.feature_storage == Storage::Ddr4;
        // A load reads the previous layer's feature maps, or in DDR4 mode the read FIFO (BRAM).
        let source = if ddr {
            Storage::Bram
        } else {
            a.feature_storage
        };
        let schedule = schedule::schedule(
            &geometry,
            &engine,
            read_latency(on_chip(a.feature_storage)),
            read_latency(source),
            read_latency(a.weight_storage),
        );
        let max_maps = layers
            .iter()
            .map(|l| l.in_channels.max(l.out_channels) as u64)
            .max()
            .unwrap_or(1);
        let dram = ddr.then(|| dram::link(&geometry, a, &a.ddr4, max_maps));
        let memories = memory::memories(
            &geometry,
            &layers,
            a,
            schedule.scan_words_per_row,
            dram.as_ref().map(|d| (d.staging_buffers, d.channels)),
        );
        let fsms = control(&geometry, &layers, &memories, schedule.scan_words_per_row);
        Plan {
            geometry,
            layers,
            engine,
            memories,
            fsms,
            arith,
            clock_mhz: a.clock_mhz,
            ddr4: ddr.then(|| a.ddr4.clone()),
            schedule,
            dram,
        }
    }

    /// Output maps computed by output group `og` of `layer` (the last group may be partial).
    pub fn maps_in_group(&self, layer: &LayerPlan, og: u32) -> u32 {
        let fpu = self.engine.filters_per_unit;
        fpu.min(layer.out_channels - og * fpu)
    }

    /// Units that hold a channel in input group `ig` of `layer` (the last group may be partial).
    pub fn units_in_group(&self, layer: &LayerPlan, ig: u32) -> u32 {
        let u = self.engine.conv_units;
        u.min(layer.in_channels - ig * u)
    }

    /// Total passes of the engine over all layers (the paper's 2D-convolution runs).
    pub fn total_passes(&self) -> u64 {
        self.layers.iter().map(|l| l.passes as u64).sum()
    }

    /// Useful multiply-accumulates of one inference.
    pub fn total_macs(&self) -> u64 {
        // Saturating: the largest validated networks would overflow a plain sum.
        self.layers
            .iter()
            .fold(0u64, |a, l| a.saturating_add(l.macs))
    }

    /// The memory of a role, if the plan has one.
    pub fn memory(&self, role: MemoryRole) -> Option<&Memory> {
        self.memories.iter().find(|m| m.role == role)
    }

    /// Whether no adder-tree stage and no accumulator can overflow whatever the data: every
    /// sum of one output (≤ K²·C_in products of at most 2^(d+w−2) each, plus a bias below
    /// 2^(d+w−1)) fits the accumulator, and no tree stage is capped below its natural width.
    pub fn sums_cannot_overflow(&self) -> bool {
        let a = &self.arith;
        let k2 = (self.geometry.kernel as u128).pow(2);
        let cin = self.layers.iter().map(|l| l.in_channels).max().unwrap_or(1) as u128;
        let worst = (1u128 << (a.data_bits + a.weight_bits - 2)) * (k2 * cin + 2);
        self.engine.unit_tree.is_exact()
            && self.engine.cross_tree.is_exact()
            && worst < (1u128 << (a.accumulator_bits - 1))
    }

    /// Whether the datapath's results can depend on how input channels are grouped into
    /// passes (conv_units): only when a saturating sum can overflow. With wrap-around every
    /// capped stage wraps at the accumulator width, one modulus, so the order is free.
    pub fn numerics_depend_on_grouping(&self) -> bool {
        self.arith.overflow == Overflow::Saturate && !self.sums_cannot_overflow()
    }

    /// Largest input-channel group count of any layer (> 1 means partial sums).
    pub fn max_in_groups(&self) -> u32 {
        self.layers.iter().map(|l| l.in_groups).max().unwrap_or(1)
    }

    /// Cycles to stream one padded image through a unit at `pixels_per_cycle`.
    pub fn stream_cycles_per_pass(&self) -> u64 {
        self.schedule.scan_cycles
    }
}

/// The two FSMs of the paper (layers; loops within a layer) and the address counters they drive.
fn control(g: &Geometry, layers: &[LayerPlan], mems: &[Memory], scan_words: u64) -> Vec<Fsm> {
    let max_og = layers.iter().map(|l| l.out_groups).max().unwrap_or(1) as u64;
    let max_ig = layers.iter().map(|l| l.in_groups).max().unwrap_or(1) as u64;
    let mut loop_counters = Vec::with_capacity(4 + 2 * mems.len());
    loop_counters.extend([
        Counter::new("output_group", max_og),
        Counter::new("input_group", max_ig),
        Counter::new("row", g.padded_rows as u64),
        Counter::new("column", scan_words),
    ]);
    // One read and one write address per memory role; instances of a role run in lockstep.
    // The DDR4 FIFOs' pointers belong to the controller (priced with it).
    for m in mems
        .iter()
        .filter(|m| m.storage != Storage::Ddr4 && m.role != MemoryRole::Ddr4Fifo)
    {
        loop_counters.push(Counter::new(m.role.read_counter(), m.depth));
        loop_counters.push(Counter::new(m.role.write_counter(), m.depth));
    }
    vec![
        Fsm {
            name: "layer",
            states: LAYER_STATES.len() as u32,
            counters: vec![Counter::new("layer", layers.len() as u64)],
        },
        Fsm {
            name: "loop",
            states: LOOP_STATES.len() as u32,
            counters: loop_counters,
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Plan {
        Plan::new(&DesignPoint::paper())
    }

    #[test]
    fn paper_layers_and_passes() {
        let p = paper();
        assert_eq!(p.layers.len(), 11);
        assert_eq!(p.layers[0].in_channels, 16);
        assert_eq!(p.layers[0].passes, 32);
        assert!(p.layers[1..10]
            .iter()
            .all(|l| l.passes == 32 && l.in_groups == 1));
        assert_eq!(p.layers[10].out_channels, 2);
        assert_eq!(p.layers[10].passes, 1);
        assert!(!p.layers[10].relu);
        // DESIGN.md: 321 passes, not the paper's 11 × 32 = 352.
        assert_eq!(p.total_passes(), 321);
    }

    #[test]
    fn paper_macs_are_15_57_g() {
        let m = paper().total_macs();
        assert_eq!(
            m,
            64 * 256 * (16 * 64 * 25 + 9 * 64 * 64 * 25 + 64 * 2 * 25)
        );
        assert!((m as f64 / 1e9 - 15.57).abs() < 0.01);
    }

    #[test]
    fn paper_engine() {
        let e = paper().engine;
        assert_eq!(e.mult.count, 64 * 2 * 25);
        assert_eq!(e.mult.product_bits, 32);
        assert_eq!(e.unit_tree.inputs, 25);
        assert_eq!(e.unit_tree.depth(), 5);
        assert_eq!(e.unit_tree.instances, 128);
        assert_eq!(e.cross_tree.depth(), 6);
        assert_eq!(e.cross_tree.instances, 2);
        assert_eq!(e.unit_tree.output_width(), 37);
        assert_eq!(e.cross_tree.output_width(), 43);
        assert_eq!(e.window.bits, 25 * 16);
    }

    #[test]
    fn paper_memories() {
        let p = paper();
        let lb = p.memory(MemoryRole::LineBuffer).unwrap();
        assert_eq!((lb.count, lb.depth, lb.width), (64, 260, 64));
        let pr = p.memory(MemoryRole::PaddingRam).unwrap();
        assert_eq!((pr.count, pr.depth, pr.width), (64, 68 * 260, 16));
        let fm = p.memory(MemoryRole::FeatureMap).unwrap();
        assert_eq!((fm.count, fm.depth, fm.width), (64, 64 * 256, 16));
        // 256 kbit each, as the paper says.
        assert_eq!(fm.depth * fm.width as u64, 256 * 1024);
        let w = p.memory(MemoryRole::Weights).unwrap();
        assert_eq!(w.depth, (32 * 2 * 25) * 10 + 2 * 25);
        // 64 channels fit 64 units: no partial sums.
        assert!(p.memory(MemoryRole::PartialSum).is_none());
    }

    #[test]
    fn fewer_units_than_channels_needs_partial_sums() {
        let mut dp = DesignPoint::paper();
        dp.accelerator.conv_units = 16;
        let p = Plan::new(&dp);
        assert_eq!(p.layers[1].in_groups, 4);
        assert_eq!(p.layers[1].passes, 4 * 32);
        let ps = p.memory(MemoryRole::PartialSum).unwrap();
        assert_eq!(ps.count, 2);
        assert_eq!(ps.width, 48);
        let pr = p.memory(MemoryRole::PaddingRam).unwrap();
        assert_eq!(pr.depth, 4 * 68 * 260);
    }

    #[test]
    fn paper_sums_cannot_overflow_but_narrow_accumulators_can() {
        let p = paper();
        assert!(p.sums_cannot_overflow());
        assert!(!p.numerics_depend_on_grouping());
        let mut dp = DesignPoint::paper();
        dp.accelerator.accumulator_bits = 36;
        let q = Plan::new(&dp);
        assert!(!q.sums_cannot_overflow());
        assert!(q.numerics_depend_on_grouping());
        dp.accelerator.overflow = Overflow::Wrap;
        assert!(!Plan::new(&dp).numerics_depend_on_grouping());
    }

    #[test]
    fn bits_for_counts() {
        assert_eq!(bits_for(1), 1);
        assert_eq!(bits_for(2), 1);
        assert_eq!(bits_for(3), 2);
        assert_eq!(bits_for(256), 8);
        assert_eq!(bits_for(257), 9);
    }
}
