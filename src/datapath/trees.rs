//! The adder trees in their order, eight filters at a time: the tree-order method of the
//! fast path. Every (pixel, filter) runs the same trees of the Plan, so the filters of a
//! pixel are independent lanes of one computation: products, the unit tree over the K²
//! taps, the cross tree over the units, each stage fitted to its width (wrap or
//! saturate), exactly as `reference::group_tree_sum` does one lane at a time. Values stay
//! in i64 lanes, which holds every stage while `accumulator_bits` ≤ 62 (a two-input sum of
//! ≤ 62-bit values cannot overflow); wider accumulators use the reference function.

use super::reference::{accumulate, group_tree_sum};
use super::{QLayer, QTensor};
use crate::arch::{AdderTree, Plan};
use crate::config::Overflow;

/// Filters per lane group.
const L: usize = 8;

/// Whether the lane implementation covers this plan.
pub fn supported(plan: &Plan) -> bool {
    plan.arith.accumulator_bits <= 62
}

/// A layer's weights laid out [channel][tap][filter, padded to L] for lane access.
pub struct TreeLayer {
    k: usize,
    k2: usize,
    fpad: usize,
    wt: Vec<i32>,
}

impl TreeLayer {
    pub fn new(ql: &QLayer, k: usize) -> TreeLayer {
        let (c, f, k2) = (ql.in_channels, ql.out_channels, k * k);
        let fpad = f.div_ceil(L) * L;
        let mut wt = vec![0i32; c * k2 * fpad];
        for fi in 0..f {
            for ci in 0..c {
                for t in 0..k2 {
                    wt[(ci * k2 + t) * fpad + fi] = ql.weights[(fi * c + ci) * k2 + t] as i32;
                }
            }
        }
        TreeLayer { k, k2, fpad, wt }
    }
}

#[inline(always)]
fn fit_lane<const WRAP: bool>(v: i64, width: u32) -> i64 {
    if WRAP {
        let sh = 64 - width;
        (v << sh) >> sh
    } else {
        let max = (1i64 << (width - 1)) - 1;
        v.clamp(-max - 1, max)
    }
}

/// One tree over `n` lane vectors, in place; returns the result lanes. A stage whose
/// width is one more than its inputs' (not capped) cannot overflow, so fitting its sums
/// would change nothing and is skipped; capped stages fit every sum. The inputs (products,
/// or unit results) already fit `input_width` (the caller fits products if needed).
#[inline(always)]
fn tree<const WRAP: bool>(vals: &mut [[i64; L]], n: usize, t: &AdderTree) -> [i64; L] {
    let mut n = n;
    let mut w = t.input_width;
    for st in &t.stages {
        let half = n / 2;
        let capped = st.width <= w;
        for i in 0..half {
            let (a, b) = (vals[2 * i], vals[2 * i + 1]);
            let mut s = [0i64; L];
            for l in 0..L {
                s[l] = a[l] + b[l];
            }
            if capped {
                for v in s.iter_mut() {
                    *v = fit_lane::<WRAP>(*v, st.width);
                }
            }
            vals[i] = s;
        }
        if n % 2 == 1 {
            // The odd value passes through a register at least as wide as it is.
            vals[half] = vals[n - 1];
        }
        n = n.div_ceil(2);
        w = st.width;
    }
    vals[0]
}

/// The partial sums (bias + every group, accumulator fitted) of output row `y`, W × F.
#[inline(always)]
fn row_body<const WRAP: bool>(
    plan: &Plan,
    ql: &QLayer,
    tl: &TreeLayer,
    x: &QTensor,
    y: usize,
    partial: &mut [i64],
) {
    let e = &plan.engine;
    let (k, k2, fpad) = (tl.k, tl.k2, tl.fpad);
    let units = e.conv_units as usize;
    let groups = ql.in_channels.div_ceil(units);
    let f = ql.out_channels;
    let p = plan.geometry.pad as isize;
    let nch = fpad / L;
    // Products are full precision; they need fitting only if the tree's input register
    // is narrower than a product (an accumulator narrower than data + weight bits).
    let fit_products = e.unit_tree.input_width < plan.arith.product_bits;
    let mut prods = vec![[0i64; L]; k2.max(1)];
    // Unit results per filter chunk: [chunk][unit].
    let mut unit_out = vec![[0i64; L]; nch * units.max(1)];
    let mut win = vec![0i32; k2];
    for xx in 0..x.w {
        for g in 0..groups {
            for u in 0..units {
                let c = g * units + u;
                if c >= ql.in_channels {
                    for ch in 0..nch {
                        unit_out[ch * units + u] = [0; L];
                    }
                    continue;
                }
                // The unit's K × K window, read once for every filter chunk.
                for ky in 0..k {
                    for kx in 0..k {
                        let sy = y as isize + ky as isize - p;
                        let sx = xx as isize + kx as isize - p;
                        win[ky * k + kx] =
                            if sy < 0 || sx < 0 || sy >= x.h as isize || sx >= x.w as isize {
                                0
                            } else {
                                x.get(sy as usize, sx as usize, c)
                            };
                    }
                }
                for ch in 0..nch {
                    for (t, pr) in prods.iter_mut().enumerate().take(k2) {
                        let o = (c * k2 + t) * fpad + ch * L;
                        let wv: &[i32; L] = tl.wt[o..o + L].try_into().expect("L lanes");
                        for l in 0..L {
                            pr[l] = win[t] as i64 * wv[l] as i64;
                        }
                    }
                    if fit_products {
                        for pr in prods.iter_mut().take(k2) {
                            for v in pr.iter_mut() {
                                *v = fit_lane::<WRAP>(*v, e.unit_tree.input_width);
                            }
                        }
                    }
                    unit_out[ch * units + u] = tree::<WRAP>(&mut prods, k2, &e.unit_tree);
                }
            }
            for ch in 0..nch {
                let s = tree::<WRAP>(
                    &mut unit_out[ch * units..(ch + 1) * units],
                    units,
                    &e.cross_tree,
                );
                for (l, sv) in s.iter().enumerate() {
                    let fi = ch * L + l;
                    if fi < f {
                        let pp = &mut partial[xx * f + fi];
                        *pp = accumulate(plan, g, *pp, ql.bias[fi], *sv);
                    }
                }
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2")]
unsafe fn row_avx512<const WRAP: bool>(
    plan: &Plan,
    ql: &QLayer,
    tl: &TreeLayer,
    x: &QTensor,
    y: usize,
    partial: &mut [i64],
) {
    row_body::<WRAP>(plan, ql, tl, x, y, partial)
}

/// The partial sums of output row `y` (W × F) through the trees in their order.
pub fn row(
    plan: &Plan,
    ql: &QLayer,
    tl: Option<&TreeLayer>,
    x: &QTensor,
    y: usize,
    partial: &mut [i64],
) {
    let Some(tl) = tl.filter(|_| supported(plan)) else {
        let units = plan.engine.conv_units as usize;
        let f = ql.out_channels;
        for g in 0..ql.in_channels.div_ceil(units) {
            for xx in 0..x.w {
                for fi in 0..f {
                    let s = group_tree_sum(plan, ql, x, y, xx, fi, g);
                    let p = &mut partial[xx * f + fi];
                    *p = accumulate(plan, g, *p, ql.bias[fi], s);
                }
            }
        }
        return;
    };
    let wrap = plan.arith.overflow == Overflow::Wrap;
    #[cfg(target_arch = "x86_64")]
    if crate::nn::conv::Isa::detect() == crate::nn::conv::Isa::Avx512 {
        // SAFETY: the CPU has AVX-512F/DQ (checked by detect).
        unsafe {
            if wrap {
                row_avx512::<true>(plan, ql, tl, x, y, partial)
            } else {
                row_avx512::<false>(plan, ql, tl, x, y, partial)
            }
        }
        return;
    }
    if wrap {
        row_body::<true>(plan, ql, tl, x, y, partial)
    } else {
        row_body::<false>(plan, ql, tl, x, y, partial)
    }
}
