//! The schedule facts of the engine: the scan geometry in memory words and the latency
//! or control cycles of every stage. Both simulator modes read only these numbers (and
//! the layers), so they can never disagree about a constant.

use super::{ceil_div, Engine, Geometry};
use serde::Serialize;

/// The layer FSM's states in order; entering one costs one cycle in which the state
/// register and the counters it clears update and no data moves.
pub const LAYER_STATES: [&str; 5] = ["idle", "load_input", "run_layer", "copy_maps", "done"];

/// The loop FSM's states with whether they move data. Between two passes the FSM runs
/// `next_pass` (advance the group counters, clear the scan counters) and `load_weights`
/// (swap the shadow weights into the active DSP48 B2 registers): one cycle each.
pub const LOOP_STATES: [(&str, bool); 6] = [
    ("idle", false),
    ("load_weights", false),
    ("fill", true),
    ("stream", true),
    ("drain", true),
    ("next_pass", false),
];

/// Cycles and word counts of every stage of a pass and of a layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Schedule {
    /// Output words per row: ceil(cols / pixels_per_cycle).
    pub out_words_per_row: u64,
    /// Words read past an output word's first column before its K×(K+L−1) window is
    /// complete: ceil((K − 1) / L). Outputs are aligned to the feature-map words.
    pub lookahead_words: u64,
    /// Words the scan reads per padded row: out_words + lookahead. Equals
    /// ceil(padded_cols / L) except when the two remainders add up, where one extra word
    /// of pre-stored zeros ends the row.
    pub scan_words_per_row: u64,
    /// Padding-RAM words of a row that hold real pixels (the ones a load writes; the
    /// zeros around them are pre-stored): floor((pad + cols − 1)/L) − floor(pad/L) + 1.
    pub load_words_per_row: u64,
    /// Words one scan of a padded image reads: padded_rows × scan_words_per_row.
    pub scan_cycles: u64,
    /// Scan cycles before the first valid window: (K − 1) lines + lookahead words (the
    /// read that completes the window counts as streaming).
    pub fill_cycles: u64,
    /// Scan cycles that complete an output word: rows × out_words_per_row.
    pub stream_cycles: u64,
    /// Scan cycles after the fill that complete nothing (row wrap): (rows − 1) × lookahead.
    pub edge_cycles: u64,
    /// Read latency of the padding RAM (the scan's source).
    pub scan_read_latency: u32,
    /// Cycles from the scan reading the word that completes an output word to that word's
    /// write: padding-RAM read + window register + multipliers + in-unit tree + cross-unit
    /// tree + pipeline register + accumulator + requantization/ReLU. Partial sums skip
    /// requantization but are delayed to the same stage, so every pass drains alike.
    pub pass_latency: u32,
    /// Cycles from a load reading its source word to the padding-RAM write: the source's
    /// read latency (feature map, or the DDR4 read FIFO) plus one write register.
    pub copy_latency: u32,
    /// Words one unit's shadow weights hold: filters_per_unit × K² (the load always
    /// fills every slot; a partial last output group loads zeros).
    pub weight_words: u64,
    /// Read latency of the weight memory.
    pub weight_read_latency: u32,
    /// Cycles to fill one unit's shadow weights: weight_words reads (one per cycle, every
    /// unit in parallel) plus the read latency.
    pub weight_load_cycles: u64,
    /// Loop-FSM cycles between passes (its states that move no data).
    pub pass_turnaround: u32,
    /// Layer-FSM cycles to enter the load (or copy) state of a layer.
    pub enter_load_cycles: u32,
    /// Layer-FSM cycles to enter the run state after the load.
    pub enter_run_cycles: u32,
    /// Layer-FSM cycles to enter `done` after the last layer.
    pub finish_cycles: u32,
}

/// Derives the schedule from the geometry, the engine and the memories' read latencies.
pub(super) fn schedule(
    g: &Geometry,
    e: &Engine,
    scan_read_latency: u32,
    source_read_latency: u32,
    weight_read_latency: u32,
) -> Schedule {
    let lanes = e.pixels_per_cycle as u64;
    let k = g.kernel as u64;
    let out_words = ceil_div(g.cols as u64, lanes);
    let look = ceil_div(k - 1, lanes);
    let scan_words = out_words + look;
    let pad = g.pad as u64;
    let load_words = (pad + g.cols as u64 - 1) / lanes - pad / lanes + 1;
    let rows = g.rows as u64;
    let one_cycle_states = LOOP_STATES.iter().filter(|s| !s.1).count() as u32;
    Schedule {
        out_words_per_row: out_words,
        lookahead_words: look,
        scan_words_per_row: scan_words,
        load_words_per_row: load_words,
        scan_cycles: g.padded_rows as u64 * scan_words,
        fill_cycles: (k - 1) * scan_words + look,
        stream_cycles: rows * out_words,
        edge_cycles: (rows - 1) * look,
        scan_read_latency,
        // window register (1) + engine pipeline + accumulator register (1) + requant.
        pass_latency: scan_read_latency + 1 + e.pipeline_depth() + 1 + e.requant_latency,
        copy_latency: source_read_latency + 1,
        weight_words: e.filters_per_unit as u64 * k * k,
        weight_read_latency,
        weight_load_cycles: e.filters_per_unit as u64 * k * k + weight_read_latency as u64,
        // The loop FSM's control-only states other than `idle` run once between passes.
        pass_turnaround: one_cycle_states - 1,
        enter_load_cycles: 1,
        enter_run_cycles: 1,
        finish_cycles: 1,
    }
}
