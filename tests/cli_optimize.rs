//! `optimize` against `sweep` on the same space, and its infeasible report.

use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_roadseg-dse"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap()
}

fn write_sweep(dir: &std::path::Path, name: &str, body: &str) -> PathBuf {
    let base = root().join("configs/paper_xcku115.toml");
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(
        &p,
        format!(
            "name = \"{name}\"\nbase = {:?}\n{body}",
            base.display().to_string()
        ),
    )
    .unwrap();
    p
}

#[test]
fn optimum_equals_the_sweep_best_for_each_objective() {
    let dir = tempfile::tempdir().unwrap();
    let f = write_sweep(
        dir.path(),
        "opt",
        "[axes]\nconv_units = [8, 16, 32, 64]\nfilters_per_unit = [1, 2, 4]\nclock_mhz = [250, 350, 500]\n\
         data_bits = [8, 16]\npart = [\"xcku040\", \"xcku115\", \"xcvu9p\"]\n[budget_pct]\ndsp = 80.0\n\
         [constraints]\nmax_latency_ms = 50.0\n[objectives]\nminimize = [\"latency_ms\", \"dsp\", \"bram36\", \"lut\"]\n",
    );
    let out_dir = dir.path().join("rep");
    assert!(run(&[
        "sweep",
        f.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap()
    ])
    .status
    .success());
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap();
    for (i, m) in ["latency_ms", "dsp", "bram36", "lut"].iter().enumerate() {
        let out = run(&[
            "optimize",
            f.to_str().unwrap(),
            "--objective",
            m,
            "--format",
            "json",
        ]);
        assert!(
            out.status.success(),
            "{m}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let o: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let ilp = o["best"][1].as_f64().unwrap();
        let best = &s["best"][i]["point"];
        let sweep = if *m == "latency_ms" {
            best["latency_ms"].as_f64().unwrap()
        } else {
            best["resources"][m].as_f64().unwrap()
        };
        assert!(
            (ilp - sweep).abs() <= 1e-9 * sweep.abs().max(1.0),
            "{m}: optimize {ilp} vs sweep {sweep}"
        );
        assert!(o["solve_seconds"].as_f64().unwrap() >= 0.0);
        assert!(o["placement"]["memories"].is_array(), "{m}: placement");
    }
}

#[test]
fn infeasible_space_exits_1_and_names_the_budget() {
    let dir = tempfile::tempdir().unwrap();
    let f = write_sweep(
        dir.path(),
        "inf",
        "[axes]\nconv_units = [32, 64]\npart = [\"xc7z020\"]\n",
    );
    let out = run(&["optimize", f.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let s = String::from_utf8(out.stdout).unwrap();
    assert!(
        s.contains("no feasible design") && s.contains("binds: budget_pct.dsp"),
        "{s}"
    );
    let out = run(&["optimize", f.to_str().unwrap(), "--objective", "speed"]);
    assert_eq!(out.status.code(), Some(2));
}
