//! Times one inference of the paper's network (64 × 256 × 16 scan, 11 layers of 5 × 5,
//! 15.57 GMAC) on the float reference and on the bit-accurate fixed-point datapath, and
//! prints the result as one JSON line for `benches/onnx_compare.py`, which times ONNX
//! Runtime on the same network in the same run.
//!
//! `cargo bench --bench infer_time -- [--reps N] [--bits B]`

use roadseg_dse::arch::Plan;
use roadseg_dse::config::DesignPoint;
use roadseg_dse::datapath::{self, fast};
use roadseg_dse::nn::{forward, Network, Tensor, Weights};
use std::time::Instant;

fn stats(mut v: Vec<f64>) -> serde_json::Value {
    v.sort_by(f64::total_cmp);
    serde_json::json!({ "min": v[0], "median": v[v.len() / 2], "reps": v.len() })
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str, default: u32| -> u32 {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .and_then(|s| s.parse().ok())
            .unwrap_or(default)
    };
    let reps = arg("--reps", 10).max(1) as usize;
    let bits = arg("--bits", 16);
    let mut dp = DesignPoint::paper();
    dp.accelerator.data_bits = bits;
    dp.accelerator.weight_bits = bits;
    let plan = Plan::new(&dp);
    let net = Network::from_plan(&plan);
    let weights = Weights::he(&net, 1);
    // A scan-sized input of deterministic pseudo-random values (timing does not depend on them).
    let mut x = Tensor::zeros(net.rows, net.cols, net.input_channels);
    let mut s = 0x2545_F491_4F6C_DD1Du64;
    for v in x.data.iter_mut() {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        *v = (s >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0;
    }
    let q = datapath::calibrate(
        &plan,
        &weights,
        std::slice::from_ref(&x),
        datapath::Method::MaxAbs,
    );
    let qn = datapath::QNetwork::new(&plan, &weights, &q).expect("quantization fits the plan");
    let (qx, _) = qn.quantize_input(&plan, &x);
    let dpath = fast::Datapath::new(&plan, &qn, fast::Engine::Auto);
    let (_, methods) = dpath.run(&qx, false);
    let _ = forward(&net, &weights, &x, false);
    let mut tf = Vec::new();
    let mut tq = Vec::new();
    for _ in 0..reps {
        let t = Instant::now();
        std::hint::black_box(forward(&net, &weights, &x, false));
        tf.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        std::hint::black_box(dpath.run(&qx, false));
        tq.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let out = serde_json::json!({
        "network": "paper (11 layers, 5x5, 64 filters, 64x256x16 input)",
        "macs": net.macs(),
        "weights": weights.label(),
        "bits": bits,
        "threads": rayon::current_num_threads(),
        "float_ms": stats(tf),
        "fixed_ms": stats(tq),
        "fixed_methods": methods.iter().map(|m| m.name()).collect::<Vec<_>>(),
        "amx": fast::amx_available(),
    });
    println!("{out}");
}
