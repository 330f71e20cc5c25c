//! The per-pass trace: one CSV row per pass, written atomically.

use super::PassRecord;
use crate::error::{Error, Result};
use crate::util::fsio::write_atomic_with;
use std::path::Path;

/// Column names of the trace, in order.
pub const COLUMNS: [&str; 16] = [
    "layer",
    "pass",
    "out_group",
    "in_group",
    "start_cycle",
    "scan_start_cycle",
    "end_cycle",
    "cycles",
    "turnaround_cycles",
    "fill_cycles",
    "stream_cycles",
    "edge_cycles",
    "drain_cycles",
    "stall_weight_load_cycles",
    "stall_ddr4_write_cycles",
    "ddr4_write_bytes",
];

/// The trace as CSV text.
pub fn to_csv(passes: &[PassRecord]) -> Result<Vec<u8>> {
    let err = |e: csv::Error| Error::Invalid(format!("csv: {e}"));
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(COLUMNS).map_err(err)?;
    for p in passes {
        w.write_record(
            [
                p.layer as u64,
                p.pass as u64,
                p.out_group as u64,
                p.in_group as u64,
                p.start,
                p.scan_start,
                p.end,
                p.cycles(),
                p.turnaround,
                p.fill,
                p.stream,
                p.edge,
                p.drain,
                p.stalls.weight_load,
                p.stalls.ddr4_write,
                p.ddr4_write_bytes,
            ]
            .map(|v| v.to_string()),
        )
        .map_err(err)?;
    }
    w.into_inner()
        .map_err(|e| Error::Invalid(format!("csv: {e}")))
}

/// Writes the trace to `path` atomically (no partial file on error).
pub fn write(path: &Path, passes: &[PassRecord]) -> Result<()> {
    let bytes = to_csv(passes)?;
    write_atomic_with(path, |w| w.write_all(&bytes))
}
