//! The paper's reported figures (Table II and its timing), read from
//! `configs/reference/paper_xcku115.toml`. For display and tests only: no model reads it.

use crate::resources::Resources;
use serde::Deserialize;

#[derive(Debug, Clone, Deserialize)]
struct Raw {
    source: String,
    part: String,
    clock_mhz: f64,
    latency_ms: f64,
    cycles_per_pass: f64,
    resources: RawRes,
}

#[derive(Debug, Clone, Deserialize)]
struct RawRes {
    ff: f64,
    lut: f64,
    bram36: f64,
    dsp: f64,
}

/// What the paper reports for its XCKU115 design.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperReference {
    pub source: String,
    pub part: String,
    pub clock_mhz: f64,
    pub latency_ms: f64,
    pub cycles_per_pass: f64,
    /// Table II (URAM: the XCKU115 has none).
    pub resources: Resources,
}

const SRC: &str = include_str!("../configs/reference/paper_xcku115.toml");

/// The paper's Table II and timing.
pub fn paper() -> PaperReference {
    let r: Raw = toml::from_str(SRC).expect("the shipped reference table parses");
    PaperReference {
        source: r.source,
        part: r.part,
        clock_mhz: r.clock_mhz,
        latency_ms: r.latency_ms,
        cycles_per_pass: r.cycles_per_pass,
        resources: Resources {
            lut: r.resources.lut,
            ff: r.resources.ff,
            dsp: r.resources.dsp,
            bram36: r.resources.bram36,
            uram: 0.0,
        },
    }
}

/// Whether a design point is the paper's design (network and accelerator as in
/// `configs/paper_xcku115.toml`, on the XCKU115), so reports can show Table II beside it.
pub fn is_paper_design(dp: &crate::config::DesignPoint, part_name: &str) -> bool {
    let p = crate::config::DesignPoint::paper();
    dp.network == p.network
        && dp.accelerator == p.accelerator
        && part_name.eq_ignore_ascii_case("xcku115")
}

#[cfg(test)]
mod tests {
    #[test]
    fn table_ii() {
        let p = super::paper();
        assert_eq!(p.resources.bram36, 1513.0);
        assert_eq!(p.resources.dsp, 4480.0);
        assert_eq!(p.latency_ms, 16.9);
    }
}
