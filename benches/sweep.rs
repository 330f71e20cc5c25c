//! Speed of the sweep engine: points per second through expand → validate → plan →
//! estimate → fit → timing → Pareto → CSV formatting (the CSV goes to a null writer, so
//! disk speed does not enter), on all cores and on one. The end-to-end 1-million-point
//! figure with disk, plots and peak memory is a documented command (README, Benchmarks).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use roadseg_dse::dse::spec::SweepSpec;
use roadseg_dse::dse::sweep::{run, CsvSink};
use std::path::Path;
use std::time::Duration;

const SPEC: &str = "name = \"bench\"\nbase = \"paper_xcku115.toml\"\n[axes]\n\
    conv_units = [4, 8, 16, 32, 64, 128]\nfilters_per_unit = [1, 2, 4, 8, 16]\n\
    pixels_per_cycle = [1, 2, 4, 8]\nclock_mhz = { from = 200, to = 500, step = 50 }\n\
    data_bits = [8, 12, 16]\nweight_bits = [8, 12, 16]\nkernel = [3, 5]\n\
    [constraints]\nmax_latency_ms = 100.0\n";

fn sweep_once(spec: &SweepSpec) -> u64 {
    let mut sink = CsvSink::new(std::io::sink(), spec, "null").expect("sink");
    run(spec, u64::MAX, &mut sink, &|_| {}, None)
        .expect("sweep runs")
        .evaluated
}

fn benches(c: &mut Criterion) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    let spec = SweepSpec::parse(SPEC, "bench.toml", &dir).expect("bench spec parses");
    let n = spec.count() as u64;
    let mut g = c.benchmark_group("sweep");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(8))
        .throughput(Throughput::Elements(n));
    g.bench_function(format!("{n}_points_all_cores"), |b| {
        b.iter(|| sweep_once(&spec))
    });
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    g.bench_function(format!("{n}_points_one_core"), |b| {
        b.iter(|| one.install(|| sweep_once(&spec)))
    });
    g.finish();
}

criterion_group!(sweep, benches);
criterion_main!(sweep);
