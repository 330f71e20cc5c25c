//! The resource estimator: reads only the `arch::Plan` (and the part's family) and prices
//! every component in DSP48, block RAM, URAM, LUT and FF, each by its primitive.

pub mod bram;
pub mod ddr4;
pub mod dsp;
pub mod fit;
pub mod logic;

pub use fit::{check_fit, Fit, Violation};

use crate::arch::{MemoryRole, Plan};
use crate::config::{AdderMapping, Storage};
use crate::device::{Family, Part};
use crate::resources::Resources;
use serde::Serialize;

/// One line of the breakdown.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Component {
    pub name: &'static str,
    /// What implements it.
    pub primitive: &'static str,
    pub resources: Resources,
}

/// A memory of the Plan with the primitive shape it maps to.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MemoryMap {
    pub role: MemoryRole,
    pub count: u32,
    pub depth: u64,
    pub width: u32,
    pub storage: Storage,
    pub mapping: bram::Mapping,
    pub total: Resources,
}

/// Totals and their breakdown.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Estimate {
    pub total: Resources,
    pub components: Vec<Component>,
    pub dsp: dsp::DspCount,
}

/// Every memory with its mapping (for the report's memory table).
pub fn memory_maps(plan: &Plan, family: Family) -> Vec<MemoryMap> {
    plan.memories
        .iter()
        .map(|m| memory_map(m, family))
        .collect()
}

/// One memory with its mapping.
pub fn memory_map(m: &crate::arch::Memory, family: Family) -> MemoryMap {
    let mapping = bram::map_memory(m, family);
    MemoryMap {
        role: m.role,
        count: m.count,
        depth: m.depth,
        width: m.width,
        storage: m.storage,
        mapping,
        total: mapping.per_instance.map(|_, v| v * m.count as f64),
    }
}

fn memory_component_name(role: MemoryRole) -> &'static str {
    match role {
        MemoryRole::LineBuffer => "line buffers",
        MemoryRole::PaddingRam => "zero-padding RAMs",
        MemoryRole::FeatureMap => "feature-map memories",
        MemoryRole::Weights => "weight memories",
        MemoryRole::Bias => "bias memory",
        MemoryRole::PartialSum => "partial-sum memories",
        MemoryRole::Ddr4Staging => "DDR4 staging buffers",
        MemoryRole::Ddr4Fifo => "DDR4 clock-crossing FIFOs",
    }
}

fn storage_primitive(s: Storage, family: Family) -> &'static str {
    match (s, family) {
        (Storage::Bram, _) => "RAMB36E2/RAMB18E2",
        (Storage::Uram, _) => "URAM288",
        (Storage::Lutram, Family::Zynq7000 | Family::Virtex7) => "RAM64M (LUTRAM)",
        (Storage::Lutram, _) => "RAM64M8 (LUTRAM)",
        (Storage::Ddr4, _) => "off chip (DDR4)",
    }
}

/// Estimates the resources of a plan on a part.
pub fn estimate(plan: &Plan, part: &Part) -> Estimate {
    let family = part.family;
    let e = &plan.engine;
    let dsp = dsp::count(plan, family);
    let dsp_name = family.dsp_name();
    let mut c: Vec<Component> = Vec::with_capacity(24);

    c.push(Component {
        name: "multipliers",
        primitive: dsp_name,
        resources: Resources {
            dsp: dsp.multipliers as f64,
            ..Resources::default()
        },
    });
    let unit_tree = match e.adder_mapping {
        AdderMapping::Fabric => logic::tree_fabric(&e.unit_tree, 0),
        AdderMapping::Dsp => Resources {
            dsp: dsp.tree_adders as f64,
            ..logic::tree_passthrough_ff(&e.unit_tree)
        },
    };
    c.push(Component {
        name: "in-unit adder trees",
        primitive: match e.adder_mapping {
            AdderMapping::Fabric => "LUT6 + CARRY8, FDRE",
            AdderMapping::Dsp => "DSP48 post-adder cascade + ALU, FDRE",
        },
        resources: unit_tree,
    });
    c.push(Component {
        name: "cross-unit adder trees",
        primitive: "LUT6 + CARRY8, FDRE",
        resources: logic::tree_fabric(&e.cross_tree, 0),
    });
    c.push(Component {
        name: "window registers",
        primitive: "FDRE",
        resources: Resources {
            ff: e.window.total_bits() as f64,
            ..Resources::default()
        },
    });
    c.push(Component {
        name: "weight registers",
        primitive: "DSP48 B1/B2 (double-buffered, no fabric)",
        resources: Resources::default(),
    });
    c.push(Component {
        name: "accumulators",
        primitive: "LUT6 + CARRY8, FDRE",
        resources: logic::accumulators(plan),
    });
    let rq = logic::requant_lane(plan.arith.accumulator_bits, plan.arith.data_bits);
    c.push(Component {
        name: "requantize + ReLU",
        primitive: "LUT6, FDRE",
        resources: rq.map(|_, v| v * e.requant_lanes as f64),
    });
    for mm in plan.memories.iter().map(|m| memory_map(m, family)) {
        c.push(Component {
            name: memory_component_name(mm.role),
            primitive: storage_primitive(mm.storage, family),
            resources: mm.total,
        });
    }
    // Each padding RAM's write port takes either the host input (layer 1) or its
    // feature map (later layers): a 2:1 mux per bit.
    let pad_width = plan
        .memory(MemoryRole::PaddingRam)
        .map_or(0, |m| m.width as u64);
    // One write enable per on-chip feature map (off-chip maps are written by the DDR4 path).
    let fm_count = plan
        .memory(MemoryRole::FeatureMap)
        .filter(|m| m.storage != crate::config::Storage::Ddr4)
        .map_or(0, |m| m.count as u64);
    c.push(Component {
        name: "padding-RAM input mux",
        primitive: "LUT6",
        resources: Resources {
            lut: (e.conv_units as u64 * pad_width) as f64,
            ..Resources::default()
        },
    });
    c.push(Component {
        name: "feature-map write enables",
        primitive: "LUT6",
        resources: Resources {
            lut: fm_count as f64,
            ..Resources::default()
        },
    });
    c.push(Component {
        name: "control FSMs and address counters",
        primitive: "LUT6 + CARRY8, FDRE",
        resources: plan.fsms.iter().map(logic::fsm).sum(),
    });

    if let Some(d) = &plan.dram {
        c.extend(ddr4::components(plan, d));
    }

    let total = c.iter().map(|x| x.resources).sum();
    Estimate {
        total,
        components: c,
        dsp,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DesignPoint;
    use crate::device::lookup;

    fn paper() -> Estimate {
        estimate(
            &Plan::new(&DesignPoint::paper()),
            lookup("xcku115").unwrap(),
        )
    }

    #[test]
    fn paper_bram_from_the_memory_organization() {
        let e = paper();
        let tiles = |n: &str| {
            e.components
                .iter()
                .find(|c| c.name == n)
                .unwrap()
                .resources
                .bram36
        };
        assert_eq!(tiles("line buffers"), 64.0);
        assert_eq!(tiles("zero-padding RAMs"), 576.0);
        assert_eq!(tiles("feature-map memories"), 512.0);
        assert_eq!(tiles("weight memories"), 512.0);
        assert_eq!(e.total.bram36, 1664.0);
        // Within the issue's ±15 % of the paper's 1,513 tiles.
        assert!((e.total.bram36 / 1513.0 - 1.0).abs() < 0.15);
    }

    #[test]
    fn paper_dsp_is_multipliers_plus_alu_adders() {
        let e = paper();
        assert_eq!(e.total.dsp, 3200.0 + 1536.0);
    }

    #[test]
    fn totals_are_the_sum_of_components() {
        let e = paper();
        let s: Resources = e.components.iter().map(|c| c.resources).sum();
        assert_eq!(s, e.total);
    }
}
