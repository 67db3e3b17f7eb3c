//! Data-parallel training over MPI (`--features mpi`, Open MPI's `mpirun`): a split update equals
//! the single-process one, and a 2-process run trains, checkpoints and resumes exactly.
#![cfg(feature = "mpi")]

use std::path::{Path, PathBuf};
use std::process::Command;

fn mpirun(n: usize, exe: &str, args: &[&str]) -> (i32, String, String) {
    let out = Command::new("mpirun")
        .args(["-n", &n.to_string(), "--oversubscribe", exe])
        .args(args)
        // CI and these VMs run as root, which Open MPI refuses unless told.
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .expect("mpirun (Open MPI) is installed: README, 'Training over MPI'");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into(), String::from_utf8_lossy(&out.stderr).into())
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("afrl-mpi-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn an_update_split_over_two_processes_equals_the_single_process_update() {
    let (code, out, err) = mpirun(2, env!("CARGO_BIN_EXE_afrl-mpi-check"), &[]);
    assert_eq!(code, 0, "{out}\n{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["processes"], 2);
    assert_eq!(v["equal"], true, "{v}");
    assert!(v["max_abs_param_diff_sum_over_processes"].as_f64().unwrap() < 2e-5, "{v}");
    assert_eq!(v["learning_rate_single"], v["learning_rate_split"], "the global KL adapts the rate alike");
}

fn rows(run: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(run.join("scalars.jsonl")).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

#[test]
fn two_processes_train_checkpoint_and_resume_exactly() {
    let dir = tmp("train");
    let runs = dir.join("runs");
    let exe = env!("CARGO_BIN_EXE_afrl");
    let set = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = ["--set", &format!("train.runs_dir={}", runs.display()), "--set", "train.num_robots=64", "--set", "env.threads=1", "--set", "train.save_interval=2", "--quiet"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let args = [vec!["train".to_string(), "--run-name".into(), "a".into(), "--set".into(), "train.iterations=3".into()], set(&[])].concat();
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let (code, out, err) = mpirun(2, exe, &refs);
    assert_eq!(code, 0, "{out}\n{err}");
    let summary: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    assert_eq!(summary["processes"], 2);
    assert_eq!(summary["transitions"], 3.0 * 64.0 * 24.0, "transitions count every process's robots");
    let run = runs.join("a");
    for f in ["checkpoints/model_2.safetensors", "checkpoints/processes/model_2.process_1.safetensors", "checkpoints/model_3.safetensors", "policy.safetensors"] {
        assert!(run.join(f).is_file(), "{f}");
    }
    let first = rows(&run);
    assert_eq!(first.len(), 3);
    assert_eq!(first[2]["Perf/processes"], 2.0);

    // Resumed from iteration 2 with the same two processes, iteration 3 is the same iteration.
    let ckpt = run.join("checkpoints/model_2.safetensors");
    let args = [vec!["train".to_string(), "--resume".into(), ckpt.display().to_string(), "--set".into(), "train.iterations=3".into()], set(&[])].concat();
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let (code, out, err) = mpirun(2, exe, &refs);
    assert_eq!(code, 0, "{out}\n{err}");
    let again = rows(&run);
    assert_eq!(again.len(), 3);
    for key in ["Train/mean_step_reward", "Loss/surrogate", "Loss/value_function", "Loss/kl", "Loss/learning_rate"] {
        assert_eq!(again[2][key], first[2][key], "{key} after resuming");
    }

    // One process cannot continue a two-process checkpoint: it lacks the other robots.
    let out = Command::new(exe).args(["train", "--resume", &ckpt.display().to_string(), "--quiet"]).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("written by 2 data-parallel processes") && err.contains("mpirun -n 2"), "{err}");
}

#[test]
fn two_processes_start_the_supervisor_on_the_plateau_together() {
    // Only process 0 evaluates; the processes agree on the start at evaluations only, so with
    // evaluations every 2 iterations a disagreement would leave the job hanging or failing.
    let dir = tmp("plateau");
    let runs = dir.join("runs");
    let exe = env!("CARGO_BIN_EXE_afrl");
    let mut args: Vec<String> = ["train", "--run-name", "p", "--quiet"].iter().map(|s| s.to_string()).collect();
    for kv in [
        format!("train.runs_dir={}", runs.display()),
        "train.num_robots=64".into(),
        "env.threads=1".into(),
        "train.iterations=6".into(),
        "train.eval.interval=2".into(),
        "train.eval.robots=2".into(),
        "train.eval.seconds=0.5".into(),
        "method.supervisor.enabled=true".into(),
        "method.supervisor.start_on_plateau=true".into(),
        // Standing from the first evaluation (2), no speed counts as progress: the plateau is
        // found at the evaluation after 2 + 2 iterations.
        "method.supervisor.plateau_min_survival=0".into(),
        "method.supervisor.plateau_min_gain_mps=100".into(),
        "method.supervisor.plateau_iterations=2".into(),
    ] {
        args.push("--set".into());
        args.push(kv);
    }
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let (code, out, err) = mpirun(2, exe, &refs);
    assert_eq!(code, 0, "{out}\n{err}");
    assert_eq!(err.matches("plateau at iteration").count(), 1, "{err}");
    assert!(err.contains("plateau at iteration 4") && err.contains("apply from iteration 5"), "{err}");
    let rows = rows(&runs.join("p"));
    let supervised: Vec<f64> = rows.iter().map(|r| r["Method/supervised"].as_f64().unwrap()).collect();
    assert_eq!(supervised, [0.0, 0.0, 0.0, 0.0, 1.0, 1.0]);
    let m: Vec<f64> = rows.iter().map(|r| r["Method/penalty_multiplier"].as_f64().unwrap()).collect();
    assert!(m[..4].iter().all(|&v| v == 1.0) && m[4..].iter().all(|&v| v != 1.0), "{m:?}");
}

#[test]
fn an_error_in_one_process_ends_the_whole_job_with_its_message() {
    let dir = tmp("fail");
    let runs = format!("train.runs_dir={}", dir.display());
    let (code, _, err) = mpirun(2, env!("CARGO_BIN_EXE_afrl"), &["train", "--run-name", "x", "--set", &runs, "--set", "train.num_robots=65", "--set", "ppo.num_mini_batches=1", "--quiet"]);
    assert_ne!(code, 0);
    assert!(err.contains("error in process") && err.contains("of 2") && err.contains("ending all 2 processes"), "{err}");
    assert!(err.contains("does not split evenly over 2 processes") || err.contains("train.num_robots"), "{err}");
}
