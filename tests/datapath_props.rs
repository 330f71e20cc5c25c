//! The fast datapath is bit-identical to the scalar reference: random small plans and
//! words (extremes included), every rounding and overflow mode, small accumulators, on
//! every engine the fast path has.

use proptest::prelude::*;
use roadseg_dse::arch::Plan;
use roadseg_dse::config::{DesignPoint, Overflow, Rounding};
use roadseg_dse::datapath::{fast, reference, QLayer, QNetwork, QTensor};

/// SplitMix64 for filling tensors from one proptest-chosen seed.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// A `bits`-bit word: often an extreme (−2^(b−1), 2^(b−1)−1, 0, ±1), else uniform.
    fn word(&mut self, bits: u32, extreme_pct: u64) -> i64 {
        let lo = -(1i64 << (bits - 1));
        let hi = (1i64 << (bits - 1)) - 1;
        if self.next() % 100 < extreme_pct {
            return [lo, hi, 0, 1, -1, lo + 1][(self.next() % 6) as usize];
        }
        lo + (self.next() % (1u64 << bits)) as i64
    }
}

#[derive(Debug, Clone)]
struct Case {
    rows: u32,
    cols: u32,
    cin: u32,
    layers: u32,
    kernel: u32,
    filters: u32,
    classes: u32,
    units: u32,
    fpu: u32,
    data_bits: u32,
    weight_bits: u32,
    acc_extra: u32,
    rounding: Rounding,
    overflow: Overflow,
    extreme_pct: u64,
    seed: u64,
}

fn case() -> impl Strategy<Value = Case> {
    (
        (
            1u32..6,
            1u32..21,
            1u32..6,
            2u32..4,
            prop_oneof![Just(1u32), Just(3), Just(5)],
            1u32..6,
            2u32..4,
        ),
        (1u32..5, 1u32..4, 2u32..25, 2u32..25, 0u32..10),
        (
            prop_oneof![
                Just(Rounding::Truncate),
                Just(Rounding::HalfUp),
                Just(Rounding::HalfEven)
            ],
            prop_oneof![Just(Overflow::Wrap), Just(Overflow::Saturate)],
            prop_oneof![Just(0u64), Just(30), Just(90)],
            any::<u64>(),
        ),
    )
        .prop_map(
            |(
                (rows, cols, cin, layers, kernel, filters, classes),
                (units, fpu, db, wb, acc_extra),
                (rounding, overflow, extreme_pct, seed),
            )| Case {
                rows,
                cols,
                cin,
                layers,
                kernel,
                filters,
                classes,
                units,
                fpu,
                data_bits: db,
                weight_bits: wb,
                acc_extra,
                rounding,
                overflow,
                extreme_pct,
                seed,
            },
        )
}

fn build(c: &Case) -> (Plan, QNetwork, QTensor) {
    let mut dp = DesignPoint::paper();
    let n = &mut dp.network;
    n.rows = c.rows;
    n.cols = c.cols;
    n.input_channels = c.cin;
    n.layers = c.layers;
    n.kernel = c.kernel;
    n.filters = c.filters;
    n.classes = c.classes;
    let a = &mut dp.accelerator;
    a.conv_units = c.units;
    a.filters_per_unit = c.fpu;
    a.data_bits = c.data_bits;
    a.weight_bits = c.weight_bits;
    a.accumulator_bits = (c.data_bits + c.weight_bits + c.acc_extra).min(64);
    a.rounding = c.rounding;
    a.overflow = c.overflow;
    let plan = Plan::new(&dp);
    let mut rng = Rng(c.seed);
    let k = c.kernel as usize;
    let bias_bits = c.data_bits + c.weight_bits;
    let mut frac = (rng.next() % 8) as i32;
    let input_frac = frac;
    let layers = plan
        .layers
        .iter()
        .map(|l| {
            let (ci, co) = (l.in_channels as usize, l.out_channels as usize);
            let weights = (0..co * ci * k * k)
                .map(|_| rng.word(c.weight_bits, c.extreme_pct))
                .collect();
            let bias = (0..co)
                .map(|_| rng.word(bias_bits, c.extreme_pct))
                .collect();
            let input_frac = frac;
            let weight_frac = (rng.next() % 12) as i32 - 2;
            // Shifts from −3 to well past the product width.
            let output_frac = input_frac + weight_frac
                - ((rng.next() % (c.data_bits as u64 + c.weight_bits as u64 + 6)) as i32 - 3);
            frac = output_frac;
            QLayer {
                in_channels: ci,
                out_channels: co,
                relu: l.relu,
                weights,
                bias,
                input_frac,
                weight_frac,
                output_frac,
            }
        })
        .collect();
    let q = QNetwork {
        kernel: k,
        input_frac,
        layers,
    };
    let (h, w, ch) = (c.rows as usize, c.cols as usize, c.cin as usize);
    let data = (0..h * w * ch)
        .map(|_| rng.word(c.data_bits, c.extreme_pct) as i32)
        .collect();
    let x = QTensor {
        h,
        w,
        c: ch,
        frac: input_frac,
        data,
    };
    (plan, q, x)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn fast_equals_reference(c in case()) {
        let (plan, q, x) = build(&c);
        let want = reference::run(&plan, &q, &x, true);
        for engine in [fast::Engine::Auto, fast::Engine::Amx, fast::Engine::F64, fast::Engine::I64, fast::Engine::TreeOrder] {
            let (got, methods) = fast::run_with(&plan, &q, &x, true, engine);
            prop_assert_eq!(&got.layers, &want.layers, "engine {:?} methods {:?}", engine, methods);
            prop_assert_eq!(&got.stats, &want.stats, "engine {:?}", engine);
        }
    }
}

/// Wrap-around in a capped tree: the order-free path must still match the tree order.
#[test]
fn wrap_with_capped_trees_matches_reference() {
    for seed in 0..20 {
        let c = Case {
            rows: 3,
            cols: 7,
            cin: 5,
            layers: 2,
            kernel: 3,
            filters: 4,
            classes: 2,
            units: 2,
            fpu: 2,
            data_bits: 8,
            weight_bits: 8,
            acc_extra: 0,
            rounding: Rounding::HalfEven,
            overflow: Overflow::Wrap,
            extreme_pct: 90,
            seed,
        };
        let (plan, q, x) = build(&c);
        assert!(!plan.engine.unit_tree.is_exact());
        let want = reference::run(&plan, &q, &x, true);
        let (got, methods) = fast::run_with(&plan, &q, &x, true, fast::Engine::Auto);
        assert_ne!(methods[0], fast::Method::TreeOrder);
        assert_eq!(got.layers, want.layers, "seed {seed}");
    }
}

/// Saturation inside a capped tree: the fast path must fall back to the tree order.
#[test]
fn saturate_with_capped_trees_takes_tree_order() {
    let c = Case {
        rows: 3,
        cols: 7,
        cin: 5,
        layers: 2,
        kernel: 3,
        filters: 4,
        classes: 2,
        units: 4,
        fpu: 2,
        data_bits: 8,
        weight_bits: 8,
        acc_extra: 0,
        rounding: Rounding::HalfUp,
        overflow: Overflow::Saturate,
        extreme_pct: 100,
        seed: 5,
    };
    let (plan, q, x) = build(&c);
    let want = reference::run(&plan, &q, &x, true);
    let (got, methods) = fast::run_with(&plan, &q, &x, true, fast::Engine::Auto);
    assert_eq!(methods[0], fast::Method::TreeOrder);
    assert_eq!(got.layers, want.layers);
}
