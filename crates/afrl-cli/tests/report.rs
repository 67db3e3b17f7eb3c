//! `afrl report` on a small report file: tables from real evaluations, curves, fuzzy plots,
//! a picture (where EGL exists), and the cache that makes a second run cheap.
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo(rel: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(rel).display().to_string()
}

#[test]
fn report_writes_tables_curves_plots_and_reuses_evaluations() {
    let d: PathBuf = std::env::temp_dir().join(format!("afrl-report-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let cfg = format!(
        r#"title = "test report"
[eval]
robots = 4
trials = 2
seconds = 1
[[policy]]
name = "walker"
path = "{walker}"
trained = "afrl train --run-name flat-walk-2 (default config, seed 1)"
scalars = "{scalars}"
[[table]]
title = "Flat ground"
terrains = ["plane", "stairs:0.05"]
conditions = ["nominal", "randomized"]
paper = "97.6 % (the paper's Table 4 mean)"
[[table]]
title = "Box stairs"
terrains = ["stairs:0.05"]
stairs = "boxes"
[[frames]]
policy = "walker"
terrain = "plane"
seconds = 0.5
[fuzzy]
files = ["{fll}"]
[ablation]
dir = "{missing}"
"#,
        walker = repo("docs/results/flat-walk/policy.safetensors"),
        scalars = repo("docs/results/flat-walk/scalars.jsonl.gz"),
        fll = repo("crates/afrl-fuzzy/controllers/stability_supervisor.fll"),
        missing = d.join("no-ablation").display(),
    );
    let file = d.join("report.toml");
    std::fs::write(&file, cfg).unwrap();
    let out = d.join("out");
    let run = || Command::new(env!("CARGO_BIN_EXE_afrl")).args(["report", "--config", file.to_str().unwrap(), "--out", out.to_str().unwrap()]).output().unwrap();
    let o = run();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let md = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    assert!(md.contains("| policy | plane (nominal) | plane (randomized) | stairs:0.05 (nominal) | stairs:0.05 (randomized) |"), "{md}");
    // The walker stands on a plane for one second: 100 % in both conditions.
    assert!(md.contains("| walker | 100 ± 0 % /"), "{md}");
    assert!(md.contains("The paper reports (not measured here): 97.6 %"));
    assert!(out.join("curve-walker-train-mean-reward.png").is_file());
    assert!(md.contains("No ablation results"));
    assert!(std::fs::read_dir(out.join("fuzzy-stability-supervisor")).unwrap().count() >= 3, "one PNG per variable");
    assert!(out.join("robot-walker-plane.png").is_file() || md.contains("No picture of walker"), "{md}");
    // The box-stairs table is evaluated on its own, not read from the heightfield one's cache.
    assert!(md.contains("--conditions C --stairs boxes`"), "{md}");
    assert!(md.contains("--conditions C --stairs heightfield`"), "{md}");
    assert_eq!(err.matches("evaluating").count(), 5, "{err}");
    // A second run reuses the five evaluations and writes the same tables.
    let o2 = run();
    assert!(o2.status.success());
    assert!(!String::from_utf8_lossy(&o2.stderr).contains("evaluating"));
    let md2 = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    assert_eq!(md.lines().filter(|l| l.starts_with("| walker")).collect::<Vec<_>>(), md2.lines().filter(|l| l.starts_with("| walker")).collect::<Vec<_>>());
}
