//! How well float weights segment held-out scans: the KITTI BEV metrics after the paper's
//! post-processing (as `validate` scores them), and the same devkit metrics over the cells
//! of the projection (occupied cells, road vs the rest: what the network itself is
//! trained to get right, before the post-processing).

use super::data::{input, EvalScan};
use crate::error::Result;
use crate::lidar::bev::BevMask;
use crate::lidar::labels::{Label, EMPTY_CELL};
use crate::lidar::postprocess::BEV_LEVELS;
use crate::lidar::{metrics, postprocess};
use crate::nn::{forward, road_scores, Network, Weights};
use ndarray::Array2;
use rayon::prelude::*;
use serde::Serialize;

/// Metrics on held-out scans.
#[derive(Debug, Clone, Serialize)]
pub struct EvalReport {
    pub scans: usize,
    /// KITTI BEV metrics over the scans with BEV ground truth.
    pub bev: Option<metrics::RoadMetrics>,
    /// The same metrics over occupied projection cells (road label vs the rest) of the
    /// scans with labels.
    pub cells: Option<metrics::RoadMetrics>,
}

/// The road probability of every cell of a scan from the float network.
pub fn scores(net: &Network, w: &Weights, scan: &EvalScan) -> Array2<f32> {
    let norm = w
        .normalization
        .as_ref()
        .expect("trained weights carry their normalization");
    let x = input(norm, &scan.proj);
    let f = forward(net, w, &x, false);
    Array2::from_shape_vec((net.rows, net.cols), road_scores(f.scores())).expect("rows × cols")
}

/// The cells of a scan as a "ground truth" for the devkit metrics: road where the label is
/// road, evaluated where a point fell.
pub fn cell_truth(labels: &Array2<u8>) -> BevMask {
    BevMask {
        road: labels.mapv(|c| c == Label::Road as u8),
        valid: labels.mapv(|c| c != EMPTY_CELL),
    }
}

/// Evaluates `w` on `scans` (in parallel over scans; counts summed in scan order).
pub fn evaluate(net: &Network, w: &Weights, scans: &[EvalScan]) -> Result<EvalReport> {
    type Parts = (Option<metrics::Sample>, Option<metrics::Sample>);
    let parts: Vec<Result<Parts>> = scans
        .par_iter()
        .map(|s| {
            let sc = scores(net, w, s);
            let bev = match &s.gt {
                Some(gt) => Some(metrics::Sample::new(
                    postprocess::road_probability_bev(&s.proj, &sc, BEV_LEVELS)?,
                    gt.clone(),
                )),
                None => None,
            };
            let cells = s
                .labels
                .as_ref()
                .map(|l| metrics::Sample::new(sc.clone(), cell_truth(l)));
            Ok((bev, cells))
        })
        .collect();
    let mut bev = metrics::Counts::default();
    let mut cells = metrics::Counts::default();
    let (mut nb, mut nc) = (0, 0);
    for p in parts {
        let (b, c) = p?;
        if let Some(b) = b {
            bev.add(&b.prob, &b.gt)?;
            nb += 1;
        }
        if let Some(c) = c {
            cells.add(&c.prob, &c.gt)?;
            nc += 1;
        }
    }
    Ok(EvalReport {
        scans: scans.len(),
        bev: if nb > 0 {
            Some(metrics::score(&bev)?)
        } else {
            None
        },
        cells: if nc > 0 {
            Some(metrics::score(&cells)?)
        } else {
            None
        },
    })
}

/// The ceiling of the post-processing on `scans`: the true cell labels (road = 1, else 0)
/// through the paper's post-processing, scored like a network's output. A network that
/// labels every cell right scores this; `None` without labelled scans with BEV ground truth.
pub fn ceiling(scans: &[EvalScan]) -> Result<Option<metrics::RoadMetrics>> {
    let mut c = metrics::Counts::default();
    let mut n = 0;
    for s in scans {
        if let (Some(l), Some(gt)) = (&s.labels, &s.gt) {
            let truth = l.mapv(|v| if v == Label::Road as u8 { 1.0f32 } else { 0.0 });
            c.add(
                &postprocess::road_probability_bev(&s.proj, &truth, BEV_LEVELS)?,
                gt,
            )?;
            n += 1;
        }
    }
    Ok(if n > 0 {
        Some(metrics::score(&c)?)
    } else {
        None
    })
}
