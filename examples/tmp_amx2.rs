use roadseg_dse::datapath::{amx, QTensor};
fn main() {
    let (h, w, c, f, k) = (64usize, 256usize, 64usize, 64usize, 5usize);
    let x = QTensor {
        h,
        w,
        c,
        frac: 0,
        data: (0..h * w * c)
            .map(|i| ((i * 7919) % 65536) as i32 - 32768)
            .collect(),
    };
    let wt: Vec<i64> = (0..f * c * k * k)
        .map(|i| ((i * 104729) % 65536) as i64 - 32768)
        .collect();
    let t = std::time::Instant::now();
    let l = amx::Packed::new(&wt, c, f, k, 64, 16, 16);
    let inp = amx::Input::new(&x, &l);
    println!("prep {:.2} ms", t.elapsed().as_secs_f64() * 1e3);
    let mut out = vec![0i64; w * f];
    let t = std::time::Instant::now();
    let reps = 3;
    amx::with_tiles(|| {
        for _ in 0..reps {
            for y in 0..h {
                l.row_sums(&inp, 0, y, &mut out);
            }
        }
    });
    let dt = t.elapsed().as_secs_f64() / reps as f64;
    let macs = (h * w * c * f * k * k) as f64;
    println!(
        "1 thread layer {:.2} ms, {:.1} GMAC/s",
        dt * 1e3,
        macs / dt / 1e9
    );
}
