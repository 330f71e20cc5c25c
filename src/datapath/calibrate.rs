//! Quantization calibration: the fractional bits of every layer's input, weights and
//! output, chosen from the ranges the float reference produces on calibration scans,
//! and stored with the design as a small JSON file.
//!
//! For a range R and b-bit words the fractional bits are the most that still hold R:
//! f = ⌊log2((2^(b−1) − 1) / R)⌋, so R·2^f ≤ 2^(b−1) − 1 (one format per tensor, as the
//! engine has one shifter setting per layer). Weights always use their max-abs; inputs
//! and activations use the max-abs seen, or a percentile of |v| (clipping outliers for
//! finer steps, at the price of saturating them).

use crate::arch::Plan;
use crate::error::{Error, Result};
use crate::nn::{forward, Network, Tensor, Weights};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// How an activation range is measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// The largest |v| seen.
    MaxAbs,
    /// The given percentile (0 < p ≤ 100) of |v| over all values seen.
    Percentile(f64),
}

impl Method {
    /// Parses `max-abs` or `percentile:P` (e.g. `percentile:99.99`).
    pub fn parse(s: &str) -> std::result::Result<Method, String> {
        let s = s.trim();
        if s == "max-abs" || s == "max_abs" {
            return Ok(Method::MaxAbs);
        }
        if let Some(p) = s.strip_prefix("percentile:") {
            let v: f64 = p.parse().map_err(|_| format!("`{p}` is not a number"))?;
            if !(v > 0.0 && v <= 100.0) {
                return Err(format!("percentile must be in (0, 100], got {v}"));
            }
            return Ok(Method::Percentile(v));
        }
        Err(format!(
            "`{s}`: expected max-abs or percentile:P (e.g. percentile:99.99)"
        ))
    }

    pub fn name(&self) -> String {
        match self {
            Method::MaxAbs => "max-abs".into(),
            Method::Percentile(p) => format!("percentile:{p}"),
        }
    }
}

/// The fractional bits of one layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayerQuant {
    /// 1-based layer number.
    pub layer: u32,
    pub input_frac: i32,
    pub weight_frac: i32,
    pub output_frac: i32,
}

/// The per-layer fixed-point formats of a design with its weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Quantization {
    pub data_bits: u32,
    pub weight_bits: u32,
    /// How the activation ranges were measured (`max-abs`, `percentile:P`).
    pub method: String,
    /// Scans the ranges were measured on.
    pub calibration_scans: usize,
    /// Fractional bits of the network input (= layer 1's `input_frac`).
    pub input_frac: i32,
    pub layers: Vec<LayerQuant>,
}

/// The most fractional bits with which `range` fits a signed `bits`-bit word.
pub fn frac_bits(range: f64, bits: u32) -> i32 {
    let max = ((1u64 << (bits - 1)) - 1) as f64;
    if !(range.is_finite() && range > 0.0) {
        return (bits - 1) as i32;
    }
    let mut f = (max / range).log2().floor() as i32;
    // Guard the floor against log2 rounding at exact powers of two.
    while range * (f as f64).exp2() > max {
        f -= 1;
    }
    while range * ((f + 1) as f64).exp2() <= max {
        f += 1;
    }
    f.clamp(-64, 64)
}

/// The range of a set of values under `method`.
fn range_of(values: &mut [f32], method: Method) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    match method {
        Method::MaxAbs => values.iter().fold(0.0f32, |m, v| m.max(v.abs())) as f64,
        Method::Percentile(p) => {
            for v in values.iter_mut() {
                *v = v.abs();
            }
            let idx =
                (((p / 100.0) * values.len() as f64).ceil() as usize).clamp(1, values.len()) - 1;
            let (_, v, _) = values.select_nth_unstable_by(idx, |a, b| a.total_cmp(b));
            *v as f64
        }
    }
}

/// The activation ranges the float reference produces on calibration scans: they do not
/// depend on any word width, so one measurement serves every arithmetic of a network.
#[derive(Debug, Clone, PartialEq)]
pub struct Ranges {
    pub method: Method,
    /// Scans the ranges were measured on.
    pub scans: usize,
    /// The network input's range.
    pub input: f64,
    /// Each layer's output range.
    pub layers: Vec<f64>,
}

/// Measures the ranges of the network input and of every layer's output on `scans` (float
/// inputs, H × W × C).
pub fn ranges(net: &Network, weights: &Weights, scans: &[Tensor], method: Method) -> Ranges {
    let mut inputs: Vec<f32> = scans.iter().flat_map(|s| s.data.iter().copied()).collect();
    let input = range_of(&mut inputs, method);
    drop(inputs);
    // The largest |v| of each layer's output for max-abs; all values for a percentile.
    let n = net.layers.len();
    let mut layers = vec![0.0f64; n];
    let mut all: Vec<Vec<f32>> = vec![Vec::new(); n];
    for s in scans {
        let fw = forward(net, weights, s, true);
        for (i, t) in fw.layers.iter().enumerate() {
            match method {
                Method::MaxAbs => layers[i] = layers[i].max(range_of(&mut t.data.clone(), method)),
                Method::Percentile(_) => all[i].extend_from_slice(&t.data),
            }
        }
    }
    if let Method::Percentile(_) = method {
        for (r, v) in layers.iter_mut().zip(all.iter_mut()) {
            *r = range_of(v, method);
        }
    }
    Ranges {
        method,
        scans: scans.len(),
        input,
        layers,
    }
}

/// The formats of every layer for the plan's word widths: each range at the most
/// fractional bits that hold it; weights at their own max-abs.
pub fn formats(plan: &Plan, weights: &Weights, r: &Ranges) -> Quantization {
    let net = Network::from_plan(plan);
    let db = plan.arith.data_bits;
    let wb = plan.arith.weight_bits;
    let input_frac = frac_bits(r.input, db);
    let mut prev = input_frac;
    let layers = net
        .layers
        .iter()
        .zip(&weights.layers)
        .enumerate()
        .map(|(i, (l, lw))| {
            let wmax = lw.weight.iter().fold(0.0f32, |m, v| m.max(v.abs())) as f64;
            let out = frac_bits(r.layers[i], db);
            let q = LayerQuant {
                layer: l.index as u32,
                input_frac: prev,
                weight_frac: frac_bits(wmax, wb),
                output_frac: out,
            };
            prev = out;
            q
        })
        .collect();
    Quantization {
        data_bits: db,
        weight_bits: wb,
        method: r.method.name(),
        calibration_scans: r.scans,
        input_frac,
        layers,
    }
}

/// Calibrates the formats of every layer on `scans` (float inputs, H × W × C).
pub fn calibrate(plan: &Plan, weights: &Weights, scans: &[Tensor], method: Method) -> Quantization {
    let net = Network::from_plan(plan);
    formats(plan, weights, &ranges(&net, weights, scans, method))
}

impl Quantization {
    /// Checks that the formats belong to this plan: word widths, layer count, chaining.
    pub fn check(&self, plan: &Plan) -> Result<()> {
        let bad = |m: String| Err(Error::Invalid(format!("quantization: {m}")));
        if self.data_bits != plan.arith.data_bits || self.weight_bits != plan.arith.weight_bits {
            return bad(format!(
                "made for {}-bit data and {}-bit weights, the design has {} and {}",
                self.data_bits, self.weight_bits, plan.arith.data_bits, plan.arith.weight_bits
            ));
        }
        if self.layers.len() != plan.layers.len() {
            return bad(format!(
                "{} layers, the design has {}",
                self.layers.len(),
                plan.layers.len()
            ));
        }
        let all = std::iter::once(self.input_frac).chain(
            self.layers
                .iter()
                .flat_map(|l| [l.input_frac, l.weight_frac, l.output_frac]),
        );
        if let Some(f) = all.into_iter().find(|f| !(-64..=64).contains(f)) {
            return bad(format!("fractional bits {f} outside −64 … 64"));
        }
        let mut prev = self.input_frac;
        for (i, l) in self.layers.iter().enumerate() {
            if l.layer as usize != i + 1 || l.input_frac != prev {
                return bad(format!(
                    "layer {} does not take the previous layer's output format",
                    i + 1
                ));
            }
            prev = l.output_frac;
        }
        Ok(())
    }

    /// Reads a quantization file and checks it against the plan.
    pub fn load(path: &Path, plan: &Plan) -> Result<Quantization> {
        let file = path.display().to_string();
        let src = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let q: Quantization = serde_json::from_str(&src).map_err(|e| {
            Error::input(&file, e.to_string()).at(crate::error::Location::Line(e.line()))
        })?;
        q.check(plan)
            .map_err(|e| Error::input(&file, e.to_string()))?;
        Ok(q)
    }

    /// Writes the formats as pretty JSON, atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut s =
            serde_json::to_string_pretty(self).map_err(|e| Error::Invalid(e.to_string()))?;
        s.push('\n');
        crate::util::fsio::write_atomic(path, s.as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frac_bits_fill_the_word() {
        assert_eq!(frac_bits(1.0, 16), 14);
        assert_eq!(frac_bits(0.999, 16), 15);
        assert_eq!(frac_bits(255.0, 16), 7);
        assert_eq!(frac_bits(255.0, 8), -2); // 255 · 2^−1 = 127.5 does not fit 127
        assert_eq!(frac_bits(0.0, 8), 7);
        for (r, b) in [(3.7, 12), (1000.0, 10), (0.01, 16), (127.0, 8)] {
            let f = frac_bits(r, b);
            let max = ((1u64 << (b - 1)) - 1) as f64;
            assert!(
                r * (f as f64).exp2() <= max && r * ((f + 1) as f64).exp2() > max,
                "{r} {b} {f}"
            );
        }
    }

    #[test]
    fn percentile_clips_outliers() {
        let mut v: Vec<f32> = (1..=1000).map(|i| i as f32 / 1000.0).collect();
        v.push(-500.0);
        assert_eq!(range_of(&mut v.clone(), Method::MaxAbs), 500.0);
        let p = range_of(&mut v, Method::Percentile(99.0));
        assert!((p - 0.991).abs() < 0.002, "{p}");
        assert!(Method::parse("percentile:101").is_err());
        assert_eq!(
            Method::parse("percentile:99.9"),
            Ok(Method::Percentile(99.9))
        );
    }
}
