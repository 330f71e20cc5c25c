//! Property: the fast mode (closed form per layer, recurrence per pass) and the exact
//! mode (cycle-stepped FSMs) agree on every count, over random small plans.

use proptest::prelude::*;
use roadseg_dse::arch::Plan;
use roadseg_dse::config::{DesignPoint, Storage};
use roadseg_dse::sim::{self, Mode};

#[derive(Debug, Clone)]
struct Small {
    rows: u32,
    cols: u32,
    kernel: u32,
    input_channels: u32,
    filters: u32,
    classes: u32,
    layers: u32,
    units: u32,
    fpu: u32,
    lanes: u32,
    storage: Storage,
    weights: Storage,
    channels: u32,
    gbps: f64,
    efficiency: f64,
    overlap: bool,
    clock: f64,
}

fn small() -> impl Strategy<Value = Small> {
    (
        (1u32..7, 1u32..14, prop::sample::select(vec![1u32, 3, 5])),
        (1u32..6, 1u32..7, 2u32..4, 2u32..7),
        (1u32..5, 1u32..5, 1u32..5),
        (
            prop::sample::select(vec![
                Storage::Bram,
                Storage::Uram,
                Storage::Lutram,
                Storage::Ddr4,
                Storage::Ddr4,
            ]),
            prop::sample::select(vec![Storage::Bram, Storage::Lutram]),
        ),
        (
            1u32..3,
            0.01f64..40.0,
            0.05f64..1.0,
            any::<bool>(),
            20.0f64..700.0,
        ),
    )
        .prop_map(
            |(
                (rows, cols, kernel),
                (input_channels, filters, classes, layers),
                (units, fpu, lanes),
                (storage, weights),
                (channels, gbps, efficiency, overlap, clock),
            )| Small {
                rows,
                cols,
                kernel,
                input_channels,
                filters,
                classes,
                layers,
                units,
                fpu,
                lanes: lanes.min(cols),
                storage,
                weights,
                channels,
                gbps,
                efficiency,
                overlap,
                clock,
            },
        )
}

fn plan(s: &Small) -> Plan {
    let mut dp = DesignPoint::paper();
    let n = &mut dp.network;
    n.rows = s.rows;
    n.cols = s.cols;
    n.kernel = s.kernel;
    n.input_channels = s.input_channels;
    n.filters = s.filters;
    n.classes = s.classes;
    n.layers = s.layers;
    let a = &mut dp.accelerator;
    a.conv_units = s.units;
    a.filters_per_unit = s.fpu;
    a.pixels_per_cycle = s.lanes;
    a.feature_storage = s.storage;
    a.weight_storage = s.weights;
    a.clock_mhz = s.clock;
    a.ddr4.channels = s.channels;
    a.ddr4.channel_gbps = s.gbps;
    a.ddr4.burst_efficiency = s.efficiency;
    a.ddr4.overlap = s.overlap;
    dp.validate().expect("generated point is valid");
    Plan::new(&dp)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn fast_equals_exact(s in small()) {
        let p = plan(&s);
        let e = sim::simulate(&p, Mode::Exact, true).unwrap();
        let f = sim::simulate(&p, Mode::Fast, true).unwrap();
        let quick = sim::fast(&p).unwrap();
        // Totals, breakdown by phase and stall cause, memory traffic.
        prop_assert_eq!(e.summary, f.summary);
        prop_assert_eq!(quick, e.summary);
        // Every layer (start, end, breakdown, accesses) and every pass.
        prop_assert_eq!(&e.layers, &f.layers);
        prop_assert_eq!(&e.passes, &f.passes);
        // The breakdown accounts for every cycle, the layers tile the timeline.
        prop_assert_eq!(e.summary.breakdown.total(), e.summary.cycles);
        let mut t = 0;
        for l in &e.layers {
            prop_assert_eq!(l.start, t);
            prop_assert_eq!(l.breakdown.total(), l.cycles());
            t = l.end;
        }
        prop_assert_eq!(t, e.summary.cycles);
        prop_assert_eq!(e.passes.len() as u64, p.total_passes());
    }
}

/// The generator reaches every stall cause and the partial-sum path, so the property
/// above compares them all.
#[test]
fn generator_reaches_every_stall_cause() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut r = TestRunner::deterministic();
    let mut hits = [0u32; 6];
    for _ in 0..200 {
        let s = small().new_tree(&mut r).unwrap().current();
        let p = plan(&s);
        let f = sim::fast(&p).unwrap();
        let st = f.breakdown.stalls;
        for (h, v) in hits.iter_mut().zip([
            st.weight_load,
            st.port_conflict,
            st.ddr4_read,
            st.ddr4_write,
            f.accesses.psum_reads,
            f.accesses.ddr4_write_bytes,
        ]) {
            *h += (v > 0) as u32;
        }
    }
    assert!(hits.iter().all(|&h| h >= 10), "{hits:?}");
}
