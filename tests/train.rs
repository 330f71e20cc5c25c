//! `roadseg-dse train` as a user runs it: a small network learns the road on synthetic
//! scans and segments held-out scans (other seeds) well through `validate`; a run is the
//! same whatever the thread count and whether or not it was stopped and resumed; bad
//! input (a checkpoint of another design, scans without labels, no scans) is one line,
//! exit 2.

use roadseg_dse::arch::Plan;
use roadseg_dse::config::DesignPoint;
use roadseg_dse::nn::{Network, Weights};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A design point with a small network: `layers` × `filters`, 5 × 5 kernels, on a
/// `cols`-column window (0.4° columns, centred forward).
fn point(dir: &Path, name: &str, layers: u32, filters: u32, cols: u32) -> PathBuf {
    let text = format!(
        r#"
name = "{name}"
[network]
rows = 64
cols = {cols}
input_channels = 16
layers = {layers}
kernel = 5
filters = {filters}
classes = 2
[accelerator]
conv_units = 16
filters_per_unit = 2
clock_mhz = 200.0
data_bits = 16
weight_bits = 16
accumulator_bits = 48
rounding = "half_up"
overflow = "saturate"
[target]
part = "xcku115"
"#
    );
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

fn run_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_roadseg-dse"));
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

fn run(args: &[&str]) -> Output {
    run_env(args, &[])
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout: {}\nstderr: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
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

fn load(toml: &Path, w: &Path) -> Weights {
    let dp = DesignPoint::load(toml).unwrap();
    Weights::load(w, &Network::from_plan(&Plan::new(&dp))).unwrap()
}

/// Trains 4 layers × 8 filters on 40 synthetic scans (60 epochs of 10 steps) and checks the float network on 8
/// held-out scans (seeds 5000…, the training scans are 100000…) through `validate`.
#[test]
fn small_network_learns_the_road() {
    let d = tempfile::tempdir().unwrap();
    let toml = point(d.path(), "small_4x8", 4, 8, 256);
    let w = d.path().join("w.npz");
    let out = ok(&run(&[
        "train",
        toml.to_str().unwrap(),
        "--scans",
        "synthetic:40",
        "--epochs",
        "60",
        "--warmup",
        "10",
        "--lr",
        "3e-3",
        "--val",
        "none",
        "--out",
        w.to_str().unwrap(),
    ]));
    assert!(out.contains("epoch 60/60"), "{out}");
    let v = ok(&run(&[
        "validate",
        toml.to_str().unwrap(),
        "--weights",
        w.to_str().unwrap(),
        "--scans",
        "synthetic:8:5000",
        "--format",
        "json",
    ]));
    let j: serde_json::Value = serde_json::from_str(&v).unwrap();
    assert_eq!(j["weights"]["trained"], true, "{v}");
    let f = j["max_f"]["float"].as_f64().unwrap();
    let q = j["max_f"]["fixed"].as_f64().unwrap();
    assert!(f >= 0.85, "held-out BEV MaxF {f}");
    assert!((f - q).abs() < 0.01, "16-bit fixed {q} vs float {f}");
    // The checkpoint and the training curve are beside the weights.
    assert!(d.path().join("w.ckpt.npz").is_file());
    let log = std::fs::read_to_string(d.path().join("w.log.csv")).unwrap();
    assert_eq!(log.lines().count(), 61, "{log}");
}

/// Same seed → same weights with 1 or 2 threads, and a run stopped after one epoch and
/// resumed to two ends where the uninterrupted run does.
#[test]
fn deterministic_and_resumable() {
    let d = tempfile::tempdir().unwrap();
    let toml = point(d.path(), "tiny", 2, 4, 64);
    let t = toml.to_str().unwrap();
    let p = |n: &str| d.path().join(n).to_str().unwrap().to_string();
    let base = [
        "train",
        t,
        "--scans",
        "synthetic:3:77",
        "--val",
        "none",
        "--batch",
        "2",
    ];
    let two = |out: &str, threads: &str| {
        let mut a = base.to_vec();
        a.extend(["--epochs", "2", "--out", out]);
        ok(&run_env(&a, &[("RAYON_NUM_THREADS", threads)]));
    };
    two(&p("a.npz"), "1");
    two(&p("b.npz"), "2");
    let wa = load(&toml, Path::new(&p("a.npz")));
    assert_eq!(wa.layers, load(&toml, Path::new(&p("b.npz"))).layers);
    assert!(wa.normalization.is_some());
    let mut a = base.to_vec();
    let c = p("c.npz");
    a.extend(["--epochs", "1", "--out", &c]);
    ok(&run(&a));
    let ck = p("c.ckpt.npz");
    let out = ok(&run(&[
        "train", t, "--resume", &ck, "--epochs", "2", "--val", "none", "--out", &c,
    ]));
    assert!(out.contains("resuming after epoch 1"), "{out}");
    assert_eq!(load(&toml, Path::new(&c)).layers, wa.layers);
    // The resumed run's curve has both epochs.
    let log = std::fs::read_to_string(d.path().join("c.log.csv")).unwrap();
    assert_eq!(log.lines().count(), 3, "{log}");
}

#[test]
fn bad_input_is_one_clear_line() {
    let d = tempfile::tempdir().unwrap();
    let tiny = point(d.path(), "tiny", 2, 4, 64);
    let other = point(d.path(), "other", 3, 4, 64);
    let t = tiny.to_str().unwrap();
    let w = d.path().join("w.npz");
    let ws = w.to_str().unwrap();
    ok(&run(&[
        "train",
        t,
        "--scans",
        "synthetic:1",
        "--epochs",
        "1",
        "--val",
        "none",
        "--out",
        ws,
    ]));
    let ck = d.path().join("w.ckpt.npz");
    let cks = ck.to_str().unwrap();
    // A checkpoint of another design point.
    assert_bad_input(
        &run(&[
            "train",
            other.to_str().unwrap(),
            "--resume",
            cks,
            "--out",
            ws,
        ]),
        &["w.ckpt.npz"],
    );
    // Options of a resumed run come from its checkpoint.
    assert_bad_input(
        &run(&["train", t, "--resume", cks, "--lr", "0.1", "--out", ws]),
        &["--lr", "--resume"],
    );
    // Plain weights are not a checkpoint.
    assert_bad_input(
        &run(&["train", t, "--resume", ws, "--out", ws]),
        &["w.npz", "not a training checkpoint"],
    );
    // A folder of scans without labels, and an empty folder.
    let scans = d.path().join("scans");
    std::fs::create_dir(&scans).unwrap();
    assert_bad_input(
        &run(&["train", t, "--scans", scans.to_str().unwrap(), "--out", ws]),
        &["scans", "no .bin scans"],
    );
    ok(&run(&[
        "scans",
        "generate",
        "--count",
        "1",
        "--out",
        scans.to_str().unwrap(),
        "--force",
    ]));
    std::fs::remove_file(scans.join("000000.label")).unwrap();
    assert_bad_input(
        &run(&["train", t, "--scans", scans.to_str().unwrap(), "--out", ws]),
        &["000000.bin", "000000.label"],
    );
    assert_bad_input(
        &run(&["train", t, "--scans", "synthetic:0", "--out", ws]),
        &["--scans", "synthetic:0"],
    );
}

/// A folder of labelled KITTI-format scans (as `scans generate` writes them) trains too.
#[test]
fn trains_on_a_folder_of_labelled_scans() {
    let d = tempfile::tempdir().unwrap();
    let toml = point(d.path(), "tiny", 2, 4, 64);
    let scans = d.path().join("scans");
    ok(&run(&[
        "scans",
        "generate",
        "--count",
        "2",
        "--seed",
        "9",
        "--out",
        scans.to_str().unwrap(),
    ]));
    let w = d.path().join("w.npz");
    let out = ok(&run(&[
        "train",
        toml.to_str().unwrap(),
        "--scans",
        scans.to_str().unwrap(),
        "--val",
        scans.to_str().unwrap(),
        "--epochs",
        "1",
        "--out",
        w.to_str().unwrap(),
    ]));
    assert!(
        out.contains("2 training scan(s)") && out.contains("held-out"),
        "{out}"
    );
    assert!(load(&toml, &w).normalization.is_some());
}

/// `validate` and `segment` use the shipped weights for the paper's network and say so;
/// a design whose network has other shapes gets untrained weights, labelled untrained.
#[test]
fn shipped_weights_are_the_default_for_the_paper_network() {
    let root = env!("CARGO_MANIFEST_DIR");
    let paper = format!("{root}/configs/paper_xcku115.toml");
    let v = ok(&run(&[
        "validate",
        &paper,
        "--scans",
        "synthetic:1:5000",
        "--format",
        "json",
    ]));
    let j: serde_json::Value = serde_json::from_str(&v).unwrap();
    assert_eq!(j["weights"]["trained"], true, "{v}");
    let label = j["weights"]["label"].as_str().unwrap();
    assert!(
        label.contains("shipped") && label.contains("paper_xcku115.npz"),
        "{label}"
    );
    assert!(j["note"].is_null(), "{v}");
    let d = tempfile::tempdir().unwrap();
    let other = point(d.path(), "other", 3, 8, 256);
    let t = ok(&run(&[
        "validate",
        other.to_str().unwrap(),
        "--scans",
        "synthetic:1:5000",
    ]));
    assert!(t.contains("untrained") && !t.contains("shipped"), "{t}");
    let kitti = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/kitti"));
    if kitti.join("000000.bin").is_file() {
        let out = d.path().join("seg");
        let s = ok(&run(&[
            "segment",
            kitti.join("000000.bin").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]));
        assert!(s.contains("shipped") && !s.contains("untrained"), "{s}");
        assert!(out.join("bev_road.png").is_file());
    }
}
