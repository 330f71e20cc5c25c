//! The comparison `validate` reports: the float reference's side of each scan
//! ([`FloatScan`], computed once per network and scan and reusable by every arithmetic of
//! that network) against the bit-accurate datapath of one arithmetic: class agreement,
//! score errors, per-layer SQNR and saturation, and the KITTI BEV metrics of both where
//! ground truth exists.

use super::fast::{Datapath, Method as EngineMethod};
use super::validate::{Model, Scan};
use crate::error::{Error, Result};
use crate::lidar::postprocess::{self, BEV_LEVELS};
use crate::lidar::{metrics, projection::Projection};
use crate::nn::{self, forward, Tensor};
use ndarray::Array2;
use serde::Serialize;

/// One scan through the float reference: its projection and network input, the float
/// outputs (every layer's, or the score layer's alone), classes, road map and BEV map.
pub struct FloatScan {
    pub projection: Projection,
    /// The normalized network input, H × W × C.
    pub input: Tensor,
    /// Outputs of the last `layers.len()` layers (all of them, or the score layer only).
    pub layers: Vec<Tensor>,
    pub classes: Vec<u8>,
    /// Road probability per cell, [rows, cols].
    pub map: Array2<f32>,
    /// The float BEV probability map and the ground truth, where the scan has one.
    pub bev: Option<metrics::Sample>,
}

impl FloatScan {
    /// Runs `scan` through the model's float network; `keep_all` keeps every layer's output
    /// (per-layer SQNR), else only the score layer (a few hundred KB per scan).
    pub fn new(model: &Model, scan: &Scan, keep_all: bool) -> Result<FloatScan> {
        let (projection, input) = model.input(scan);
        let fw = forward(&model.net, model.weights, &input, keep_all);
        let map = nn::road_map(fw.scores());
        let classes = nn::classes(fw.scores());
        let bev = match &scan.gt {
            Some(gt) => Some(metrics::Sample::new(
                postprocess::road_probability_bev(&projection, &map, BEV_LEVELS)?,
                gt.clone(),
            )),
            None => None,
        };
        Ok(FloatScan {
            projection,
            input,
            layers: fw.layers,
            classes,
            map,
            bev,
        })
    }
}

/// Per-layer comparison of the datapath against the float reference.
#[derive(Debug, Clone, Serialize)]
pub struct LayerReport {
    pub layer: u32,
    /// 10·log10(Σ float² / Σ (float − fixed)²) over all scans, in dB; null when the two
    /// agree exactly, or when the float outputs of this layer were not kept (see
    /// [`FloatScan::new`]).
    pub sqnr_db: Option<f64>,
    /// Output words the requantization saturated, over all scans.
    pub saturated: u64,
    pub outputs: u64,
    /// How the fast datapath computed the layer (`amx`, `f64`, `i64`, `tree-order`).
    pub method: String,
    pub input_frac: i32,
    pub weight_frac: i32,
    pub output_frac: i32,
}

/// KITTI BEV metrics of the float reference and of the datapath.
#[derive(Debug, Clone, Serialize)]
pub struct Metrics {
    pub float: metrics::RoadMetrics,
    pub fixed: metrics::RoadMetrics,
    pub scans: usize,
}

/// What `validate` reports.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub scans: usize,
    pub cells: u64,
    /// Fraction of cells whose fixed-point class equals the float class.
    pub agreement: f64,
    /// Largest |road probability (float) − road probability (fixed)| over all cells.
    pub max_abs_error: f64,
    pub mean_abs_error: f64,
    pub layers: Vec<LayerReport>,
    /// Input values the quantization of the scans saturated.
    pub input_saturated: u64,
    /// BEV metrics over the scans that have ground truth.
    pub metrics: Option<Metrics>,
}

/// Runs the float reference and the datapath on every scan and compares them (every
/// layer's float output kept one scan at a time).
pub fn validate(model: &Model, scans: &[Scan]) -> Result<Report> {
    let dp = model.datapath();
    let mut c = Comparison::new(model.net.layers.len());
    for s in scans {
        c.add(model, &dp, &FloatScan::new(model, s, true)?)?;
    }
    c.finish(model)
}

/// Compares the model's datapath with float results computed before (by a model of the
/// same network, weights and normalization: any arithmetic).
pub fn validate_against(model: &Model, floats: &[FloatScan]) -> Result<Report> {
    let dp = model.datapath();
    let mut c = Comparison::new(model.net.layers.len());
    for f in floats {
        c.add(model, &dp, f)?;
    }
    c.finish(model)
}

/// The sums a comparison collects scan by scan.
struct Comparison {
    sig: Vec<f64>,
    noise: Vec<f64>,
    sat: Vec<u64>,
    outs: Vec<u64>,
    methods: Vec<EngineMethod>,
    agree: u64,
    cells: u64,
    max_err: f64,
    sum_err: f64,
    in_sat: u64,
    scans: usize,
    /// Devkit counts of the float and fixed BEV maps over the scans with ground truth,
    /// summed as they come (no map is kept).
    float_counts: metrics::Counts,
    fixed_counts: metrics::Counts,
    with_gt: usize,
}

impl Comparison {
    fn new(n: usize) -> Comparison {
        Comparison {
            sig: vec![0.0; n],
            noise: vec![0.0; n],
            sat: vec![0; n],
            outs: vec![0; n],
            methods: Vec::new(),
            agree: 0,
            cells: 0,
            max_err: 0.0,
            sum_err: 0.0,
            in_sat: 0,
            scans: 0,
            float_counts: metrics::Counts::default(),
            fixed_counts: metrics::Counts::default(),
            with_gt: 0,
        }
    }

    /// Runs the datapath on one scan's input and adds its differences from the float run.
    fn add(&mut self, model: &Model, dp: &Datapath, f: &FloatScan) -> Result<()> {
        let n = self.sig.len();
        if f.layers.is_empty() || f.layers.len() > n || f.classes.len() != f.map.len() {
            return Err(Error::Invalid(format!(
                "float results of {} layer(s) for a network of {n}",
                f.layers.len()
            )));
        }
        let (qx, isat) = model.qnet.quantize_input(model.plan, &f.input);
        self.in_sat += isat;
        let keep_all = f.layers.len() == n;
        let (run, m) = dp.run(&qx, keep_all);
        if self.methods.is_empty() {
            self.methods = m;
        }
        // The float outputs kept are the network's last ones; so are the run's.
        let first = n - f.layers.len();
        let qlayers = &run.layers[run.layers.len() - f.layers.len()..];
        for (k, (ft, qt)) in f.layers.iter().zip(qlayers).enumerate() {
            let i = first + k;
            let scale = (-(qt.frac as f64)).exp2();
            for (a, b) in ft.data.iter().zip(&qt.data) {
                let a = *a as f64;
                let d = a - *b as f64 * scale;
                self.sig[i] += a * a;
                self.noise[i] += d * d;
            }
        }
        for (i, st) in run.stats.iter().enumerate().take(n) {
            self.sat[i] += st.saturated;
            self.outs[i] += st.outputs;
        }
        let qsc = run.scores().dequantize();
        let qc = nn::classes(&qsc);
        self.agree += f.classes.iter().zip(&qc).filter(|(a, b)| a == b).count() as u64;
        self.cells += qc.len() as u64;
        let qmap = nn::road_map(&qsc);
        for (a, b) in f.map.iter().zip(qmap.iter()) {
            let d = (*a as f64 - *b as f64).abs();
            self.max_err = self.max_err.max(d);
            self.sum_err += d;
        }
        if let Some(fb) = &f.bev {
            self.float_counts.add(&fb.prob, &fb.gt)?;
            let qprob = postprocess::road_probability_bev(&f.projection, &qmap, BEV_LEVELS)?;
            self.fixed_counts.add(&qprob, &fb.gt)?;
            self.with_gt += 1;
        }
        self.scans += 1;
        Ok(())
    }

    fn finish(self, model: &Model) -> Result<Report> {
        let layers = (0..self.sig.len())
            .map(|i| {
                let lq = &model.quant.layers[i];
                LayerReport {
                    layer: lq.layer,
                    sqnr_db: (self.noise[i] > 0.0)
                        .then(|| 10.0 * (self.sig[i] / self.noise[i]).log10()),
                    saturated: self.sat[i],
                    outputs: self.outs[i],
                    method: self.methods.get(i).map_or("-", |m| m.name()).to_string(),
                    input_frac: lq.input_frac,
                    weight_frac: lq.weight_frac,
                    output_frac: lq.output_frac,
                }
            })
            .collect();
        let metrics = if self.with_gt == 0 {
            None
        } else {
            Some(Metrics {
                float: metrics::score(&self.float_counts)?,
                fixed: metrics::score(&self.fixed_counts)?,
                scans: self.with_gt,
            })
        };
        let cells = self.cells;
        Ok(Report {
            scans: self.scans,
            cells,
            agreement: if cells > 0 {
                self.agree as f64 / cells as f64
            } else {
                1.0
            },
            max_abs_error: self.max_err,
            mean_abs_error: if cells > 0 {
                self.sum_err / cells as f64
            } else {
                0.0
            },
            layers,
            input_saturated: self.in_sat,
            metrics,
        })
    }
}
