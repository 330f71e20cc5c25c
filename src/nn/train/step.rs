//! One training sample: the forward pass with every activation kept (and dropout where
//! the network has it), the loss, and backpropagation to the gradient of every weight.

use super::backward::{bias_grad, input_grad, weight_grad};
use super::loss::{softmax_cross_entropy, LossGrad};
use crate::lidar::rng::Rng;
use crate::nn::conv::conv2d;
use crate::nn::{Network, Tensor, Weights};

/// The trainable parameters of every layer as flat vectors: weight [F][C][K][K], bias [F].
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    pub layers: Vec<(Vec<f32>, Vec<f32>)>,
}

impl Params {
    pub fn from_weights(w: &Weights) -> Params {
        Params {
            layers: w
                .layers
                .iter()
                .map(|l| {
                    (
                        l.weight.as_standard_layout().iter().copied().collect(),
                        l.bias.iter().copied().collect(),
                    )
                })
                .collect(),
        }
    }

    /// Zeros of the same shapes.
    pub fn zeros_like(&self) -> Params {
        Params {
            layers: self
                .layers
                .iter()
                .map(|(w, b)| (vec![0.0; w.len()], vec![0.0; b.len()]))
                .collect(),
        }
    }

    /// Writes the values back into `w` (same shapes).
    pub fn store(&self, w: &mut Weights) {
        for (lw, (pw, pb)) in w.layers.iter_mut().zip(&self.layers) {
            for (d, s) in lw.weight.iter_mut().zip(pw) {
                *d = *s;
            }
            for (d, s) in lw.bias.iter_mut().zip(pb) {
                *d = *s;
            }
        }
    }

    /// self += other, element by element.
    pub fn add(&mut self, other: &Params) {
        for ((w, b), (ow, ob)) in self.layers.iter_mut().zip(&other.layers) {
            for (a, v) in w.iter_mut().zip(ow) {
                *a += *v;
            }
            for (a, v) in b.iter_mut().zip(ob) {
                *a += *v;
            }
        }
    }

    /// self *= s.
    pub fn scale(&mut self, s: f32) {
        for (w, b) in self.layers.iter_mut() {
            for a in w.iter_mut().chain(b.iter_mut()) {
                *a *= s;
            }
        }
    }
}

/// Dropout in training: after which layers (1-based) and the drop probability.
#[derive(Debug, Clone, PartialEq)]
pub struct Dropout {
    pub after: Vec<usize>,
    pub rate: f32,
}

impl Dropout {
    /// The paper's placement, "after the 6th and the 10th block" of 11, scaled to `layers`:
    /// the second dropout sits after the last block before the score layer (block L − 1),
    /// the first after block round(0.6 · (L − 1)) (6 for L = 11); none for L = 1.
    pub fn paper(layers: usize, rate: f32) -> Dropout {
        let mut after = Vec::new();
        if layers >= 2 {
            let hidden = layers - 1;
            let first = ((0.6 * hidden as f64).round() as usize).max(1);
            after.push(first);
            if hidden != first {
                after.push(hidden);
            }
        }
        Dropout { after, rate }
    }

    pub fn none() -> Dropout {
        Dropout {
            after: Vec::new(),
            rate: 0.0,
        }
    }

    fn at(&self, layer: usize) -> bool {
        self.rate > 0.0 && self.after.contains(&layer)
    }
}

/// What one sample contributes: its loss, the weight of its labelled cells, its gradient.
pub struct SampleGrad {
    pub loss: f64,
    pub weight: f64,
    pub grad: Params,
}

/// The forward pass for training: the input and every layer's output (after ReLU and
/// dropout); the last is the logits. Dropout keeps each value with probability 1 − rate
/// and scales kept values by 1 / (1 − rate) (inverted dropout, so inference needs none);
/// `rng_key` seeds its masks.
pub fn forward_train(
    net: &Network,
    params: &Params,
    input: &Tensor,
    dropout: &Dropout,
    rng_key: (u64, u64, u64),
) -> Vec<Vec<f32>> {
    let (h, w, k) = (net.rows, net.cols, net.kernel);
    assert_eq!((input.h, input.w, input.c), (h, w, net.input_channels));
    let mut acts: Vec<Vec<f32>> = Vec::with_capacity(net.layers.len() + 1);
    acts.push(input.data.clone());
    for (l, (wt, b)) in net.layers.iter().zip(&params.layers) {
        let x = acts.last().expect("input");
        let mut out = conv2d(x, h, w, l.in_channels, wt, l.out_channels, k);
        for px in out.chunks_exact_mut(l.out_channels) {
            for (v, bi) in px.iter_mut().zip(b) {
                *v += *bi;
                if l.relu && *v < 0.0 {
                    *v = 0.0;
                }
            }
        }
        if dropout.at(l.index) {
            let keep = 1.0 - dropout.rate as f64;
            let scale = (1.0 / keep) as f32;
            let mut rng = Rng::stream(rng_key.0 ^ ((l.index as u64) << 48), rng_key.1, rng_key.2);
            for v in out.iter_mut() {
                if rng.f64() < keep {
                    *v *= scale;
                } else {
                    // A dropped value is exactly 0, so its gradient below is 0 too.
                    *v = 0.0;
                }
            }
        }
        acts.push(out);
    }
    acts
}

/// Forward, loss and backward for one sample. `target` has one class per cell (or
/// `loss::IGNORE`), `class_w` a weight per class.
pub fn sample_grad(
    net: &Network,
    params: &Params,
    input: &Tensor,
    target: &[u8],
    class_w: &[f32],
    dropout: &Dropout,
    rng_key: (u64, u64, u64),
) -> SampleGrad {
    let acts = forward_train(net, params, input, dropout, rng_key);
    let logits = acts.last().expect("logits");
    let LossGrad { loss, weight, grad } =
        softmax_cross_entropy(logits, net.classes, target, class_w);
    let mut g = grad;
    let (h, w, k) = (net.rows, net.cols, net.kernel);
    let mut out = params.zeros_like();
    for (li, l) in net.layers.iter().enumerate().rev() {
        let y = &acts[li + 1];
        let scale = if dropout.at(l.index) {
            (1.0 / (1.0 - dropout.rate as f64)) as f32
        } else {
            1.0
        };
        // dz = dy · (dropout mask / keep) · ReLU'(z). A kept value is z / keep, so y > 0
        // exactly where the ReLU passed it; a dropped one is 0 and gets no gradient.
        if l.relu || scale != 1.0 {
            for (gv, yv) in g.iter_mut().zip(y) {
                if l.relu && *yv <= 0.0 || scale != 1.0 && *yv == 0.0 {
                    *gv = 0.0;
                } else {
                    *gv *= scale;
                }
            }
        }
        let x = &acts[li];
        out.layers[li].0 = weight_grad(x, h, w, l.in_channels, &g, l.out_channels, k);
        out.layers[li].1 = bias_grad(&g, l.out_channels);
        if li > 0 {
            g = input_grad(
                &g,
                h,
                w,
                l.out_channels,
                &params.layers[li].0,
                l.in_channels,
                k,
            );
        }
    }
    SampleGrad {
        loss,
        weight,
        grad: out,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arch::Plan;
    use crate::config::DesignPoint;
    use crate::nn::train::loss::IGNORE;

    fn small_net() -> Network {
        let mut dp = DesignPoint::paper();
        dp.network.rows = 5;
        dp.network.cols = 9;
        dp.network.layers = 3;
        dp.network.filters = 4;
        dp.network.input_channels = 3;
        dp.network.kernel = 3;
        Network::from_plan(&Plan::new(&dp))
    }

    fn setup() -> (Network, Params, Tensor, Vec<u8>) {
        let net = small_net();
        let w = Weights::he(&net, 11);
        let mut p = Params::from_weights(&w);
        // Shift biases up so few ReLUs sit at their kink (finite differences need smoothness).
        for (_, b) in p.layers.iter_mut() {
            for v in b.iter_mut() {
                *v += 0.3;
            }
        }
        let mut r = Rng::new(5);
        let input = Tensor {
            h: net.rows,
            w: net.cols,
            c: net.input_channels,
            data: (0..net.rows * net.cols * net.input_channels)
                .map(|_| r.range(-1.0, 1.0) as f32)
                .collect(),
        };
        let target: Vec<u8> = (0..net.rows * net.cols)
            .map(|i| {
                if i % 7 == 3 {
                    IGNORE
                } else {
                    (i % 3 == 0) as u8
                }
            })
            .collect();
        (net, p, input, target)
    }

    /// The loss of the network in f64 arithmetic, by the definition (no kernels shared with
    /// the code under test), for finite differences.
    fn loss_f64(net: &Network, p: &Params, input: &Tensor, target: &[u8], cw: &[f32]) -> f64 {
        let (h, w, k) = (net.rows, net.cols, net.kernel);
        let pd = (k / 2) as isize;
        let mut x: Vec<f64> = input.data.iter().map(|v| *v as f64).collect();
        for (l, (wt, b)) in net.layers.iter().zip(&p.layers) {
            let (c, f) = (l.in_channels, l.out_channels);
            let mut out = vec![0.0f64; h * w * f];
            for yy in 0..h {
                for xx in 0..w {
                    for fi in 0..f {
                        let mut s = b[fi] as f64;
                        for ci in 0..c {
                            for ky in 0..k {
                                for kx in 0..k {
                                    let (sy, sx) = (
                                        yy as isize + ky as isize - pd,
                                        xx as isize + kx as isize - pd,
                                    );
                                    if sy >= 0 && sx >= 0 && (sy as usize) < h && (sx as usize) < w
                                    {
                                        s += x[((sy as usize) * w + sx as usize) * c + ci]
                                            * wt[((fi * c + ci) * k + ky) * k + kx] as f64;
                                    }
                                }
                            }
                        }
                        out[(yy * w + xx) * f + fi] = if l.relu { s.max(0.0) } else { s };
                    }
                }
            }
            x = out;
        }
        let nc = net.classes;
        let (mut sl, mut sw) = (0.0, 0.0);
        for (cell, &t) in target.iter().enumerate() {
            if t == IGNORE {
                continue;
            }
            let z = &x[cell * nc..(cell + 1) * nc];
            let m = z.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let s: f64 = z.iter().map(|v| (v - m).exp()).sum();
            let wt = cw[t as usize] as f64;
            sl += wt * (s.ln() - (z[t as usize] - m));
            sw += wt;
        }
        sl / sw
    }

    #[test]
    fn gradients_match_finite_differences() {
        let (net, p, input, target) = setup();
        let cw = [0.7f32, 2.5];
        let sg = sample_grad(&net, &p, &input, &target, &cw, &Dropout::none(), (0, 0, 0));
        let l0 = loss_f64(&net, &p, &input, &target, &cw);
        assert!(
            (sg.loss - l0).abs() < 1e-5 * l0.abs().max(1.0),
            "{} vs {l0}",
            sg.loss
        );
        let h = 1e-3;
        let mut checked = 0;
        for li in 0..net.layers.len() {
            let nw = p.layers[li].0.len();
            let nb = p.layers[li].1.len();
            // Every bias, and every 7th weight.
            let idx: Vec<(bool, usize)> = (0..nw)
                .step_by(7)
                .map(|i| (true, i))
                .chain((0..nb).map(|i| (false, i)))
                .collect();
            for (is_w, i) in idx {
                let mut a = p.clone();
                let mut b = p.clone();
                let (va, vb) = if is_w {
                    (&mut a.layers[li].0[i], &mut b.layers[li].0[i])
                } else {
                    (&mut a.layers[li].1[i], &mut b.layers[li].1[i])
                };
                *va += h as f32;
                *vb -= h as f32;
                let fd = (loss_f64(&net, &a, &input, &target, &cw)
                    - loss_f64(&net, &b, &input, &target, &cw))
                    / (2.0 * h);
                let an = if is_w {
                    sg.grad.layers[li].0[i]
                } else {
                    sg.grad.layers[li].1[i]
                } as f64;
                assert!(
                    (fd - an).abs() <= 2e-3 * fd.abs().max(an.abs()) + 2e-5,
                    "layer {} {} {i}: finite difference {fd}, backprop {an}",
                    li + 1,
                    if is_w { "weight" } else { "bias" }
                );
                checked += 1;
            }
        }
        assert!(checked > 50);
    }

    #[test]
    fn dropout_masks_gradients_and_is_deterministic() {
        let (net, p, input, target) = setup();
        let d = Dropout {
            after: vec![1],
            rate: 0.5,
        };
        let a = forward_train(&net, &p, &input, &d, (3, 4, 5));
        let b = forward_train(&net, &p, &input, &d, (3, 4, 5));
        assert_eq!(a, b);
        let c = forward_train(&net, &p, &input, &d, (3, 4, 6));
        assert_ne!(a, c);
        let zeros = a[1].iter().filter(|v| **v == 0.0).count();
        assert!(zeros > a[1].len() / 3, "{zeros} of {}", a[1].len());
        // With the mask fixed, the loss is the same smooth function of the weights of the
        // layers after the dropout; check one weight of layer 2 by finite differences.
        let cw = [1.0f32, 1.0];
        let sg = sample_grad(&net, &p, &input, &target, &cw, &d, (3, 4, 5));
        let lossd = |p: &Params| {
            let acts = forward_train(&net, p, &input, &d, (3, 4, 5));
            softmax_cross_entropy(acts.last().unwrap(), 2, &target, &cw).loss
        };
        let h = 1e-2f32;
        for i in [0usize, 5, 17] {
            let (mut a, mut b) = (p.clone(), p.clone());
            a.layers[1].0[i] += h;
            b.layers[1].0[i] -= h;
            let fd = (lossd(&a) - lossd(&b)) / (2.0 * h as f64);
            let an = sg.grad.layers[1].0[i] as f64;
            assert!(
                (fd - an).abs() < 2e-3 + 1e-2 * an.abs(),
                "{i}: {fd} vs {an}"
            );
        }
    }

    #[test]
    fn paper_dropout_placement() {
        assert_eq!(Dropout::paper(11, 0.5).after, vec![6, 10]);
        assert_eq!(Dropout::paper(4, 0.5).after, vec![2, 3]);
        assert_eq!(Dropout::paper(2, 0.5).after, vec![1]);
        assert!(Dropout::paper(1, 0.5).after.is_empty());
    }
}
