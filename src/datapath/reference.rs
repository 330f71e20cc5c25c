//! The scalar reference: the module-level semantics followed literally, one i64 value at
//! a time, pass by pass in the Plan's order and adder stage by adder stage. Slow (every
//! product of the network goes through two trees); it defines what the fast path must
//! reproduce, and is what tests compare against.

use super::arith::{add_fit, fit, requantize};
use super::{check_input, LayerStats, QLayer, QNetwork, QTensor, Run};
use crate::arch::{AdderTree, LayerPlan, Plan};
use crate::config::Overflow;

/// Runs `values` through a pipelined tree of the Plan: stage s adds neighbours 2i, 2i+1
/// and fits each sum into the stage width; an odd last value passes through its register.
pub fn tree_sum(values: &mut Vec<i64>, tree: &AdderTree, ov: Overflow) -> i64 {
    assert_eq!(values.len(), tree.inputs.max(1) as usize, "tree inputs");
    for v in values.iter_mut() {
        *v = fit(*v as i128, tree.input_width, ov);
    }
    for st in &tree.stages {
        let n = values.len();
        let mut next = Vec::with_capacity(st.outputs as usize);
        for i in 0..n / 2 {
            next.push(fit(
                values[2 * i] as i128 + values[2 * i + 1] as i128,
                st.width,
                ov,
            ));
        }
        if n % 2 == 1 {
            next.push(fit(values[n - 1] as i128, st.width, ov));
        }
        debug_assert_eq!(next.len(), st.outputs as usize);
        *values = next;
    }
    values[0]
}

/// The cross-unit tree's result for one output pixel, one filter and one input group:
/// every unit's K² products through its tree, then the units through the cross tree.
pub fn group_tree_sum(
    plan: &Plan,
    ql: &QLayer,
    x: &QTensor,
    y: usize,
    xx: usize,
    f: usize,
    g: usize,
) -> i64 {
    let e = &plan.engine;
    let ov = plan.arith.overflow;
    let k = e.kernel as usize;
    let p = plan.geometry.pad as isize;
    let units = e.conv_units as usize;
    let mut unit_out = Vec::with_capacity(units);
    let mut prods = Vec::with_capacity(k * k);
    for u in 0..units {
        let c = g * units + u;
        if c >= ql.in_channels {
            unit_out.push(0);
            continue;
        }
        prods.clear();
        for ky in 0..k {
            for kx in 0..k {
                let sy = y as isize + ky as isize - p;
                let sx = xx as isize + kx as isize - p;
                let a = if sy < 0 || sx < 0 || sy >= x.h as isize || sx >= x.w as isize {
                    0
                } else {
                    x.get(sy as usize, sx as usize, c) as i64
                };
                let w = ql.weights[((f * ql.in_channels + c) * k + ky) * k + kx];
                prods.push(a * w);
            }
        }
        unit_out.push(tree_sum(&mut prods, &e.unit_tree, ov));
    }
    tree_sum(&mut unit_out, &e.cross_tree, ov)
}

/// The accumulator step: the first group starts from the bias, later ones add to the
/// partial sum; the result is fitted into `accumulator_bits`.
#[inline]
pub fn accumulate(plan: &Plan, g: usize, partial: i64, bias: i64, tree: i64) -> i64 {
    let base = if g == 0 { bias } else { partial };
    add_fit(base, tree, plan.arith.accumulator_bits, plan.arith.overflow)
}

fn layer(plan: &Plan, lp: &LayerPlan, ql: &QLayer, x: &QTensor) -> (QTensor, LayerStats) {
    let (h, w) = (x.h, x.w);
    let fpu = plan.engine.filters_per_unit as usize;
    let a = &plan.arith;
    let mut out = QTensor {
        h,
        w,
        c: ql.out_channels,
        frac: ql.output_frac,
        data: vec![0; h * w * ql.out_channels],
    };
    let mut stats = LayerStats::default();
    // The partial-sum maps: one per filter of a pass.
    let mut partial = vec![0i64; fpu * h * w];
    for og in 0..lp.out_groups as usize {
        for ig in 0..lp.in_groups as usize {
            for j in 0..fpu {
                let f = og * fpu + j;
                if f >= ql.out_channels {
                    continue;
                }
                for y in 0..h {
                    for xx in 0..w {
                        let s = group_tree_sum(plan, ql, x, y, xx, f, ig);
                        let ps = &mut partial[(j * h + y) * w + xx];
                        *ps = accumulate(plan, ig, *ps, ql.bias[f], s);
                    }
                }
            }
        }
        for j in 0..fpu {
            let f = og * fpu + j;
            if f >= ql.out_channels {
                continue;
            }
            for i in 0..h * w {
                let (v, sat) = requantize(
                    partial[j * h * w + i],
                    ql.shift(),
                    a.rounding,
                    a.data_bits,
                    ql.relu,
                );
                out.data[i * ql.out_channels + f] = v;
                stats.outputs += 1;
                stats.saturated += sat as u64;
            }
        }
    }
    (out, stats)
}

/// Runs the whole network on quantized input words.
pub fn run(plan: &Plan, q: &QNetwork, input: &QTensor, keep_all: bool) -> Run {
    check_input(plan, input);
    let mut layers = Vec::new();
    let mut stats = Vec::new();
    let mut cur = input.clone();
    for (lp, ql) in plan.layers.iter().zip(&q.layers) {
        let (o, s) = layer(plan, lp, ql, &cur);
        stats.push(s);
        if keep_all {
            layers.push(o.clone());
        }
        cur = o;
    }
    if !keep_all {
        layers.push(cur);
    }
    Run { layers, stats }
}
