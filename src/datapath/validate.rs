//! Running the float reference and the bit-accurate datapath side by side on LiDAR
//! scans: where scans come from, the projection the network reads, input normalization,
//! calibration, the shipped weights and segmentation; the comparison itself is in
//! [`super::compare`].

use super::fast::{Datapath, Engine};
use super::{calibrate, Method, QNetwork, Quantization};
use crate::arch::Plan;
use crate::error::{Error, Result};
use crate::lidar::{
    self, bev::BevMask, hdl64, kitti, normalize::Normalization, postprocess, projection,
};
use crate::nn::{self, Network, Tensor, Weights};
use ndarray::Array2;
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
        ScanSource::Dir(dir) => kitti::bin_files(dir)?
            .iter()
            .map(|b| read_scan(b))
            .collect(),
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
    /// The calibration's activation ranges, when this model calibrated its formats
    /// (the same for every arithmetic of the network: see `calibrate::formats`).
    pub ranges: Option<calibrate::Ranges>,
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
        let (quant, ranges) = match quant {
            Some(q) => (q, None),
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
                let r = calibrate::ranges(&net, weights, &inputs, method);
                (calibrate::formats(plan, weights, &r), Some(r))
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
            ranges,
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
    let scores = nn::road_map(&run.scores().dequantize());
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
