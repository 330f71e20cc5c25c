//! The fast datapath: the same integers as [`super::reference`], computed with exact
//! group sums where the order of additions provably cannot change the result, and with
//! the trees in their order (in parallel) where it could.
//!
//! Per layer the method is chosen from the Plan and the actual words:
//! * **order-free** when overflow is wrap (two's-complement addition is associative
//!   modulo 2^w and only stages capped at `accumulator_bits` reduce), or when both
//!   trees are exact (`AdderTree::is_exact`), or when for every filter and input group
//!   Σ|w|·max|x| < 2^(accumulator_bits−1), so no partial sum in any order can reach the
//!   cap. Then each group's cross-tree result is the exact sum of its products (fitted
//!   to the cross tree's output width, which wrap needs), computed by:
//!   - `amx`: AMX-INT8 tile multiplies on 8-bit limbs (≤ 16-bit words, x86-64 Linux);
//!   - `f64`: the float kernel in f64, exact while Σ|w|·max|x| < 2^53 (every product
//!     and partial sum is then an integer below 2^53);
//!   - `i64`: the same kernel in wrapping i64 (exact modulo 2^64, enough for ≤ 64-bit
//!     registers).
//! * **tree-order** otherwise: every unit tree and the cross tree stage by stage, as the
//!   reference does, in parallel over rows.
//!
//! The accumulator step and requantization are the reference's functions, per pixel.

use super::arith::{fit64, requantize};
use super::reference::{accumulate, group_tree_sum};
use super::{check_input, LayerStats, QLayer, QNetwork, QTensor, Run};
use crate::arch::{LayerPlan, Plan};
use crate::config::Overflow;
use crate::nn::conv::conv2d;
use rayon::prelude::*;

/// How group sums are computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Engine {
    /// The fastest exact method available (AMX, then f64 where exact, then i64).
    Auto,
    /// AMX-INT8 tiles; falls back to `Auto` where AMX is missing or words exceed 16 bits.
    Amx,
    /// The f64 kernel; falls back to i64 where a bound exceeds 2^53.
    F64,
    /// The wrapping i64 kernel.
    I64,
    /// The trees in order (what the fast path does when order matters), always.
    TreeOrder,
}

/// What a layer ran on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    Amx,
    F64,
    I64,
    TreeOrder,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Amx => "amx",
            Method::F64 => "f64",
            Method::I64 => "i64",
            Method::TreeOrder => "tree-order",
        }
    }
}

/// Whether AMX-INT8 is usable on this machine.
pub fn amx_available() -> bool {
    #[cfg(all(target_arch = "x86_64", target_os = "linux"))]
    {
        super::amx::available()
    }
    #[cfg(not(all(target_arch = "x86_64", target_os = "linux")))]
    {
        false
    }
}

/// Σ|w|·max|x| over each (filter, input group), the largest over all of them: a bound
/// on the magnitude of every partial sum any tree order can form.
fn max_group_bound(plan: &Plan, ql: &QLayer, x: &QTensor) -> u128 {
    let units = plan.engine.conv_units as usize;
    let k2 = (plan.engine.kernel * plan.engine.kernel) as usize;
    let groups = ql.in_channels.div_ceil(units);
    let mut maxabs = vec![0u64; ql.in_channels];
    for px in x.data.chunks(x.c) {
        for (m, v) in maxabs.iter_mut().zip(px) {
            *m = (*m).max(v.unsigned_abs() as u64);
        }
    }
    let mut best = 0u128;
    for f in 0..ql.out_channels {
        for g in 0..groups {
            let c0 = g * units;
            let c1 = (c0 + units).min(ql.in_channels);
            let gx = maxabs[c0..c1].iter().copied().max().unwrap_or(0) as u128;
            let sw: u128 = (c0..c1)
                .map(|c| {
                    let o = (f * ql.in_channels + c) * k2;
                    ql.weights[o..o + k2]
                        .iter()
                        .map(|w| w.unsigned_abs() as u128)
                        .sum::<u128>()
                })
                .sum();
            best = best.max(sw * gx);
        }
    }
    best
}

/// The method a layer takes for this input.
fn choose(plan: &Plan, ql: &QLayer, x: &QTensor, engine: Engine) -> Method {
    let e = &plan.engine;
    let a = &plan.arith;
    if engine == Engine::TreeOrder {
        return Method::TreeOrder;
    }
    let order_free =
        a.overflow == Overflow::Wrap || (e.unit_tree.is_exact() && e.cross_tree.is_exact());
    let amx = amx_available() && super::amx_supports(a.data_bits, a.weight_bits);
    let wants_amx = matches!(engine, Engine::Auto | Engine::Amx);
    if order_free && amx && wants_amx {
        return Method::Amx;
    }
    let bound = max_group_bound(plan, ql, x);
    if !(order_free || bound < (1u128 << (a.accumulator_bits - 1))) {
        return Method::TreeOrder;
    }
    if amx && wants_amx {
        Method::Amx
    } else if engine != Engine::I64 && bound < (1u128 << 53) {
        Method::F64
    } else {
        Method::I64
    }
}

/// Exact sums of one input group for every pixel and filter (H × W × F) with a kernel.
fn group_sums_kernel(
    ql: &QLayer,
    x: &QTensor,
    k: usize,
    units: usize,
    g: usize,
    method: Method,
) -> Vec<i64> {
    let c0 = g * units;
    let cg = units.min(ql.in_channels - c0);
    let f = ql.out_channels;
    let pick = |px: &[i32]| px[c0..c0 + cg].to_vec();
    let xs: Vec<i32> = x.data.chunks(x.c).flat_map(pick).collect();
    let mut wt = Vec::with_capacity(f * cg * k * k);
    for fi in 0..f {
        let o = (fi * ql.in_channels + c0) * k * k;
        wt.extend_from_slice(&ql.weights[o..o + cg * k * k]);
    }
    match method {
        Method::F64 => {
            let xf: Vec<f64> = xs.iter().map(|&v| v as f64).collect();
            let wf: Vec<f64> = wt.iter().map(|&v| v as f64).collect();
            conv2d(&xf, x.h, x.w, cg, &wf, f, k)
                .into_iter()
                .map(|v| v as i64)
                .collect()
        }
        _ => {
            let xi: Vec<i64> = xs.iter().map(|&v| v as i64).collect();
            conv2d(&xi, x.h, x.w, cg, &wt, f, k)
        }
    }
}

fn layer(
    plan: &Plan,
    lp: &LayerPlan,
    ql: &QLayer,
    x: &QTensor,
    engine: Engine,
) -> (QTensor, LayerStats, Method) {
    let (h, w, f) = (x.h, x.w, ql.out_channels);
    let a = plan.arith;
    let e = &plan.engine;
    let units = e.conv_units as usize;
    let k = e.kernel as usize;
    let groups = lp.in_groups as usize;
    let cross_w = e.cross_tree.output_width();
    let t0 = std::time::Instant::now();
    let method = choose(plan, ql, x, engine);
    let t_choose = t0.elapsed();
    let shift = ql.shift();
    let mut out = QTensor {
        h,
        w,
        c: f,
        frac: ql.output_frac,
        data: vec![0; h * w * f],
    };
    // Accumulates one group's exact sums into a row's partial sums.
    let acc_row = |g: usize, partial: &mut [i64], sums: &[i64]| {
        for (pp, sp) in partial.chunks_exact_mut(f).zip(sums.chunks_exact(f)) {
            for ((p, s), b) in pp.iter_mut().zip(sp).zip(&ql.bias) {
                *p = accumulate(plan, g, *p, *b, fit64(*s, cross_w, a.overflow));
            }
        }
    };
    let finish_row = |partial: &[i64], o: &mut [i32]| -> u64 {
        let mut sat = 0;
        for (p, v) in partial.iter().zip(o.iter_mut()) {
            let (q, s) = requantize(*p, shift, a.rounding, a.data_bits, ql.relu);
            *v = q;
            sat += s as u64;
        }
        sat
    };
    let saturated: u64 = match method {
        Method::TreeOrder => out
            .data
            .par_chunks_mut(w * f)
            .enumerate()
            .map(|(y, o)| {
                let mut partial = vec![0i64; w * f];
                for g in 0..groups {
                    for xx in 0..w {
                        for fi in 0..f {
                            let s = group_tree_sum(plan, ql, x, y, xx, fi, g);
                            let p = &mut partial[xx * f + fi];
                            *p = accumulate(plan, g, *p, ql.bias[fi], s);
                        }
                    }
                }
                finish_row(&partial, o)
            })
            .sum(),
        Method::F64 | Method::I64 => {
            let mut partial = vec![0i64; h * w * f];
            for g in 0..groups {
                let sums = group_sums_kernel(ql, x, k, units, g, method);
                partial
                    .par_chunks_mut(w * f)
                    .zip(sums.par_chunks(w * f))
                    .for_each(|(p, s)| acc_row(g, p, s));
            }
            out.data
                .par_chunks_mut(w * f)
                .zip(partial.par_chunks(w * f))
                .map(|(o, p)| finish_row(p, o))
                .sum()
        }
        Method::Amx => {
            #[cfg(all(target_arch = "x86_64", target_os = "linux"))]
            {
                let al =
                    super::amx::Layer::new(x, &ql.weights, f, k, units, a.data_bits, a.weight_bits);
                if std::env::var_os("DP_TIME").is_some() {
                    eprintln!("choose {:?} prep {:?}", t_choose, t0.elapsed());
                }
                debug_assert_eq!(al.groups(), groups);
                out.data
                    .par_chunks_mut(w * f)
                    .enumerate()
                    .map(|(y, o)| {
                        super::amx::with_tiles(|| {
                            let mut partial = vec![0i64; w * f];
                            let mut sums = vec![0i64; w * f];
                            for g in 0..groups {
                                al.row_sums(g, y, &mut sums);
                                acc_row(g, &mut partial, &sums);
                            }
                            finish_row(&partial, o)
                        })
                    })
                    .sum()
            }
            #[cfg(not(all(target_arch = "x86_64", target_os = "linux")))]
            unreachable!("AMX is only chosen where it exists")
        }
    };
    if std::env::var_os("DP_TIME").is_some() {
        eprintln!("layer total {:?}", t0.elapsed());
    }
    let stats = LayerStats {
        outputs: (h * w * f) as u64,
        saturated,
    };
    (out, stats, method)
}

/// Runs the network with the fastest exact engine ([`Engine::Auto`]).
pub fn run(plan: &Plan, q: &QNetwork, input: &QTensor, keep_all: bool) -> Run {
    run_with(plan, q, input, keep_all, Engine::Auto).0
}

/// Runs the network with a chosen engine; also returns the method each layer used.
pub fn run_with(
    plan: &Plan,
    q: &QNetwork,
    input: &QTensor,
    keep_all: bool,
    engine: Engine,
) -> (Run, Vec<Method>) {
    check_input(plan, input);
    let mut layers = Vec::new();
    let mut stats = Vec::new();
    let mut methods = Vec::new();
    let mut cur = input.clone();
    for (lp, ql) in plan.layers.iter().zip(&q.layers) {
        let (o, s, m) = layer(plan, lp, ql, &cur, engine);
        stats.push(s);
        methods.push(m);
        if keep_all {
            layers.push(o.clone());
        }
        cur = o;
    }
    if !keep_all {
        layers.push(cur);
    }
    (Run { layers, stats }, methods)
}
