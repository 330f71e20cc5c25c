//! A sweep file: a base design point, axes over design parameters, budgets, constraints
//! and objectives. Parsed strictly; every error names the file, the line and the key.

use super::params::{self, Param, Value};
use crate::config::{
    line_of_key, parse_toml, Accelerator, BudgetPct, DesignPoint, Invalid, Network, Target,
};
use crate::error::{Error, Location, Result};
use serde::Deserialize;
use std::path::Path;

/// Hard ceiling on one range axis (a typo like step = 0.0001 should not eat the memory).
const MAX_AXIS_VALUES: u64 = 1_000_000;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSweep {
    #[serde(default)]
    name: String,
    #[serde(default)]
    description: String,
    base: Option<String>,
    network: Option<Network>,
    accelerator: Option<Accelerator>,
    target: Option<Target>,
    axes: toml::Table,
    budget_pct: Option<BudgetPct>,
    #[serde(default)]
    constraints: Constraints,
    objectives: Option<RawObjectives>,
    #[serde(default)]
    validate: Option<RawValidate>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObjectives {
    #[serde(default)]
    minimize: Vec<String>,
    #[serde(default)]
    maximize: Vec<String>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawValidate {
    /// Pareto points to validate with the bit-accurate datapath (like `--validate K`).
    #[serde(default)]
    picks: usize,
    /// Scans to validate on: "synthetic:N[:SEED]" or a folder of KITTI scans.
    scans: Option<String>,
    /// Calibration scans for the fixed-point formats, same forms.
    calib: Option<String>,
    /// Weights (.npz) for the validation, relative to the sweep file.
    weights: Option<String>,
}

/// Limits every feasible point must meet besides the resource budgets.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Constraints {
    /// Largest latency per scan, ms.
    pub max_latency_ms: Option<f64>,
    /// Smallest throughput, scans per second.
    pub min_fps: Option<f64>,
    /// Smallest BEV MaxF of the fixed-point datapath (a fraction; needs the validation).
    pub min_max_f: Option<f64>,
    /// Smallest fixed/float class agreement (a fraction; needs the validation).
    pub min_agreement: Option<f64>,
}

/// A figure of merit of a design point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Metric {
    LatencyMs,
    Fps,
    Cycles,
    Lut,
    Ff,
    Dsp,
    Bram36,
    Uram,
    /// BEV MaxF of the bit-accurate datapath on the validation scans.
    MaxF,
    /// Fraction of cells whose fixed-point class equals the float reference's.
    Agreement,
}

impl Metric {
    pub const ALL: [Metric; 10] = [
        Metric::LatencyMs,
        Metric::Fps,
        Metric::Cycles,
        Metric::Lut,
        Metric::Ff,
        Metric::Dsp,
        Metric::Bram36,
        Metric::Uram,
        Metric::MaxF,
        Metric::Agreement,
    ];

    /// Whether the metric needs the bit-accurate validation.
    pub fn is_accuracy(self) -> bool {
        matches!(self, Metric::MaxF | Metric::Agreement)
    }

    pub fn key(self) -> &'static str {
        match self {
            Metric::LatencyMs => "latency_ms",
            Metric::Fps => "fps",
            Metric::Cycles => "cycles",
            Metric::Lut => "lut",
            Metric::Ff => "ff",
            Metric::Dsp => "dsp",
            Metric::Bram36 => "bram36",
            Metric::Uram => "uram",
            Metric::MaxF => "max_f",
            Metric::Agreement => "agreement",
        }
    }

    /// A label with its unit.
    pub fn label(self) -> &'static str {
        match self {
            Metric::LatencyMs => "latency (ms)",
            Metric::Fps => "throughput (scans/s)",
            Metric::Cycles => "cycles",
            Metric::Lut => "LUT",
            Metric::Ff => "FF",
            Metric::Dsp => "DSP slices",
            Metric::Bram36 => "BRAM (36 kbit tiles)",
            Metric::Uram => "URAM blocks",
            Metric::MaxF => "BEV MaxF, fixed point (fraction)",
            Metric::Agreement => "fixed/float class agreement (fraction)",
        }
    }

    pub fn parse(s: &str) -> Option<Metric> {
        Metric::ALL.into_iter().find(|m| m.key() == s)
    }
}

/// One objective: a metric and its direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Objective {
    pub metric: Metric,
    pub maximize: bool,
}

impl Objective {
    pub fn describe(&self) -> String {
        format!(
            "{} {}",
            if self.maximize {
                "maximize"
            } else {
                "minimize"
            },
            self.metric.key()
        )
    }
}

/// One axis: a parameter and the values it takes, in file order.
#[derive(Debug, Clone)]
pub struct Axis {
    pub param: &'static Param,
    pub values: Vec<Value>,
}

/// Bit-accurate validation of the best Pareto points, requested in the sweep file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ValidateSpec {
    pub picks: usize,
    pub scans: Option<String>,
    pub calib: Option<String>,
    pub weights: Option<String>,
}

/// A parsed, checked sweep.
#[derive(Debug, Clone)]
pub struct SweepSpec {
    pub name: String,
    pub description: String,
    /// The sweep file, as named in errors.
    pub file: String,
    pub base: DesignPoint,
    pub axes: Vec<Axis>,
    pub constraints: Constraints,
    pub objectives: Vec<Objective>,
    pub validate: ValidateSpec,
}

impl SweepSpec {
    /// Reads a sweep file; `base = "x.toml"` is found relative to the sweep file.
    pub fn load(path: &Path) -> Result<SweepSpec> {
        let file = path.display().to_string();
        let src = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let dir = path.parent().unwrap_or_else(|| Path::new("."));
        let mut s = SweepSpec::parse(&src, &file, dir)?;
        if s.name.is_empty() {
            s.name = path
                .file_stem()
                .map(|x| x.to_string_lossy().into_owned())
                .unwrap_or_else(|| "sweep".into());
        }
        Ok(s)
    }

    /// Parses sweep text; `dir` is where a relative `base` file is looked up.
    pub fn parse(src: &str, file: &str, dir: &Path) -> Result<SweepSpec> {
        let raw: RawSweep = parse_toml(src, file)?;
        let at = |key: &str, msg: String| -> Error {
            let mut e = Error::input(file, msg).field(key);
            if let Some(l) = line_of_key(src, key) {
                e = e.at(Location::Line(l));
            }
            e
        };

        let mut base = match (&raw.base, &raw.network, &raw.accelerator, &raw.target) {
            (Some(b), None, None, None) => DesignPoint::load(&dir.join(b))?,
            (None, Some(n), Some(a), Some(t)) => {
                let dp = DesignPoint {
                    name: String::new(),
                    network: n.clone(),
                    accelerator: a.clone(),
                    target: t.clone(),
                };
                dp.validate().map_err(|v| v.into_error(file, Some(src)))?;
                dp
            }
            (Some(_), _, _, _) => {
                return Err(at(
                    "base",
                    "give either `base = \"file.toml\"` or inline [network], [accelerator] and [target] sections, not both".into(),
                ))
            }
            _ => {
                return Err(Error::input(
                    file,
                    "a sweep needs a base design point: `base = \"file.toml\"` or inline [network], [accelerator] and [target] sections",
                ))
            }
        };
        let is_custom = base
            .target
            .custom_part
            .as_ref()
            .is_some_and(|c| c.name.eq_ignore_ascii_case(&base.target.part));
        if !is_custom {
            if let Some(p) = crate::device::lookup(&base.target.part) {
                base.target.part = p.name.clone();
            }
        }
        if let Some(b) = raw.budget_pct {
            base.target.budget_pct = b;
            base.validate()
                .map_err(|v: Invalid| v.into_error(file, Some(src)))?;
        }

        let mut axes: Vec<Axis> = Vec::new();
        for (name, raw_v) in &raw.axes {
            let key = format!("axes.{name}");
            let param = params::find(name).ok_or_else(|| {
                at(
                    &key,
                    format!(
                        "unknown design parameter {name:?}; known: {}",
                        params::names()
                    ),
                )
            })?;
            if axes.iter().any(|a| a.param.name == param.name) {
                return Err(at(&key, format!("{} is swept twice", param.name)));
            }
            let mut values = axis_values(param, raw_v).map_err(|m| at(&key, m))?;
            if param.short == "part" {
                // Database parts by their canonical names; a custom part by its own.
                for v in values.iter_mut() {
                    if let Value::Text(t) = v {
                        let custom = base.target.custom_part.as_ref().map(|c| c.name.as_str());
                        if custom.is_some_and(|c| c.eq_ignore_ascii_case(t)) {
                            continue;
                        }
                        match crate::device::lookup(t) {
                            Some(p) => *t = p.name.clone(),
                            None => {
                                return Err(at(
                                    &key,
                                    format!("unknown part {t:?}; `roadseg-dse devices` lists the known ones"),
                                ))
                            }
                        }
                    }
                }
            }
            axes.push(Axis { param, values });
        }

        let c = &raw.constraints;
        for (k, v) in [("max_latency_ms", c.max_latency_ms), ("min_fps", c.min_fps)] {
            if let Some(x) = v {
                if !x.is_finite() || x <= 0.0 {
                    return Err(at(
                        &format!("constraints.{k}"),
                        format!("must be a positive number, got {x}"),
                    ));
                }
            }
        }
        for (k, v) in [
            ("min_max_f", c.min_max_f),
            ("min_agreement", c.min_agreement),
        ] {
            if let Some(x) = v {
                if !(0.0..=1.0).contains(&x) {
                    return Err(at(
                        &format!("constraints.{k}"),
                        format!("must be a fraction from 0 to 1, got {x}"),
                    ));
                }
            }
        }

        let objectives = match raw.objectives {
            None => vec![
                Objective {
                    metric: Metric::LatencyMs,
                    maximize: false,
                },
                Objective {
                    metric: Metric::Dsp,
                    maximize: false,
                },
                Objective {
                    metric: Metric::Bram36,
                    maximize: false,
                },
            ],
            Some(o) => {
                let mut v = Vec::new();
                for (list, maximize, key) in [
                    (&o.minimize, false, "objectives.minimize"),
                    (&o.maximize, true, "objectives.maximize"),
                ] {
                    for m in list {
                        let metric = Metric::parse(m).ok_or_else(|| {
                            at(
                                key,
                                format!(
                                    "unknown metric {m:?}; known: {}",
                                    Metric::ALL.map(|m| m.key()).join(", ")
                                ),
                            )
                        })?;
                        if v.iter().any(|x: &Objective| x.metric == metric) {
                            return Err(at(key, format!("{m} appears twice")));
                        }
                        v.push(Objective { metric, maximize });
                    }
                }
                if v.is_empty() {
                    return Err(at("objectives", "name at least one objective".into()));
                }
                if v.len() > super::pareto::MAX_OBJECTIVES {
                    return Err(at(
                        "objectives",
                        format!("at most {} objectives", super::pareto::MAX_OBJECTIVES),
                    ));
                }
                v
            }
        };
        let rv = raw.validate.unwrap_or_default();

        Ok(SweepSpec {
            name: raw.name,
            description: raw.description,
            file: file.to_string(),
            base,
            axes,
            constraints: raw.constraints,
            objectives,
            validate: ValidateSpec {
                picks: rv.picks,
                scans: rv.scans,
                calib: rv.calib,
                weights: rv.weights.map(|w| dir.join(w).display().to_string()),
            },
        })
    }

    /// Whether any objective or constraint needs the bit-accurate validation of every point.
    pub fn needs_accuracy(&self) -> bool {
        self.objectives.iter().any(|o| o.metric.is_accuracy())
            || self.constraints.min_max_f.is_some()
            || self.constraints.min_agreement.is_some()
    }

    /// Points in the cartesian product of the axes (saturating; compared against --max-points).
    pub fn count(&self) -> u128 {
        self.axes
            .iter()
            .fold(1u128, |n, a| n.saturating_mul(a.values.len() as u128))
    }
}

/// The values of one axis: a list, or a range `{ from, to, step }` (to inclusive).
fn axis_values(param: &Param, raw: &toml::Value) -> std::result::Result<Vec<Value>, String> {
    match raw {
        toml::Value::Array(items) => {
            if items.is_empty() {
                return Err("an axis needs at least one value".into());
            }
            let mut out = Vec::with_capacity(items.len());
            for it in items {
                let v = param.typed(it)?;
                if out.contains(&v) {
                    return Err(format!("value {v} is listed twice"));
                }
                out.push(v);
            }
            Ok(out)
        }
        toml::Value::Table(t) => {
            for k in t.keys() {
                if !["from", "to", "step"].contains(&k.as_str()) {
                    return Err(format!(
                        "unknown range key {k:?}; a range is {{ from, to, step }}"
                    ));
                }
            }
            let num = |k: &str| -> std::result::Result<f64, String> {
                match t.get(k) {
                    Some(toml::Value::Integer(i)) => Ok(*i as f64),
                    Some(toml::Value::Float(f)) => Ok(*f),
                    Some(v) => Err(format!(
                        "range `{k}` must be a number, got {}",
                        v.type_str()
                    )),
                    None => Err(format!("a range needs `{k}` (it is {{ from, to, step }})")),
                }
            };
            let (from, to, step) = (num("from")?, num("to")?, num("step")?);
            if !(from.is_finite() && to.is_finite() && step.is_finite()) {
                return Err("range bounds must be finite".into());
            }
            if step <= 0.0 {
                return Err(format!("range step must be above 0, got {step}"));
            }
            if to < from {
                return Err(format!("range `to` ({to}) is below `from` ({from})"));
            }
            let n = ((to - from) / step + 1e-9).floor() as u64 + 1;
            if n > MAX_AXIS_VALUES {
                return Err(format!(
                    "range has {n} values; at most {MAX_AXIS_VALUES} per axis"
                ));
            }
            let mut out = Vec::with_capacity(n as usize);
            for i in 0..n {
                let x = from + i as f64 * step;
                let x = (x * 1e9).round() / 1e9;
                let v = match param.kind {
                    params::Kind::Int => {
                        if x.fract() != 0.0 {
                            return Err(format!(
                                "{} takes whole numbers; the range gives {x}",
                                param.short
                            ));
                        }
                        toml::Value::Integer(x as i64)
                    }
                    params::Kind::Float => toml::Value::Float(x),
                    k => {
                        return Err(format!(
                            "a range needs a numeric parameter; {} takes {}",
                            param.short,
                            k.describe()
                        ))
                    }
                };
                out.push(param.typed(&v)?);
            }
            Ok(out)
        }
        v => Err(format!(
            "an axis is a list of values or a range {{ from, to, step }}, got {}",
            v.type_str()
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(axes: &str) -> Result<SweepSpec> {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
        let src = format!("name = \"t\"\nbase = \"paper_xcku115.toml\"\n\n[axes]\n{axes}\n");
        SweepSpec::parse(&src, "t.toml", &dir)
    }

    #[test]
    fn lists_and_ranges() {
        let s = parse("conv_units = [16, 32, 64]\nclock_mhz = { from = 200, to = 400, step = 50 }\npart = [\"xcku115\", \"xcvu9p\"]").unwrap();
        assert_eq!(s.axes.len(), 3);
        assert_eq!(s.axes[1].values.len(), 5);
        assert_eq!(s.count(), 3 * 5 * 2);
        assert_eq!(s.objectives.len(), 3);
    }

    #[test]
    fn float_ranges_do_not_drift() {
        let s = parse("clock_mhz = { from = 0.1, to = 0.3, step = 0.1 }").unwrap();
        assert_eq!(
            s.axes[0].values,
            vec![Value::Float(0.1), Value::Float(0.2), Value::Float(0.3)]
        );
    }

    #[test]
    fn bad_axes_name_line_and_key() {
        let e = parse("conv_units = []").unwrap_err().to_string();
        assert!(
            e.contains("line 5") && e.contains("axes.conv_units") && e.contains("at least one"),
            "{e}"
        );
        let e = parse("kernal = [3]").unwrap_err().to_string();
        assert!(e.contains("unknown design parameter"), "{e}");
        let e = parse("clock_mhz = { from = 1, to = 5, step = 0 }")
            .unwrap_err()
            .to_string();
        assert!(e.contains("step must be above 0"), "{e}");
        let e = parse("kernel = { from = 1, to = 5, step = 0.5 }")
            .unwrap_err()
            .to_string();
        assert!(e.contains("whole numbers"), "{e}");
        let e = parse("kernel = [3, \"5\"]").unwrap_err().to_string();
        assert!(e.contains("expected a whole number"), "{e}");
        let e = parse("kernel = [3]\n\"network.kernel\" = [5]")
            .unwrap_err()
            .to_string();
        assert!(e.contains("swept twice"), "{e}");
    }
}
