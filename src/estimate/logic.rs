//! LUT and FF of the engine's fabric logic, from first principles: one LUT6 per bit of a
//! two-input adder (the carry runs in CARRY8/CARRY4), one FDRE per stored bit, LUT6s as
//! 4:1 multiplexers. Nothing here is fitted to a synthesis report.

use crate::arch::{AdderTree, Fsm, Plan};
use crate::resources::Resources;

/// LUT and FF of `tree` built in fabric, skipping the first `skip_stages` stages (in DSPs).
/// Every stage registers all its outputs (adders and an odd pass-through value).
pub fn tree_fabric(tree: &AdderTree, skip_stages: usize) -> Resources {
    let mut lut = 0u64;
    let mut ff = 0u64;
    for s in tree.stages.iter().skip(skip_stages) {
        lut += s.adders as u64 * s.width as u64;
        ff += s.outputs as u64 * s.width as u64;
    }
    Resources {
        lut: (lut * tree.instances) as f64,
        ff: (ff * tree.instances) as f64,
        ..Resources::default()
    }
}

/// Registers an in-DSP tree still needs in fabric: the odd values that skip an adder level
/// after the first (the first level's odd value rides in its multiplier's P register).
pub fn tree_passthrough_ff(tree: &AdderTree) -> Resources {
    let ff: u64 = tree
        .stages
        .iter()
        .skip(1)
        .map(|s| (s.outputs - s.adders) as u64 * s.width as u64)
        .sum();
    Resources {
        ff: (ff * tree.instances) as f64,
        ..Resources::default()
    }
}

/// One requantization lane: a rounding adder over the accumulator, a barrel shifter to
/// data_bits (LUT6 4:1 mux levels over the shift amount), saturation compare, ReLU gating;
/// two register stages.
pub fn requant_lane(acc_bits: u32, data_bits: u32) -> Resources {
    let acc = acc_bits as u64;
    let d = data_bits as u64;
    let shift_levels = (crate::arch::bits_for(acc) as u64).div_ceil(2);
    // Saturation: are the bits above data_bits all equal to the sign? ~one LUT6 per 6 bits.
    let sat = (acc - d).div_ceil(6) + d;
    Resources {
        lut: (acc + d * shift_levels + sat + d) as f64,
        ff: (acc + d) as f64,
        ..Resources::default()
    }
}

/// LUT and FF of the control FSMs: one-hot state registers with ~2 LUTs of next-state
/// logic per state; each counter an incrementer (one LUT per bit on the carry chain), its
/// register, and a terminal-count compare (a LUT6 compares 6 bits, a second level joins).
pub fn fsm(f: &Fsm) -> Resources {
    let mut lut = 2 * f.states as u64;
    let mut ff = f.states as u64;
    for c in &f.counters {
        let (l, r) = counter_cost(c);
        lut += l;
        ff += r;
    }
    Resources {
        lut: lut as f64,
        ff: ff as f64,
        ..Resources::default()
    }
}

/// LUT and FF of one counter: incrementer, register, terminal-count compare.
pub fn counter_cost(c: &crate::arch::Counter) -> (u64, u64) {
    let b = c.bits as u64;
    (b + b.div_ceil(6) + 1, b)
}

/// Accumulators: an adder of accumulator_bits per lane plus, when partial sums exist, a 2:1
/// mux choosing bias or partial sum as the other addend (one LUT per bit).
pub fn accumulators(plan: &Plan) -> Resources {
    let a = &plan.engine.accumulators;
    let muxed = plan.max_in_groups() > 1;
    let per_bit = if muxed { 2 } else { 1 };
    Resources {
        lut: (a.count * a.bits * per_bit) as f64,
        ff: a.total_bits() as f64,
        ..Resources::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fabric_tree_prices_each_bit() {
        let t = AdderTree::new(4, 2, 10, 48);
        // Stage 1: 2 adders × 11 bits, stage 2: 1 adder × 12 bits, × 2 instances.
        let r = tree_fabric(&t, 0);
        assert_eq!(r.lut, ((2 * 11 + 12) * 2) as f64);
        assert_eq!(r.ff, ((2 * 11 + 12) * 2) as f64);
        assert_eq!(tree_fabric(&t, 1).lut, (12 * 2) as f64);
    }

    #[test]
    fn passthrough_of_25_tree() {
        // 25 → 13 → 7 → 4 → 2 → 1: odd values at stages 2 (34 bits) and 3 (35 bits).
        let t = AdderTree::new(25, 1, 32, 48);
        assert_eq!(tree_passthrough_ff(&t).ff, (34 + 35) as f64);
    }
}
