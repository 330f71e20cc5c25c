//! Every memory of the engine as (role, count, depth × width, storage).

use super::{ceil_div, Geometry, LayerPlan};
use crate::config::{Accelerator, Storage};
use serde::Serialize;

/// What a memory holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MemoryRole {
    /// K−1 image lines per unit, all lines of a column in one word, read and written every cycle.
    LineBuffer,
    /// The zero-padding dual-port RAM of each unit: its padded input channel(s), zeros pre-stored.
    PaddingRam,
    /// The layer outputs: one memory per output map.
    FeatureMap,
    /// Each unit's weights for every pass it takes part in (loaded into shadow registers).
    Weights,
    /// Biases of every layer, aligned to the products' fractional bits.
    Bias,
    /// Partial sums across input-channel groups, one map per filter of a pass.
    PartialSum,
    /// DDR4 mode: the write-back staging buffers, one pass's output each (per filter).
    Ddr4Staging,
    /// DDR4 mode: the clock-crossing FIFOs between engine and controller (read and write, per channel).
    Ddr4Fifo,
}

impl MemoryRole {
    pub fn name(self) -> &'static str {
        match self {
            MemoryRole::LineBuffer => "line_buffer",
            MemoryRole::PaddingRam => "padding_ram",
            MemoryRole::FeatureMap => "feature_map",
            MemoryRole::Weights => "weights",
            MemoryRole::Bias => "bias",
            MemoryRole::PartialSum => "partial_sum",
            MemoryRole::Ddr4Staging => "ddr4_staging",
            MemoryRole::Ddr4Fifo => "ddr4_fifo",
        }
    }

    pub(super) fn read_counter(self) -> &'static str {
        match self {
            MemoryRole::LineBuffer => "line_buffer_read_addr",
            MemoryRole::PaddingRam => "padding_ram_read_addr",
            MemoryRole::FeatureMap => "feature_map_read_addr",
            MemoryRole::Weights => "weights_read_addr",
            MemoryRole::Bias => "bias_read_addr",
            MemoryRole::PartialSum => "partial_sum_read_addr",
            MemoryRole::Ddr4Staging => "ddr4_staging_read_addr",
            MemoryRole::Ddr4Fifo => "ddr4_fifo_read_addr",
        }
    }

    pub(super) fn write_counter(self) -> &'static str {
        match self {
            MemoryRole::LineBuffer => "line_buffer_write_addr",
            MemoryRole::PaddingRam => "padding_ram_write_addr",
            MemoryRole::FeatureMap => "feature_map_write_addr",
            MemoryRole::Weights => "weights_write_addr",
            MemoryRole::Bias => "bias_write_addr",
            MemoryRole::PartialSum => "partial_sum_write_addr",
            MemoryRole::Ddr4Staging => "ddr4_staging_write_addr",
            MemoryRole::Ddr4Fifo => "ddr4_fifo_write_addr",
        }
    }
}

/// `count` identical simple-dual-port memories of `depth` words of `width` bits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Memory {
    pub role: MemoryRole,
    pub count: u32,
    pub depth: u64,
    pub width: u32,
    pub storage: Storage,
    /// Cycles from read address to data: `read_latency(storage)`.
    pub read_latency: u32,
}

/// Read latency of a memory primitive in the configuration the part database's fmax is
/// quoted for: RAMB36E2/RAMB18E2 with the output register (DO_REG = 1) 2 cycles; URAM288
/// with its output register (OREG) 2; LUTRAM (asynchronous read) plus one FDRE 1. DDR4
/// is reached through `DramLink` instead (0 here).
pub fn read_latency(s: Storage) -> u32 {
    match s {
        Storage::Bram | Storage::Uram => 2,
        Storage::Lutram => 1,
        Storage::Ddr4 => 0,
    }
}

impl Memory {
    /// Bits in one instance.
    pub fn bits(&self) -> u64 {
        self.depth * self.width as u64
    }

    /// Bits in all instances.
    pub fn total_bits(&self) -> u64 {
        self.bits() * self.count as u64
    }
}

/// A memory with the read latency of its storage.
fn mem(role: MemoryRole, count: u32, depth: u64, width: u32, storage: Storage) -> Memory {
    Memory {
        role,
        count,
        depth,
        width,
        storage,
        read_latency: read_latency(storage),
    }
}

/// The memories of the engine, derived from the geometry, the layers and the accelerator;
/// `scan_words` is the padded row length in words (`Schedule::scan_words_per_row`) and
/// `dram` (staging buffers, channels) adds the DDR4 buffers when feature maps are off chip.
pub(super) fn memories(
    g: &Geometry,
    layers: &[LayerPlan],
    a: &Accelerator,
    scan_words: u64,
    dram: Option<(u32, u32)>,
) -> Vec<Memory> {
    let lanes = a.pixels_per_cycle as u64;
    let k = g.kernel as u64;
    let fpu = a.filters_per_unit as u64;
    let k2 = k * k;
    let max_ig = layers.iter().map(|l| l.in_groups).max().unwrap_or(1) as u64;
    let max_cout = layers.iter().map(|l| l.out_channels).max().unwrap_or(1);
    // Feature maps off chip keep the padding RAMs (the layer input) and partial sums on chip.
    let on_chip = |s: Storage| if s == Storage::Ddr4 { Storage::Bram } else { s };
    let map_words = g.rows as u64 * ceil_div(g.cols as u64, lanes);
    let word = lanes as u32 * a.data_bits;
    let mut v = Vec::with_capacity(8);
    if k > 1 {
        v.push(mem(
            MemoryRole::LineBuffer,
            a.conv_units,
            scan_words,
            ((k - 1) * lanes) as u32 * a.data_bits,
            a.line_buffer_storage,
        ));
    }
    v.push(mem(
        MemoryRole::PaddingRam,
        a.conv_units,
        max_ig * g.padded_rows as u64 * scan_words,
        word,
        on_chip(a.feature_storage),
    ));
    v.push(mem(
        MemoryRole::FeatureMap,
        max_cout,
        map_words,
        word,
        a.feature_storage,
    ));
    let weight_words: u64 = layers
        .iter()
        .map(|l| l.in_groups as u64 * l.out_groups as u64 * fpu * k2)
        .sum();
    v.push(mem(
        MemoryRole::Weights,
        a.conv_units,
        weight_words,
        a.weight_bits,
        a.weight_storage,
    ));
    v.push(mem(
        MemoryRole::Bias,
        1,
        layers.iter().map(|l| l.out_channels as u64).sum(),
        a.data_bits + a.weight_bits,
        Storage::Lutram,
    ));
    if max_ig > 1 {
        v.push(mem(
            MemoryRole::PartialSum,
            a.filters_per_unit,
            map_words,
            lanes as u32 * a.accumulator_bits,
            on_chip(a.feature_storage),
        ));
    }
    if let Some((buffers, channels)) = dram {
        v.push(mem(
            MemoryRole::Ddr4Staging,
            buffers * a.filters_per_unit,
            map_words,
            word,
            Storage::Bram,
        ));
        v.push(mem(
            MemoryRole::Ddr4Fifo,
            2 * channels,
            super::dram::FIFO_DEPTH,
            super::dram::UI_DATA_BITS,
            Storage::Bram,
        ));
    }
    v
}
