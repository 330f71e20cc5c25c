//! A design point: the network, the accelerator that runs it and the target part,
//! read from TOML strictly (unknown keys and wrong types are errors with a line).

pub mod locate;
mod validate;

pub use locate::{key_at_line, line_of_key, line_of_offset, parse_toml};

use crate::error::{Error, Location, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The CNN: a stack of `layers` K×K stride-1 "same" convolutions with ReLU.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Network {
    /// Rows of the projected scan (laser rings).
    pub rows: u32,
    /// Columns of the projected scan (azimuth bins).
    pub cols: u32,
    /// Channels of the input blob (16 in the paper).
    pub input_channels: u32,
    /// Convolution layers, first and last included (11 in the paper).
    pub layers: u32,
    /// Kernel size K (odd); padding is (K−1)/2 so every blob keeps its size.
    pub kernel: u32,
    /// Filters of every hidden layer (64 in the paper).
    pub filters: u32,
    /// Output classes of the score layer (2: road, not road).
    pub classes: u32,
}

/// Arithmetic rounding used when a wide value is shifted down to fewer fractional bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Rounding {
    /// Drop the low bits (round toward −∞ in two's complement).
    Truncate,
    /// Add half an LSB, then truncate (round half up).
    HalfUp,
    /// Round to nearest, ties to even (convergent rounding).
    HalfEven,
}

/// What happens when a value does not fit its register.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Overflow {
    /// Two's-complement wrap-around (keep the low bits).
    Wrap,
    /// Clamp to the largest or smallest representable value.
    Saturate,
}

/// Where a memory lives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Storage {
    /// RAMB36E2 / RAMB18E2 block RAM.
    Bram,
    /// URAM288 UltraRAM (UltraScale+ only).
    Uram,
    /// Distributed RAM in SLICEM LUTs (RAM64M / RAM32M).
    Lutram,
    /// External DDR4 SDRAM behind a memory controller (feature maps only).
    Ddr4,
}

impl Storage {
    pub const ALL: [Storage; 4] = [Storage::Bram, Storage::Uram, Storage::Lutram, Storage::Ddr4];

    pub fn name(self) -> &'static str {
        match self {
            Storage::Bram => "bram",
            Storage::Uram => "uram",
            Storage::Lutram => "lutram",
            Storage::Ddr4 => "ddr4",
        }
    }
}

/// Which primitive the adder trees inside each 2D convolution unit use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AdderMapping {
    /// Every adder in LUT6 + CARRY8 fabric.
    Fabric,
    /// The first tree level in the multipliers' DSP48 post-adders (PCIN cascade),
    /// every further in-unit adder in a DSP48 ALU; the cross-unit tree in fabric.
    Dsp,
}

/// Off-chip DDR4 for feature maps: channels, peak rate per channel, and how much of it bursts achieve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ddr4 {
    /// Independent 64-bit DDR4 channels.
    #[serde(default = "default_ddr4_channels")]
    pub channels: u32,
    /// Peak bandwidth of one channel in GB/s (DDR4-2400 ×64: 19.2).
    #[serde(default = "default_ddr4_gbps")]
    pub channel_gbps: f64,
    /// Fraction of the peak that long bursts sustain (0 < e ≤ 1).
    #[serde(default = "default_ddr4_efficiency")]
    pub burst_efficiency: f64,
    /// Whether transfers overlap compute through on-chip ping-pong buffers.
    #[serde(default = "default_true")]
    pub overlap: bool,
}

fn default_ddr4_channels() -> u32 {
    1
}
fn default_ddr4_gbps() -> f64 {
    19.2
}
fn default_ddr4_efficiency() -> f64 {
    0.8
}
fn default_true() -> bool {
    true
}

impl Default for Ddr4 {
    fn default() -> Self {
        Ddr4 {
            channels: default_ddr4_channels(),
            channel_gbps: default_ddr4_gbps(),
            burst_efficiency: default_ddr4_efficiency(),
            overlap: true,
        }
    }
}

/// The convolution engine and its memories.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Accelerator {
    /// Parallel 2D convolution units: input channels consumed per pass.
    pub conv_units: u32,
    /// Output filters each unit computes per pass.
    pub filters_per_unit: u32,
    /// Output pixels each filter produces per clock cycle.
    #[serde(default = "default_one")]
    pub pixels_per_cycle: u32,
    /// Clock frequency in MHz.
    pub clock_mhz: f64,
    /// Activation (feature-map) word width in bits.
    pub data_bits: u32,
    /// Weight word width in bits.
    pub weight_bits: u32,
    /// Accumulator and adder-tree width cap in bits (48 = the DSP48E2 P register).
    #[serde(default = "default_acc")]
    pub accumulator_bits: u32,
    #[serde(default = "default_rounding")]
    pub rounding: Rounding,
    #[serde(default = "default_overflow")]
    pub overflow: Overflow,
    /// Where feature maps (and the zero-padding RAMs holding the layer input) live.
    #[serde(default = "default_bram")]
    pub feature_storage: Storage,
    /// Where the weights of all layers live.
    #[serde(default = "default_bram")]
    pub weight_storage: Storage,
    /// Where the line buffers live.
    #[serde(default = "default_bram")]
    pub line_buffer_storage: Storage,
    /// Which primitive the in-unit adder trees use.
    #[serde(default = "default_adder_mapping")]
    pub adder_mapping: AdderMapping,
    /// DDR4 parameters, used when `feature_storage = "ddr4"`.
    #[serde(default)]
    pub ddr4: Ddr4,
}

fn default_one() -> u32 {
    1
}
fn default_acc() -> u32 {
    48
}
fn default_rounding() -> Rounding {
    Rounding::HalfUp
}
fn default_overflow() -> Overflow {
    Overflow::Saturate
}
fn default_bram() -> Storage {
    Storage::Bram
}
fn default_adder_mapping() -> AdderMapping {
    AdderMapping::Dsp
}

/// Largest allowed utilization per resource, in percent of the part's capacity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BudgetPct {
    #[serde(default = "default_pct")]
    pub lut: f64,
    #[serde(default = "default_pct")]
    pub ff: f64,
    #[serde(default = "default_pct")]
    pub dsp: f64,
    #[serde(default = "default_pct")]
    pub bram36: f64,
    #[serde(default = "default_pct")]
    pub uram: f64,
}

fn default_pct() -> f64 {
    100.0
}

impl BudgetPct {
    /// The percentages as a `Resources` value.
    pub fn pct(&self) -> crate::resources::Resources {
        crate::resources::Resources {
            lut: self.lut,
            ff: self.ff,
            dsp: self.dsp,
            bram36: self.bram36,
            uram: self.uram,
        }
    }

    /// The largest amounts allowed on a part of `capacity`.
    pub fn limits(&self, capacity: &crate::resources::Resources) -> crate::resources::Resources {
        let pct = self.pct();
        capacity.map(|k, c| c * pct.get(k) / 100.0)
    }
}

impl Default for BudgetPct {
    fn default() -> Self {
        BudgetPct {
            lut: 100.0,
            ff: 100.0,
            dsp: 100.0,
            bram36: 100.0,
            uram: 100.0,
        }
    }
}

/// The part the design must fit, by name from the database or described inline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Target {
    /// A part name from `roadseg-dse devices` (case-insensitive), or the name of `custom_part`.
    pub part: String,
    /// Speed grade, e.g. "-2".
    #[serde(default = "default_grade")]
    pub speed_grade: String,
    #[serde(default)]
    pub budget_pct: BudgetPct,
    /// A part not in the database, with the same fields as a database entry.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub custom_part: Option<crate::device::PartSpec>,
}

impl Target {
    /// The part this target names: its inline custom part when the names match, else the
    /// database entry.
    pub fn part(&self) -> std::result::Result<crate::device::Part, String> {
        self.part_ref().cloned()
    }

    /// Like `part`, without copying it.
    pub fn part_ref(&self) -> std::result::Result<&crate::device::Part, String> {
        use crate::device::{builtin, lookup};
        if let Some(c) = &self.custom_part {
            c.check()?;
            if c.name.eq_ignore_ascii_case(&self.part) {
                return Ok(c);
            }
        }
        lookup(&self.part).ok_or_else(|| {
            format!(
                "unknown part {:?}; known parts: {} (or describe it in [target.custom_part])",
                self.part,
                builtin()
                    .iter()
                    .map(|p| p.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
    }
}

fn default_grade() -> String {
    "-2".into()
}

/// One design point: everything needed to build its `arch::Plan` and judge it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignPoint {
    /// A short name for reports (defaults to the file stem).
    #[serde(default)]
    pub name: String,
    pub network: Network,
    pub accelerator: Accelerator,
    pub target: Target,
}

impl DesignPoint {
    /// Reads and validates a design point from a TOML file.
    pub fn load(path: &Path) -> Result<DesignPoint> {
        let file = path.display().to_string();
        let src = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let mut dp = DesignPoint::parse(&src, &file)?;
        if dp.name.is_empty() {
            dp.name = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
        }
        Ok(dp)
    }

    /// Parses and validates TOML text; `file` names the source in errors.
    pub fn parse(src: &str, file: &str) -> Result<DesignPoint> {
        let dp: DesignPoint = parse_toml(src, file)?;
        dp.validate().map_err(|v| v.into_error(file, Some(src)))?;
        Ok(dp)
    }

    /// Checks every field and combination; the error names the field and what is allowed.
    pub fn validate(&self) -> std::result::Result<(), Invalid> {
        validate::design_point(self)
    }

    /// The paper's design: 11 layers of 5×5, 64 filters, 64 units × 2 filters, 16 bit, 350 MHz, XCKU115.
    pub fn paper() -> DesignPoint {
        DesignPoint::parse(PAPER_TOML, "configs/paper_xcku115.toml")
            .expect("the built-in paper design is valid")
    }
}

/// The paper's design point, shipped as `configs/paper_xcku115.toml` and built in.
pub const PAPER_TOML: &str = include_str!("../../configs/paper_xcku115.toml");

/// A validation failure: the dotted field and what is wrong with it.
#[derive(Debug, Clone, PartialEq)]
pub struct Invalid {
    pub field: String,
    pub message: String,
}

impl Invalid {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Invalid {
            field: field.into(),
            message: message.into(),
        }
    }

    /// The error a user sees: file, the line holding the field when the source is known, field, message.
    pub fn into_error(self, file: &str, src: Option<&str>) -> Error {
        let mut e = Error::input(file, self.message).field(&self.field);
        if let Some(line) = src.and_then(|s| line_of_key(s, &self.field)) {
            e = e.at(Location::Line(line));
        }
        e
    }
}

impl std::fmt::Display for Invalid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "`{}`: {}", self.field, self.message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_point_parses() {
        let dp = DesignPoint::paper();
        assert_eq!(dp.network.layers, 11);
        assert_eq!(dp.network.kernel, 5);
        assert_eq!(dp.accelerator.conv_units, 64);
        assert_eq!(dp.accelerator.filters_per_unit, 2);
        assert_eq!(dp.target.part.to_lowercase(), "xcku115");
    }

    #[test]
    fn unknown_key_names_line_and_key() {
        let src = PAPER_TOML.replace("kernel = 5", "kernel = 5\nkernal = 3");
        let e = DesignPoint::parse(&src, "x.toml").unwrap_err().to_string();
        assert!(e.starts_with("x.toml: line "), "{e}");
        assert!(e.contains("kernal"), "{e}");
        assert!(!e.contains('\n'));
    }

    #[test]
    fn wrong_type_names_key() {
        let src = PAPER_TOML.replace("kernel = 5", "kernel = \"five\"");
        let e = DesignPoint::parse(&src, "x.toml").unwrap_err().to_string();
        assert!(e.contains("network.kernel"), "{e}");
    }

    #[test]
    fn even_kernel_is_rejected_with_line() {
        let src = PAPER_TOML.replace("kernel = 5", "kernel = 4");
        let e = DesignPoint::parse(&src, "x.toml").unwrap_err().to_string();
        let line = src.lines().position(|l| l.starts_with("kernel")).unwrap() + 1;
        assert!(e.contains(&format!("line {line}")), "{e}");
        assert!(e.contains("`network.kernel`") && e.contains("odd"), "{e}");
    }
}
