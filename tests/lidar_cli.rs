//! The `scans` subcommand run as a user runs it: generation, inspection, pictures,
//! evaluation, the real KITTI scans when they are there, and every bad scan file.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_roadseg-dse"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("binary runs")
}

fn kitti_dir() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/kitti"))
}

/// Exit 2, exactly one line on stderr naming `name` and containing `needle`, no panic.
fn assert_one_line_error(out: &Output, name: &str, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains(name), "names the file: {err}");
    assert!(err.contains(needle), "says `{needle}`: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

fn points(n: usize) -> Vec<u8> {
    let mut b = Vec::new();
    for k in 0..n {
        for v in [10.0f32, k as f32 * 0.01, -1.7, 0.3] {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    b
}

#[test]
fn bad_scan_files_give_one_line_and_exit_2() {
    let d = tempfile::tempdir().unwrap();
    let truncated = write(d.path(), "truncated.bin", &points(10)[..150]);
    let empty = write(d.path(), "empty.bin", &[]);
    let mut nan = Vec::new();
    for _ in 0..40 {
        nan.extend_from_slice(&f32::NAN.to_le_bytes());
    }
    let nan = write(d.path(), "nan.bin", &nan);
    let mut inf = points(4);
    inf[3 * 16 + 4..3 * 16 + 8].copy_from_slice(&f32::INFINITY.to_le_bytes());
    let inf = write(d.path(), "inf.bin", &inf);
    let big = d.path().join("oversized.bin");
    // Sparse: no disk is used for the zeros.
    std::fs::File::create(&big)
        .unwrap()
        .set_len((64 << 20) + 16)
        .unwrap();
    let cases: [(&Path, &str, &str); 5] = [
        (&truncated, "truncated.bin", "byte offset 144"),
        (&empty, "empty.bin", "empty file"),
        (&nan, "nan.bin", "byte offset 0: `x`: point 0: x is NaN"),
        (&inf, "inf.bin", "byte offset 52: `y`: point 3: y is inf"),
        (&big, "oversized.bin", "over the 67108864 byte limit"),
    ];
    for (p, name, needle) in cases {
        let ps = p.to_str().unwrap();
        assert_one_line_error(&run(&["scans", "inspect", ps]), name, needle);
        let out = d.path().join(format!("{name}.pictures"));
        assert_one_line_error(
            &run(&["scans", "project", ps, "--out", out.to_str().unwrap()]),
            name,
            needle,
        );
        assert!(!out.exists(), "no output folder left behind");
    }
    let missing = d.path().join("missing.bin");
    assert_one_line_error(
        &run(&["scans", "inspect", missing.to_str().unwrap()]),
        "missing.bin",
        "No such file",
    );
}

#[test]
fn bad_labels_and_options_are_one_line_errors() {
    let d = tempfile::tempdir().unwrap();
    let scan = write(d.path(), "s.bin", &points(20));
    let lab = write(d.path(), "s.label", &[0u8; 19]);
    let out = d.path().join("o");
    let o = out.to_str().unwrap();
    assert_one_line_error(
        &run(&["scans", "project", scan.to_str().unwrap(), "--out", o]),
        "s.label",
        "19 labels for a scan of 20 points",
    );
    std::fs::write(&lab, [7u8; 20]).unwrap();
    assert_one_line_error(
        &run(&["scans", "project", scan.to_str().unwrap(), "--out", o]),
        "s.label",
        "label 7",
    );
    std::fs::remove_file(&lab).unwrap();
    let r = run(&["scans", "inspect", scan.to_str().unwrap(), "--cols", "2000"]);
    assert_one_line_error(&r, "resolution", "cover at most 360");
    let calib = write(d.path(), "c.txt", b"P2: 1 2 3\n");
    let r = run(&[
        "scans",
        "project",
        scan.to_str().unwrap(),
        "--out",
        o,
        "--calib",
        calib.to_str().unwrap(),
    ]);
    assert_one_line_error(&r, "c.txt", "line 1: `P2`: needs 12 numbers");
}

#[test]
fn generate_inspect_project_evaluate_end_to_end() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("syn");
    let r = run(&[
        "scans",
        "generate",
        "--count",
        "2",
        "--seed",
        "11",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    for stem in ["000000", "000001"] {
        for ext in [".bin", ".label", "_gt.png", ".scene.json"] {
            assert!(out.join(format!("{stem}{ext}")).is_file(), "{stem}{ext}");
        }
    }
    // Same seed, same bytes.
    let again = d.path().join("again");
    assert!(run(&[
        "scans",
        "generate",
        "--count",
        "1",
        "--seed",
        "11",
        "--out",
        again.to_str().unwrap()
    ])
    .status
    .success());
    assert_eq!(
        std::fs::read(out.join("000000.bin")).unwrap(),
        std::fs::read(again.join("000000.bin")).unwrap()
    );
    // A non-empty folder is not replaced without --force.
    let r = run(&[
        "scans",
        "generate",
        "--count",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("--force"));

    let scan = out.join("000000.bin");
    let r = run(&[
        "scans",
        "inspect",
        scan.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert!(r.status.success());
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(v[0]["rings_scan_order"], 64);
    let cov = v[0]["coverage_scan_order"].as_f64().unwrap();
    assert!(cov > 0.75 && cov <= 1.0, "coverage {cov}");
    let pts = v[0]["points"].as_u64().unwrap();
    assert!((90_000..160_000).contains(&pts), "{pts} points");

    let pics = d.path().join("pics");
    let r = run(&[
        "scans",
        "project",
        scan.to_str().unwrap(),
        "--out",
        pics.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    for f in [
        "range.png",
        "height_low.png",
        "height_high.png",
        "intensity.png",
        "mask.png",
        "labels.png",
        "bev_points.png",
        "bev_oracle_vs_gt.png",
    ] {
        let img = image::open(pics.join(f)).unwrap();
        assert!(img.width() > 0, "{f}");
    }
    assert_eq!(
        image::open(pics.join("range.png")).unwrap().width(),
        256 * 3
    );

    let r = run(&[
        "scans",
        "evaluate",
        out.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(v["scans"], 2);
    let f = v["metrics"]["max_f"].as_f64().unwrap();
    // The true labels through the paper's post-processing recover most of the road.
    assert!(f > 0.8 && f <= 1.0, "oracle MaxF {f}");
}

#[test]
fn real_kitti_scans_have_64_rings_and_high_coverage() {
    let k = kitti_dir();
    if !k.join("000000.bin").is_file() {
        eprintln!("skipped: {} not found", k.display());
        return;
    }
    for f in ["000000.bin", "000001.bin"] {
        let p = k.join(f);
        let r = run(&["scans", "inspect", p.to_str().unwrap(), "--format", "json"]);
        assert!(r.status.success());
        let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
        assert_eq!(v[0]["rings_scan_order"], 64, "{f}");
        let cov = v[0]["coverage_scan_order"].as_f64().unwrap();
        assert!(cov > 0.85, "{f}: coverage {cov}");
    }
    let d = tempfile::tempdir().unwrap();
    let pics = d.path().join("p");
    let r = run(&[
        "scans",
        "project",
        k.join("000001.bin").to_str().unwrap(),
        "--out",
        pics.to_str().unwrap(),
        "--calib",
        k.join("000001.calib.txt").to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let cam = image::open(pics.join("camera_points.png"))
        .unwrap()
        .to_rgb8();
    assert_eq!((cam.width(), cam.height()), (1242, 375));
    // Points fill the lower image (the ground ahead) and leave the sky empty.
    let lit = |y0: u32, y1: u32| {
        let mut n = 0;
        for y in y0..y1 {
            for x in 0..cam.width() {
                if cam.get_pixel(x, y).0 != [0, 0, 0] {
                    n += 1;
                }
            }
        }
        n as f64 / ((y1 - y0) * cam.width()) as f64
    };
    assert!(lit(250, 375) > 0.15, "ground rows lit {}", lit(250, 375));
    assert!(lit(0, 60) < 0.01, "sky rows lit {}", lit(0, 60));
}
