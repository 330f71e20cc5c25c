//! `roadseg-dse simulate` as a user runs it: reports, JSON keys, the trace, bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_roadseg-dse");

fn paper_toml() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/paper_xcku115.toml"
    ))
    .unwrap()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn json(args: &[&str]) -> serde_json::Value {
    let o = run(args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// Exit 2, one line on stderr that contains `needle`, no panic.
fn bad(args: &[&str], needle: &str) {
    let o = run(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains(needle), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn paper_json_has_the_design_keys_and_modes_agree() {
    let cfg = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/paper_xcku115.toml");
    let e = json(&["simulate", cfg, "--mode", "exact", "--format", "json"]);
    let f = json(&["simulate", cfg, "--format", "json"]);
    assert_eq!(e["mode"], "exact");
    assert_eq!(f["mode"], "fast");
    for k in ["cycles", "latency_ms", "fps", "clock_mhz", "dsp_efficiency"] {
        assert!(e["timing"][k].is_number(), "timing.{k}");
        assert_eq!(e["timing"][k], f["timing"][k], "timing.{k}");
    }
    let ms = e["timing"]["latency_ms"].as_f64().unwrap();
    assert!((ms / 16.9 - 1.0).abs() < 0.05, "{ms}");
    let layers = e["per_layer"].as_array().unwrap();
    assert_eq!(layers.len(), 11);
    let passes: u64 = layers.iter().map(|l| l["passes"].as_u64().unwrap()).sum();
    assert_eq!(passes, 321);
    let cycles: u64 = layers.iter().map(|l| l["cycles"].as_u64().unwrap()).sum();
    assert_eq!(cycles, e["timing"]["cycles"].as_u64().unwrap());
    assert_eq!(e["per_layer"], f["per_layer"]);
    assert_eq!(e["stalls"], f["stalls"]);
    assert_eq!(e["clock"]["feasible"], true);
    assert_eq!(e["ops_per_mac"], 2);
    let mean = e["cycles_per_pass"]["mean"].as_f64().unwrap();
    assert!((mean / 18000.0 - 1.0).abs() < 0.05, "{mean}");
}

#[test]
fn trace_has_one_row_per_pass() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(dir.path(), "p.toml", &paper_toml());
    let tr = dir.path().join("trace.csv");
    let o = run(&[
        "simulate",
        cfg.to_str().unwrap(),
        "--mode",
        "exact",
        "--trace",
        tr.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let text = std::fs::read_to_string(&tr).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&head[..2], ["layer", "pass"]);
    assert!(
        head.contains(&"stall_weight_load_cycles") && head.contains(&"stall_ddr4_write_cycles")
    );
    let rows: Vec<Vec<u64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 321);
    // Passes follow one another; each lasts end − start.
    for w in rows.windows(2) {
        assert!(w[1][4] >= w[0][6]);
        assert_eq!(w[0][7], w[0][6] - w[0][4]);
    }
    // The same trace from the fast mode.
    let tf = dir.path().join("fast.csv");
    run(&[
        "simulate",
        cfg.to_str().unwrap(),
        "--trace",
        tf.to_str().unwrap(),
    ]);
    assert_eq!(std::fs::read_to_string(&tf).unwrap(), text);
    // Only the two files and the config: no temporary left behind.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 3);
}

#[test]
fn ddr4_table_reports_stalls_by_cause() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(
        dir.path(),
        "d.toml",
        &paper_toml().replace("feature_storage = \"bram\"", "feature_storage = \"ddr4\""),
    );
    let o = run(&["simulate", cfg.to_str().unwrap()]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success());
    assert!(
        out.contains("ddr4_read") && out.contains("DDR4: 1 channel(s)"),
        "{out}"
    );
    let j = json(&["simulate", cfg.to_str().unwrap(), "--format", "json"]);
    assert!(j["stalls"]["ddr4_read"].as_u64().unwrap() > 0);
    assert_eq!(
        j["ddr4"]["read_bytes"].as_u64(),
        Some(16 * 32768 + 10 * 64 * 32768)
    );
}

#[test]
fn clock_above_fmax_is_reported_by_simulate_and_fit() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(
        dir.path(),
        "fast.toml",
        &paper_toml().replace("clock_mhz = 350.0", "clock_mhz = 700.0"),
    );
    let c = cfg.to_str().unwrap();
    let j = json(&["simulate", c, "--format", "json"]);
    assert_eq!(j["clock"]["feasible"], false);
    assert!(!j["clock"]["violations"].as_array().unwrap().is_empty());
    let o = run(&["simulate", c]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("CLOCK VIOLATION"));
    let o = run(&["fit", c]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stdout).contains("clock_mhz"));
    let f = json(&["estimate", c, "--format", "json"]);
    assert_eq!(f["timing"]["mode"], "fast");
}

#[test]
fn plans_that_cannot_run_exit_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let t = paper_toml();
    let ddr = t.replace("feature_storage = \"bram\"", "feature_storage = \"ddr4\"");
    let cases = [
        (
            "clock0.toml",
            t.replace("clock_mhz = 350.0", "clock_mhz = 0.0"),
            "accelerator.clock_mhz",
        ),
        (
            "bw0.toml",
            format!("{ddr}\n[accelerator.ddr4]\nchannel_gbps = 0.0\n"),
            "channel_gbps",
        ),
        (
            "eff.toml",
            format!("{ddr}\n[accelerator.ddr4]\nburst_efficiency = 1e-12\n"),
            "cannot run",
        ),
    ];
    for (name, text, needle) in cases {
        // [accelerator.ddr4] must follow [accelerator]: move [target] sections after it.
        let text = if text.contains("[accelerator.ddr4]") {
            let (head, ddr_tab) = text.split_at(text.find("\n[accelerator.ddr4]").unwrap());
            let at = head.find("[target]").unwrap();
            format!("{}{}\n{}", &head[..at], ddr_tab.trim_start(), &head[at..])
        } else {
            text
        };
        let p = write(dir.path(), name, &text);
        bad(&["simulate", p.to_str().unwrap()], needle);
        bad(&["simulate", p.to_str().unwrap()], name);
    }
    bad(&["simulate", "/nonexistent/x.toml"], "/nonexistent/x.toml");
    // A trace that cannot be written: exit 2, nothing left behind.
    let cfg = write(dir.path(), "ok.toml", &t);
    let tr = dir.path().join("no_such_dir").join("t.csv");
    bad(
        &[
            "simulate",
            cfg.to_str().unwrap(),
            "--trace",
            tr.to_str().unwrap(),
        ],
        "t.csv",
    );
    assert!(!tr.exists());
}
