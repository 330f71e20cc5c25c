//! `estimate`, `fit` and `devices` run as a user runs them, including every kind of bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_roadseg-dse"))
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn paper_toml() -> String {
    std::fs::read_to_string(root().join("configs/paper_xcku115.toml")).unwrap()
}

fn run(args: &[&str]) -> Output {
    bin().args(args).current_dir(root()).output().unwrap()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Asserts exit 2 and one stderr line that names the file and contains each of `needles`.
fn assert_bad(out: &Output, file: &str, needles: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains(file), "names the file: {err}");
    for n in needles {
        assert!(err.contains(n), "mentions {n}: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    assert!(out.stdout.is_empty(), "no partial output on stdout");
}

#[test]
fn estimate_paper_point_shows_table_ii() {
    let out = run(&["estimate", "configs/paper_xcku115.toml"]);
    assert!(out.status.success());
    let s = String::from_utf8(out.stdout).unwrap();
    assert!(s.contains("paper Table II"));
    assert!(s.contains("1,513") && s.contains("4,480"));
    assert!(s.contains("RAMB36E2"));
}

#[test]
fn estimate_json_has_the_design_keys() {
    let out = run(&["estimate", "configs/paper_xcku115.toml", "--format", "json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in [
        "resources",
        "capacity",
        "utilization",
        "fits",
        "violations",
        "timing",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    for k in ["lut", "ff", "dsp", "bram36", "uram"] {
        assert!(v["resources"][k].is_number(), "resources.{k}");
        assert!(v["capacity"][k].is_number(), "capacity.{k}");
        assert!(v["utilization"][k].is_number(), "utilization.{k}");
    }
    for k in ["cycles", "latency_ms", "fps", "clock_mhz", "dsp_efficiency"] {
        assert!(v["timing"][k].is_number(), "timing.{k}");
    }
    assert_eq!(v["capacity"]["bram36"], 2160.0);
    let u = v["utilization"]["bram36"].as_f64().unwrap();
    let used = v["resources"]["bram36"].as_f64().unwrap();
    assert!((u - used / 2160.0).abs() < 1e-12);
}

#[test]
fn estimate_csv_breakdown_sums_to_total() {
    let out = run(&["estimate", "configs/paper_xcku115.toml", "--format", "csv"]);
    assert!(out.status.success());
    let s = String::from_utf8(out.stdout).unwrap();
    let mut rdr = csv::Reader::from_reader(s.as_bytes());
    let mut sum = 0.0;
    let mut total = None;
    for r in rdr.records() {
        let r = r.unwrap();
        let bram: f64 = r[5].parse().unwrap();
        if &r[0] == "total" {
            total = Some(bram);
        } else {
            sum += bram;
        }
    }
    assert_eq!(Some(sum), total);
}

#[test]
fn fit_exit_codes() {
    let dir = tempfile::tempdir().unwrap();
    assert_eq!(
        run(&["fit", "configs/paper_xcku115.toml"]).status.code(),
        Some(0)
    );
    // The paper's design cannot fit a Zynq-7020.
    let out = run(&[
        "fit",
        "configs/paper_xcku115.toml",
        "--part",
        "xc7z020",
        "--speed-grade",
        "-1",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let s = String::from_utf8(out.stdout).unwrap();
    assert!(
        s.contains("dsp") && s.contains("bram36") && s.contains("over"),
        "{s}"
    );
    // A 50 % DSP budget on the XCKU115 is violated.
    let t = paper_toml().replace("dsp = 100.0", "dsp = 50.0");
    let f = write(dir.path(), "b.toml", &t);
    let out = run(&["fit", f.to_str().unwrap(), "--format", "json"]);
    assert_eq!(out.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["fits"], false);
    assert_eq!(v["violations"][0]["resource"], "dsp");
    assert_eq!(v["violations"][0]["limit"], 2760.0);
    // A clock above the -1 grade's DSP48E2 fmax is a violation too.
    let t = paper_toml().replace("clock_mhz = 350.0", "clock_mhz = 700.0");
    let f = write(dir.path(), "c.toml", &t);
    let out = run(&["fit", f.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stdout).contains("clock_mhz"));
}

#[test]
fn custom_part_file_and_inline_part() {
    let dir = tempfile::tempdir().unwrap();
    let part = "name = \"MYPART\"\nfamily = \"kintex_ultrascale\"\nlut = 100000\nff = 200000\n\
                dsp = 5000\nbram36 = 1700\nuram = 0\n\n[[speed_grades]]\ngrade = \"-2\"\n\
                dsp_fmax_mhz = 600.0\nbram_fmax_mhz = 500.0\n";
    let pf = write(dir.path(), "mypart.toml", part);
    let out = run(&[
        "fit",
        "configs/paper_xcku115.toml",
        "--part",
        pf.to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("MYPART"));
    // The same part inline, too small in BRAM.
    let inline = paper_toml().replace("part = \"xcku115\"", "part = \"tiny\"")
        + "\n[target.custom_part]\nname = \"tiny\"\nfamily = \"kintex_ultrascale\"\nlut = 100000\n\
           ff = 200000\ndsp = 5000\nbram36 = 1000\n\n[[target.custom_part.speed_grades]]\n\
           grade = \"-2\"\ndsp_fmax_mhz = 600.0\nbram_fmax_mhz = 500.0\n";
    let f = write(dir.path(), "inline.toml", &inline);
    let out = run(&["fit", f.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn devices_lists_the_database() {
    let out = run(&["devices"]);
    assert!(out.status.success());
    let s = String::from_utf8(out.stdout).unwrap();
    for p in ["XC7Z020", "XCKU115", "XCVU13P", "XCU280", "XCZU7EV"] {
        assert!(s.contains(p), "{p}");
    }
    let out = run(&["devices", "--format", "json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v.as_array().unwrap().len() >= 16);
}

#[test]
fn bad_inputs_give_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let base = paper_toml();
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "malformed.toml",
            base.replace("[network]", "[network"),
            vec!["line 7", "unclosed table"],
        ),
        (
            "unknown.toml",
            base.replace("kernel = 5", "kernel = 5\nkernal = 3"),
            vec!["kernal", "line"],
        ),
        (
            "kernel4.toml",
            base.replace("kernel = 5", "kernel = 4"),
            vec!["network.kernel", "odd"],
        ),
        (
            "layers0.toml",
            base.replace("layers = 11", "layers = 0"),
            vec!["network.layers"],
        ),
        (
            "part.toml",
            base.replace("part = \"xcku115\"", "part = \"xc9zz99\""),
            vec!["target.part", "unknown part"],
        ),
        (
            "clock.toml",
            base.replace("clock_mhz = 350.0", "clock_mhz = -350.0"),
            vec!["accelerator.clock_mhz"],
        ),
        (
            "type.toml",
            base.replace("filters = 64", "filters = \"many\""),
            vec!["network.filters"],
        ),
        (
            "missing.toml",
            base.replace("filters = 64\n", ""),
            vec!["filters"],
        ),
    ];
    for (name, text, needles) in cases {
        let f = write(dir.path(), name, &text);
        for cmd in ["estimate", "fit"] {
            let out = run(&[cmd, f.to_str().unwrap()]);
            assert_bad(&out, name, &needles);
        }
    }
    // A file that does not exist, and an unknown --part.
    let out = run(&["estimate", "no/such/file.toml"]);
    assert_bad(&out, "no/such/file.toml", &[]);
    let out = run(&["estimate", "configs/paper_xcku115.toml", "--part", "xcnope"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("xcnope"));
}
