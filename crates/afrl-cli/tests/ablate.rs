//! `afrl ablate` end to end on a tiny study: trains, evaluates, tables, plots, resumes.
use std::path::{Path, PathBuf};
use std::process::Command;

fn afrl_in(dir: &Path, args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_afrl")).current_dir(dir).args(args).output().expect("run afrl");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into(), String::from_utf8_lossy(&out.stderr).into())
}

fn study_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("afrl-ablate-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

const STUDY: &str = r#"
seeds = [1, 2]
sets = ["train.num_robots=8", "ppo.num_steps_per_env=8", "ppo.num_mini_batches=2", "train.save_interval=1"]
curves = ["Episode/terrain_level"]
[[variant]]
name = "fixed"
config = "fixed.toml"
iterations = 2
[[variant]]
name = "strict"
config = "strict.toml"
iterations = 2
[[variant]]
name = "two-phase"
pipeline = "two.toml"
[[variant]]
name = "two-phase-b"
pipeline = "two-b.toml"
[eval]
terrains = ["plane"]
robots = 4
trials = 1
seconds = 1
[level]
scalar = "Train/transitions"
threshold = 100
"#;

#[test]
fn a_tiny_ablation_trains_evaluates_reports_and_resumes() {
    let d = study_dir();
    std::fs::write(d.join("fixed.toml"), "[train]\niterations = 2\n").unwrap();
    std::fs::write(d.join("strict.toml"), "[train]\niterations = 2\n[env.rewards.scales]\norientation = -3.0\n").unwrap();
    std::fs::write(d.join("study.toml"), STUDY).unwrap();
    // Two pipelines with the same first phase: it is trained once per seed and shared.
    let phase = |name: &str, cfg: &str| format!("[[phase]]\nname = \"{name}\"\nconfig = \"{cfg}\"\niterations = 1\n");
    std::fs::write(d.join("two.toml"), phase("first", "fixed.toml") + &phase("second", "strict.toml")).unwrap();
    std::fs::write(d.join("two-b.toml"), phase("first", "fixed.toml") + &phase("second", "fixed.toml")).unwrap();
    let (code, out, err) = afrl_in(&d, &["ablate", "--config", "study.toml", "--run-name", "tiny"]);
    assert_eq!(code, 0, "{out}\n{err}");
    let root = d.join("runs/tiny");
    // Seed-major: every variant's seed 1 trains before any seed 2.
    let at = |what: &str| err.find(what).unwrap_or_else(|| panic!("no `{what}` in {err}"));
    assert!(at("training two-phase-b seed 1") < at("training fixed seed 2"), "{err}");
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(root.join("ablation.json")).unwrap()).unwrap();
    assert_eq!(j["budget_transitions"], 2 * 8 * 8);
    assert!(err.contains("two-phase-b seed 1: phase first shared with two-phase"), "{err}");
    let link = std::fs::read_link(root.join("two-phase-b/seed1/first")).unwrap();
    assert_eq!(link, PathBuf::from("../../two-phase/seed1/first"));
    assert!(!std::fs::read_to_string(root.join("two-phase-b/seed1/train.log")).unwrap().contains("phase first: starting"), "the shared phase is not trained again");
    for v in ["fixed", "strict", "two-phase", "two-phase-b"] {
        let seeds = j["variants"][v]["seeds"].as_array().unwrap();
        assert_eq!(seeds.len(), 2);
        for s in seeds {
            assert_eq!(s["finished"], true, "{s}");
            let sr = s["eval"]["plane"]["success_rate_mean"].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&sr));
            // 64 transitions per iteration: the level of 100 is reached at the second (the
            // two-phase runs restart their count in their second phase, so never reach it).
            if !v.starts_with("two") {
                assert_eq!(s["iterations_to_level"], 2.0, "{s}");
            }
        }
    }
    // The two seeds are different runs.
    let f = |seed: u64| std::fs::read_to_string(root.join(format!("fixed/seed{seed}/train/scalars.jsonl"))).unwrap();
    assert_ne!(f(1), f(2), "seeds change the run");
    let md = std::fs::read_to_string(root.join("ablation.md")).unwrap();
    assert!(md.contains("| fixed | 2/2 |") && md.contains("| strict | 2/2 |"), "{md}");
    // Each success cell lists the two seeds' rates after the means.
    let row = md.lines().find(|l| l.starts_with("| fixed | 2/2 |")).unwrap();
    let cell = row.split('|').nth(3).unwrap();
    let per_seed = cell.split('(').nth(1).and_then(|c| c.split(')').next()).unwrap_or_else(|| panic!("{row}"));
    assert_eq!(per_seed.split(", ").filter(|v| v.parse::<f64>().is_ok()).count(), 2, "{row}");
    // Two 8-step iterations end no episode, so there is no return curve yet; the level's is drawn.
    assert!(root.join("convergence.png").metadata().unwrap().len() > 1000);
    assert!(md.contains("no episode has ended"), "{md}");
    assert!(md.contains("curve-Episode-terrain_level.png") && root.join("curve-Episode-terrain_level.png").is_file() || md.contains("no run has logged `Episode/terrain_level`"), "{md}");
    // Run again: nothing is trained or evaluated again, the report is the same.
    let before = std::fs::read_to_string(root.join("fixed/seed1/eval.json")).unwrap();
    let (code, out, err) = afrl_in(&d, &["ablate", "--config", "study.toml", "--run-name", "tiny"]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(!err.contains("evaluating"), "cached evaluations are reused: {err}");
    assert_eq!(before, std::fs::read_to_string(root.join("fixed/seed1/eval.json")).unwrap());
    let log = std::fs::read_to_string(root.join("fixed/seed1/train.log")).unwrap();
    assert!(log.contains("phase train: done"), "{log}");
    // Side by side: two single-threaded runs at a time give the same finished study.
    let (code, out, err) = afrl_in(&d, &["ablate", "--config", "study.toml", "--run-name", "tiny-jobs", "--jobs", "2"]);
    assert_eq!(code, 0, "{out}\n{err}");
    let j2: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("runs/tiny-jobs/ablation.json")).unwrap()).unwrap();
    assert!(j2["variants"]["strict"]["seeds"].as_array().unwrap().iter().all(|s| s["finished"] == true));
    // A subset of the seeds, reported apart; a seed the file does not have is an error.
    let (code, out, err) = afrl_in(&d, &["ablate", "--config", "study.toml", "--run-name", "tiny", "--report-only", "--seeds", "2", "--out", "seed2"]);
    assert_eq!(code, 0, "{out}\n{err}");
    let j3: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("seed2/ablation.json")).unwrap()).unwrap();
    let seeds = j3["variants"]["fixed"]["seeds"].as_array().unwrap();
    assert_eq!((seeds.len(), &seeds[0]["seed"]), (1, &serde_json::json!(2)), "{j3}");
    assert!(std::fs::read_to_string(d.join("seed2/ablation.md")).unwrap().contains("--seeds 2"));
    let (code, _, err) = afrl_in(&d, &["ablate", "--config", "study.toml", "--run-name", "tiny", "--report-only", "--seeds", "3"]);
    assert_ne!(code, 0);
    assert!(err.contains("seed 3 is not one of"), "{err}");
    // Budgets must match.
    std::fs::write(d.join("unequal.toml"), STUDY.replacen("config = \"strict.toml\"\niterations = 2", "config = \"strict.toml\"\niterations = 3", 1)).unwrap();
    let (code, _, err) = afrl_in(&d, &["ablate", "--config", "unequal.toml", "--check"]);
    assert_ne!(code, 0);
    assert!(err.contains("same budget"), "{err}");
}
