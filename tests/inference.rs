//! The inference chain end to end: scan → projection → float reference and bit-accurate
//! datapath → post-processing → KITTI metrics, through the library and through the
//! `validate` and `segment` commands; and their bad-input behaviour.

use roadseg_dse::arch::Plan;
use roadseg_dse::config::DesignPoint;
use roadseg_dse::datapath::compare::validate;
use roadseg_dse::datapath::validate::{self as v, ScanSource};
use roadseg_dse::datapath::{fast, reference, Method};
use roadseg_dse::nn::{Network, Weights};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const SMALL: &str = r#"
name = "small"
[network]
rows = 32
cols = 64
input_channels = 16
layers = 3
kernel = 3
filters = 8
classes = 2
[accelerator]
conv_units = 8
filters_per_unit = 2
clock_mhz = 200.0
data_bits = 12
weight_bits = 12
accumulator_bits = 30
rounding = "half_even"
overflow = "saturate"
[target]
part = "xcku115"
"#;

fn small_point(dir: &Path) -> PathBuf {
    let p = dir.join("small.toml");
    std::fs::write(&p, SMALL).unwrap();
    p
}

fn kitti_dir() -> Option<PathBuf> {
    let d = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/kitti"));
    d.join("000000.bin").is_file().then_some(d)
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_roadseg-dse"))
        .args(args)
        .output()
        .unwrap()
}

fn assert_bad_input(o: &Output, needles: &[&str]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
}

#[test]
fn whole_chain_on_a_small_design_point() {
    let dp = DesignPoint::parse(SMALL, "small.toml").unwrap();
    let plan = Plan::new(&dp);
    let w = Weights::he(&Network::from_plan(&plan), 3);
    let calib = v::load_scans(&ScanSource::Synthetic {
        count: 1,
        seed: 1000,
    })
    .unwrap();
    let scans = v::load_scans(&ScanSource::Synthetic { count: 1, seed: 5 }).unwrap();
    let model = v::Model::new(&plan, &w, &calib, None, Method::MaxAbs).unwrap();
    // On a real projection, the fast datapath is the scalar reference bit for bit.
    let (_, x) = model.input(&scans[0]);
    let (qx, _) = model.qnet.quantize_input(&plan, &x);
    let want = reference::run(&plan, &model.qnet, &qx, true);
    let got = fast::run(&plan, &model.qnet, &qx, true);
    assert_eq!(got.layers, want.layers);
    assert_eq!(got.stats, want.stats);
    // And the comparison with the float reference, down to the BEV metrics.
    let r = validate(&model, &scans).unwrap();
    assert_eq!(r.cells, 32 * 64);
    assert!(r.agreement > 0.95, "12-bit agreement {}", r.agreement);
    assert!(
        r.layers.iter().all(|l| l.sqnr_db.is_none_or(|s| s > 30.0)),
        "{:?}",
        r.layers
    );
    let m = r.metrics.expect("synthetic scans have ground truth");
    assert_eq!(m.scans, 1);
    assert!((0.0..=1.0).contains(&m.float.max_f) && (0.0..=1.0).contains(&m.fixed.ap));
    let seg = v::segment(&model, &scans[0]).unwrap();
    assert_eq!(seg.scores.dim(), (32, 64));
}

#[test]
fn paper_network_16_bit_agrees_on_a_real_kitti_scan() {
    let Some(dir) = kitti_dir() else {
        eprintln!("skipped: no KITTI scans at ../shared/data/kitti");
        return;
    };
    let plan = Plan::new(&DesignPoint::paper());
    let w = Weights::he(&Network::from_plan(&plan), 1);
    let calib = v::load_scans(&ScanSource::Synthetic {
        count: 2,
        seed: 1000,
    })
    .unwrap();
    let model = v::Model::new(&plan, &w, &calib, None, Method::MaxAbs).unwrap();
    let scan = v::read_scan(&dir.join("000000.bin")).unwrap();
    let r = validate(&model, &[scan]).unwrap();
    assert!(r.agreement >= 0.999, "16-bit agreement {}", r.agreement);
}

#[test]
fn validate_json_has_the_design_keys_and_quant_round_trips() {
    let d = tempfile::tempdir().unwrap();
    let toml = small_point(d.path());
    let q = d.path().join("q.json");
    let args = |extra: &[&str]| {
        let mut a = vec![
            "validate",
            toml.to_str().unwrap(),
            "--scans",
            "synthetic:1:7",
            "--calib",
            "synthetic:1:1000",
            "--format",
            "json",
        ];
        a.extend_from_slice(extra);
        a.iter().map(|s| s.to_string()).collect::<Vec<_>>()
    };
    let a1 = args(&["--save-quant", q.to_str().unwrap()]);
    let o = run(&a1.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for k in [
        "agreement",
        "max_abs_error",
        "sqnr_db",
        "max_f",
        "ap",
        "resources",
        "timing",
        "per_layer",
    ] {
        assert!(j.get(k).is_some(), "missing {k}");
    }
    assert!(j["max_f"]["float"].is_number() && j["ap"]["fixed"].is_number());
    assert_eq!(j["weights"]["trained"], false);
    assert!(j["note"].as_str().unwrap().contains("MaxF"));
    // One figure for the score layer (the last of the per-layer list), finite here.
    let per_layer = j["sqnr_db_per_layer"].as_array().unwrap();
    assert_eq!(per_layer.len(), 3);
    assert!(j["sqnr_db"].as_f64().unwrap() > 0.0);
    assert_eq!(j["sqnr_db"], per_layer[2]);
    // The stored formats give the same result without calibrating again.
    let a2 = args(&["--quant", q.to_str().unwrap()]);
    let o2 = run(&a2.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(
        o2.status.success(),
        "{}",
        String::from_utf8_lossy(&o2.stderr)
    );
    let j2: serde_json::Value = serde_json::from_slice(&o2.stdout).unwrap();
    assert_eq!(j["agreement"], j2["agreement"]);
    assert_eq!(j["per_layer"], j2["per_layer"]);
    // The table says the weights are untrained and MaxF means nothing.
    let a3: Vec<String> = args(&[])
        .into_iter()
        .filter(|s| s != "--format" && s != "json")
        .collect();
    let o3 = run(&a3.iter().map(String::as_str).collect::<Vec<_>>());
    let t = String::from_utf8_lossy(&o3.stdout);
    assert!(
        t.contains("untrained") && t.contains("MaxF and AP mean nothing"),
        "{t}"
    );
}

#[test]
fn segment_writes_pictures() {
    let d = tempfile::tempdir().unwrap();
    let toml = small_point(d.path());
    let scans = d.path().join("scans");
    let o = run(&[
        "scans",
        "generate",
        "--count",
        "1",
        "--seed",
        "3",
        "--out",
        scans.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = d.path().join("seg");
    let o = run(&[
        "segment",
        scans.join("000000.bin").to_str().unwrap(),
        "--design",
        toml.to_str().unwrap(),
        "--calib",
        "synthetic:1:1000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "bev_road.png",
        "bev_points.png",
        "road_scores.png",
        "range_road.png",
        "segment.json",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    assert!(String::from_utf8_lossy(&o.stdout).contains("untrained"));
    // A second run refuses the non-empty folder without --force.
    let o = run(&[
        "segment",
        scans.join("000000.bin").to_str().unwrap(),
        "--design",
        toml.to_str().unwrap(),
        "--calib",
        "synthetic:1:1000",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_bad_input(&o, &["--force"]);
}

fn validate_with_weights(toml: &Path, w: &Path) -> Output {
    run(&[
        "validate",
        toml.to_str().unwrap(),
        "--scans",
        "synthetic:1",
        "--calib",
        "synthetic:1:1000",
        "--weights",
        w.to_str().unwrap(),
    ])
}

#[test]
fn bad_weights_are_one_clear_line() {
    let d = tempfile::tempdir().unwrap();
    let toml = small_point(d.path());
    let dp = DesignPoint::parse(SMALL, "small.toml").unwrap();
    let net = Network::from_plan(&Plan::new(&dp));
    // Wrong shape: weights of a network with 5 filters.
    let mut other = dp.clone();
    other.network.filters = 5;
    let wrong = d.path().join("wrong.npz");
    Weights::he(&Network::from_plan(&Plan::new(&other)), 1)
        .save(&wrong)
        .unwrap();
    assert_bad_input(
        &validate_with_weights(&toml, &wrong),
        &[
            "wrong.npz",
            "conv1.weight",
            "[5, 16, 3, 3]",
            "[8, 16, 3, 3]",
        ],
    );
    // A missing array: only the first layer.
    let mut w = Weights::he(&net, 1);
    w.layers.truncate(1);
    let missing = d.path().join("missing.npz");
    w.save(&missing).unwrap();
    assert_bad_input(
        &validate_with_weights(&toml, &missing),
        &["missing.npz", "conv2.weight", "missing array"],
    );
    // Not an .npz at all.
    let junk = d.path().join("junk.npz");
    std::fs::write(&junk, "this is not a zip archive").unwrap();
    assert_bad_input(
        &validate_with_weights(&toml, &junk),
        &["junk.npz", "not a NumPy .npz"],
    );
}

#[test]
fn scan_folder_without_scans_is_one_clear_line() {
    let d = tempfile::tempdir().unwrap();
    let toml = small_point(d.path());
    let empty = d.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    std::fs::write(empty.join("notes.txt"), "no scans here").unwrap();
    let o = run(&[
        "validate",
        toml.to_str().unwrap(),
        "--scans",
        empty.to_str().unwrap(),
        "--calib",
        "synthetic:1:1000",
    ]);
    assert_bad_input(&o, &["empty", "no .bin scans"]);
    let o = run(&["validate", toml.to_str().unwrap(), "--scans", "synthetic:0"]);
    assert_bad_input(&o, &["--scans", "synthetic:N"]);
    let o = run(&[
        "validate",
        toml.to_str().unwrap(),
        "--calib-method",
        "median",
    ]);
    assert_bad_input(&o, &["--calib-method", "max-abs"]);
    // A file where a folder of scans is expected (say, a calibration file for --calib).
    let o = run(&[
        "validate",
        toml.to_str().unwrap(),
        "--calib",
        empty.join("notes.txt").to_str().unwrap(),
    ]);
    assert_bad_input(&o, &["notes.txt", "not a folder"]);
}
