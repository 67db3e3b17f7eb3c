//! `afrl report` on a small report file: tables from real evaluations, curves, fuzzy plots,
//! a picture (where EGL exists), and the cache that makes a second run cheap.
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo(rel: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(rel).display().to_string()
}

/// Writes `cfg` as `dir/report.toml` and runs `afrl report` on it into `dir/out`; checks that it
/// succeeded and returns REPORT.md's text and the command's stderr.
fn report(dir: &Path, cfg: &str) -> (String, String) {
    let file = dir.join("report.toml");
    std::fs::write(&file, cfg).unwrap();
    let out = dir.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_afrl")).args(["report", "--config", file.to_str().unwrap(), "--out", out.to_str().unwrap()]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{err}");
    (std::fs::read_to_string(out.join("REPORT.md")).unwrap(), err)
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
    let out = d.join("out");
    let (md, err) = report(&d, &cfg);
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
    let (md2, err2) = report(&d, &cfg);
    assert!(!err2.contains("evaluating"), "{err2}");
    assert_eq!(md.lines().filter(|l| l.starts_with("| walker")).collect::<Vec<_>>(), md2.lines().filter(|l| l.starts_with("| walker")).collect::<Vec<_>>());
}

/// A picture's env config and policy are checked with the rest of the file, before any
/// evaluation runs: a missing config or an unknown policy is a named error, and a config
/// that exists passes.
#[test]
fn report_check_names_a_frames_config_that_is_missing_and_an_unknown_policy() {
    let d: PathBuf = std::env::temp_dir().join(format!("afrl-report-frames-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let write = |frames_policy: &str, config: &str| {
        let cfg = format!(
            "title = \"t\"\n[[policy]]\nname = \"walker\"\npath = \"{walker}\"\ntrained = \"flat-walk-2\"\n[[frames]]\npolicy = \"{frames_policy}\"\nterrain = \"stairs:0.15\"\nconfig = \"{config}\"\n",
            walker = repo("docs/results/flat-walk/policy.safetensors"),
        );
        let file = d.join("report.toml");
        std::fs::write(&file, cfg).unwrap();
        Command::new(env!("CARGO_BIN_EXE_afrl")).args(["report", "--check", "--config", file.to_str().unwrap()]).output().unwrap()
    };
    let o = write("walker", "no-such-config.toml");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("frames of `walker` on stairs:0.15: config") && err.contains("no-such-config.toml does not exist"), "{err}");
    let o = write("runner", &repo("configs/g1-terrain.toml"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("frames: no policy named `runner`"), "{err}");
    let o = write("walker", &repo("configs/g1-terrain.toml"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A sim2sim table runs `afrl sim2sim` per policy and terrain, real MuJoCo in the MJCF it names
/// (here afrl's own G1, as `afrl model` writes it), caches the result, and where the MJCF is
/// missing says so in the table's place instead of failing the report.
#[test]
fn report_runs_sim2sim_tables_and_notes_a_missing_mjcf() {
    let d: PathBuf = std::env::temp_dir().join(format!("afrl-report-sim2sim-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let xml = d.join("g1.xml");
    let o = Command::new(env!("CARGO_BIN_EXE_afrl")).args(["model", "--out", xml.to_str().unwrap()]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cfg = format!(
        r#"title = "t"
[[policy]]
name = "walker"
path = "{walker}"
trained = "flat-walk-2"
[[sim2sim]]
title = "In afrl's own MJCF"
deploy_yaml = "{yaml}"
xml = "{xml}"
terrains = ["plane", "stairs:0.05"]
trials = 2
seconds = 1
[[sim2sim]]
title = "In a model that is not here"
deploy_yaml = "{yaml}"
xml = "{missing}"
terrains = ["plane"]
"#,
        walker = repo("docs/results/flat-walk/policy.safetensors"),
        yaml = repo("configs/deploy/g1-afrl-mjcf.yaml"),
        xml = xml.display(),
        missing = d.join("no-such.xml").display(),
    );
    let (md, err) = report(&d, &cfg);
    assert!(md.contains("| policy | plane | stairs:0.05 |"), "{md}");
    // One second from the reference pose and from an offset start: the walker stays up in both.
    let row = md.lines().find(|l| l.starts_with("| walker | 2/2 · ")).unwrap_or_else(|| panic!("{md}"));
    assert!(row.contains(" m/s | 2/2 · "), "{row}");
    assert!(md.contains(&format!("(Not measured: {} does not exist on this machine.)", d.join("no-such.xml").display())), "{md}");
    assert_eq!(err.matches("evaluating").count(), 2, "{err}");
    let (md2, err2) = report(&d, &cfg);
    assert!(!err2.contains("evaluating"), "the second run reuses both: {err2}");
    assert_eq!(md2, md);
}
