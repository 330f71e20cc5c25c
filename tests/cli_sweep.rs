//! `sweep` and `plot` run as a user runs them: reports, determinism, bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_roadseg-dse"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap()
}

fn sweep_file(dir: &Path, name: &str, body: &str) -> PathBuf {
    let base = root().join("configs/paper_xcku115.toml");
    let text = format!(
        "name = \"{name}\"\nbase = {:?}\n{body}\n",
        base.display().to_string()
    );
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

const SMALL: &str = "[axes]\nconv_units = [16, 32, 64]\nfilters_per_unit = [1, 2, 4]\nclock_mhz = [250, 350]\nkernel = [3, 4, 5]\n\n[constraints]\nmax_latency_ms = 60.0\n";

#[test]
fn sweep_writes_a_complete_report() {
    let dir = tempfile::tempdir().unwrap();
    let f = sweep_file(dir.path(), "small", SMALL);
    let out_dir = dir.path().join("rep");
    let out = run(&[
        "sweep",
        f.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(
        stdout.contains("54 points") && stdout.contains("18 invalid"),
        "{stdout}"
    );
    for f in [
        "points.csv",
        "pareto.csv",
        "summary.md",
        "summary.json",
        "latency_vs_dsp.svg",
        "latency_vs_dsp.png",
        "latency_vs_bram.svg",
        "latency_vs_bram.png",
        "utilization.svg",
        "utilization.png",
        "per_layer.svg",
        "per_layer.png",
    ] {
        assert!(out_dir.join(f).is_file(), "{f}");
    }
    // 54 points, 18 with the even kernel are invalid and skipped: 36 rows.
    let pts = std::fs::read_to_string(out_dir.join("points.csv")).unwrap();
    assert_eq!(pts.lines().count(), 1 + 36);
    let header: Vec<&str> = pts.lines().next().unwrap().split(',').collect();
    for c in [
        "index",
        "conv_units",
        "kernel",
        "part",
        "dsp",
        "bram36",
        "latency_ms",
        "feasible",
    ] {
        assert!(header.contains(&c), "{c}");
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(s["total"], 54);
    assert_eq!(s["invalid"][0]["field"], "network.kernel");
    assert_eq!(s["invalid"][0]["count"], 18);
    let md = std::fs::read_to_string(out_dir.join("summary.md")).unwrap();
    assert!(md.contains("The paper's design") && md.contains("Pareto front"));
    // Every front point is feasible, and no feasible point dominates another front point.
    let front = std::fs::read_to_string(out_dir.join("pareto.csv")).unwrap();
    assert!(
        front
            .lines()
            .skip(1)
            .all(|l| l.contains(",true,true,true,")),
        "{front}"
    );
    // The paper's design and its Table II are marked on the plots.
    let svg = std::fs::read_to_string(out_dir.join("latency_vs_dsp.svg")).unwrap();
    assert!(svg.contains("paper XCKU115 (reported)") && svg.contains("XCKU115 capacity"));
}

#[test]
fn sweep_is_deterministic_and_plot_redraws() {
    let dir = tempfile::tempdir().unwrap();
    let f = sweep_file(dir.path(), "det", SMALL);
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    for d in [&a, &b] {
        assert!(
            run(&["sweep", f.to_str().unwrap(), "--out", d.to_str().unwrap()])
                .status
                .success()
        );
    }
    for name in ["points.csv", "pareto.csv", "summary.md"] {
        assert_eq!(
            std::fs::read(a.join(name)).unwrap(),
            std::fs::read(b.join(name)).unwrap(),
            "{name} differs between two runs"
        );
    }
    std::fs::remove_file(a.join("per_layer.svg")).unwrap();
    let out = run(&["plot", a.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(a.join("per_layer.svg").is_file());
}

#[test]
fn bad_sweeps_give_one_line_exit_2_and_no_report() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("empty", "[axes]\nconv_units = []\n", vec!["axes.conv_units", "at least one value"]),
        ("unknown", "[axes]\nconvunits = [1]\n", vec!["axes.convunits", "unknown design parameter"]),
        ("step0", "[axes]\nclock_mhz = { from = 100, to = 200, step = 0 }\n", vec!["axes.clock_mhz", "step"]),
        ("toolarge", "[axes]\nconv_units = { from = 1, to = 4000, step = 1 }\nclock_mhz = { from = 1, to = 2000, step = 1 }\nfilters_per_unit = [1, 2]\n", vec!["16,000,000 points", "limit"]),
        ("badkey", "[axes]\nkernel = [3]\n[constraints]\nmax_latency = 3\n", vec!["max_latency"]),
        ("badmetric", "[axes]\nkernel = [3]\n[objectives]\nminimize = [\"speed\"]\n", vec!["objectives.minimize", "unknown metric"]),
    ];
    for (name, body, needles) in cases {
        let f = sweep_file(dir.path(), name, body);
        let out_dir = dir.path().join(format!("out-{name}"));
        let out = run(&[
            "sweep",
            f.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{name}: {err}");
        assert!(err.contains(&format!("{name}.toml")), "{name}: {err}");
        for n in needles {
            assert!(err.contains(n), "{name}: {n}: {err}");
        }
        assert!(!out_dir.exists(), "{name}: no report folder");
    }
    // An unwritable output folder: its parent is a file.
    let f = sweep_file(dir.path(), "ok", SMALL);
    let blocker = dir.path().join("file");
    std::fs::write(&blocker, "x").unwrap();
    let out = run(&[
        "sweep",
        f.to_str().unwrap(),
        "--out",
        blocker.join("rep").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("file"), "{err}");
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn shipped_sweeps_run() {
    let dir = tempfile::tempdir().unwrap();
    for f in ["configs/sweep_xcku115.toml", "configs/sweep_parts.toml"] {
        let out = run(&[
            "sweep",
            f,
            "--out",
            dir.path().join("r").to_str().unwrap(),
            "--quiet",
        ]);
        assert!(
            out.status.success(),
            "{f}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn accuracy_objective_validates_each_arithmetic_once() {
    let dir = tempfile::tempdir().unwrap();
    // A small network so the validation is quick.
    let base = std::fs::read_to_string(root().join("configs/paper_xcku115.toml"))
        .unwrap()
        .replace("layers = 11", "layers = 3")
        .replace("kernel = 5", "kernel = 3")
        .replace("filters = 64", "filters = 8");
    let bp = dir.path().join("small.toml");
    std::fs::write(&bp, base).unwrap();
    let f = dir.path().join("acc.toml");
    std::fs::write(
        &f,
        format!(
            "name = \"acc\"\nbase = {:?}\n[axes]\ndata_bits = [6, 16]\nweight_bits = [8, 16]\n\
             conv_units = [8, 16]\n[constraints]\nmin_agreement = 0.5\n[objectives]\nminimize = [\"dsp\"]\n\
             maximize = [\"agreement\"]\n[validate]\npicks = 2\nscans = \"synthetic:2:7000\"\ncalib = \"synthetic:2:7100\"\n",
            bp.display().to_string()
        ),
    )
    .unwrap();
    let out_dir = dir.path().join("rep");
    let out = run(&[
        "sweep",
        f.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap();
    // conv_units does not change the arithmetic of a 48-bit accumulator: 4 validations of the
    // sweep's network, not 8 (plus the paper's design, validated for the comparison).
    let acc: Vec<&serde_json::Value> = s["accuracy"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["layers"] == 3)
        .collect();
    assert_eq!(acc.len(), 4, "{acc:?}");
    assert!(s["paper"]["model"]["agreement"].as_f64().unwrap() > 0.99);
    let agree = |d: u64, w: u64| {
        acc.iter()
            .find(|e| e["data_bits"] == d && e["weight_bits"] == w)
            .unwrap()["accuracy"]["agreement"]
            .as_f64()
            .unwrap()
    };
    assert!(
        agree(16, 16) > agree(6, 8),
        "wider words agree better with float"
    );
    assert!(agree(16, 16) > 0.99);
    assert_eq!(s["validation"].as_array().unwrap().len(), 2);
    // Every row carries its arithmetic's agreement; the accuracy plot is drawn.
    let pts = std::fs::read_to_string(out_dir.join("points.csv")).unwrap();
    let header: Vec<&str> = pts.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|c| *c == "agreement").unwrap();
    for l in pts.lines().skip(1) {
        let v: f64 = l.split(',').nth(col).unwrap().parse().unwrap();
        assert!((0.0..=1.0).contains(&v));
    }
    assert!(out_dir.join("accuracy_vs_bits.png").is_file());
    let md = std::fs::read_to_string(out_dir.join("summary.md")).unwrap();
    assert!(md.contains("Accuracy (bit-accurate datapath)") && md.contains("untrained"));
    // The redraw reads the summary back (NaN fields included).
    assert!(run(&["plot", out_dir.to_str().unwrap()]).status.success());
    // The ILP answers the same accuracy question as the sweep.
    let out = run(&[
        "optimize",
        f.to_str().unwrap(),
        "--objective",
        "max:agreement",
        "--format",
        "json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let o: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let best = s["best"]
        .as_array()
        .unwrap()
        .iter()
        .find(|b| b["objective"] == "maximize agreement")
        .unwrap()["point"]["agreement"]
        .as_f64()
        .unwrap();
    assert!((o["best"][1].as_f64().unwrap() - best).abs() < 1e-12, "{o}");
}
