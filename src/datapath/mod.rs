//! The accelerator's arithmetic, bit for bit: fixed-point inference of a design point
//! exactly as its `arch::Plan` computes it.
//!
//! # Semantics (what the hardware does, and therefore what both implementations do)
//!
//! * **Words.** Activations are two's-complement `data_bits` words, weights
//!   `weight_bits` words. Each layer has its own fractional bits (from calibration, see
//!   [`Quantization`]): `input_frac` for the layer input, `weight_frac` for its weights,
//!   `output_frac` for its output (the next layer's `input_frac`).
//! * **Passes.** Layer by layer, pass by pass in the Plan's order: for each output group
//!   (`filters_per_unit` filters), for each input-channel group (`conv_units` channels).
//!   Unit `u` of input group `g` handles channel `g·conv_units + u`; a unit without a
//!   channel (the last group of a layer with fewer channels) sees zeros and contributes 0.
//!   The image is zero-padded by (K−1)/2 on every side (the padding RAM's stored zeros).
//! * **Products.** Full precision: `data_bits × weight_bits → product_bits`
//!   (`Multipliers::product_bits`), at `input_frac + weight_frac` fractional bits.
//! * **Trees.** Each unit's tree (`Engine::unit_tree`) adds its K² products (taps in
//!   row-major order), then the cross-unit tree (`Engine::cross_tree`) adds the units'
//!   results (unit order); both pairwise as the Plan lays them out: stage s adds
//!   neighbours 2i and 2i+1 of stage s−1, an odd last value passes through, and every
//!   value leaving a stage is put into that stage's `width` by the configured overflow
//!   (wrap: keep the low bits; saturate: clamp). Stage widths grow one bit per stage up to
//!   `accumulator_bits`, so overflow can only act at the capped stages.
//! * **Accumulator** (`accumulator_bits`): the first input group starts from the bias,
//!   the later ones add to the partial sum; each result is fitted by the overflow rule.
//!   The bias is stored at the products' fractional bits, rounded to nearest and
//!   saturated to the Bias memory's width (`data_bits + weight_bits`).
//! * **Requantization** after the last group: shift right by
//!   `input_frac + weight_frac − output_frac` with the configured rounding (truncate =
//!   floor; half-up = add half an LSB, then floor; half-even = nearest, ties to even), or
//!   left when that is negative; ReLU on every layer but the score layer; saturate to
//!   `data_bits`. The rounding adder is taken one bit wider than the accumulator (it
//!   never wraps), so requantization is exact before the final saturation.
//! * **Offline conversions** (not hardware): the scan, the weights and the biases are
//!   quantized from float by rounding to nearest (ties away from zero) and saturating.
//!
//! # Two implementations
//!
//! [`reference`] follows the list above literally, one scalar i64 value at a time,
//! pass by pass and stage by stage. [`fast`] computes the same integers much faster; it
//! is bit-identical to the reference (property-tested on random small plans, extreme
//! values, every rounding and overflow mode, small accumulators), because it only
//! reorders sums where the order provably cannot matter: with wrap, two's-complement
//! addition is associative modulo 2^w (and the only stages that reduce are capped at
//! `accumulator_bits`, where every later stage also sits); with saturate, when no stage is
//! capped (`AdderTree::is_exact`) or when Σ|w|·max|x| of a group proves that no partial
//! sum can reach the cap. Otherwise it runs the trees in their order, in parallel.

#[cfg(all(target_arch = "x86_64", target_os = "linux"))]
pub mod amx;
pub mod arith;
pub mod calibrate;
pub mod compare;
pub mod fast;
pub mod reference;
mod trees;
pub mod validate;

pub use calibrate::{calibrate, LayerQuant, Method, Quantization};

use crate::arch::{MemoryRole, Plan};
use crate::error::{Error, Result};
use crate::nn::{Network, Tensor, Weights};

/// A fixed-point feature map: integer words, height × width × channels, channel innermost.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct QTensor {
    pub h: usize,
    pub w: usize,
    pub c: usize,
    /// The fractional bits of the words (value = word / 2^frac).
    pub frac: i32,
    pub data: Vec<i32>,
}

impl QTensor {
    /// The float values the words stand for.
    pub fn dequantize(&self) -> Tensor {
        let s = (-(self.frac as f64)).exp2();
        Tensor {
            h: self.h,
            w: self.w,
            c: self.c,
            data: self.data.iter().map(|&v| (v as f64 * s) as f32).collect(),
        }
    }

    #[inline]
    pub fn get(&self, y: usize, x: usize, c: usize) -> i32 {
        self.data[(y * self.w + x) * self.c + c]
    }
}

/// Rounds `v · 2^frac` to nearest and saturates it to a signed `bits`-bit word.
/// Returns the word and whether it saturated.
pub fn quantize_value(v: f64, frac: i32, bits: u32) -> (i64, bool) {
    let (lo, hi) = arith::limits(bits);
    let s = v * (frac as f64).exp2();
    if s.is_nan() {
        return (0, true);
    }
    let r = s.round();
    if r < lo as f64 {
        (lo, true)
    } else if r > hi as f64 {
        (hi, true)
    } else {
        (r as i64, false)
    }
}

/// Quantizes a float input at `frac` fractional bits to `bits`-bit words; also returns
/// how many values saturated.
pub fn quantize_tensor(t: &Tensor, frac: i32, bits: u32) -> (QTensor, u64) {
    let mut sat = 0;
    let data = t
        .data
        .iter()
        .map(|&v| {
            let (q, s) = quantize_value(v as f64, frac, bits);
            sat += s as u64;
            q as i32
        })
        .collect();
    (
        QTensor {
            h: t.h,
            w: t.w,
            c: t.c,
            frac,
            data,
        },
        sat,
    )
}

/// One layer in integers: the words the weight and bias memories hold.
#[derive(Debug, Clone, PartialEq)]
pub struct QLayer {
    pub in_channels: usize,
    pub out_channels: usize,
    pub relu: bool,
    /// [out][in][k][k], `weight_bits` words.
    pub weights: Vec<i64>,
    /// [out], at `input_frac + weight_frac` fractional bits, within the Bias memory width.
    pub bias: Vec<i64>,
    pub input_frac: i32,
    pub weight_frac: i32,
    pub output_frac: i32,
}

impl QLayer {
    /// Right shift of the requantization: input_frac + weight_frac − output_frac.
    pub fn shift(&self) -> i32 {
        self.input_frac + self.weight_frac - self.output_frac
    }
}

/// The network as the weight and bias memories of a plan hold it.
#[derive(Debug, Clone, PartialEq)]
pub struct QNetwork {
    pub kernel: usize,
    pub input_frac: i32,
    pub layers: Vec<QLayer>,
}

impl QNetwork {
    /// Quantizes float weights with the per-layer fractional bits of `q`.
    pub fn new(plan: &Plan, weights: &Weights, q: &Quantization) -> Result<QNetwork> {
        let net = Network::from_plan(plan);
        q.check(plan)?;
        if weights.layers.len() != net.layers.len() {
            return Err(Error::Invalid(format!(
                "{} weight layers for a {}-layer network",
                weights.layers.len(),
                net.layers.len()
            )));
        }
        let wb = plan.arith.weight_bits;
        let bias_bits = plan
            .memory(MemoryRole::Bias)
            .map(|m| m.width)
            .unwrap_or(plan.arith.data_bits + plan.arith.weight_bits);
        let layers = net
            .layers
            .iter()
            .zip(&weights.layers)
            .zip(&q.layers)
            .map(|((l, lw), lq)| {
                let wt = lw.weight.as_standard_layout();
                let weights = wt
                    .iter()
                    .map(|&v| quantize_value(v as f64, lq.weight_frac, wb).0)
                    .collect();
                let bias = lw
                    .bias
                    .iter()
                    .map(|&v| quantize_value(v as f64, lq.input_frac + lq.weight_frac, bias_bits).0)
                    .collect();
                QLayer {
                    in_channels: l.in_channels,
                    out_channels: l.out_channels,
                    relu: l.relu,
                    weights,
                    bias,
                    input_frac: lq.input_frac,
                    weight_frac: lq.weight_frac,
                    output_frac: lq.output_frac,
                }
            })
            .collect();
        Ok(QNetwork {
            kernel: net.kernel,
            input_frac: q.input_frac,
            layers,
        })
    }

    /// Quantizes a float scan tensor to the first layer's input words.
    pub fn quantize_input(&self, plan: &Plan, t: &Tensor) -> (QTensor, u64) {
        quantize_tensor(t, self.input_frac, plan.arith.data_bits)
    }
}

/// Per-layer counters of one run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LayerStats {
    /// Output words written.
    pub outputs: u64,
    /// Output words the requantization saturated (the value did not fit `data_bits`).
    pub saturated: u64,
}

/// The result of one fixed-point inference.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// Every layer's output when asked for, else only the score layer's.
    pub layers: Vec<QTensor>,
    pub stats: Vec<LayerStats>,
}

impl Run {
    /// The score layer's output words (logits at its `output_frac`).
    pub fn scores(&self) -> &QTensor {
        self.layers.last().expect("a run has at least one layer")
    }
}

/// Whether the AMX limb scheme covers these word widths (≤ 16 bits each).
pub(crate) fn amx_supports(data_bits: u32, weight_bits: u32) -> bool {
    data_bits <= 16 && weight_bits <= 16
}

/// Checks that an input tensor matches the plan's first layer.
pub(crate) fn check_input(plan: &Plan, x: &QTensor) {
    let g = &plan.geometry;
    assert_eq!(
        (x.h, x.w, x.c),
        (g.rows as usize, g.cols as usize, g.input_channels as usize),
        "datapath input shape"
    );
}
