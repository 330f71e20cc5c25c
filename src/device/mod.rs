//! The part database: datasheet capacities (LUT, FF, DSP, 36 kbit block-RAM tiles, URAM)
//! and per-speed-grade maximum clocks of the DSP48 and block RAM primitives.

mod db;

pub use db::builtin;

use crate::config::locate::parse_toml;
use crate::error::{Error, Result};
use crate::resources::Resources;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Device family: decides the DSP primitive, the carry chain and whether URAM exists.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    Zynq7000,
    Virtex7,
    KintexUltrascale,
    VirtexUltrascale,
    KintexUltrascalePlus,
    VirtexUltrascalePlus,
    ZynqUltrascalePlus,
    AlveoUltrascalePlus,
}

impl Family {
    /// The multiplier operand widths of the family's DSP slice (signed A × B).
    pub fn dsp_operands(self) -> (u32, u32) {
        match self {
            // DSP48E1: 25 × 18 signed multiplier.
            Family::Zynq7000 | Family::Virtex7 => (25, 18),
            // DSP48E2: 27 × 18 signed multiplier.
            _ => (27, 18),
        }
    }

    /// The DSP primitive's name, for reports.
    pub fn dsp_name(self) -> &'static str {
        match self {
            Family::Zynq7000 | Family::Virtex7 => "DSP48E1",
            _ => "DSP48E2",
        }
    }

    /// Bits a carry primitive spans (CARRY4 in 7 series, CARRY8 in UltraScale and later).
    pub fn carry_bits(self) -> u32 {
        match self {
            Family::Zynq7000 | Family::Virtex7 => 4,
            _ => 8,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Family::Zynq7000 => "Zynq-7000",
            Family::Virtex7 => "Virtex-7",
            Family::KintexUltrascale => "Kintex UltraScale",
            Family::VirtexUltrascale => "Virtex UltraScale",
            Family::KintexUltrascalePlus => "Kintex UltraScale+",
            Family::VirtexUltrascalePlus => "Virtex UltraScale+",
            Family::ZynqUltrascalePlus => "Zynq UltraScale+",
            Family::AlveoUltrascalePlus => "Alveo (UltraScale+)",
        }
    }
}

/// Maximum clocks of one speed grade, from the family's DC and AC switching datasheet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedGrade {
    /// The grade as ordered, e.g. "-2".
    pub grade: String,
    /// DSP48 with every pipeline register used, MHz.
    pub dsp_fmax_mhz: f64,
    /// Block RAM (no ECC, output register used), MHz.
    pub bram_fmax_mhz: f64,
    /// URAM288, MHz (UltraScale+ parts with URAM).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uram_fmax_mhz: Option<f64>,
}

/// A part as described in TOML (a database entry, or a user's custom part).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartSpec {
    pub name: String,
    pub family: Family,
    pub lut: u64,
    pub ff: u64,
    pub dsp: u64,
    /// 36 kbit block-RAM tiles (RAMB36E2; each splits into two RAMB18E2).
    pub bram36: u64,
    /// URAM288 blocks.
    #[serde(default)]
    pub uram: u64,
    pub speed_grades: Vec<SpeedGrade>,
}

/// A resolved part: its capacities and clock limits.
pub type Part = PartSpec;

impl PartSpec {
    /// The capacities as a `Resources` value.
    pub fn capacity(&self) -> Resources {
        Resources {
            lut: self.lut as f64,
            ff: self.ff as f64,
            dsp: self.dsp as f64,
            bram36: self.bram36 as f64,
            uram: self.uram as f64,
        }
    }

    /// The speed grade named `g` ("-2" and "2" both match).
    pub fn grade(&self, g: &str) -> Option<&SpeedGrade> {
        let norm = |s: &str| s.trim().trim_start_matches('-').to_ascii_lowercase();
        self.speed_grades.iter().find(|s| norm(&s.grade) == norm(g))
    }

    pub fn grade_names(&self) -> Vec<String> {
        self.speed_grades.iter().map(|s| s.grade.clone()).collect()
    }

    /// Checks that the description is usable (a name, at least one grade, positive clocks).
    pub fn check(&self) -> std::result::Result<(), String> {
        if self.name.trim().is_empty() {
            return Err("a part needs a name".into());
        }
        if self.speed_grades.is_empty() {
            return Err(format!("part {} lists no speed grades", self.name));
        }
        for g in &self.speed_grades {
            let ok = |v: f64| v.is_finite() && v > 0.0;
            if !ok(g.dsp_fmax_mhz)
                || !ok(g.bram_fmax_mhz)
                || g.uram_fmax_mhz.is_some_and(|v| !ok(v))
            {
                return Err(format!(
                    "part {} grade {}: every fmax must be a positive number of MHz",
                    self.name, g.grade
                ));
            }
        }
        Ok(())
    }
}

/// Finds a database part by name, case-insensitively (with or without the "xc" prefix).
pub fn lookup(name: &str) -> Option<&'static Part> {
    fn bare(s: &str) -> &str {
        let s = s.trim();
        match s.get(..2) {
            Some(p) if p.eq_ignore_ascii_case("xc") => &s[2..],
            _ => s,
        }
    }
    let want = bare(name);
    builtin()
        .iter()
        .find(|p| bare(&p.name).eq_ignore_ascii_case(want))
}

/// A part given on the command line: a database name, or a TOML file with a part's fields.
pub fn from_arg(arg: &str) -> Result<Part> {
    let p = Path::new(arg);
    if arg.ends_with(".toml") || p.is_file() {
        let src = std::fs::read_to_string(p).map_err(|e| Error::io(p, e))?;
        let spec: PartSpec = parse_toml(&src, arg)?;
        spec.check().map_err(|m| Error::input(arg, m))?;
        return Ok(spec);
    }
    lookup(arg).cloned().ok_or_else(|| {
        Error::Invalid(format!(
            "--part {arg:?}: unknown part; `roadseg-dse devices` lists the known ones, or pass a part TOML file"
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lookup_ignores_case_and_prefix() {
        assert_eq!(lookup("xcku115").unwrap().name, "XCKU115");
        assert_eq!(lookup("KU115").unwrap().name, "XCKU115");
        assert!(lookup("xcku999").is_none());
    }

    #[test]
    fn xcku115_has_the_datasheet_bram_count() {
        // The paper's 70.05 % is 1513 / 2160: the 2,688 it prints is a typo.
        let p = lookup("xcku115").unwrap();
        assert_eq!(p.bram36, 2160);
        assert!((1513.0 / p.bram36 as f64 * 100.0 - 70.05).abs() < 0.01);
        assert!((4480.0 / p.dsp as f64 * 100.0 - 81.16).abs() < 0.01);
    }

    #[test]
    fn ultrascale_plus_dsp_fmax_by_grade() {
        let p = lookup("xcvu9p").unwrap();
        let f: Vec<f64> = ["-3", "-2", "-1"]
            .iter()
            .map(|g| p.grade(g).unwrap().dsp_fmax_mhz)
            .collect();
        assert_eq!(f, vec![891.0, 775.0, 645.0]);
    }

    #[test]
    fn every_builtin_part_is_consistent() {
        for p in builtin() {
            p.check().unwrap();
            let has_uram_family = matches!(
                p.family,
                Family::KintexUltrascalePlus
                    | Family::VirtexUltrascalePlus
                    | Family::ZynqUltrascalePlus
                    | Family::AlveoUltrascalePlus
            );
            assert!(p.uram == 0 || has_uram_family, "{}", p.name);
            assert_eq!(p.ff, 2 * p.lut, "{}: 2 FF per LUT in every CLB", p.name);
        }
    }
}
