//! The design parameters a sweep can vary: their names (dotted, or short when unique),
//! their types, and how a value is set on a design point.

use crate::config::{AdderMapping, DesignPoint, Overflow, Rounding, Storage};
use serde::Deserialize;

/// The type of a parameter's values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A whole number (counts, bits).
    Int,
    /// A real number (MHz, GB/s, fractions).
    Float,
    /// One of a fixed set of names.
    Choice(&'static [&'static str]),
    Bool,
    /// Free text (a part name, a speed grade).
    Text,
}

/// One value of a parameter, typed once when the sweep file is read.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Int(i64),
    Float(f64),
    Text(String),
    Bool(bool),
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Int(v) => write!(f, "{v}"),
            Value::Float(v) => write!(f, "{v}"),
            Value::Text(v) => write!(f, "{v}"),
            Value::Bool(v) => write!(f, "{v}"),
        }
    }
}

impl Value {
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Int(v) => Some(*v as f64),
            Value::Float(v) => Some(*v),
            _ => None,
        }
    }
}

/// A parameter: its dotted name, short name, type and setter.
pub struct Param {
    pub name: &'static str,
    pub short: &'static str,
    pub kind: Kind,
    set: fn(&mut DesignPoint, &Value),
}

impl std::fmt::Debug for Param {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name)
    }
}

impl Param {
    /// Sets `v` (already checked against `kind`) on a design point.
    pub fn apply(&self, dp: &mut DesignPoint, v: &Value) {
        (self.set)(dp, v)
    }

    /// Checks and types a raw TOML value for this parameter.
    pub fn typed(&self, raw: &toml::Value) -> Result<Value, String> {
        match (self.kind, raw) {
            (Kind::Int, toml::Value::Integer(i)) => {
                if *i < 0 || *i > u32::MAX as i64 {
                    Err(format!("{i} is out of range for a count"))
                } else {
                    Ok(Value::Int(*i))
                }
            }
            (Kind::Float, toml::Value::Integer(i)) => Ok(Value::Float(*i as f64)),
            (Kind::Float, toml::Value::Float(x)) => Ok(Value::Float(*x)),
            (Kind::Choice(opts), toml::Value::String(s)) => {
                if opts.contains(&s.as_str()) {
                    Ok(Value::Text(s.clone()))
                } else {
                    Err(format!("{s:?} is not one of {}", opts.join(", ")))
                }
            }
            (Kind::Bool, toml::Value::Boolean(b)) => Ok(Value::Bool(*b)),
            (Kind::Text, toml::Value::String(s)) => Ok(Value::Text(s.clone())),
            (k, v) => Err(format!("expected {}, got {}", k.describe(), v.type_str())),
        }
    }
}

impl Kind {
    pub fn describe(self) -> String {
        match self {
            Kind::Int => "a whole number".into(),
            Kind::Float => "a number".into(),
            Kind::Choice(o) => format!("one of {}", o.join(", ")),
            Kind::Bool => "true or false".into(),
            Kind::Text => "a string".into(),
        }
    }
}

fn int(v: &Value) -> u32 {
    match v {
        Value::Int(i) => *i as u32,
        _ => unreachable!("typed as Int"),
    }
}
fn float(v: &Value) -> f64 {
    v.as_f64().expect("typed as Float")
}
fn text(v: &Value) -> &str {
    match v {
        Value::Text(s) => s,
        _ => unreachable!("typed as Text/Choice"),
    }
}
fn choice<T: for<'de> Deserialize<'de>>(v: &Value) -> T {
    T::deserialize(toml::Value::String(text(v).to_string())).expect("checked against the choices")
}
fn boolean(v: &Value) -> bool {
    matches!(v, Value::Bool(true))
}

const ROUNDING: &[&str] = &["truncate", "half_up", "half_even"];
const OVERFLOW: &[&str] = &["wrap", "saturate"];
const STORAGE: &[&str] = &["bram", "uram", "lutram", "ddr4"];
const MAPPING: &[&str] = &["fabric", "dsp"];

macro_rules! p {
    ($name:literal, $short:literal, $kind:expr, |$dp:ident, $v:ident| $body:expr) => {
        Param {
            name: $name,
            short: $short,
            kind: $kind,
            set: |$dp: &mut DesignPoint, $v: &Value| $body,
        }
    };
}

/// Every parameter a sweep axis may name.
pub static PARAMS: &[Param] = &[
    p!("network.rows", "rows", Kind::Int, |d, v| d.network.rows =
        int(v)),
    p!("network.cols", "cols", Kind::Int, |d, v| d.network.cols =
        int(v)),
    p!(
        "network.input_channels",
        "input_channels",
        Kind::Int,
        |d, v| d.network.input_channels = int(v)
    ),
    p!("network.layers", "layers", Kind::Int, |d, v| d
        .network
        .layers =
        int(v)),
    p!("network.kernel", "kernel", Kind::Int, |d, v| d
        .network
        .kernel =
        int(v)),
    p!("network.filters", "filters", Kind::Int, |d, v| d
        .network
        .filters =
        int(v)),
    p!("network.classes", "classes", Kind::Int, |d, v| d
        .network
        .classes =
        int(v)),
    p!("accelerator.conv_units", "conv_units", Kind::Int, |d, v| {
        d.accelerator.conv_units = int(v)
    }),
    p!(
        "accelerator.filters_per_unit",
        "filters_per_unit",
        Kind::Int,
        |d, v| d.accelerator.filters_per_unit = int(v)
    ),
    p!(
        "accelerator.pixels_per_cycle",
        "pixels_per_cycle",
        Kind::Int,
        |d, v| d.accelerator.pixels_per_cycle = int(v)
    ),
    p!("accelerator.clock_mhz", "clock_mhz", Kind::Float, |d, v| {
        d.accelerator.clock_mhz = float(v)
    }),
    p!("accelerator.data_bits", "data_bits", Kind::Int, |d, v| d
        .accelerator
        .data_bits =
        int(v)),
    p!(
        "accelerator.weight_bits",
        "weight_bits",
        Kind::Int,
        |d, v| d.accelerator.weight_bits = int(v)
    ),
    p!(
        "accelerator.accumulator_bits",
        "accumulator_bits",
        Kind::Int,
        |d, v| d.accelerator.accumulator_bits = int(v)
    ),
    p!(
        "accelerator.rounding",
        "rounding",
        Kind::Choice(ROUNDING),
        |d, v| d.accelerator.rounding = choice::<Rounding>(v)
    ),
    p!(
        "accelerator.overflow",
        "overflow",
        Kind::Choice(OVERFLOW),
        |d, v| d.accelerator.overflow = choice::<Overflow>(v)
    ),
    p!(
        "accelerator.feature_storage",
        "feature_storage",
        Kind::Choice(STORAGE),
        |d, v| d.accelerator.feature_storage = choice::<Storage>(v)
    ),
    p!(
        "accelerator.weight_storage",
        "weight_storage",
        Kind::Choice(STORAGE),
        |d, v| d.accelerator.weight_storage = choice::<Storage>(v)
    ),
    p!(
        "accelerator.line_buffer_storage",
        "line_buffer_storage",
        Kind::Choice(STORAGE),
        |d, v| d.accelerator.line_buffer_storage = choice::<Storage>(v)
    ),
    p!(
        "accelerator.adder_mapping",
        "adder_mapping",
        Kind::Choice(MAPPING),
        |d, v| d.accelerator.adder_mapping = choice::<AdderMapping>(v)
    ),
    p!(
        "accelerator.ddr4.channels",
        "ddr4_channels",
        Kind::Int,
        |d, v| d.accelerator.ddr4.channels = int(v)
    ),
    p!(
        "accelerator.ddr4.channel_gbps",
        "ddr4_channel_gbps",
        Kind::Float,
        |d, v| d.accelerator.ddr4.channel_gbps = float(v)
    ),
    p!(
        "accelerator.ddr4.burst_efficiency",
        "ddr4_burst_efficiency",
        Kind::Float,
        |d, v| d.accelerator.ddr4.burst_efficiency = float(v)
    ),
    p!(
        "accelerator.ddr4.overlap",
        "ddr4_overlap",
        Kind::Bool,
        |d, v| d.accelerator.ddr4.overlap = boolean(v)
    ),
    p!("target.part", "part", Kind::Text, |d, v| d.target.part =
        text(v).to_string()),
    p!("target.speed_grade", "speed_grade", Kind::Text, |d, v| d
        .target
        .speed_grade =
        text(v).to_string()),
];

/// Finds a parameter by dotted or short name; "storage" means where feature maps live.
pub fn find(name: &str) -> Option<&'static Param> {
    let name = match name {
        "storage" => "feature_storage",
        n => n,
    };
    PARAMS.iter().find(|p| p.name == name || p.short == name)
}

/// All names, for the error that lists what is allowed.
pub fn names() -> String {
    PARAMS
        .iter()
        .map(|p| p.short)
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_and_dotted_names() {
        assert_eq!(find("kernel").unwrap().name, "network.kernel");
        assert_eq!(find("accelerator.clock_mhz").unwrap().short, "clock_mhz");
        assert_eq!(find("storage").unwrap().name, "accelerator.feature_storage");
        assert!(find("kernal").is_none());
        // Short names are unique.
        for p in PARAMS {
            assert_eq!(PARAMS.iter().filter(|q| q.short == p.short).count(), 1);
        }
    }

    #[test]
    fn every_setter_changes_its_field() {
        for p in PARAMS {
            let mut dp = DesignPoint::paper();
            let before = dp.clone();
            let v = match p.kind {
                Kind::Int => Value::Int(7),
                Kind::Float => Value::Float(0.5),
                Kind::Choice(o) => Value::Text(
                    o.iter()
                        .find(|c| {
                            let mut t = dp.clone();
                            p.apply(&mut t, &Value::Text(c.to_string()));
                            t != dp
                        })
                        .unwrap()
                        .to_string(),
                ),
                Kind::Bool => Value::Bool(false),
                Kind::Text => Value::Text("xcvu9p".into()),
            };
            p.apply(&mut dp, &v);
            assert_ne!(dp, before, "{}", p.name);
        }
    }

    #[test]
    fn typing_rejects_wrong_types() {
        let k = find("kernel").unwrap();
        assert!(k.typed(&toml::Value::String("5".into())).is_err());
        assert_eq!(k.typed(&toml::Value::Integer(5)).unwrap(), Value::Int(5));
        let s = find("storage").unwrap();
        assert!(s.typed(&toml::Value::String("sram".into())).is_err());
        let c = find("clock_mhz").unwrap();
        assert_eq!(
            c.typed(&toml::Value::Integer(300)).unwrap(),
            Value::Float(300.0)
        );
    }
}
