//! Feature maps in external DDR4 (the paper's future work): the link's sustained rate in
//! engine cycles, the transfer granularity, and the controller's structure the estimator
//! prices. Derived once in `Plan::new` from the `[accelerator.ddr4]` table.

use super::{bits_for, ceil_div, Counter, Fsm, Geometry};
use crate::config::{Accelerator, Ddr4};
use serde::Serialize;

/// Fraction bits of `bytes_per_cycle_q16`: rates are fixed point so both simulator modes
/// count the same integers.
pub const RATE_FRAC_BITS: u32 = 16;

/// One DDR4 burst on a ×64 channel: BL8 × 8 bytes (JEDEC JESD79-4).
pub const BURST_BYTES: u64 = 64;

/// Data bits per controller user-interface word of one ×64 channel at the 4:1 PHY ratio:
/// 8 beats × 64 bits (Xilinx PG150's app_wdf_data / app_rd_data width).
pub const UI_DATA_BITS: u32 = 512;

/// Depth of each clock-crossing FIFO between the engine and the controller: one block RAM
/// deep in its widest mode (512 words; 32 KiB per FIFO at 512 bits), enough to ride out
/// a refresh (tRFC ≈ 350 ns ≈ 120 cycles).
pub const FIFO_DEPTH: u64 = 512;

/// Assumed read latency, request to first data, in ns: CL17 at DDR4-2400 (14 ns) plus
/// the controller's and PHY's pipelines. An assumption (not from a datasheet); it only
/// delays the start of each layer's read phase.
pub const READ_LATENCY_NS: f64 = 100.0;

/// Banks per DDR4 device: 4 bank groups × 4 banks, one bank machine each in the controller.
pub const BANKS: u32 = 16;

/// Row-address bits of an 8 Gb ×8 DDR4 device (64 K rows) plus one for 16 Gb parts.
pub const ROW_BITS: u32 = 17;

/// Controller (UI) clock in MHz: DDR4-2400 runs its memory clock at 1200 MHz, the UI at 1/4.
pub const UI_CLOCK_MHZ: f64 = 300.0;

/// Average refresh interval tREFI in ns (JESD79-4, ≤ 85 °C).
pub const T_REFI_NS: f64 = 7800.0;

/// Row cycle time tRC in ns (DDR4-2400): the longest per-bank timer a bank machine runs.
pub const T_RC_NS: f64 = 46.0;

/// The DDR4 link as the engine sees it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DramLink {
    pub channels: u32,
    /// Whether write-backs overlap compute (two staging buffers) or not (one).
    pub overlap: bool,
    /// channels × channel_gbps, GB/s.
    pub peak_gbps: f64,
    /// peak × burst_efficiency, GB/s.
    pub sustained_gbps: f64,
    /// Sustained bytes per engine cycle, fixed point with `RATE_FRAC_BITS` fraction bits
    /// (floored): sustained_gbps × 1e9 / (clock_mhz × 1e6) × 2^16. 0 means no bandwidth.
    pub bytes_per_cycle_q16: u64,
    /// Bytes one feature map occupies, rounded up to whole bursts (each map contiguous).
    pub map_bytes: u64,
    /// `READ_LATENCY_NS` in engine cycles (rounded up).
    pub read_latency: u32,
    /// Staging buffers for the write-back, each one pass's output (2 = ping-pong).
    pub staging_buffers: u32,
    /// Serializers that split UI words into padding-RAM words on the read side: enough
    /// to absorb the sustained rate, ceil(bytes per cycle / bytes per padding-RAM word),
    /// at most one per unit.
    pub read_serializers: u32,
    /// Byte-address bits of the feature-map region (all maps of a layer's input and output).
    pub address_bits: u32,
    /// Bank machines per channel (`BANKS`).
    pub banks: u32,
    /// Row-address bits each bank machine holds and compares (`ROW_BITS`).
    pub row_bits: u32,
    /// The controller's command FSM (one per channel) and its counters.
    pub controller: Fsm,
    /// One bank machine's open-row timer (per bank, per channel).
    pub bank_timer: Counter,
}

impl DramLink {
    /// Cycles the link needs to move `bytes` (ceil(bytes / rate)); `None` without bandwidth.
    pub fn transfer_cycles(&self, bytes: u64) -> Option<u64> {
        if self.bytes_per_cycle_q16 == 0 {
            return None;
        }
        // u64 arithmetic while it cannot overflow (a sweep's hot path), u128 beyond.
        if bytes < 1 << (63 - RATE_FRAC_BITS) {
            return Some((bytes << RATE_FRAC_BITS).div_ceil(self.bytes_per_cycle_q16));
        }
        let num = (bytes as u128) << RATE_FRAC_BITS;
        Some(num.div_ceil(self.bytes_per_cycle_q16 as u128) as u64)
    }
}

/// Derives the link for an accelerator whose feature maps live in DDR4.
pub(super) fn link(g: &Geometry, a: &Accelerator, d: &Ddr4, max_maps: u64) -> DramLink {
    let lanes = a.pixels_per_cycle as u64;
    let peak = d.channels as f64 * d.channel_gbps;
    let sustained = peak * d.burst_efficiency;
    let per_cycle = sustained * 1e3 / a.clock_mhz;
    let q = per_cycle * (1u64 << RATE_FRAC_BITS) as f64;
    let bytes_per_cycle_q16 = if q.is_finite() && q > 0.0 {
        q.min(u64::MAX as f64 / 2.0) as u64
    } else {
        0
    };
    let words = g.rows as u64 * ceil_div(g.cols as u64, lanes);
    let map_bytes = ceil_div(words * lanes * a.data_bits as u64, 8 * BURST_BYTES) * BURST_BYTES;
    let read_latency = (READ_LATENCY_NS * a.clock_mhz / 1e3).ceil().max(0.0) as u32;
    let word_bytes = lanes * a.data_bits as u64 / 8;
    let serializers =
        ((per_cycle / word_bytes.max(1) as f64).ceil() as u64).clamp(1, a.conv_units as u64) as u32;
    let region = 2 * max_maps * map_bytes;
    let address_bits = bits_for(region.max(2));
    let ui = |ns: f64| (ns * UI_CLOCK_MHZ / 1e3).ceil() as u64;
    let controller = Fsm {
        name: "ddr4_controller",
        // init, idle, activate, read, write, precharge, refresh
        states: 7,
        counters: vec![
            Counter::new("refresh_interval", ui(T_REFI_NS)),
            Counter::new("read_address", ceil_div(region, BURST_BYTES)),
            Counter::new("write_address", ceil_div(region, BURST_BYTES)),
            Counter::new("burst", ceil_div(max_maps * map_bytes, BURST_BYTES)),
        ],
    };
    DramLink {
        channels: d.channels,
        overlap: d.overlap,
        peak_gbps: peak,
        sustained_gbps: sustained,
        bytes_per_cycle_q16,
        map_bytes,
        read_latency,
        staging_buffers: if d.overlap { 2 } else { 1 },
        read_serializers: serializers,
        address_bits,
        banks: BANKS,
        row_bits: ROW_BITS,
        controller,
        bank_timer: Counter::new("bank_timer", ui(T_RC_NS)),
    }
}
