//! Criterion benchmarks of inference: the paper's network on one scan (float reference
//! and fixed-point datapath), and one small layer on every fast engine and the scalar
//! reference. Small sample sizes keep the run short; the ratio to ONNX Runtime comes
//! from `benches/onnx_compare.py`.

use criterion::{criterion_group, criterion_main, Criterion};
use roadseg_dse::arch::Plan;
use roadseg_dse::config::DesignPoint;
use roadseg_dse::datapath::{self, fast, reference};
use roadseg_dse::nn::{forward, Network, Tensor, Weights};
use std::time::Duration;

fn input(net: &Network) -> Tensor {
    let mut x = Tensor::zeros(net.rows, net.cols, net.input_channels);
    for (i, v) in x.data.iter_mut().enumerate() {
        *v = ((i * 7919) % 2001) as f32 / 1000.0 - 1.0;
    }
    x
}

/// A plan's network with He weights from `seed`, its input, calibrated on that input,
/// and the quantized network and input.
fn quantized(
    plan: &Plan,
    seed: u64,
) -> (
    Network,
    Weights,
    Tensor,
    datapath::QNetwork,
    datapath::QTensor,
) {
    let net = Network::from_plan(plan);
    let w = Weights::he(&net, seed);
    let x = input(&net);
    let q = datapath::calibrate(plan, &w, std::slice::from_ref(&x), datapath::Method::MaxAbs);
    let qn = datapath::QNetwork::new(plan, &w, &q).unwrap();
    let (qx, _) = qn.quantize_input(plan, &x);
    (net, w, x, qn, qx)
}

fn paper(c: &mut Criterion) {
    let plan = Plan::new(&DesignPoint::paper());
    let (net, w, x, qn, qx) = quantized(&plan, 1);
    let dp = fast::Datapath::new(&plan, &qn, fast::Engine::Auto);
    let mut g = c.benchmark_group("paper_scan_15.57GMAC");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(4))
        .warm_up_time(Duration::from_secs(1));
    g.bench_function("float_reference", |b| {
        b.iter(|| forward(&net, &w, &x, false))
    });
    g.bench_function("fixed_datapath", |b| b.iter(|| dp.run(&qx, false)));
    g.finish();
}

fn small(c: &mut Criterion) {
    let mut dp = DesignPoint::paper();
    dp.network.rows = 16;
    dp.network.cols = 32;
    dp.network.layers = 2;
    dp.network.filters = 16;
    dp.accelerator.conv_units = 8;
    let plan = Plan::new(&dp);
    let (_, _, _, qn, qx) = quantized(&plan, 2);
    let mut g = c.benchmark_group("small_2_layers");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(300));
    g.bench_function("reference", |b| {
        b.iter(|| reference::run(&plan, &qn, &qx, false))
    });
    for (name, e) in [
        ("auto", fast::Engine::Auto),
        ("f64", fast::Engine::F64),
        ("i64", fast::Engine::I64),
        ("tree_order", fast::Engine::TreeOrder),
    ] {
        let d = fast::Datapath::new(&plan, &qn, e);
        g.bench_function(name, |b| b.iter(|| d.run(&qx, false)));
    }
    g.finish();
}

criterion_group!(benches, paper, small);
criterion_main!(benches);
