//! Speed of the LiDAR pipeline: reading a KITTI scan, projecting ~120 k points (target
//! under 10 ms), generating one synthetic scan (target under 1 s). Uses the real scan in
//! ../shared/data/kitti when present, else a synthetic one.

use criterion::{criterion_group, criterion_main, Criterion};
use roadseg_dse::lidar::{self, hdl64::Sensor, kitti, projection};
use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

fn scan_file() -> (PathBuf, Option<tempfile::TempDir>) {
    let real = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/data/kitti/000001.bin"
    ));
    if real.is_file() {
        return (real, None);
    }
    let d = tempfile::tempdir().expect("temp dir");
    let scene = lidar::generate_scene(1, &Default::default());
    let s = lidar::scan(&scene, &Sensor::default(), 1);
    let p = d.path().join("000000.bin");
    kitti::write_bin(&p, &s.points).expect("write scan");
    (p, Some(d))
}

fn benches(c: &mut Criterion) {
    let (path, _keep) = scan_file();
    let pts = kitti::read_bin(&path).expect("scan reads");
    eprintln!("scan: {} ({} points)", path.display(), pts.len());
    let mut g = c.benchmark_group("lidar");
    g.sample_size(20)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1));
    g.bench_function("kitti_read_bin", |b| {
        b.iter(|| kitti::read_bin(black_box(&path)).expect("reads"))
    });
    let cfg = projection::ProjectionConfig::default();
    g.bench_function("project_scan_order", |b| {
        b.iter(|| projection::project(black_box(&pts), &cfg))
    });
    let el = projection::ProjectionConfig::by_elevation();
    g.bench_function("project_elevation", |b| {
        b.iter(|| projection::project(black_box(&pts), &el))
    });
    g.finish();
    let mut g = c.benchmark_group("synthetic");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(6))
        .warm_up_time(Duration::from_secs(1));
    let sensor = Sensor::default();
    let params = lidar::SceneParams::default();
    let mut seed = 0u64;
    g.bench_function("generate_scene_and_scan", |b| {
        b.iter(|| {
            seed += 1;
            let scene = lidar::generate_scene(seed, &params);
            lidar::scan(&scene, &sensor, seed)
        })
    });
    g.finish();
}

criterion_group!(lidar_benches, benches);
criterion_main!(lidar_benches);
