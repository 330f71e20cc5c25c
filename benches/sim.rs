//! Speed of the sweep's inner loop (Plan::new + estimate + fast simulator per design
//! point) and of the exact simulator on the paper's point (about 5.9 M cycles).

use criterion::measurement::{Measurement, ValueFormatter, WallTime};
use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use roadseg_dse::arch::Plan;
use roadseg_dse::config::{DesignPoint, Storage};
use roadseg_dse::device::lookup;
use roadseg_dse::estimate::estimate;
use roadseg_dse::sim::{self, Mode};
use std::hint::black_box;
use std::time::Duration;

/// CPU time of the benchmark thread (Linux `/proc/thread-self/schedstat`, ns on CPU):
/// "per core" throughput on a machine shared with other jobs, where wall time counts the
/// time the scheduler gives to others. Falls back to 0 where the file is missing.
struct CpuTime;

fn thread_cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}

impl Measurement for CpuTime {
    type Intermediate = u64;
    type Value = Duration;
    fn start(&self) -> u64 {
        thread_cpu_ns()
    }
    fn end(&self, i: u64) -> Duration {
        Duration::from_nanos(thread_cpu_ns().saturating_sub(i))
    }
    fn add(&self, a: &Duration, b: &Duration) -> Duration {
        *a + *b
    }
    fn zero(&self) -> Duration {
        Duration::ZERO
    }
    fn to_f64(&self, v: &Duration) -> f64 {
        v.as_nanos() as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        WallTime.formatter()
    }
}

/// A spread of design points like a sweep's: units, filters per unit, lanes, storage.
fn points() -> Vec<DesignPoint> {
    let mut v = Vec::new();
    for units in [16, 32, 64] {
        for fpu in [1, 2, 4] {
            for lanes in [1, 2] {
                for storage in [Storage::Bram, Storage::Ddr4] {
                    let mut dp = DesignPoint::paper();
                    dp.accelerator.conv_units = units;
                    dp.accelerator.filters_per_unit = fpu;
                    dp.accelerator.pixels_per_cycle = lanes;
                    dp.accelerator.feature_storage = storage;
                    v.push(dp);
                }
            }
        }
    }
    v
}

fn sweep_point<M: Measurement>(c: &mut Criterion<M>) {
    let part = lookup("xcku115").unwrap();
    let pts = points();
    let mut g = c.benchmark_group(if std::any::type_name::<M>().contains("CpuTime") {
        "per_design_point_cpu_time"
    } else {
        "per_design_point_wall_time"
    });
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    g.throughput(Throughput::Elements(pts.len() as u64));
    g.bench_function("plan_estimate_fast", |b| {
        b.iter(|| {
            for dp in &pts {
                let plan = Plan::new(black_box(dp));
                let e = estimate(&plan, part);
                let s = sim::fast(&plan).unwrap();
                black_box((e.total, s.cycles));
            }
        })
    });
    g.bench_function("plan_new", |b| {
        b.iter(|| {
            for dp in &pts {
                black_box(Plan::new(black_box(dp)));
            }
        })
    });
    let plans: Vec<Plan> = pts.iter().map(Plan::new).collect();
    g.bench_function("estimate", |b| {
        b.iter(|| {
            for p in &plans {
                black_box(estimate(black_box(p), part).total);
            }
        })
    });
    g.bench_function("fast_sim", |b| {
        b.iter(|| {
            for p in &plans {
                black_box(sim::fast(black_box(p)).unwrap().cycles);
            }
        })
    });
    g.finish();
}

fn exact_paper<M: Measurement>(c: &mut Criterion<M>) {
    let plan = Plan::new(&DesignPoint::paper());
    let mut g = c.benchmark_group(if std::any::type_name::<M>().contains("CpuTime") {
        "exact_cpu_time"
    } else {
        "exact_wall_time"
    });
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    g.bench_function("paper_point", |b| {
        b.iter_batched(
            || (),
            |_| {
                black_box(
                    sim::simulate(&plan, Mode::Exact, false)
                        .unwrap()
                        .summary
                        .cycles,
                )
            },
            BatchSize::SmallInput,
        )
    });
    g.finish();
}

criterion_group!(wall, sweep_point, exact_paper);
criterion_group! {
    name = cpu;
    config = Criterion::default().with_measurement(CpuTime);
    targets = sweep_point, exact_paper
}
criterion_main!(wall, cpu);
