//! Float32 reference inference: each layer is a direct convolution (the register-blocked
//! kernel of `conv`), plus bias, then ReLU on every layer but the score layer.

use super::conv::conv2d;
use super::{Network, Tensor, Weights};
use rayon::prelude::*;

/// The result of one forward pass.
#[derive(Debug, Clone)]
pub struct Forward {
    /// The output of every layer (ReLU applied where the layer has one); the last is
    /// the score layer's logits. Only the last is kept when not asked for all.
    pub layers: Vec<Tensor>,
}

impl Forward {
    /// The score layer's logits, H × W × classes.
    pub fn scores(&self) -> &Tensor {
        self.layers
            .last()
            .expect("a forward pass has at least one layer")
    }
}

/// Runs the network on an H × W × C input. `keep_all` keeps every layer's output
/// (for per-layer error statistics and calibration).
pub fn forward(net: &Network, weights: &Weights, input: &Tensor, keep_all: bool) -> Forward {
    assert_eq!(
        (input.h, input.w, input.c),
        (net.rows, net.cols, net.input_channels),
        "forward: input shape"
    );
    let mut layers = Vec::with_capacity(if keep_all { net.layers.len() } else { 1 });
    let mut cur = input.clone();
    for (l, lw) in net.layers.iter().zip(&weights.layers) {
        let wt = lw.weight.as_standard_layout();
        let wt = wt.as_slice().expect("standard layout");
        let mut out = conv2d(
            &cur.data,
            cur.h,
            cur.w,
            cur.c,
            wt,
            l.out_channels,
            net.kernel,
        );
        let bias = lw.bias.as_slice().expect("contiguous bias");
        out.par_chunks_mut(l.out_channels * cur.w).for_each(|row| {
            for px in row.chunks_exact_mut(l.out_channels) {
                for (v, b) in px.iter_mut().zip(bias) {
                    *v += *b;
                    if l.relu && *v < 0.0 {
                        *v = 0.0;
                    }
                }
            }
        });
        let t = Tensor {
            h: cur.h,
            w: cur.w,
            c: l.out_channels,
            data: out,
        };
        if keep_all {
            layers.push(t.clone());
        }
        cur = t;
    }
    if !keep_all {
        layers.push(cur);
    }
    Forward { layers }
}
