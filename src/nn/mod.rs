//! The network of a design point and its float32 reference inference.
//!
//! The network is the paper's fully convolutional stack: `layers` K×K stride-1 "same"
//! convolutions (zero padding (K−1)/2), ReLU after every layer but the last, whose
//! `classes` outputs are logits; the road score of a cell is the softmax probability of
//! class [`ROAD_CLASS`]. Its shapes come from the `arch::Plan` (the layer list the
//! engine runs), so the float reference and the datapath can never disagree about them.
//!
//! Tensors are stored height × width × channels (channel innermost), the layout the
//! fast convolution kernels read; [`Tensor::from_chw`] / [`Tensor::to_chw`] convert from
//! and to the PyTorch-style [C, H, W] arrays the LiDAR projection produces.

pub mod conv;
mod float;
pub mod train;
mod weights;

pub use float::{forward, Forward};
pub use weights::{LayerWeights, Provenance, Weights};

use crate::arch::Plan;
use ndarray::{Array3, ArrayView3};

/// Index of the road class among the score layer's outputs (PyTorch convention for a
/// binary segmentation: 0 = background, 1 = road).
pub const ROAD_CLASS: usize = 1;

/// One convolution layer of the network.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layer {
    /// 1-based, as in the weight names `conv{i}.weight`.
    pub index: usize,
    pub in_channels: usize,
    pub out_channels: usize,
    pub relu: bool,
}

/// The network a design point runs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Network {
    pub rows: usize,
    pub cols: usize,
    pub kernel: usize,
    pub input_channels: usize,
    pub classes: usize,
    pub layers: Vec<Layer>,
}

impl Network {
    /// The network of a plan: the layers exactly as the engine runs them.
    pub fn from_plan(plan: &Plan) -> Network {
        let g = &plan.geometry;
        Network {
            rows: g.rows as usize,
            cols: g.cols as usize,
            kernel: g.kernel as usize,
            input_channels: g.input_channels as usize,
            classes: g.classes as usize,
            layers: plan
                .layers
                .iter()
                .map(|l| Layer {
                    index: l.index as usize,
                    in_channels: l.in_channels as usize,
                    out_channels: l.out_channels as usize,
                    relu: l.relu,
                })
                .collect(),
        }
    }

    /// Zero padding on each side: (K − 1) / 2.
    pub fn pad(&self) -> usize {
        (self.kernel - 1) / 2
    }

    /// Multiply-accumulates of one inference.
    pub fn macs(&self) -> u64 {
        let k2 = (self.kernel * self.kernel) as u64;
        let px = (self.rows * self.cols) as u64;
        self.layers
            .iter()
            .map(|l| px * k2 * l.in_channels as u64 * l.out_channels as u64)
            .sum()
    }
}

/// A float feature map, height × width × channels, channel innermost.
#[derive(Debug, Clone, PartialEq)]
pub struct Tensor {
    pub h: usize,
    pub w: usize,
    pub c: usize,
    pub data: Vec<f32>,
}

impl Tensor {
    pub fn zeros(h: usize, w: usize, c: usize) -> Tensor {
        Tensor {
            h,
            w,
            c,
            data: vec![0.0; h * w * c],
        }
    }

    /// From a [C, H, W] array (the projection's and PyTorch's layout).
    pub fn from_chw(a: ArrayView3<f32>) -> Tensor {
        let (c, h, w) = a.dim();
        let mut t = Tensor::zeros(h, w, c);
        for ((ci, y, x), v) in a.indexed_iter() {
            t.data[(y * w + x) * c + ci] = *v;
        }
        t
    }

    /// To a [C, H, W] array.
    pub fn to_chw(&self) -> Array3<f32> {
        Array3::from_shape_fn((self.c, self.h, self.w), |(ci, y, x)| self.get(y, x, ci))
    }

    #[inline]
    pub fn get(&self, y: usize, x: usize, c: usize) -> f32 {
        self.data[(y * self.w + x) * self.c + c]
    }

    /// The channels of one cell.
    #[inline]
    pub fn cell(&self, y: usize, x: usize) -> &[f32] {
        let o = (y * self.w + x) * self.c;
        &self.data[o..o + self.c]
    }
}

/// Softmax probability of class `class` from one cell's logits (max-subtracted, so
/// large logits do not overflow).
pub fn softmax_prob(logits: &[f32], class: usize) -> f32 {
    let m = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    if !m.is_finite() {
        return 0.0;
    }
    let mut sum = 0.0f64;
    let mut mine = 0.0f64;
    for (i, &l) in logits.iter().enumerate() {
        let e = ((l - m) as f64).exp();
        sum += e;
        if i == class {
            mine = e;
        }
    }
    (mine / sum) as f32
}

/// Index of the largest value (the first on ties).
pub fn argmax<T: PartialOrd + Copy>(v: &[T]) -> usize {
    let mut best = 0;
    for i in 1..v.len() {
        if v[i] > v[best] {
            best = i;
        }
    }
    best
}

/// Road probability of every cell of a score tensor (H × W × classes), row-major.
pub fn road_scores(scores: &Tensor) -> Vec<f32> {
    (0..scores.h * scores.w)
        .map(|i| softmax_prob(&scores.data[i * scores.c..(i + 1) * scores.c], ROAD_CLASS))
        .collect()
}

/// Road probability of every cell as a [rows, cols] map.
pub fn road_map(scores: &Tensor) -> ndarray::Array2<f32> {
    ndarray::Array2::from_shape_vec((scores.h, scores.w), road_scores(scores))
        .expect("h × w scores")
}

/// Class (argmax of the logits) of every cell, row-major.
pub fn classes(scores: &Tensor) -> Vec<u8> {
    (0..scores.h * scores.w)
        .map(|i| argmax(&scores.data[i * scores.c..(i + 1) * scores.c]) as u8)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DesignPoint;

    #[test]
    fn paper_network_shapes() {
        let n = Network::from_plan(&Plan::new(&DesignPoint::paper()));
        assert_eq!(n.layers.len(), 11);
        assert_eq!(n.layers[0].in_channels, 16);
        assert_eq!(n.layers[10].out_channels, 2);
        assert!(!n.layers[10].relu && n.layers[9].relu);
        assert_eq!(n.macs(), Plan::new(&DesignPoint::paper()).total_macs());
    }

    #[test]
    fn chw_round_trip() {
        let a = Array3::from_shape_fn((3, 4, 5), |(c, y, x)| (c * 100 + y * 10 + x) as f32);
        let t = Tensor::from_chw(a.view());
        assert_eq!(t.get(2, 3, 1), 123.0);
        assert_eq!(t.to_chw(), a);
    }

    #[test]
    fn softmax_is_stable_and_sums_to_one() {
        let p = softmax_prob(&[1000.0, 1001.0], 1);
        assert!((p - 1.0 / (1.0 + (-1.0f32).exp())).abs() < 1e-6);
        let q = softmax_prob(&[1000.0, 1001.0], 0);
        assert!((p + q - 1.0).abs() < 1e-6);
        assert_eq!(argmax(&[1, 3, 3]), 1);
    }
}
