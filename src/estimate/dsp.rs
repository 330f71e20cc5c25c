//! DSP48 slices: multipliers mapped by operand width, WP486 packing of two narrow
//! products that share an operand, and the in-unit adders placed in DSP ALUs.

use crate::arch::{ceil_div, Plan};
use crate::config::AdderMapping;
use crate::device::Family;
use serde::Serialize;

/// DSP slices for one signed `a × b` product on a slice with a `pa × pb` signed multiplier.
/// A wider operand is split into a signed top chunk of the port's width and unsigned lower
/// chunks one bit narrower; every pair of chunks is one slice. Both orientations are tried.
pub fn dsp_per_multiplier(a: u32, b: u32, (pa, pb): (u32, u32)) -> u64 {
    let chunks = |bits: u32, port: u32| -> u64 {
        if bits <= port {
            1
        } else {
            1 + ceil_div((bits - port) as u64, (port - 1) as u64)
        }
    };
    (chunks(a, pa) * chunks(b, pb)).min(chunks(a, pb) * chunks(b, pa))
}

/// Whether two products sharing one operand pack into one DSP48E2 (WP486: both weights
/// side by side on the 27-bit pre-adder path, the shared activation on B, ≤ 8 bits each).
pub fn packs_two(plan: &Plan, family: Family) -> bool {
    let m = &plan.engine.mult;
    family.dsp_name() == "DSP48E2" && m.a_bits <= 8 && m.b_bits <= 8 && m.shared_operand_group >= 2
}

/// DSP slices of the engine, by use.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DspCount {
    /// Slices computing products.
    pub multipliers: u64,
    /// Slices used as two-input adders (ALU mode) in the in-unit trees.
    pub tree_adders: u64,
    /// Whether pairs of products share a slice (WP486).
    pub packed: bool,
    /// In-unit adders absorbed by the multipliers' post-adders through the PCIN cascade.
    pub absorbed_adders: u64,
}

impl DspCount {
    pub fn total(&self) -> u64 {
        self.multipliers + self.tree_adders
    }
}

/// Counts the DSP slices a plan needs on a family.
pub fn count(plan: &Plan, family: Family) -> DspCount {
    let e = &plan.engine;
    let m = &e.mult;
    let packed = packs_two(plan, family);
    let per_product = dsp_per_multiplier(m.a_bits, m.b_bits, family.dsp_operands());
    let multipliers = if packed {
        // Filters of a unit pair up; an odd filter out keeps a slice of its own.
        let taps = m.count / e.filters_per_unit as u64;
        taps * ceil_div(e.filters_per_unit as u64, 2)
    } else {
        m.count * per_product
    };
    let (tree_adders, absorbed_adders) = match e.adder_mapping {
        AdderMapping::Fabric => (0, 0),
        AdderMapping::Dsp => {
            let t = &e.unit_tree;
            // Unpacked single-slice products: each pair of the first level is summed by the
            // second product's slice (P = A·B + PCIN). Packed or multi-slice products cannot.
            let absorbed = if !packed && per_product == 1 {
                t.stages.first().map_or(0, |s| s.adders as u64)
            } else {
                0
            };
            // Every other adder is one slice per 48 bits of the ALU.
            let alu: u64 = t
                .stages
                .iter()
                .enumerate()
                .map(|(i, s)| {
                    let n = if i == 0 {
                        s.adders as u64 - absorbed
                    } else {
                        s.adders as u64
                    };
                    n * ceil_div(s.width as u64, 48)
                })
                .sum();
            (alu * t.instances, absorbed * t.instances)
        }
    };
    DspCount {
        multipliers,
        tree_adders,
        packed,
        absorbed_adders,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DesignPoint;

    const E2: (u32, u32) = (27, 18);

    #[test]
    fn operand_widths() {
        assert_eq!(dsp_per_multiplier(16, 16, E2), 1);
        assert_eq!(dsp_per_multiplier(27, 18, E2), 1);
        assert_eq!(dsp_per_multiplier(18, 27, E2), 1);
        assert_eq!(dsp_per_multiplier(27, 27, E2), 2);
        assert_eq!(dsp_per_multiplier(32, 32, E2), 4);
        assert_eq!(dsp_per_multiplier(25, 18, (25, 18)), 1);
        assert_eq!(dsp_per_multiplier(26, 18, (25, 18)), 2);
    }

    #[test]
    fn paper_point_dsps() {
        let plan = Plan::new(&DesignPoint::paper());
        let c = count(&plan, Family::KintexUltrascale);
        assert_eq!(c.multipliers, 3200);
        // 24 adders per tree: 12 absorbed by the cascade, 12 in ALUs, 128 trees.
        assert_eq!(c.absorbed_adders, 12 * 128);
        assert_eq!(c.tree_adders, 12 * 128);
        assert!(!c.packed);
    }

    #[test]
    fn eight_bit_products_pack_in_pairs() {
        let mut dp = DesignPoint::paper();
        dp.accelerator.data_bits = 8;
        dp.accelerator.weight_bits = 8;
        dp.accelerator.accumulator_bits = 32;
        dp.accelerator.adder_mapping = AdderMapping::Fabric;
        let plan = Plan::new(&dp);
        let c = count(&plan, Family::KintexUltrascale);
        assert!(c.packed);
        assert_eq!(c.multipliers, 1600);
        // DSP48E1 has no WP486 packing.
        assert_eq!(count(&plan, Family::Virtex7).multipliers, 3200);
    }
}
