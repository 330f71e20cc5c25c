//! Running the float reference and the bit-accurate datapath side by side on LiDAR
//! scans: the projection the network reads, input normalization, calibration, and the
//! comparison `validate` reports (class agreement, score errors, per-layer SQNR,
//! saturation, and the KITTI BEV metrics of both where ground truth exists).

use super::fast::{Datapath, Engine, Method as EngineMethod};
use super::{calibrate, Method, QNetwork, Quantization};
use crate::arch::Plan;
use crate::error::{Error, Result};
use crate::lidar::{
    self, bev::BevMask, hdl64, kitti, metrics, normalize::Normalization, postprocess, projection,
};
use crate::nn::{self, forward, Network, Tensor, Weights};
use ndarray::Array2;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Where scans come from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ScanSource {
    /// `count` synthetic HDL-64E scans of procedural road scenes (with BEV ground truth),
    /// seeds `seed`, `seed + 1`, ….
    Synthetic { count: usize, seed: u64 },
    /// Every `.bin` (KITTI Velodyne) scan of a folder; `NAME_gt.png` beside a scan is its
    /// BEV ground truth.
    Dir(PathBuf),
}

impl ScanSource {
    /// `synthetic:N`, `synthetic:N:SEED` (default seed `seed`), or a folder.
    pub fn parse(s: &str, seed: u64) -> std::result::Result<ScanSource, String> {
        if let Some(rest) = s.strip_prefix("synthetic:") {
            let mut it = rest.split(':');
            let n: usize = it
                .next()
                .and_then(|v| v.parse().ok())
                .filter(|&n| (1..=10_000).contains(&n))
                .ok_or_else(|| format!("`{s}`: expected synthetic:N with N from 1 to 10000"))?;
            let seed = match it.next() {
                Some(v) => v
                    .parse()
                    .map_err(|_| format!("`{s}`: seed `{v}` is not a number"))?,
                None => seed,
            };
            return Ok(ScanSource::Synthetic { count: n, seed });
        }
        Ok(ScanSource::Dir(PathBuf::from(s)))
    }

    pub fn describe(&self) -> String {
        match self {
            ScanSource::Synthetic { count, seed } => format!(
                "{count} synthetic scan(s), seeds {seed}…{}",
                seed + *count as u64 - 1
            ),
            ScanSource::Dir(d) => format!("scans in {}", d.display()),
        }
    }
}

/// One scan: its points and, when known, the BEV road ground truth.
#[derive(Debug, Clone)]
pub struct Scan {
    pub name: String,
    pub points: Vec<kitti::Point>,
    pub gt: Option<BevMask>,
}

/// Reads or generates the scans of a source.
pub fn load_scans(src: &ScanSource) -> Result<Vec<Scan>> {
    match src {
        ScanSource::Synthetic { count, seed } => {
            use rayon::prelude::*;
            let params = lidar::SceneParams::default();
            let sensor = hdl64::Sensor::default();
            Ok((0..*count as u64)
                .into_par_iter()
                .map(|k| {
                    let s = seed + k;
                    let scene = lidar::generate_scene(s, &params);
                    let scan = lidar::scan(&scene, &sensor, s);
                    Scan {
                        name: format!("synthetic seed {s}"),
                        points: scan.points,
                        gt: Some(scene.bev_ground_truth()),
                    }
                })
                .collect())
        }
        ScanSource::Dir(dir) => {
            let mut bins: Vec<PathBuf> = std::fs::read_dir(dir)
                .map_err(|e| Error::io(dir, e))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "bin") && p.is_file())
                .collect();
            bins.sort();
            if bins.is_empty() {
                return Err(Error::input(
                    dir.display().to_string(),
                    "no .bin scans in this folder",
                ));
            }
            bins.iter().map(|b| read_scan(b)).collect()
        }
    }
}

/// One KITTI `.bin` scan, with `NAME_gt.png` beside it as ground truth when present.
pub fn read_scan(path: &Path) -> Result<Scan> {
    let points = kitti::read_bin(path)?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let g = path.with_file_name(format!("{stem}_gt.png"));
    let gt = if g.is_file() {
        Some(BevMask::read_png(&g)?)
    } else {
        None
    };
    Ok(Scan {
        name: path.display().to_string(),
        points,
        gt,
    })
}

/// The weights shipped for the paper's network, trained by `roadseg-dse train` on synthetic
/// scans (the command and seed that reproduce them: `configs/weights/paper_xcku115.txt`),
/// built into the binary.
const SHIPPED_PAPER: &[u8] = include_bytes!("../../configs/weights/paper_xcku115.npz");

/// Where the shipped weights live in the repository.
pub const SHIPPED_PAPER_NAME: &str = "configs/weights/paper_xcku115.npz";

/// The input window the shipped weights were trained on (rows, columns).
pub const SHIPPED_PAPER_WINDOW: (usize, usize) = (64, 256);

/// The shipped weights when `net` is the network they were trained for: the same layer
/// shapes (11 layers of 5 × 5, 16 → 64 → … → 2) on the same 64 × 256 window; any
/// arithmetic widths, accelerator or part. `None` for any other network.
pub fn shipped_weights(net: &Network) -> Option<Weights> {
    if (net.rows, net.cols) != SHIPPED_PAPER_WINDOW {
        return None;
    }
    Weights::from_npz_bytes(SHIPPED_PAPER.to_vec(), SHIPPED_PAPER_NAME, net, || {
        nn::Provenance::Shipped(SHIPPED_PAPER_NAME.to_string())
    })
    .ok()
}

/// The weights `validate` and `segment` use without `--weights`: the shipped trained ones
/// where they fit the design's network (`shipped_weights`), else He-initialized from
/// `seed` (labelled untrained).
pub fn default_weights(net: &Network, seed: u64) -> Weights {
    shipped_weights(net).unwrap_or_else(|| Weights::he(net, seed))
}

/// A design point's network with its weights, input normalization and fixed-point formats:
/// everything needed to run a scan through the float reference and the datapath.
pub struct Model<'a> {
    pub plan: &'a Plan,
    pub net: Network,
    pub weights: &'a Weights,
    pub normalization: Normalization,
    /// Where the normalization came from.
    pub normalization_source: String,
    pub projection: projection::ProjectionConfig,
    pub quant: Quantization,
    pub qnet: QNetwork,
}

impl<'a> Model<'a> {
    /// Builds the model: the normalization from the weights file, else fitted on the
    /// calibration scans; the formats from `quant`, else calibrated on those scans.
    pub fn new(
        plan: &'a Plan,
        weights: &'a Weights,
        calib: &[Scan],
        quant: Option<Quantization>,
        method: Method,
    ) -> Result<Model<'a>> {
        let net = Network::from_plan(plan);
        if net.input_channels != projection::CHANNELS {
            return Err(Error::Invalid(format!(
                "the design's network takes {} input channels; LiDAR projections have {}",
                net.input_channels,
                projection::CHANNELS
            )));
        }
        let cfg = projection::ProjectionConfig {
            rows: net.rows,
            cols: net.cols,
            ..Default::default()
        };
        cfg.validate()?;
        let (normalization, normalization_source) = match &weights.normalization {
            Some(n) => (n.clone(), "from the weights file".to_string()),
            None => {
                if calib.is_empty() {
                    return Err(Error::Invalid(
                        "no calibration scans to fit the input normalization on".into(),
                    ));
                }
                let projs: Vec<_> = calib
                    .iter()
                    .map(|s| projection::project(&s.points, &cfg))
                    .collect();
                let refs: Vec<&projection::Projection> = projs.iter().collect();
                (
                    Normalization::fit(&refs)?,
                    format!("fitted on {} calibration scan(s)", calib.len()),
                )
            }
        };
        let quant = match quant {
            Some(q) => q,
            None => {
                if calib.is_empty() {
                    return Err(Error::Invalid(
                        "no calibration scans to calibrate the fixed-point formats on".into(),
                    ));
                }
                let inputs: Vec<Tensor> = calib
                    .iter()
                    .map(|s| network_input(&cfg, &normalization, s).1)
                    .collect();
                calibrate(plan, weights, &inputs, method)
            }
        };
        let qnet = QNetwork::new(plan, weights, &quant)?;
        Ok(Model {
            plan,
            net,
            weights,
            normalization,
            normalization_source,
            projection: cfg,
            quant,
            qnet,
        })
    }

    /// The projection of a scan and the normalized network input.
    pub fn input(&self, scan: &Scan) -> (projection::Projection, Tensor) {
        network_input(&self.projection, &self.normalization, scan)
    }

    /// The datapath of this model (AMX weights packed once).
    pub fn datapath(&self) -> Datapath<'_> {
        Datapath::new(self.plan, &self.qnet, Engine::Auto)
    }
}

/// A scan's projection and the normalized network input built from it.
fn network_input(
    cfg: &projection::ProjectionConfig,
    norm: &Normalization,
    scan: &Scan,
) -> (projection::Projection, Tensor) {
    let proj = projection::project(&scan.points, cfg);
    let x = norm.apply(&proj);
    (proj, Tensor::from_chw(x.view()))
}

/// Road probability per cell as a [rows, cols] map.
fn score_map(scores: &Tensor) -> Array2<f32> {
    let v = nn::road_scores(scores);
    Array2::from_shape_vec((scores.h, scores.w), v).expect("h × w scores")
}

/// Per-layer comparison of the datapath against the float reference.
#[derive(Debug, Clone, Serialize)]
pub struct LayerReport {
    pub layer: u32,
    /// 10·log10(Σ float² / Σ (float − fixed)²) over all scans, in dB; null when the two agree exactly.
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

/// Levels of the BEV probability map the metrics are computed on (thresholds l / levels).
pub const BEV_LEVELS: usize = 16;

/// Runs the float reference and the datapath on every scan and compares them.
pub fn validate(model: &Model, scans: &[Scan]) -> Result<Report> {
    let dp = model.datapath();
    let n = model.net.layers.len();
    let mut sig = vec![0f64; n];
    let mut noise = vec![0f64; n];
    let mut sat = vec![0u64; n];
    let mut outs = vec![0u64; n];
    let mut methods: Vec<EngineMethod> = Vec::new();
    let (mut agree, mut cells, mut max_err, mut sum_err, mut in_sat) =
        (0u64, 0u64, 0f64, 0f64, 0u64);
    let mut fs = Vec::new();
    let mut qs = Vec::new();
    for s in scans {
        let (proj, x) = model.input(s);
        let fw = forward(&model.net, model.weights, &x, true);
        let (qx, isat) = model.qnet.quantize_input(model.plan, &x);
        in_sat += isat;
        let (run, m) = dp.run(&qx, true);
        if methods.is_empty() {
            methods = m;
        }
        for (i, (ft, qt)) in fw.layers.iter().zip(&run.layers).enumerate() {
            let scale = (-(qt.frac as f64)).exp2();
            for (a, b) in ft.data.iter().zip(&qt.data) {
                let a = *a as f64;
                let d = a - *b as f64 * scale;
                sig[i] += a * a;
                noise[i] += d * d;
            }
            sat[i] += run.stats[i].saturated;
            outs[i] += run.stats[i].outputs;
        }
        let fsc = fw.scores();
        let qsc = run.scores().dequantize();
        let fc = nn::classes(fsc);
        let qc = nn::classes(&qsc);
        agree += fc.iter().zip(&qc).filter(|(a, b)| a == b).count() as u64;
        cells += fc.len() as u64;
        let fmap = score_map(fsc);
        let qmap = score_map(&qsc);
        for (a, b) in fmap.iter().zip(qmap.iter()) {
            let d = (*a as f64 - *b as f64).abs();
            max_err = max_err.max(d);
            sum_err += d;
        }
        if let Some(gt) = &s.gt {
            fs.push(metrics::Sample::new(
                postprocess::road_probability_bev(&proj, &fmap, BEV_LEVELS)?,
                gt.clone(),
            ));
            qs.push(metrics::Sample::new(
                postprocess::road_probability_bev(&proj, &qmap, BEV_LEVELS)?,
                gt.clone(),
            ));
        }
    }
    let layers = (0..n)
        .map(|i| {
            let lq = &model.quant.layers[i];
            LayerReport {
                layer: lq.layer,
                sqnr_db: (noise[i] > 0.0).then(|| 10.0 * (sig[i] / noise[i]).log10()),
                saturated: sat[i],
                outputs: outs[i],
                method: methods.get(i).map_or("-", |m| m.name()).to_string(),
                input_frac: lq.input_frac,
                weight_frac: lq.weight_frac,
                output_frac: lq.output_frac,
            }
        })
        .collect();
    let metrics = if fs.is_empty() {
        None
    } else {
        Some(Metrics {
            float: metrics::evaluate(&fs)?,
            fixed: metrics::evaluate(&qs)?,
            scans: fs.len(),
        })
    };
    Ok(Report {
        scans: scans.len(),
        cells,
        agreement: if cells > 0 {
            agree as f64 / cells as f64
        } else {
            1.0
        },
        max_abs_error: max_err,
        mean_abs_error: if cells > 0 {
            sum_err / cells as f64
        } else {
            0.0
        },
        layers,
        input_saturated: in_sat,
        metrics,
    })
}

/// The fixed-point segmentation of one scan.
pub struct Segmentation {
    pub projection: projection::Projection,
    /// Road probability per cell from the datapath's logits, [rows, cols].
    pub scores: Array2<f32>,
    /// The road in the KITTI BEV grid (the paper's post-processing at 0.5).
    pub bev: BevMask,
}

/// Segments a scan with the bit-accurate datapath.
pub fn segment(model: &Model, scan: &Scan) -> Result<Segmentation> {
    let (proj, x) = model.input(scan);
    let (qx, _) = model.qnet.quantize_input(model.plan, &x);
    let (run, _) = model.datapath().run(&qx, false);
    let scores = score_map(&run.scores().dequantize());
    let bev = postprocess::road_polygon_bev(&proj, &scores)?;
    Ok(Segmentation {
        projection: proj,
        scores,
        bev,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DesignPoint;

    #[test]
    fn shipped_weights_fit_only_the_paper_network() {
        let paper = Network::from_plan(&Plan::new(&DesignPoint::paper()));
        let w = shipped_weights(&paper).expect("the shipped weights load for the paper");
        assert!(w.is_trained() && w.normalization.is_some());
        assert!(w.label().contains(SHIPPED_PAPER_NAME));
        // Any arithmetic: the same network.
        let mut dp = DesignPoint::paper();
        dp.accelerator.data_bits = 8;
        dp.accelerator.weight_bits = 8;
        dp.accelerator.accumulator_bits = 24;
        assert!(shipped_weights(&Network::from_plan(&Plan::new(&dp))).is_some());
        // Other layer shapes or another window: untrained defaults.
        let mut dp = DesignPoint::paper();
        dp.network.filters = 32;
        let n = Network::from_plan(&Plan::new(&dp));
        assert!(shipped_weights(&n).is_none() && !default_weights(&n, 1).is_trained());
        let mut dp = DesignPoint::paper();
        dp.network.cols = 128;
        assert!(shipped_weights(&Network::from_plan(&Plan::new(&dp))).is_none());
    }
}

