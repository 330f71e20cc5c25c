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
//!   reference does, eight filters at a time as SIMD lanes (`trees`), in parallel over rows.
//!
//! The accumulator step and requantization are the reference's rules: the same `arith`
//! functions, or for one-group layers an i64 specialization of them with the modes
//! decided outside the loop (`Post::single`), property-tested equal like the rest.

use super::arith::{add_fit, fit64, limits, requantize};

use super::{check_input, LayerStats, QLayer, QNetwork, QTensor, Run};
use crate::arch::{LayerPlan, Plan};
use crate::config::{Overflow, Rounding};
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
    let mut wt = Vec::with_capacity(f * cg * k * k);
    for fi in 0..f {
        let o = (fi * ql.in_channels + c0) * k * k;
        wt.extend_from_slice(&ql.weights[o..o + cg * k * k]);
    }
    // The group's channels of every pixel, converted in parallel.
    fn gather<T: Copy + Send + Sync + Default>(
        x: &QTensor,
        c0: usize,
        cg: usize,
        cv: impl Fn(i32) -> T + Sync,
    ) -> Vec<T> {
        let mut out = vec![T::default(); x.h * x.w * cg];
        out.par_chunks_mut(x.w * cg)
            .zip(x.data.par_chunks(x.w * x.c))
            .for_each(|(o, r)| {
                for (op, rp) in o.chunks_exact_mut(cg).zip(r.chunks_exact(x.c)) {
                    for (a, b) in op.iter_mut().zip(&rp[c0..c0 + cg]) {
                        *a = cv(*b);
                    }
                }
            });
        out
    }
    match method {
        Method::F64 => {
            let xf = gather(x, c0, cg, |v| v as f64);
            let wf: Vec<f64> = wt.iter().map(|&v| v as f64).collect();
            let s = conv2d(&xf, x.h, x.w, cg, &wf, f, k);
            let mut out = vec![0i64; s.len()];
            out.par_chunks_mut(1 << 14)
                .zip(s.par_chunks(1 << 14))
                .for_each(|(o, s)| {
                    for (a, b) in o.iter_mut().zip(s) {
                        *a = *b as i64;
                    }
                });
            out
        }
        _ => conv2d(&gather(x, c0, cg, |v| v as i64), x.h, x.w, cg, &wt, f, k),
    }
}

/// The accumulator step and requantization of a layer, with the Plan's widths copied
/// out of the loops.
#[derive(Debug, Clone, Copy)]
struct Post {
    cross_w: u32,
    acc_bits: u32,
    ov: Overflow,
    shift: i32,
    rounding: Rounding,
    data_bits: u32,
    relu: bool,
}

impl Post {
    fn new(plan: &Plan, ql: &QLayer) -> Post {
        Post {
            cross_w: plan.engine.cross_tree.output_width(),
            acc_bits: plan.arith.accumulator_bits,
            ov: plan.arith.overflow,
            shift: ql.shift(),
            rounding: plan.arith.rounding,
            data_bits: plan.arith.data_bits,
            relu: ql.relu,
        }
    }

    /// Adds one group's exact sums (pixels × F) into the partial sums.
    fn accumulate(&self, g: usize, partial: &mut [i64], sums: &[i64], bias: &[i64]) {
        let f = bias.len();
        for (pp, sp) in partial.chunks_exact_mut(f).zip(sums.chunks_exact(f)) {
            for ((p, s), b) in pp.iter_mut().zip(sp).zip(bias) {
                let base = if g == 0 { *b } else { *p };
                *p = add_fit(
                    base,
                    fit64(*s, self.cross_w, self.ov),
                    self.acc_bits,
                    self.ov,
                );
            }
        }
    }

    /// Requantizes partial sums into output words; returns the saturation count.
    fn finish(&self, partial: &[i64], out: &mut [i32]) -> u64 {
        let mut sat = 0;
        for (p, o) in partial.iter().zip(out.iter_mut()) {
            let (q, s) = requantize(*p, self.shift, self.rounding, self.data_bits, self.relu);
            *o = q;
            sat += s as u64;
        }
        sat
    }

    /// Bias + the only group's sums, accumulator, requantization, for a one-group layer.
    /// Where every width is at most 62 bits and the shift is 0 … 62, the same arithmetic
    /// runs in plain i64 with the modes decided once, outside the loop.
    fn single(&self, sums: &[i64], bias: &[i64], out: &mut [i32]) -> u64 {
        let fast = self.cross_w <= 62 && self.acc_bits <= 62 && (0..=62).contains(&self.shift);
        if !fast {
            let mut partial = vec![0i64; sums.len()];
            self.accumulate(0, &mut partial, sums, bias);
            return self.finish(&partial, out);
        }
        let r = if self.shift == 0 {
            Rounding::Truncate
        } else {
            self.rounding
        };
        #[cfg(target_arch = "x86_64")]
        if crate::nn::conv::Isa::detect() == crate::nn::conv::Isa::Avx512 {
            // SAFETY: the CPU has AVX-512F/DQ (checked by detect).
            return unsafe { self.single_avx512(r, sums, bias, out) };
        }
        self.single_portable(r, sums, bias, out)
    }

    /// [`Post::single`] compiled for AVX-512 (the same code, vectorized by the compiler).
    ///
    /// # Safety
    /// The CPU has AVX-512F and AVX-512DQ.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2")]
    unsafe fn single_avx512(
        &self,
        r: Rounding,
        sums: &[i64],
        bias: &[i64],
        out: &mut [i32],
    ) -> u64 {
        self.single_portable(r, sums, bias, out)
    }

    #[inline(always)]
    fn single_portable(&self, r: Rounding, sums: &[i64], bias: &[i64], out: &mut [i32]) -> u64 {
        match (self.ov, r) {
            (Overflow::Saturate, Rounding::Truncate) => {
                self.single_i64::<false, 0>(sums, bias, out)
            }
            (Overflow::Saturate, Rounding::HalfUp) => self.single_i64::<false, 1>(sums, bias, out),
            (Overflow::Saturate, Rounding::HalfEven) => {
                self.single_i64::<false, 2>(sums, bias, out)
            }
            (Overflow::Wrap, Rounding::Truncate) => self.single_i64::<true, 0>(sums, bias, out),
            (Overflow::Wrap, Rounding::HalfUp) => self.single_i64::<true, 1>(sums, bias, out),
            (Overflow::Wrap, Rounding::HalfEven) => self.single_i64::<true, 2>(sums, bias, out),
        }
    }

    /// [`Post::single`] in i64. With |bias| < 2^62 and the sum fitted to ≤ 62 bits,
    /// bias + sum cannot overflow; half-up is ⌊(v + 2^(s−1)) / 2^s⌋ and half-even
    /// ⌊(v + 2^(s−1) − 1 + (q₀ mod 2)) / 2^s⌋ with q₀ = ⌊v / 2^s⌋ (s ≥ 1), neither
    /// overflowing since |v| < 2^61.
    #[inline(always)]
    fn single_i64<const WRAP: bool, const R: u8>(
        &self,
        sums: &[i64],
        bias: &[i64],
        out: &mut [i32],
    ) -> u64 {
        let f = bias.len();
        let (clo, chi) = limits(self.cross_w);
        let (alo, ahi) = limits(self.acc_bits);
        let (lo, hi) = limits(self.data_bits);
        let (csh, ash) = (64 - self.cross_w, 64 - self.acc_bits);
        let s = self.shift as u32;
        let half = if s > 0 { 1i64 << (s - 1) } else { 0 };
        let relu = self.relu;
        let mut sat = 0u64;
        for (sp, op) in sums.chunks_exact(f).zip(out.chunks_exact_mut(f)) {
            for ((x, b), o) in sp.iter().zip(bias).zip(op.iter_mut()) {
                let v = if WRAP {
                    let t = (*x << csh) >> csh;
                    let v = *b + t;
                    (v << ash) >> ash
                } else {
                    (*b + (*x).clamp(clo, chi)).clamp(alo, ahi)
                };
                let q = match R {
                    0 => v >> s,
                    1 => (v + half) >> s,
                    _ => (v + half - 1 + ((v >> s) & 1)) >> s,
                };
                let q = if relu { q.max(0) } else { q };
                let c = q.clamp(lo, hi);
                sat += (c != q) as u64;
                *o = c as i32;
            }
        }
        sat
    }
}

/// A network ready for the fast datapath: the plan, the words, and the weights packed
/// for AMX when that engine will be used. Build it once and reuse it across scans.
pub struct Datapath<'a> {
    plan: &'a Plan,
    q: &'a QNetwork,
    engine: Engine,
    #[cfg(all(target_arch = "x86_64", target_os = "linux"))]
    packed: Vec<Option<super::amx::Packed>>,
}

impl<'a> Datapath<'a> {
    pub fn new(plan: &'a Plan, q: &'a QNetwork, engine: Engine) -> Datapath<'a> {
        #[cfg(all(target_arch = "x86_64", target_os = "linux"))]
        let packed = {
            let a = &plan.arith;
            let use_amx = matches!(engine, Engine::Auto | Engine::Amx)
                && amx_available()
                && super::amx_supports(a.data_bits, a.weight_bits);
            q.layers
                .iter()
                .map(|ql| {
                    use_amx.then(|| {
                        super::amx::Packed::new(
                            &ql.weights,
                            ql.in_channels,
                            ql.out_channels,
                            q.kernel,
                            plan.engine.conv_units as usize,
                            a.data_bits,
                            a.weight_bits,
                        )
                    })
                })
                .collect()
        };
        Datapath {
            plan,
            q,
            engine,
            #[cfg(all(target_arch = "x86_64", target_os = "linux"))]
            packed,
        }
    }

    /// Runs the network on quantized input words; also returns each layer's method.
    pub fn run(&self, input: &QTensor, keep_all: bool) -> (Run, Vec<Method>) {
        check_input(self.plan, input);
        let mut layers = Vec::new();
        let mut stats = Vec::new();
        let mut methods = Vec::new();
        let mut cur = input.clone();
        for (i, (lp, ql)) in self.plan.layers.iter().zip(&self.q.layers).enumerate() {
            let (o, s, m) = self.layer(i, lp, ql, &cur);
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

    fn layer(
        &self,
        i: usize,
        lp: &LayerPlan,
        ql: &QLayer,
        x: &QTensor,
    ) -> (QTensor, LayerStats, Method) {
        let plan = self.plan;
        let (h, w, f) = (x.h, x.w, ql.out_channels);
        let e = &plan.engine;
        let units = e.conv_units as usize;
        let k = e.kernel as usize;
        let groups = lp.in_groups as usize;
        let method = choose(plan, ql, x, self.engine);
        let post = Post::new(plan, ql);
        let mut out = QTensor {
            h,
            w,
            c: f,
            frac: ql.output_frac,
            data: vec![0; h * w * f],
        };
        let saturated: u64 = match method {
            Method::TreeOrder => {
                let tl = super::trees::supported(plan).then(|| super::trees::TreeLayer::new(ql, k));
                out.data
                    .par_chunks_mut(w * f)
                    .enumerate()
                    .map(|(y, o)| {
                        let mut partial = vec![0i64; w * f];
                        super::trees::row(plan, ql, tl.as_ref(), x, y, &mut partial);
                        post.finish(&partial, o)
                    })
                    .sum()
            }
            Method::F64 | Method::I64 if groups == 1 => {
                let sums = group_sums_kernel(ql, x, k, units, 0, method);
                out.data
                    .par_chunks_mut(w * f)
                    .zip(sums.par_chunks(w * f))
                    .map(|(o, s)| post.single(s, &ql.bias, o))
                    .sum()
            }
            Method::F64 | Method::I64 => {
                let mut partial = vec![0i64; h * w * f];
                for g in 0..groups {
                    let sums = group_sums_kernel(ql, x, k, units, g, method);
                    partial
                        .par_chunks_mut(w * f)
                        .zip(sums.par_chunks(w * f))
                        .for_each(|(p, s)| post.accumulate(g, p, s, &ql.bias));
                }
                out.data
                    .par_chunks_mut(w * f)
                    .zip(partial.par_chunks(w * f))
                    .map(|(o, p)| post.finish(p, o))
                    .sum()
            }
            Method::Amx => {
                #[cfg(all(target_arch = "x86_64", target_os = "linux"))]
                {
                    let fresh;
                    let packed = match self.packed.get(i).and_then(Option::as_ref) {
                        Some(p) => p,
                        None => {
                            let a = &plan.arith;
                            fresh = super::amx::Packed::new(
                                &ql.weights,
                                ql.in_channels,
                                f,
                                k,
                                units,
                                a.data_bits,
                                a.weight_bits,
                            );
                            &fresh
                        }
                    };
                    debug_assert_eq!(packed.groups(), groups);
                    let input = super::amx::Input::new(x, packed);
                    out.data
                        .par_chunks_mut(w * f)
                        .enumerate()
                        .map(|(y, o)| {
                            super::amx::with_tiles(|| {
                                let mut sums = vec![0i64; w * f];
                                if groups == 1 {
                                    packed.row_sums(&input, 0, y, &mut sums);
                                    return post.single(&sums, &ql.bias, o);
                                }
                                let mut partial = vec![0i64; w * f];
                                for g in 0..groups {
                                    packed.row_sums(&input, g, y, &mut sums);
                                    post.accumulate(g, &mut partial, &sums, &ql.bias);
                                }
                                post.finish(&partial, o)
                            })
                        })
                        .sum()
                }
                #[cfg(not(all(target_arch = "x86_64", target_os = "linux")))]
                {
                    let _ = i;
                    unreachable!("AMX is only chosen where it exists")
                }
            }
        };
        let stats = LayerStats {
            outputs: (h * w * f) as u64,
            saturated,
        };
        (out, stats, method)
    }
}

/// Runs the network with the fastest exact engine ([`Engine::Auto`]).
pub fn run(plan: &Plan, q: &QNetwork, input: &QTensor, keep_all: bool) -> Run {
    Datapath::new(plan, q, Engine::Auto).run(input, keep_all).0
}

/// Runs the network with a chosen engine; also returns the method each layer used.
pub fn run_with(
    plan: &Plan,
    q: &QNetwork,
    input: &QTensor,
    keep_all: bool,
    engine: Engine,
) -> (Run, Vec<Method>) {
    Datapath::new(plan, q, engine).run(input, keep_all)
}
