//! One training step of the paper's network (11 layers of 5 × 5, 64 filters) on one
//! 64 × 256 × 16 scan: the forward pass with every activation kept and dropout, the
//! class-weighted softmax cross-entropy, and backpropagation to every weight gradient,
//! against the plain forward pass, in the same run. Criterion reports each with its
//! throughput; afterwards both are timed alternately and the ratio (step / forward) and
//! GMAC/s are printed (a step costs about 3 forward passes of multiply-accumulates:
//! forward, input gradients of layers 2–11, weight gradients of all 11).
//!
//! `cargo bench --bench train`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use roadseg_dse::arch::Plan;
use roadseg_dse::config::DesignPoint;
use roadseg_dse::nn::train::step::{sample_grad, Dropout, Params};
use roadseg_dse::nn::{forward, Network, Tensor, Weights};
use std::time::{Duration, Instant};

fn setup() -> (Network, Weights, Params, Tensor, Vec<u8>) {
    let net = Network::from_plan(&Plan::new(&DesignPoint::paper()));
    let w = Weights::he(&net, 1);
    let p = Params::from_weights(&w);
    let mut x = Tensor::zeros(net.rows, net.cols, net.input_channels);
    for (i, v) in x.data.iter_mut().enumerate() {
        *v = ((i * 7919) % 2001) as f32 / 1000.0 - 1.0;
    }
    // A third of the cells road, one in eight empty (no loss).
    let t = (0..net.rows * net.cols)
        .map(|i| if i % 8 == 7 { 255 } else { (i % 3 == 0) as u8 })
        .collect();
    (net, w, p, x, t)
}

/// MACs of one training step: the forward pass, the weight gradients (same count) and the
/// input gradients of every layer but the first.
fn step_macs(net: &Network) -> u64 {
    let first = net.rows as u64
        * net.cols as u64
        * (net.kernel * net.kernel) as u64
        * (net.layers[0].in_channels * net.layers[0].out_channels) as u64;
    3 * net.macs() - first
}

fn bench(c: &mut Criterion) {
    let (net, w, p, x, t) = setup();
    let drop = Dropout::paper(net.layers.len(), 0.1);
    let cw = [1.0f32, 1.5];
    let mut g = c.benchmark_group("paper_train_step");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(8))
        .warm_up_time(Duration::from_secs(1));
    g.throughput(Throughput::Elements(net.macs()));
    g.bench_function("forward_15.57GMAC", |b| {
        b.iter(|| forward(&net, &w, &x, false))
    });
    g.throughput(Throughput::Elements(step_macs(&net)));
    g.bench_function("train_step_fwd_bwd", |b| {
        b.iter(|| sample_grad(&net, &p, &x, &t, &cw, &drop, (1, 2, 3)))
    });
    g.finish();

    // The ratio in one run: alternate the two, best and median of each.
    let reps = 5;
    let (mut tf, mut ts) = (Vec::new(), Vec::new());
    for _ in 0..reps {
        let t0 = Instant::now();
        std::hint::black_box(forward(&net, &w, &x, false));
        tf.push(t0.elapsed().as_secs_f64());
        let t0 = Instant::now();
        std::hint::black_box(sample_grad(&net, &p, &x, &t, &cw, &drop, (1, 2, 3)));
        ts.push(t0.elapsed().as_secs_f64());
    }
    tf.sort_by(f64::total_cmp);
    ts.sort_by(f64::total_cmp);
    let (f, s) = (tf[0], ts[0]);
    let (fm, sm) = (tf[reps / 2], ts[reps / 2]);
    println!(
        "paper network, one 64 x 256 scan, {} threads: forward {:.1} ms ({:.1} GMAC/s), \
         train step {:.1} ms ({:.1} GMAC/s over {:.2} GMAC); step / forward = {:.2} (best), {:.2} (median)",
        rayon::current_num_threads(),
        f * 1e3,
        net.macs() as f64 / f / 1e9,
        s * 1e3,
        step_macs(&net) as f64 / s / 1e9,
        step_macs(&net) as f64 / 1e9,
        s / f,
        sm / fm
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
