//! Accuracy as a design-space figure: the bit-accurate datapath against the float
//! reference on sample scans, and both against the BEV ground truth (MaxF, AP).
//!
//! Accuracy depends only on the network, the arithmetic (data, weight and accumulator
//! widths, rounding, overflow) and — when a saturating sum can overflow — on how input
//! channels are grouped (conv_units). Parallelism in filters or pixels, the clock, the
//! storage and the part change nothing, so a sweep validates each distinct arithmetic once
//! and every point shares the result.

use crate::arch::Plan;
use crate::config::DesignPoint;
use crate::datapath::compare::{self, FloatScan};
use crate::datapath::validate::{self as v, Model, Scan, ScanSource};
use crate::datapath::{calibrate, Method};
use crate::error::{Error, Result};
use crate::nn::{Network, Weights};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// What the validation of one arithmetic found.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Accuracy {
    /// Fraction of cells whose fixed-point class equals the float class.
    #[serde(deserialize_with = "crate::util::serde_f64::nullable")]
    pub agreement: f64,
    /// Largest |road probability (float) − (fixed)| over all cells.
    #[serde(deserialize_with = "crate::util::serde_f64::nullable")]
    pub max_abs_error: f64,
    /// SQNR of the score layer, dB (∞ when fixed equals float).
    #[serde(deserialize_with = "crate::util::serde_f64::nullable")]
    pub score_sqnr_db: f64,
    /// BEV MaxF and AP of the float reference and of the datapath (NaN without ground truth).
    #[serde(deserialize_with = "crate::util::serde_f64::nullable")]
    pub max_f_float: f64,
    #[serde(deserialize_with = "crate::util::serde_f64::nullable")]
    pub max_f_fixed: f64,
    #[serde(deserialize_with = "crate::util::serde_f64::nullable")]
    pub ap_float: f64,
    #[serde(deserialize_with = "crate::util::serde_f64::nullable")]
    pub ap_fixed: f64,
    /// Whether the weights were trained (MaxF means nothing otherwise).
    pub trained: bool,
}

/// Where validation scans, calibration scans and weights come from.
#[derive(Debug, Clone)]
pub struct Options {
    pub scans: ScanSource,
    pub calib: ScanSource,
    /// A weights file used for every network whose shapes it matches.
    pub weights: Option<PathBuf>,
    /// Seed of the He initialization for networks without weights.
    pub seed: u64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            // Held-out seeds, apart from the calibration scans'.
            scans: ScanSource::Synthetic {
                count: 4,
                seed: 5000,
            },
            calib: ScanSource::Synthetic {
                count: 4,
                seed: 1000,
            },
            weights: None,
            seed: 1,
        }
    }
}

/// The validation options a sweep file asks for (its `[validate]` section), defaults otherwise.
pub fn options(spec: &super::spec::SweepSpec) -> Result<Options> {
    let mut o = Options::default();
    let v = &spec.validate;
    let bad = |k: &str, m: String| Error::input(&spec.file, m).field(format!("validate.{k}"));
    if let Some(s) = &v.scans {
        o.scans = ScanSource::parse(s, 5000).map_err(|m| bad("scans", m))?;
    }
    if let Some(s) = &v.calib {
        o.calib = ScanSource::parse(s, 1000).map_err(|m| bad("calib", m))?;
    }
    o.weights = v.weights.as_ref().map(PathBuf::from);
    Ok(o)
}

/// The network of a design point (what its weights and float results depend on), as a
/// stable text key.
fn network_key(dp: &DesignPoint) -> String {
    let n = &dp.network;
    format!(
        "{}x{}x{} L{} K{} F{} C{}",
        n.rows, n.cols, n.input_channels, n.layers, n.kernel, n.filters, n.classes
    )
}

/// The part of a design point accuracy depends on, as a stable text key.
pub fn key(dp: &DesignPoint, plan: &Plan) -> String {
    let a = &dp.accelerator;
    let mut k = format!(
        "{} d{} w{} acc{} {:?} {:?}",
        network_key(dp),
        a.data_bits,
        a.weight_bits,
        a.accumulator_bits,
        a.rounding,
        a.overflow
    );
    if plan.numerics_depend_on_grouping() {
        k.push_str(&format!(" units{}", a.conv_units));
    }
    k
}

/// Validations done so far, by key, with the scans loaded once and the float side of each
/// network (weights, calibration ranges, float results on the scans) computed once.
pub struct Cache {
    opts: Options,
    scans: Vec<Scan>,
    calib: Vec<Scan>,
    file_weights: Option<(PathBuf, Network, Weights)>,
    networks: BTreeMap<String, FloatSide>,
    results: BTreeMap<String, Entry>,
}

/// What every arithmetic of one network shares: nothing in it depends on a word width.
struct FloatSide {
    weights: Weights,
    ranges: calibrate::Ranges,
    floats: Vec<FloatScan>,
}

/// One validated arithmetic: what it is and what it gave.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    pub key: String,
    pub data_bits: u32,
    pub weight_bits: u32,
    pub accumulator_bits: u32,
    pub layers: u32,
    pub kernel: u32,
    pub filters: u32,
    pub accuracy: Accuracy,
}

impl Cache {
    /// Loads (or generates) the scans once.
    pub fn new(opts: Options) -> Result<Cache> {
        let scans = v::load_scans(&opts.scans)?;
        if scans.is_empty() {
            return Err(Error::Invalid(format!(
                "{}: no scans",
                opts.scans.describe()
            )));
        }
        let calib = v::load_scans(&opts.calib)?;
        Ok(Cache {
            opts,
            scans,
            calib,
            file_weights: None,
            networks: BTreeMap::new(),
            results: BTreeMap::new(),
        })
    }

    fn weights(&mut self, net: &Network) -> Result<Weights> {
        if let Some(p) = self.opts.weights.clone() {
            if let Some((fp, fnet, w)) = &self.file_weights {
                if *fp == p && fnet == net {
                    return Ok(w.clone());
                }
            }
            match Weights::load(&p, net) {
                Ok(w) => {
                    self.file_weights = Some((p, net.clone(), w.clone()));
                    return Ok(w);
                }
                // A file for another architecture: this network gets untrained weights.
                Err(Error::Input { .. }) if p.is_file() => {}
                Err(e) => return Err(e),
            }
        }
        Ok(v::default_weights(net, self.opts.seed))
    }

    /// The float side of a design point's network, computed on first use: calibrated once
    /// (the ranges hold for any widths) and run once on the validation scans.
    fn float_side(&mut self, dp: &DesignPoint, plan: &Plan) -> Result<String> {
        let nk = network_key(dp);
        if !self.networks.contains_key(&nk) {
            let net = Network::from_plan(plan);
            let mut weights = self.weights(&net)?;
            let m = Model::new(plan, &weights, &self.calib, None, Method::MaxAbs)?;
            let floats = self
                .scans
                .iter()
                .map(|s| FloatScan::new(&m, s, false))
                .collect::<Result<Vec<_>>>()?;
            let ranges = m
                .ranges
                .clone()
                .expect("a model built without formats calibrates");
            // The normalization fitted on the calibration scans (when the weights bring
            // none) travels with the weights, so no arithmetic fits it again.
            let normalization = m.normalization.clone();
            drop(m);
            weights.normalization.get_or_insert(normalization);
            self.networks.insert(
                nk.clone(),
                FloatSide {
                    weights,
                    ranges,
                    floats,
                },
            );
        }
        Ok(nk)
    }

    /// The accuracy of a design point's arithmetic (validated on first use).
    pub fn get(&mut self, dp: &DesignPoint) -> Result<Accuracy> {
        let plan = Plan::new(dp);
        let k = key(dp, &plan);
        if let Some(e) = self.results.get(&k) {
            return Ok(e.accuracy);
        }
        let nk = self.float_side(dp, &plan)?;
        let side = &self.networks[&nk];
        let w = &side.weights;
        let quant = calibrate::formats(&plan, w, &side.ranges);
        // Formats and normalization come from the float side: no calibration scan is read here.
        let model = Model::new(&plan, w, &[], Some(quant), Method::MaxAbs)?;
        let r = compare::validate_against(&model, &side.floats)?;
        let nan = f64::NAN;
        let (mff, mfx, apf, apx) = r.metrics.as_ref().map_or((nan, nan, nan, nan), |m| {
            (m.float.max_f, m.fixed.max_f, m.float.ap, m.fixed.ap)
        });
        let a = Accuracy {
            agreement: r.agreement,
            max_abs_error: r.max_abs_error,
            score_sqnr_db: r
                .layers
                .last()
                .and_then(|l| l.sqnr_db)
                .unwrap_or(f64::INFINITY),
            max_f_float: mff,
            max_f_fixed: mfx,
            ap_float: apf,
            ap_fixed: apx,
            trained: w.is_trained(),
        };
        let e = Entry {
            key: k.clone(),
            data_bits: dp.accelerator.data_bits,
            weight_bits: dp.accelerator.weight_bits,
            accumulator_bits: dp.accelerator.accumulator_bits,
            layers: dp.network.layers,
            kernel: dp.network.kernel,
            filters: dp.network.filters,
            accuracy: a,
        };
        self.results.insert(k, e);
        Ok(a)
    }

    /// Every validation done, by network, then data, weight and accumulator width (in
    /// numbers: 6 before 10).
    pub fn entries(&self) -> Vec<Entry> {
        let mut v: Vec<Entry> = self.results.values().cloned().collect();
        v.sort_by(|a, b| {
            let k = |e: &Entry| {
                (
                    e.layers,
                    e.kernel,
                    e.filters,
                    e.data_bits,
                    e.weight_bits,
                    e.accumulator_bits,
                )
            };
            k(a).cmp(&k(b)).then_with(|| a.key.cmp(&b.key))
        });
        v
    }

    pub fn describe(&self) -> String {
        format!(
            "{} (calibration: {})",
            self.opts.scans.describe(),
            self.opts.calib.describe()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_ignores_parallelism_unless_saturation_can_act() {
        let a = DesignPoint::paper();
        let mut b = a.clone();
        b.accelerator.conv_units = 16;
        b.accelerator.filters_per_unit = 8;
        b.accelerator.clock_mhz = 200.0;
        assert_eq!(key(&a, &Plan::new(&a)), key(&b, &Plan::new(&b)));
        let mut c = a.clone();
        c.accelerator.data_bits = 8;
        assert_ne!(key(&a, &Plan::new(&a)), key(&c, &Plan::new(&c)));
        // A 36-bit saturating accumulator can overflow: the grouping matters.
        let mut d = a.clone();
        d.accelerator.accumulator_bits = 36;
        let mut e = d.clone();
        e.accelerator.conv_units = 16;
        assert_ne!(key(&d, &Plan::new(&d)), key(&e, &Plan::new(&e)));
    }

    /// The cache's shortcut (float results and calibration ranges computed once per
    /// network, score layer only) gives exactly what a full `validate` of each design gives.
    #[test]
    fn cached_float_side_equals_a_full_validation() {
        let mut base = DesignPoint::paper();
        base.network.layers = 3;
        base.network.kernel = 3;
        base.network.filters = 8;
        let opts = Options {
            scans: ScanSource::Synthetic {
                count: 2,
                seed: 7000,
            },
            calib: ScanSource::Synthetic {
                count: 1,
                seed: 7100,
            },
            weights: None,
            seed: 3,
        };
        let mut cache = Cache::new(opts.clone()).unwrap();
        let scans = v::load_scans(&opts.scans).unwrap();
        let calib = v::load_scans(&opts.calib).unwrap();
        for (d, w) in [(8, 8), (16, 16), (6, 10)] {
            let mut dp = base.clone();
            dp.accelerator.data_bits = d;
            dp.accelerator.weight_bits = w;
            let got = cache.get(&dp).unwrap();
            let plan = Plan::new(&dp);
            let net = Network::from_plan(&plan);
            let weights = v::default_weights(&net, 3);
            let m = Model::new(&plan, &weights, &calib, None, Method::MaxAbs).unwrap();
            let r = compare::validate(&m, &scans).unwrap();
            let mt = r.metrics.as_ref().unwrap();
            assert_eq!(got.agreement, r.agreement, "{d}/{w}");
            assert_eq!(got.max_abs_error, r.max_abs_error, "{d}/{w}");
            assert_eq!(
                got.score_sqnr_db,
                r.layers.last().unwrap().sqnr_db.unwrap_or(f64::INFINITY)
            );
            assert_eq!(
                (got.max_f_float, got.max_f_fixed),
                (mt.float.max_f, mt.fixed.max_f)
            );
            assert_eq!((got.ap_float, got.ap_fixed), (mt.float.ap, mt.fixed.ap));
        }
        // One float side for the three arithmetics; entries in numeric width order.
        assert_eq!(cache.networks.len(), 1);
        let widths: Vec<(u32, u32)> = cache
            .entries()
            .iter()
            .map(|e| (e.data_bits, e.weight_bits))
            .collect();
        assert_eq!(widths, [(6, 10), (8, 8), (16, 16)]);
    }
}
