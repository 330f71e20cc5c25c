//! Training and evaluation data: scans projected once, per-cell labels, the paper's
//! field-of-view shift as crops of a wider projection, and the per-cell targets.
//!
//! FOV shift: the paper "shifts the FOV" of its 256-column window to augment the training
//! data. Each training scan is projected once over a window `shift` columns wider on each
//! side (same 0.4° columns, centred forward); a sample is the `cols`-wide crop at a random
//! offset, which is the projection with its centre moved by a whole number of columns
//! (the `j` channel is rewritten to the crop's own column index, as a projection centred
//! there would hold). Crops cost a copy instead of a projection per sample.

use crate::datapath::validate::ScanSource;
use crate::error::{Error, Result};
use crate::lidar::bev::BevMask;
use crate::lidar::labels::{self, Label, EMPTY_CELL};
use crate::lidar::normalize::Normalization;
use crate::lidar::projection::{self, Projection, ProjectionConfig, CH_I};
use crate::lidar::{self, hdl64, kitti};
use crate::nn::train::loss::IGNORE;
use crate::nn::{Tensor, ROAD_CLASS};
use ndarray::{s, Array2};
use rayon::prelude::*;
use std::path::Path;

/// The projection window a network trains on and the FOV shift around it.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    pub rows: usize,
    pub cols: usize,
    /// Largest shift of the window's centre, in columns, each way.
    pub shift: usize,
}

impl Window {
    /// The network's own window (centre forward), as inference uses it.
    pub fn centre_config(&self) -> ProjectionConfig {
        ProjectionConfig {
            rows: self.rows,
            cols: self.cols,
            ..Default::default()
        }
    }

    /// The window widened by `shift` columns on each side.
    pub fn wide_config(&self) -> ProjectionConfig {
        ProjectionConfig {
            rows: self.rows,
            cols: self.cols + 2 * self.shift,
            ..Default::default()
        }
    }
}

/// One training scan: the wide projection and the label of every cell (`EMPTY_CELL` where
/// no point fell).
#[derive(Debug, Clone)]
pub struct TrainScan {
    pub name: String,
    pub wide: Projection,
    pub labels: Array2<u8>,
}

impl TrainScan {
    pub fn new(name: String, points: &[kitti::Point], labels: &[Label], win: &Window) -> Self {
        let wide = projection::project(points, &win.wide_config());
        let cells = labels::cell_labels(&wide, labels);
        TrainScan {
            name,
            wide,
            labels: cells,
        }
    }

    /// The `win.cols`-wide crop starting at wide column `offset` (0…2·shift; `shift` is
    /// the centred window) and its cell labels.
    pub fn crop(&self, win: &Window, offset: usize) -> (Projection, Array2<u8>) {
        let (o, n) = (offset, win.cols);
        let cols = s![.., o..o + n];
        let mut channels = self.wide.channels.slice(s![.., .., o..o + n]).to_owned();
        for ((_, _, j), v) in channels
            .slice_mut(s![CH_I + 1..CH_I + 2, .., ..])
            .indexed_iter_mut()
        {
            *v = j as f32;
        }
        let mask = self.wide.mask.slice(cols).to_owned();
        let config = ProjectionConfig {
            centre_deg: (win.shift as f64 - o as f64) * self.wide.config.resolution_deg,
            ..win.centre_config()
        };
        let count = self.wide.count.slice(cols).to_owned();
        let p = Projection {
            channels,
            points_in_window: count.iter().map(|&c| c as usize).sum(),
            points_total: self.wide.points_total,
            rings_found: self.wide.rings_found,
            low: self.wide.low.slice(cols).to_owned(),
            high: self.wide.high.slice(cols).to_owned(),
            count,
            mask,
            config,
        };
        let l = self.labels.slice(cols).to_owned();
        (p, l)
    }
}

/// The training target of each cell, row-major: `ROAD_CLASS` where the cell's label is
/// road, 0 for any other label, `IGNORE` for an empty cell (no loss).
pub fn target(cells: &Array2<u8>) -> Vec<u8> {
    cells
        .iter()
        .map(|&c| {
            if c == EMPTY_CELL {
                IGNORE
            } else if c == Label::Road as u8 {
                ROAD_CLASS as u8
            } else {
                0
            }
        })
        .collect()
}

/// The normalized network input of a projection.
pub fn input(norm: &Normalization, proj: &Projection) -> Tensor {
    Tensor::from_chw(norm.apply(proj).view())
}

fn synthetic(count: usize, seed: u64) -> Vec<(u64, lidar::Scene, lidar::LabeledScan)> {
    let params = lidar::SceneParams::default();
    let sensor = hdl64::Sensor::default();
    (0..count as u64)
        .into_par_iter()
        .map(|k| {
            let s = seed + k;
            let scene = lidar::generate_scene(s, &params);
            let scan = lidar::scan(&scene, &sensor, s);
            (s, scene, scan)
        })
        .collect()
}

/// A KITTI scan and the per-point labels beside it (`NAME.label`); training needs them.
fn labelled(bin: &Path) -> Result<(Vec<kitti::Point>, Vec<Label>)> {
    let pts = kitti::read_bin(bin)?;
    let lp = bin.with_extension("label");
    if !lp.is_file() {
        return Err(Error::input(
            bin.display().to_string(),
            format!(
                "no per-point labels: training needs {} beside the scan (one byte per point, \
                 0 road … 4 obstacle, as `scans generate` writes)",
                lp.file_name()
                    .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
            ),
        ));
    }
    let l = labels::read_labels(&lp, pts.len())?;
    Ok((pts, l))
}

/// Loads the training scans of a source: generated (with labels), or every `.bin` of a
/// folder with its `.label`.
pub fn load_training(src: &ScanSource, win: &Window) -> Result<Vec<TrainScan>> {
    match src {
        ScanSource::Synthetic { count, seed } => Ok(synthetic(*count, *seed)
            .into_iter()
            .map(|(s, _, scan)| {
                TrainScan::new(
                    format!("synthetic seed {s}"),
                    &scan.points,
                    &scan.labels,
                    win,
                )
            })
            .collect()),
        ScanSource::Dir(dir) => kitti::bin_files(dir)?
            .iter()
            .map(|b| {
                let (p, l) = labelled(b)?;
                Ok(TrainScan::new(b.display().to_string(), &p, &l, win))
            })
            .collect(),
    }
}

/// The input normalization fitted on the centred windows of the training scans.
pub fn fit_normalization(scans: &[TrainScan], win: &Window) -> Result<Normalization> {
    let crops: Vec<Projection> = scans.iter().map(|s| s.crop(win, win.shift).0).collect();
    let refs: Vec<&Projection> = crops.iter().collect();
    Normalization::fit(&refs)
}

/// A held-out scan for evaluation: its projection in the network's window, the cell
/// labels and the BEV ground truth where known.
#[derive(Debug, Clone)]
pub struct EvalScan {
    pub name: String,
    pub proj: Projection,
    pub labels: Option<Array2<u8>>,
    pub gt: Option<BevMask>,
}

/// Loads evaluation scans: generated (labels and BEV ground truth), or every `.bin` of a
/// folder with `NAME.label` and `NAME_gt.png` where present.
pub fn load_eval(src: &ScanSource, win: &Window) -> Result<Vec<EvalScan>> {
    let cfg = win.centre_config();
    match src {
        ScanSource::Synthetic { count, seed } => Ok(synthetic(*count, *seed)
            .into_par_iter()
            .map(|(s, scene, scan)| {
                let proj = projection::project(&scan.points, &cfg);
                let labels = labels::cell_labels(&proj, &scan.labels);
                EvalScan {
                    name: format!("synthetic seed {s}"),
                    proj,
                    labels: Some(labels),
                    gt: Some(scene.bev_ground_truth()),
                }
            })
            .collect()),
        ScanSource::Dir(dir) => kitti::bin_files(dir)?
            .iter()
            .map(|b| {
                let scan = crate::datapath::validate::read_scan(b)?;
                let proj = projection::project(&scan.points, &cfg);
                let lp = b.with_extension("label");
                let labels = if lp.is_file() {
                    let l = labels::read_labels(&lp, scan.points.len())?;
                    Some(labels::cell_labels(&proj, &l))
                } else {
                    None
                };
                Ok(EvalScan {
                    name: scan.name,
                    proj,
                    labels,
                    gt: scan.gt,
                })
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crop_equals_a_shifted_projection() {
        let scene = lidar::generate_scene(21, &Default::default());
        let scan = lidar::scan(&scene, &hdl64::Sensor::default(), 21);
        let win = Window {
            rows: 64,
            cols: 256,
            shift: 30,
        };
        let ts = TrainScan::new("t".into(), &scan.points, &scan.labels, &win);
        for offset in [0usize, 13, 30, 60] {
            let (crop, lab) = ts.crop(&win, offset);
            let cfg = ProjectionConfig {
                centre_deg: (30.0 - offset as f64) * 0.4,
                ..win.centre_config()
            };
            let direct = projection::project(&scan.points, &cfg);
            let dl = labels::cell_labels(&direct, &scan.labels);
            // Bin edges are computed from different centres, so a point exactly on an edge
            // may land one column over; all but a handful of cells must agree exactly.
            let same = crop
                .mask
                .iter()
                .zip(direct.mask.iter())
                .zip(lab.iter().zip(dl.iter()))
                .filter(|((a, b), (c, d))| a == b && c == d)
                .count();
            assert!(same + 20 >= crop.mask.len(), "offset {offset}: {same}");
            assert_eq!(
                crop.channels.slice(s![CH_I + 1, 3, ..]),
                direct.channels.slice(s![CH_I + 1, 3, ..])
            );
            assert_eq!(
                crop.channels.slice(s![CH_I, .., 7]),
                direct.channels.slice(s![CH_I, .., 7])
            );
        }
        let t = target(&ts.labels);
        assert!(t.contains(&1) && t.contains(&0) && t.contains(&IGNORE));
    }
}
