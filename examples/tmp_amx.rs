use roadseg_dse::arch::Plan;
use roadseg_dse::config::DesignPoint;
use roadseg_dse::datapath::{self, fast};
use roadseg_dse::nn::*;
fn cpu_s() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap();
    let f: Vec<&str> = s.rsplit(')').next().unwrap().split_whitespace().collect();
    (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / 100.0
}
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
    let dp = fast::Datapath::new(&plan, &qn, fast::Engine::Auto);
    let n = 10;
    let c0 = cpu_s();
    let t = std::time::Instant::now();
    for _ in 0..n {
        std::hint::black_box(dp.run(&qx, false));
    }
    println!(
        "amx wall {:.1} ms, cpu {:.1} ms/run",
        t.elapsed().as_secs_f64() / n as f64 * 1e3,
        (cpu_s() - c0) / n as f64 * 1e3
    );
    if std::env::args().count() > 1 {
        let c0 = cpu_s();
        let t = std::time::Instant::now();
        for _ in 0..n {
            std::hint::black_box(forward(&net, &w, &x, false));
        }
        println!(
            "f32 wall {:.1} ms, cpu {:.1} ms/run",
            t.elapsed().as_secs_f64() / n as f64 * 1e3,
            (cpu_s() - c0) / n as f64 * 1e3
        );
    }
}
