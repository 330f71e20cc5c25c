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

/// The memories of the engine, derived from the geometry, the layers and the accelerator.
pub(super) fn memories(g: &Geometry, layers: &[LayerPlan], a: &Accelerator) -> Vec<Memory> {
    let lanes = a.pixels_per_cycle as u64;
    let k = g.kernel as u64;
    let fpu = a.filters_per_unit as u64;
    let k2 = k * k;
    let max_ig = layers.iter().map(|l| l.in_groups).max().unwrap_or(1) as u64;
    let max_cout = layers.iter().map(|l| l.out_channels).max().unwrap_or(1);
    // Feature maps off chip keep the padding RAMs (the layer input) and partial sums on chip.
    let on_chip = |s: Storage| if s == Storage::Ddr4 { Storage::Bram } else { s };
    let padded_words_per_row = ceil_div(g.padded_cols as u64, lanes);
    let mut v = Vec::with_capacity(6);
    if k > 1 {
        v.push(Memory {
            role: MemoryRole::LineBuffer,
            count: a.conv_units,
            depth: padded_words_per_row,
            width: ((k - 1) * lanes) as u32 * a.data_bits,
            storage: a.line_buffer_storage,
        });
    }
    v.push(Memory {
        role: MemoryRole::PaddingRam,
        count: a.conv_units,
        depth: max_ig * g.padded_rows as u64 * padded_words_per_row,
        width: lanes as u32 * a.data_bits,
        storage: on_chip(a.feature_storage),
    });
    v.push(Memory {
        role: MemoryRole::FeatureMap,
        count: max_cout,
        depth: g.rows as u64 * ceil_div(g.cols as u64, lanes),
        width: lanes as u32 * a.data_bits,
        storage: a.feature_storage,
    });
    let weight_words: u64 = layers
        .iter()
        .map(|l| l.in_groups as u64 * l.out_groups as u64 * fpu * k2)
        .sum();
    v.push(Memory {
        role: MemoryRole::Weights,
        count: a.conv_units,
        depth: weight_words,
        width: a.weight_bits,
        storage: a.weight_storage,
    });
    v.push(Memory {
        role: MemoryRole::Bias,
        count: 1,
        depth: layers.iter().map(|l| l.out_channels as u64).sum(),
        width: a.data_bits + a.weight_bits,
        storage: Storage::Lutram,
    });
    if max_ig > 1 {
        v.push(Memory {
            role: MemoryRole::PartialSum,
            count: a.filters_per_unit,
            depth: g.rows as u64 * ceil_div(g.cols as u64, lanes),
            width: lanes as u32 * a.accumulator_bits,
            storage: on_chip(a.feature_storage),
        });
    }
    v
}
