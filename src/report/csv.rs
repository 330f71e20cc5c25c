//! CSV writers (plain files users load in pandas).

use crate::error::{Error, Result};
use crate::evaluate::Evaluation;

/// The breakdown of one design point: one component per row, then a total row.
pub fn breakdown(ev: &Evaluation) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let err = |e: csv::Error| Error::Invalid(format!("csv: {e}"));
    w.write_record([
        "component",
        "primitive",
        "lut",
        "ff",
        "dsp",
        "bram36",
        "uram",
    ])
    .map_err(err)?;
    let rows = ev
        .estimate
        .components
        .iter()
        .map(|c| (c.name, c.primitive, c.resources))
        .chain(std::iter::once(("total", "", ev.estimate.total)));
    for (n, p, r) in rows {
        w.write_record([
            n.to_string(),
            p.to_string(),
            r.lut.to_string(),
            r.ff.to_string(),
            r.dsp.to_string(),
            r.bram36.to_string(),
            r.uram.to_string(),
        ])
        .map_err(err)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::Invalid(format!("csv: {e}")))?;
    Ok(String::from_utf8(bytes).expect("csv is utf-8"))
}
