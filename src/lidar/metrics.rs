//! The KITTI road benchmark's pixel metrics, as its devkit (`evalExp`,
//! `pxEval_maximizeFMeasure`, `calcEvalMeasures`) computes them: thresholds t_k = k/255
//! (k = 0…255); at each, a pixel is road when prob ≥ t_k; FN, FP and the positive and
//! negative counts are summed over all images before scoring; precision = TP/(TP+FP+1e-10),
//! recall = TP/P; thresholds with precision = recall = 0 are dropped; MaxF is the largest
//! 2PR/(P+R+1e-10); AP is the mean over r = 0, 0.1, …, 1.0 (numpy `arange(0, 1.1, 0.1)`,
//! so 3·0.1 = 0.30000000000000004) of the best precision at recall ≥ r; PRE, REC, FPR,
//! FNR are taken at the MaxF threshold.

use crate::error::{Error, Result};
use crate::lidar::bev::BevMask;
use ndarray::Array2;
use serde::Serialize;

/// Number of thresholds.
pub const THRESHOLDS: usize = 256;

/// The devkit's threshold k: k / 255 in double precision.
pub fn threshold(k: usize) -> f64 {
    k as f64 / 255.0
}

/// One evaluated image: a road-probability map and its ground truth (same shape).
#[derive(Debug, Clone)]
pub struct Sample {
    pub prob: Array2<f32>,
    pub gt: BevMask,
}

impl Sample {
    pub fn new(prob: Array2<f32>, gt: BevMask) -> Self {
        Sample { prob, gt }
    }
}

/// Counts summed over images: FN[k], FP[k], positives and negatives in the valid area.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Counts {
    pub fn_: Vec<u64>,
    pub fp: Vec<u64>,
    pub pos: u64,
    pub neg: u64,
}

impl Default for Counts {
    fn default() -> Self {
        Counts {
            fn_: vec![0; THRESHOLDS],
            fp: vec![0; THRESHOLDS],
            pos: 0,
            neg: 0,
        }
    }
}

/// How many thresholds t_k satisfy t_k ≤ p (0…256), compared in f64 as numpy does.
fn thresholds_at_or_below(p: f64) -> usize {
    if p < 0.0 {
        return 0;
    }
    let mut b = ((p * 255.0).floor() as i64 + 1).clamp(0, THRESHOLDS as i64) as usize;
    while b > 0 && threshold(b - 1) > p {
        b -= 1;
    }
    while b < THRESHOLDS && threshold(b) <= p {
        b += 1;
    }
    b
}

impl Counts {
    /// Adds one image (the devkit's `evalExp`).
    pub fn add(&mut self, prob: &Array2<f32>, gt: &BevMask) -> Result<()> {
        if prob.dim() != gt.road.dim() || gt.valid.dim() != gt.road.dim() {
            return Err(Error::Invalid(format!(
                "probability map {:?} and ground truth {:?} differ in size",
                prob.dim(),
                gt.road.dim()
            )));
        }
        let mut pos_hist = [0u64; THRESHOLDS + 1];
        let mut neg_hist = [0u64; THRESHOLDS + 1];
        for ((&p, &g), &v) in prob.iter().zip(gt.road.iter()).zip(gt.valid.iter()) {
            if !v {
                continue;
            }
            if p.is_nan() {
                return Err(Error::Invalid("road probability map holds NaN".into()));
            }
            let b = thresholds_at_or_below(p as f64);
            if g {
                pos_hist[b] += 1;
            } else {
                neg_hist[b] += 1;
            }
        }
        // FN[k]: positives with p < t_k, i.e. fewer than k+1 thresholds at or below p.
        let mut cum = 0;
        for (f, &h) in self.fn_.iter_mut().zip(&pos_hist[..THRESHOLDS]) {
            cum += h;
            *f += cum;
        }
        // FP[k]: negatives with p ≥ t_k.
        let mut cum = 0;
        for k in (0..THRESHOLDS).rev() {
            cum += neg_hist[k + 1];
            self.fp[k] += cum;
        }
        self.pos += pos_hist.iter().sum::<u64>();
        self.neg += neg_hist.iter().sum::<u64>();
        Ok(())
    }
}

/// The scores the devkit reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RoadMetrics {
    pub max_f: f64,
    pub ap: f64,
    pub precision: f64,
    pub recall: f64,
    pub fpr: f64,
    pub fnr: f64,
    /// The MaxF threshold t_k.
    pub best_threshold: f64,
    pub tp: u64,
    pub fp: u64,
    pub fn_: u64,
    pub tn: u64,
    pub pos: u64,
    pub neg: u64,
}

/// Scores summed counts (the devkit's `pxEval_maximizeFMeasure` + `calcEvalMeasures`).
pub fn score(c: &Counts) -> Result<RoadMetrics> {
    if c.pos == 0 {
        return Err(Error::Invalid(
            "no road pixel in the ground truth's valid area: recall is undefined".into(),
        ));
    }
    let mut rec = Vec::with_capacity(THRESHOLDS);
    let mut pre = Vec::with_capacity(THRESHOLDS);
    let mut idx = Vec::with_capacity(THRESHOLDS);
    for k in 0..THRESHOLDS {
        let tp = c.pos - c.fn_[k];
        let r = tp as f64 / c.pos as f64;
        let p = tp as f64 / (tp as f64 + c.fp[k] as f64 + 1e-10);
        if r == 0.0 && p == 0.0 {
            continue;
        }
        rec.push(r);
        pre.push(p);
        idx.push(k);
    }
    let mut ap = 0.0;
    for step in 0..11 {
        let r0 = step as f64 * 0.1;
        let best = rec
            .iter()
            .zip(&pre)
            .filter(|(&r, _)| r >= r0)
            .map(|(_, &p)| p)
            .fold(f64::NEG_INFINITY, f64::max);
        // With t_0 = 0 every pixel is road, so recall 1 is always reached; an empty set
        // can only come from an empty prediction set and contributes 0.
        ap += if best.is_finite() { best } else { 0.0 };
    }
    ap /= 11.0;
    let mut best_i = 0;
    let mut best_f = f64::NEG_INFINITY;
    for i in 0..rec.len() {
        let f = 2.0 * pre[i] * rec[i] / (pre[i] + rec[i] + 1e-10);
        // numpy argmax: the first maximum.
        if f > best_f {
            best_f = f;
            best_i = i;
        }
    }
    if rec.is_empty() {
        return Err(Error::Invalid("no threshold gives a true positive".into()));
    }
    let k = idx[best_i];
    let tp = c.pos - c.fn_[k];
    let fp = c.fp[k];
    let fn_ = c.fn_[k];
    let tn = c.neg - fp;
    let ratio = |a: u64, b: u64| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    Ok(RoadMetrics {
        max_f: best_f,
        ap,
        precision: ratio(tp, tp + fp),
        recall: ratio(tp, c.pos),
        fpr: ratio(fp, c.neg),
        fnr: ratio(fn_, c.pos),
        best_threshold: threshold(k),
        tp,
        fp,
        fn_,
        tn,
        pos: c.pos,
        neg: c.neg,
    })
}

/// MaxF, AP and the rest over a set of images (counts summed first, as the devkit does).
pub fn evaluate(samples: &[Sample]) -> Result<RoadMetrics> {
    let mut c = Counts::default();
    for s in samples {
        c.add(&s.prob, &s.gt)?;
    }
    score(&c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    fn gt(road: Array2<bool>) -> BevMask {
        let valid = road.mapv(|_| true);
        BevMask { road, valid }
    }

    #[test]
    fn threshold_bins_match_numpy_histogram() {
        assert_eq!(thresholds_at_or_below(0.0), 1);
        assert_eq!(thresholds_at_or_below(-0.1), 0);
        assert_eq!(thresholds_at_or_below(1.0), 256);
        assert_eq!(thresholds_at_or_below(128.0 / 255.0), 129);
        assert_eq!(thresholds_at_or_below(0.5), 128);
    }

    #[test]
    fn hand_computed_four_pixels() {
        // Probabilities 0.9 (road), 0.6 (road), 0.4 (not), 0.1 (road); P = 3, N = 1.
        // Thresholds k/255: road when p ≥ t.
        //   t ≤ 0.1    : TP 3, FP 1 → P 0.75, R 1     → F = 0.857142…
        //   0.1 < t ≤ 0.4: TP 2, FP 1 → P 2/3, R 2/3 → F = 0.666…
        //   0.4 < t ≤ 0.6: TP 2, FP 0 → P 1,  R 2/3  → F = 0.8
        //   0.6 < t ≤ 0.9: TP 1, FP 0 → P 1,  R 1/3  → F = 0.5
        //   t > 0.9    : TP 0 → dropped.
        // MaxF = 6/7 at t_0 = 0; AP: r = 0 … 0.6 → best precision 1 (7 values); r = 0.7 … 1.0
        // → 0.75 (4 values): (7 + 3) / 11 = 0.909090…
        let prob = array![[0.9f32, 0.6], [0.4, 0.1]];
        let g = gt(array![[true, true], [false, true]]);
        let m = evaluate(&[Sample::new(prob, g)]).unwrap();
        assert!((m.max_f - 6.0 / 7.0).abs() < 1e-9, "{}", m.max_f);
        assert!((m.ap - 10.0 / 11.0).abs() < 1e-9, "{}", m.ap);
        assert_eq!((m.tp, m.fp, m.fn_, m.tn), (3, 1, 0, 0));
        assert_eq!(m.best_threshold, 0.0);
        assert!((m.precision - 0.75).abs() < 1e-12 && m.recall == 1.0);
        assert_eq!(m.fpr, 1.0);
        assert_eq!(m.fnr, 0.0);
    }

    #[test]
    fn hand_computed_two_images_summed_and_invalid_ignored() {
        // Image A: road p = 1.0, not-road p = 0.0. Image B: road p = 0.2, not-road p = 0.8,
        // plus an invalid pixel that must not count. Summed: P = 2, N = 2.
        //   t = 0      : TP 2, FP 2 → P .5, R 1 → F 2/3
        //   0 < t ≤ .2 : TP 2, FP 1 → P 2/3, R 1 → F 0.8
        //   .2 < t ≤ .8: TP 1, FP 1 → P .5, R .5 → F .5
        //   .8 < t ≤ 1 : TP 1, FP 0 → P 1, R .5 → F 2/3
        // MaxF 0.8 at t_1 = 1/255; AP: r ≤ .5 (6 values) → 1; r ≥ .6 (5) → 2/3: (6 + 10/3)/11.
        let a = Sample::new(array![[1.0f32, 0.0]], gt(array![[true, false]]));
        let mut gb = gt(array![[true, false, true]]);
        gb.valid[[0, 2]] = false;
        let b = Sample::new(array![[0.2f32, 0.8, 0.0]], gb);
        let m = evaluate(&[a.clone(), b.clone()]).unwrap();
        assert!((m.max_f - 0.8).abs() < 1e-9, "{}", m.max_f);
        assert!((m.ap - (6.0 + 10.0 / 3.0) / 11.0).abs() < 1e-9, "{}", m.ap);
        assert_eq!(m.best_threshold, 1.0 / 255.0);
        assert_eq!((m.tp, m.fp, m.fn_, m.tn, m.pos, m.neg), (2, 1, 0, 1, 2, 2));
        assert!((m.fpr - 0.5).abs() < 1e-12);
        // Order of images does not matter.
        assert_eq!(evaluate(&[b, a]).unwrap(), m);
    }

    #[test]
    fn perfect_and_degenerate() {
        let road = array![[true, false], [true, true]];
        let m = evaluate(&[Sample::new(
            road.mapv(|r| if r { 1.0 } else { 0.0 }),
            gt(road),
        )])
        .unwrap();
        assert!((m.max_f - 1.0).abs() < 1e-9 && (m.ap - 1.0).abs() < 1e-9);
        let none = array![[false, false]];
        assert!(evaluate(&[Sample::new(array![[0.5f32, 0.5]], gt(none))]).is_err());
        assert!(evaluate(&[Sample::new(
            array![[f32::NAN, 0.5]],
            gt(array![[true, false]])
        )])
        .is_err());
    }
}
