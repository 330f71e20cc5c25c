use roadseg_dse::arch::Plan;
use roadseg_dse::config::DesignPoint;
use roadseg_dse::datapath::{self, fast};
use roadseg_dse::nn::*;
fn main() {
    let plan = Plan::new(&DesignPoint::paper());
    let net = Network::from_plan(&plan);
    let w = Weights::he(&net, 1);
    let mut x = Tensor::zeros(64, 256, 16);
    for (i, v) in x.data.iter_mut().enumerate() {
        *v = ((i * 7919) % 1000) as f32 / 500.0 - 1.0;
    }
    let q = datapath::calibrate(&plan, &w, &[x.clone()], datapath::Method::MaxAbs);
    let qn = datapath::QNetwork::new(&plan, &w, &q).unwrap();
    let (qx, _) = qn.quantize_input(&plan, &x);
    let n = 3;
    for eng in [fast::Engine::Amx, fast::Engine::F64] {
        let (r0, m) = fast::run_with(&plan, &qn, &qx, false, eng);
        let t = std::time::Instant::now();
        for _ in 0..n {
            std::hint::black_box(fast::run_with(&plan, &qn, &qx, false, eng));
        }
        let dt = t.elapsed().as_secs_f64() / n as f64;
        println!(
            "{:?} {:?} {:.1} ms, {:.1} GMAC/s sat {:?}",
            eng,
            m[0],
            dt * 1e3,
            net.macs() as f64 / dt / 1e9,
            r0.stats.iter().map(|s| s.saturated).collect::<Vec<_>>()
        );
        let d: i64 = r0.scores().data.iter().map(|&v| v as i64).sum();
        println!("checksum {d}");
    }
    let t = std::time::Instant::now();
    for _ in 0..n {
        std::hint::black_box(forward(&net, &w, &x, false));
    }
    let dt = t.elapsed().as_secs_f64() / n as f64;
    println!(
        "float {:.1} ms, {:.1} GMAC/s",
        dt * 1e3,
        net.macs() as f64 / dt / 1e9
    );
}
