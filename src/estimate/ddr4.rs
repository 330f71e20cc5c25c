//! The DDR4 memory controller's fabric logic, priced from the primitives it needs (its
//! staging buffers and clock-crossing FIFOs are memories of the Plan, priced with the
//! others). Per channel: a command FSM with refresh, address and burst counters; one bank
//! machine per bank (open-row register, row-hit compare, tRC timer); the user-interface
//! data registers; a packer from engine words to UI words; gray-coded FIFO pointers with
//! two-flop synchronizers. Shared: the read serializers that split UI words into
//! padding-RAM words and the staging-buffer read mux.
//!
//! Not priced (not derivable from the Plan): the PHY (hard XIPHY byte lanes on
//! UltraScale; ISERDES/OSERDES and IDELAY on 7 series) and the calibration microcontroller
//! of the vendor IP (PG150's MicroBlaze MCS), which Vivado reports on top of this.

use super::bram::mux_luts_per_bit;
use super::logic;
use super::Component;
use crate::arch::{bits_for, DramLink, MemoryRole, Plan, UI_DATA_BITS};
use crate::resources::Resources;

/// LUT6s to compare two `bits`-wide values for equality: three bit pairs per LUT6, then
/// an AND of the partial results (six per LUT6).
fn eq_compare_luts(bits: u64) -> u64 {
    let first = bits.div_ceil(3);
    first + if first > 1 { first.div_ceil(6) } else { 0 }
}

/// The controller's components, appended to the estimate when feature maps are in DDR4.
pub fn components(plan: &Plan, d: &DramLink) -> [Component; 4] {
    let ch = d.channels as f64;
    let ui = UI_DATA_BITS as u64;
    // Command FSM, refresh/address/burst counters: as every FSM of the Plan.
    let fsm = logic::fsm(&d.controller).map(|_, v| v * ch);
    // Bank machines: open-row register + valid bit, row-hit compare, tRC timer.
    let (timer_lut, timer_ff) = logic::counter_cost(&d.bank_timer);
    let row = d.row_bits as u64;
    let banks = d.banks as f64 * ch;
    let bank = Resources {
        lut: (eq_compare_luts(row) + timer_lut) as f64 * banks,
        ff: (row + 1 + timer_ff) as f64 * banks,
        ..Resources::default()
    };
    // Data path: UI write and read data registers and byte mask per channel; a packer
    // (engine words shift into a UI-wide register: FDRE only) per channel; the read
    // serializers (a UI-wide shift register each); the staging-buffer read mux.
    let staging = plan.memory(MemoryRole::Ddr4Staging);
    let (st_count, st_width) = staging.map_or((1, 0), |m| (m.count as u64, m.width as u64));
    let datapath = Resources {
        lut: (st_width * mux_luts_per_bit(st_count)) as f64,
        ff: (2 * ui + ui / 8 + ui) as f64 * ch + (d.read_serializers as u64 * ui) as f64,
        ..Resources::default()
    };
    // Clock-crossing FIFOs: binary and gray pointers on each side, two synchronizer flops
    // per gray bit, binary-to-gray XORs, full/empty compares.
    let fifos = plan
        .memory(MemoryRole::Ddr4Fifo)
        .map_or(0, |m| m.count as u64);
    let depth = plan.memory(MemoryRole::Ddr4Fifo).map_or(2, |m| m.depth);
    let p = bits_for(depth) as u64 + 1;
    let per_fifo = Resources {
        // Two incrementers, two gray encoders, two compares.
        lut: (2 * p + 2 * p + 2 * eq_compare_luts(p)) as f64,
        // Binary + gray pointers on both sides, two-flop synchronizers both ways.
        ff: (2 * 2 * p + 2 * 2 * p) as f64,
        ..Resources::default()
    };
    [
        Component {
            name: "DDR4 command FSM and counters",
            primitive: "LUT6 + CARRY8, FDRE",
            resources: fsm,
        },
        Component {
            name: "DDR4 bank machines",
            primitive: "LUT6 + CARRY8, FDRE",
            resources: bank,
        },
        Component {
            name: "DDR4 data path (UI registers, packers, serializers)",
            primitive: "FDRE, LUT6",
            resources: datapath,
        },
        Component {
            name: "DDR4 clock-crossing FIFO control",
            primitive: "LUT6, FDRE",
            resources: per_fifo.map(|_, v| v * fifos as f64),
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{DesignPoint, Storage};
    use crate::device::lookup;

    fn ddr_paper(overlap: bool) -> Plan {
        let mut dp = DesignPoint::paper();
        dp.accelerator.feature_storage = Storage::Ddr4;
        dp.accelerator.ddr4.overlap = overlap;
        Plan::new(&dp)
    }

    #[test]
    fn compare_luts() {
        assert_eq!(eq_compare_luts(3), 1);
        assert_eq!(eq_compare_luts(17), 6 + 1);
        assert_eq!(eq_compare_luts(10), 4 + 1);
    }

    #[test]
    fn ddr4_replaces_feature_bram_with_buffers() {
        let part = lookup("xcku115").unwrap();
        let on = super::super::estimate(&Plan::new(&DesignPoint::paper()), part);
        let off = super::super::estimate(&ddr_paper(true), part);
        let one = super::super::estimate(&ddr_paper(false), part);
        let tiles = |e: &super::super::Estimate, n: &str| {
            e.components
                .iter()
                .find(|c| c.name == n)
                .map(|c| c.resources.bram36)
        };
        // 64 feature maps of 8 tiles leave; 2 × 2 staging maps of 8 tiles and
        // 2 FIFOs of 15 RAMB18 (512 × 36) arrive.
        assert_eq!(tiles(&on, "feature-map memories"), Some(512.0));
        assert_eq!(tiles(&off, "feature-map memories"), Some(0.0));
        assert_eq!(tiles(&off, "DDR4 staging buffers"), Some(32.0));
        assert_eq!(tiles(&one, "DDR4 staging buffers"), Some(16.0));
        assert_eq!(tiles(&off, "DDR4 clock-crossing FIFOs"), Some(15.0));
        assert_eq!(on.total.bram36 - off.total.bram36, 512.0 - 32.0 - 15.0);
        // The controller adds fabric logic.
        assert!(off.total.lut > on.total.lut && off.total.ff > on.total.ff);
        let s: Resources = off.components.iter().map(|c| c.resources).sum();
        assert_eq!(s, off.total);
    }

    #[test]
    fn controller_scales_with_channels() {
        let mut dp = DesignPoint::paper();
        dp.accelerator.feature_storage = Storage::Ddr4;
        let one = Plan::new(&dp);
        dp.accelerator.ddr4.channels = 2;
        let two = Plan::new(&dp);
        let c1 = components(&one, one.dram.as_ref().unwrap());
        let c2 = components(&two, two.dram.as_ref().unwrap());
        assert_eq!(c2[1].resources.ff, 2.0 * c1[1].resources.ff);
        assert_eq!(c2[3].resources.lut, 2.0 * c1[3].resources.lut);
        // Twice the bandwidth needs twice the read serializers (22 → 44 of 512 FF).
        assert_eq!(one.dram.as_ref().unwrap().read_serializers, 22);
        assert_eq!(two.dram.as_ref().unwrap().read_serializers, 44);
    }
}
