//! Laws of the resource estimator over random design points.

use proptest::prelude::*;
use roadseg_dse::arch::Plan;
use roadseg_dse::config::{AdderMapping, DesignPoint, Storage};
use roadseg_dse::device::lookup;
use roadseg_dse::estimate::estimate;
use roadseg_dse::resources::Kind;

#[derive(Debug, Clone)]
struct P {
    rows: u32,
    cols: u32,
    layers: u32,
    kernel: u32,
    filters: u32,
    units: u32,
    fpu: u32,
    ppc: u32,
    data: u32,
    weight: u32,
    mapping: AdderMapping,
    feature: Storage,
    part: &'static str,
}

fn arb() -> impl Strategy<Value = P> {
    (
        (1u32..80, 1u32..300, 2u32..12, 0u32..4, 1u32..96),
        (1u32..80, 1u32..8, 1u32..4, 2u32..24, 2u32..24),
        (
            prop::bool::ANY,
            prop::sample::select(vec![
                Storage::Bram,
                Storage::Uram,
                Storage::Lutram,
                Storage::Ddr4,
            ]),
            prop::sample::select(vec!["xcku115", "xcvu9p", "xc7z020", "xczu7ev"]),
        ),
    )
        .prop_map(
            |(
                (rows, cols, layers, k, filters),
                (units, fpu, ppc, data, weight),
                (m, feature, part),
            )| P {
                rows,
                cols,
                layers,
                kernel: 2 * k + 1,
                filters,
                units,
                fpu,
                ppc: ppc.min(cols),
                data,
                weight,
                mapping: if m {
                    AdderMapping::Dsp
                } else {
                    AdderMapping::Fabric
                },
                feature,
                part,
            },
        )
}

fn point(p: &P) -> DesignPoint {
    let mut dp = DesignPoint::paper();
    let n = &mut dp.network;
    n.rows = p.rows;
    n.cols = p.cols;
    n.layers = p.layers;
    n.kernel = p.kernel;
    n.filters = p.filters;
    let a = &mut dp.accelerator;
    a.conv_units = p.units;
    a.filters_per_unit = p.fpu;
    a.pixels_per_cycle = p.ppc;
    a.data_bits = p.data;
    a.weight_bits = p.weight;
    a.accumulator_bits = 64;
    a.adder_mapping = p.mapping;
    a.feature_storage = p.feature;
    dp.target.part = p.part.into();
    dp.validate().expect("generated point is valid");
    dp
}

fn res(dp: &DesignPoint) -> roadseg_dse::resources::Resources {
    estimate(&Plan::new(dp), lookup(&dp.target.part).unwrap()).total
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn more_parallelism_or_kernel_never_lowers_dsp(p in arb(), which in 0usize..4) {
        let base = point(&p);
        let mut q = p.clone();
        match which {
            0 => q.units += 1,
            1 => q.fpu += 1,
            2 => q.ppc = (q.ppc + 1).min(q.cols),
            _ => q.kernel += 2,
        }
        let more = point(&q);
        prop_assert!(res(&more).dsp >= res(&base).dsp);
    }

    #[test]
    fn more_cols_or_wider_data_never_lowers_bram(p in arb(), which in 0usize..2) {
        let base = point(&p);
        let mut q = p.clone();
        match which {
            0 => q.cols += 1 + q.cols / 3,
            _ => q.data = (q.data + 1).min(32),
        }
        let more = point(&q);
        prop_assert!(res(&more).bram36 >= res(&base).bram36);
        prop_assert!(res(&more).uram >= res(&base).uram);
    }

    #[test]
    fn utilization_is_used_over_capacity(p in arb()) {
        let dp = point(&p);
        let ev = roadseg_dse::evaluate::evaluate(&dp, None).unwrap();
        for k in Kind::ALL {
            let cap = ev.fit.capacity.get(k);
            let used = ev.estimate.total.get(k);
            let u = ev.fit.utilization.get(k);
            if cap > 0.0 {
                prop_assert!((u - used / cap).abs() <= 1e-12 * u.abs().max(1.0));
            } else {
                let ok = if used > 0.0 { u.is_infinite() } else { u == 0.0 };
                prop_assert!(ok);
            }
        }
        prop_assert_eq!(ev.fit.fits, ev.fit.violations.is_empty());
    }

    #[test]
    fn bram_tiles_are_half_integers_and_nonnegative(p in arb()) {
        let r = res(&point(&p));
        prop_assert!(r.bram36 >= 0.0 && (r.bram36 * 2.0).fract() == 0.0);
        for k in Kind::ALL {
            let v = r.get(k);
            prop_assert!(v >= 0.0 && v.is_finite());
        }
    }
}
