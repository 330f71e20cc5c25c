use roadseg_dse::nn::conv::conv2d;
fn cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .unwrap()
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap()
}
fn main() {
    let (h, w, c, f, k) = (64usize, 256usize, 64usize, 64usize, 5usize);
    let x: Vec<f32> = (0..h * w * c)
        .map(|i| ((i * 7919) % 1000) as f32 / 1000.0)
        .collect();
    let wt: Vec<f32> = (0..f * c * k * k)
        .map(|i| ((i * 104729) % 1000) as f32 / 1000.0 - 0.5)
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .use_current_thread()
        .build()
        .unwrap();
    pool.install(|| {
        let _ = conv2d(&x, h, w, c, &wt, f, k);
        let c0 = cpu_ns();
        let t = std::time::Instant::now();
        for _ in 0..3 {
            std::hint::black_box(conv2d(&x, h, w, c, &wt, f, k));
        }
        let dt = t.elapsed().as_secs_f64() / 3.0;
        let cpu = (cpu_ns() - c0) as f64 / 3e9;
        println!(
            "wall {:.2} ms cpu {:.2} ms, {:.1} GMAC/s per cpu-s",
            dt * 1e3,
            cpu * 1e3,
            (h * w * c * f * k * k) as f64 / cpu / 1e9
        );
    });
}
