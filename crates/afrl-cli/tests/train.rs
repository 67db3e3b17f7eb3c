//! `afrl train` as users run it: run directories, determinism, resume, interruption, export.
use std::path::{Path, PathBuf};
use std::process::Command;

fn afrl(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_afrl")).args(args).output().expect("run afrl");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into(), String::from_utf8_lossy(&out.stderr).into())
}

fn runs_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("afrl-train-test-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A small but complete G1 training run: 8 robots x 8 steps, 2 mini-batches.
fn tiny(runs: &Path, iterations: u64) -> Vec<String> {
    [
        format!("train.runs_dir={}", runs.display()),
        "train.num_robots=8".into(),
        format!("train.iterations={iterations}"),
        "train.save_interval=2".into(),
        "ppo.num_steps_per_env=8".into(),
        "ppo.num_mini_batches=2".into(),
        "env.threads=1".into(),
    ]
    .into_iter()
    .collect()
}

fn train(sets: &[String], extra: &[&str]) -> (i32, String, String) {
    let mut args: Vec<String> = vec!["train".into(), "--quiet".into()];
    for s in sets {
        args.push("--set".into());
        args.push(s.clone());
    }
    args.extend(extra.iter().map(|s| s.to_string()));
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    afrl(&refs)
}

/// Scalars of a run without the timing ones.
fn numbers(run: &Path) -> Vec<serde_json::Map<String, serde_json::Value>> {
    numbers_in(&run.join("scalars.jsonl"))
}

fn numbers_in(file: &Path) -> Vec<serde_json::Map<String, serde_json::Value>> {
    let text = std::fs::read_to_string(file).unwrap();
    text.lines()
        .map(|l| {
            let mut m: serde_json::Map<String, serde_json::Value> = serde_json::from_str(l).unwrap();
            m.retain(|k, _| !k.starts_with("Perf/") && k != "Train/wall_time_s");
            m
        })
        .collect()
}

#[test]
fn a_run_writes_its_directory_and_the_same_seed_repeats_it() {
    let runs = runs_dir("det");
    let sets = tiny(&runs, 4);
    for name in ["a", "b"] {
        let (code, out, err) = train(&sets, &["--run-name", name]);
        assert_eq!(code, 0, "{err}");
        assert!(out.contains("\"iterations\":4"), "{out}");
    }
    let a = runs.join("a");
    for f in ["config.toml", "scalars.jsonl", "policy.safetensors", "checkpoints/model_2.safetensors", "checkpoints/model_4.safetensors", "curve_losses.png"] {
        assert!(a.join(f).is_file(), "missing {f}");
    }
    assert!(std::fs::read_dir(&a).unwrap().flatten().any(|e| e.file_name().to_string_lossy().starts_with("events.out.tfevents.")));
    let (na, nb) = (numbers(&a), numbers(&runs.join("b")));
    assert_eq!(na.len(), 4);
    assert_eq!(na, nb, "same seed and threads, same numbers");
    assert!(na[0].contains_key("Loss/value_function") && na[3].contains_key("Episode/rew_tracking_lin_vel"));
    // The physics is part of the collection, and every iteration takes its own.
    for l in std::fs::read_to_string(a.join("scalars.jsonl")).unwrap().lines() {
        let m: serde_json::Value = serde_json::from_str(l).unwrap();
        let (physics, collection) = (m["Perf/physics_time"].as_f64().unwrap(), m["Perf/collection_time"].as_f64().unwrap());
        assert!(physics > 0.0 && physics < collection, "physics {physics} s of a {collection} s collection");
    }
    // The resolved config is a config file again.
    let cfg = std::fs::read_to_string(a.join("config.toml")).unwrap();
    assert!(cfg.contains("num_robots = 8"), "{cfg}");
    // The same name twice is refused, nothing overwritten.
    let (code, _, err) = train(&sets, &["--run-name", "a"]);
    assert_ne!(code, 0);
    assert!(err.contains("already holds a run"), "{err}");
    // The exported policy plays, and exports to the rsl_rl layout.
    let (code, out, err) = afrl(&["play", "--policy", a.join("policy.safetensors").to_str().unwrap(), "--seconds", "0.5", "--robots", "2", "--json"]);
    assert_eq!(code, 0, "{err}: {out}");
    let ex = runs.join("exported.safetensors");
    let (code, _, err) = afrl(&["export", "--policy", a.join("checkpoints/model_4.safetensors").to_str().unwrap(), "--format", "rsl-rl-safetensors", "--out", ex.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let bytes = std::fs::read(&ex).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let mut names = st.names();
    names.sort();
    assert_eq!(names, ["actor.0.bias", "actor.0.weight", "actor.2.bias", "actor.2.weight", "memory.bias_hh_l0", "memory.bias_ih_l0", "memory.weight_hh_l0", "memory.weight_ih_l0"]);
    assert_eq!(st.tensor("memory.weight_ih_l0").unwrap().shape(), [256, 47]);
    assert_eq!(st.tensor("actor.2.weight").unwrap().shape(), [12, 32]);
}

#[test]
fn resume_continues_exactly_where_the_run_stopped() {
    let runs = runs_dir("resume");
    let (code, _, err) = train(&tiny(&runs, 4), &["--run-name", "straight"]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = train(&tiny(&runs, 2), &["--run-name", "split"]);
    assert_eq!(code, 0, "{err}");
    let ckpt = runs.join("split/checkpoints/model_2.safetensors");
    let (code, _, err) = train(&["train.iterations=4".into()], &["--resume", ckpt.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let (a, b) = (numbers(&runs.join("straight")), numbers(&runs.join("split")));
    assert_eq!(b.len(), 4);
    assert_eq!(a, b, "2 + resume + 2 iterations equal 4 straight");
}

/// A resume that fails (here: a --set the env snapshot rejects) leaves the run's config as it
/// was, so the plain resume still works afterwards.
#[test]
fn a_failed_resume_changes_nothing() {
    let runs = runs_dir("failed-resume");
    let (code, _, err) = train(&tiny(&runs, 2), &["--run-name", "r"]);
    assert_eq!(code, 0, "{err}");
    let config = std::fs::read_to_string(runs.join("r/config.toml")).unwrap();
    let ckpt = runs.join("r/checkpoints/model_2.safetensors");
    let (code, _, err) = train(&["train.iterations=3".into(), "env.sim.ground_friction=0.5".into()], &["--resume", ckpt.to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(err.contains("different env config: env.sim.ground_friction = 1.0 in the snapshot, 0.5 now"), "{err}");
    assert_eq!(std::fs::read_to_string(runs.join("r/config.toml")).unwrap(), config);
    let (code, _, err) = train(&["train.iterations=3".into()], &["--resume", ckpt.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
}

/// `--continue-from` forks a run's whole state under a reward that differs where the state
/// does not depend on it (a clearance radius), and says so; `--resume` keeps refusing that, and
/// a fork still refuses changed scales, which the snapshot carries per robot.
#[test]
fn a_fork_may_change_the_reward_but_not_its_scales() {
    let runs = runs_dir("fork-reward");
    let (code, _, err) = train(&tiny(&runs, 2), &["--run-name", "r"]);
    assert_eq!(code, 0, "{err}");
    let ckpt = runs.join("r/checkpoints/model_2.safetensors");
    let ckpt = ckpt.to_str().unwrap();
    let radius = "env.rewards.feet_swing_clearance_radius=0.15".to_string();
    let (code, _, err) = train(&["train.iterations=3".into(), radius.clone()], &["--resume", ckpt]);
    assert_ne!(code, 0);
    assert!(err.contains("env.rewards.feet_swing_clearance_radius = 0.0 in the snapshot, 0.15 now"), "{err}");
    let mut sets = tiny(&runs, 1);
    sets.push(radius.clone());
    sets.push("env.rewards.scales.feet_swing_height=-40.0".into());
    let (code, _, err) = train(&sets, &["--continue-from", ckpt, "--run-name", "scaled"]);
    assert_ne!(code, 0);
    assert!(err.contains("env.rewards.scales.feet_swing_height"), "{err}");
    sets.pop();
    let (code, _, err) = train(&sets, &["--continue-from", ckpt, "--run-name", "fork"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("the fork changes the reward: env.rewards.feet_swing_clearance_radius = 0.0 in the snapshot, 0.15 now"), "{err}");
    assert!(runs.join("fork/checkpoints/model_1.safetensors").exists());
}

#[test]
fn interruption_leaves_only_complete_checkpoints() {
    let runs = runs_dir("kill");
    let mut sets = tiny(&runs, 100000);
    sets.push("train.save_interval=1".into());
    let mut args: Vec<String> = vec!["train".into(), "--quiet".into(), "--run-name".into(), "k".into()];
    for s in &sets {
        args.push("--set".into());
        args.push(s.clone());
    }
    // SIGKILL at several moments, resuming in between.
    let ckdir = runs.join("k/checkpoints");
    for round in 0..3 {
        let mut child = Command::new(env!("CARGO_BIN_EXE_afrl")).args(&args).stdout(std::process::Stdio::null()).stderr(std::process::Stdio::null()).spawn().unwrap();
        let t0 = std::time::Instant::now();
        while std::fs::read_dir(&ckdir).map(|d| d.count()).unwrap_or(0) < 2 * (round + 1) && t0.elapsed().as_secs() < 60 {
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        std::thread::sleep(std::time::Duration::from_millis(7 * round as u64 + 3));
        child.kill().unwrap();
        child.wait().unwrap();
        for e in std::fs::read_dir(&ckdir).unwrap().flatten() {
            let p = e.path();
            if p.extension().is_some_and(|x| x == "safetensors") {
                let bytes = std::fs::read(&p).unwrap();
                assert!(safetensors::SafeTensors::deserialize(&bytes).is_ok(), "{} is torn", p.display());
                afrl_policy::Actor::from_bytes(&bytes, "ckpt").unwrap();
            }
        }
        // Resume from the newest checkpoint: it must load.
        let newest = std::fs::read_dir(&ckdir)
            .unwrap()
            .flatten()
            .filter_map(|e| e.file_name().to_str()?.strip_prefix("model_")?.strip_suffix(".safetensors")?.parse::<u64>().ok())
            .max()
            .unwrap();
        args = vec!["train".into(), "--quiet".into(), "--resume".into(), ckdir.join(format!("model_{newest}.safetensors")).display().to_string()];
    }
}

#[test]
fn ctrl_c_saves_a_checkpoint_and_says_how_to_resume() {
    let runs = runs_dir("int");
    let sets = tiny(&runs, 100000);
    let mut args: Vec<String> = vec!["train".into(), "--quiet".into(), "--run-name".into(), "i".into()];
    for s in &sets {
        args.push("--set".into());
        args.push(s.clone());
    }
    let child = Command::new(env!("CARGO_BIN_EXE_afrl")).args(&args).stdout(std::process::Stdio::piped()).stderr(std::process::Stdio::piped()).spawn().unwrap();
    let log = runs.join("i/scalars.jsonl");
    let t0 = std::time::Instant::now();
    while std::fs::read_to_string(&log).map(|s| s.lines().count()).unwrap_or(0) < 3 && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let status = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--resume"), "{err}");
    let n = std::fs::read_to_string(&log).unwrap().lines().count() as u64;
    assert!(runs.join(format!("i/checkpoints/model_{n}.safetensors")).is_file(), "checkpoint at the interrupted iteration {n}");
}

#[test]
fn bad_train_input_is_a_named_error() {
    let runs = runs_dir("bad");
    let mut sets = tiny(&runs, 2);
    sets.push("ppo.gamma=1.5".into());
    let (code, _, err) = train(&sets, &["--run-name", "x"]);
    assert_ne!(code, 0);
    assert!(err.contains("ppo.gamma"), "{err}");
    let mut sets = tiny(&runs, 2);
    sets.push("env.rewards.scales.no_such_term=1".into());
    let (code, _, err) = train(&sets, &["--run-name", "y"]);
    assert_ne!(code, 0);
    assert!(err.contains("no_such_term"), "{err}");
    let (code, _, err) = train(&tiny(&runs, 2), &["--resume", "/nonexistent/checkpoints/model_1.safetensors"]);
    assert_ne!(code, 0);
    assert!(err.contains("config.toml") && !err.contains("panicked"), "{err}");
    let (code, _, err) = train(&["train.num_robots".into()], &["--run-name", "z"]);
    assert_ne!(code, 0);
    assert!(err.contains("KEY=VALUE"), "{err}");
}

#[test]
fn terrain_training_with_height_scan_runs_and_its_policy_plays() {
    let runs = runs_dir("terrain");
    let cfg = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs/g1-terrain.toml");
    let (code, _, err) = train(&tiny(&runs, 2), &["--config", cfg.to_str().unwrap(), "--run-name", "t"]);
    assert_eq!(code, 0, "{err}");
    let rows = numbers(&runs.join("t"));
    assert!(rows[1].contains_key("Episode/terrain_level"), "{:?}", rows[1].keys());
    let policy = runs.join("t/policy.safetensors");
    let (code, out, err) = afrl(&["play", "--policy", policy.to_str().unwrap(), "--config", cfg.to_str().unwrap(), "--terrain", "stairs:0.1", "--seconds", "0.5", "--robots", "1", "--json"]);
    assert_eq!(code, 0, "{err}: {out}");
    // Without the config, its 47 + 187 inputs say it is a height-scan policy: it gets its scan.
    let (code, out, err) = afrl(&["play", "--policy", policy.to_str().unwrap(), "--terrain", "stairs:0.1", "--seconds", "0.5", "--robots", "1", "--json"]);
    assert_eq!(code, 0, "{err}: {out}");
    // A blind (47-input) policy in an env whose actor sees the scan is refused with the reason.
    let blind = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/results/flat-walk/policy.safetensors");
    let (code, _, err) = afrl(&["play", "--policy", blind.to_str().unwrap(), "--config", cfg.to_str().unwrap(), "--seconds", "0.5", "--robots", "1"]);
    assert_ne!(code, 0);
    assert!(err.contains("234 observations") && err.contains("height_scan"), "{err}");
}

#[test]
fn the_linear_curriculum_raises_the_row_with_the_iteration() {
    let runs = runs_dir("linear");
    let mut sets = tiny(&runs, 6);
    sets.extend(["env.terrain.spec=\"grid\"".into(), "env.terrain.curriculum=\"linear\"".into(), "env.terrain.linear_iterations=4".into(), "env.episode_length_s=0.1".into()]);
    let (code, _, err) = train(&sets, &["--run-name", "l"]);
    assert_eq!(code, 0, "{err}");
    let levels: Vec<f64> = numbers(&runs.join("l")).iter().map(|r| r["Episode/terrain_level"].as_f64().unwrap()).collect();
    // Rows 0, 2, 5, 7 for iterations 0..4 of 4 over 10 rows, then the hardest (9).
    assert_eq!(levels[0], 0.0, "{levels:?}");
    assert!(levels.windows(2).all(|w| w[1] >= w[0]), "{levels:?}");
    assert_eq!(*levels.last().unwrap(), 9.0, "{levels:?}");
    // The linear curriculum gives every column the same row, so each kind's mean is that row;
    // the run's curves include one line per kind.
    let rows = numbers(&runs.join("l"));
    let kinds: Vec<&String> = rows[0].keys().filter(|k| k.starts_with("Episode/terrain_level/")).collect();
    assert!(kinds.len() >= 2, "one mean row per column kind: {:?}", rows[0].keys());
    for r in &rows {
        for k in &kinds {
            assert_eq!(r[k.as_str()], r["Episode/terrain_level"], "{k} in {r:?}");
        }
    }
    assert!(runs.join("l/curve_terrain_kinds.png").is_file());
    // Every episode ends within the iteration (0.1 s episodes); each kind's fall rate is a rate.
    for r in &rows {
        let falls: Vec<f64> = r.iter().filter(|(k, _)| k.starts_with("Episode/fall_rate/")).map(|(_, v)| v.as_f64().unwrap()).collect();
        assert_eq!(falls.len(), kinds.len(), "{r:?}");
        assert!(falls.iter().all(|f| (0.0..=1.0).contains(f)), "{falls:?}");
    }
}

#[test]
fn the_fuzzy_supervisor_drives_training_and_resumes_exactly() {
    let runs = runs_dir("supervisor");
    let with = |n: u64| {
        let mut s = tiny(&runs, n);
        s.push("method.supervisor.enabled=true".into());
        s
    };
    let (code, _, err) = train(&with(4), &["--run-name", "straight"]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = train(&with(2), &["--run-name", "split"]);
    assert_eq!(code, 0, "{err}");
    let ckpt = runs.join("split/checkpoints/model_2.safetensors");
    let (code, _, err) = train(&["train.iterations=4".into()], &["--resume", ckpt.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let (a, b) = (numbers(&runs.join("straight")), numbers(&runs.join("split")));
    assert_eq!(a, b, "2 + resume + 2 iterations equal 4 straight, supervisor state included");
    for r in &a {
        let m = r["Method/penalty_multiplier"].as_f64().unwrap();
        let s = r["Method/stability_index"].as_f64().unwrap();
        assert!((0.5..=4.0).contains(&m) && (0.0..=1.0).contains(&s), "{m} {s}");
    }
    // Switched off at a resume, the supervisor's state is dropped with a note and the resumed
    // iterations are fixed-weight ones (the multipliers back at 1: g1_task's unit test).
    let (code, _, err) = train(&["method.supervisor.enabled=false".into(), "train.iterations=4".into()], &["--resume", ckpt.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("its state is dropped"), "{err}");
    let rows = numbers(&runs.join("split"));
    assert_eq!(rows.len(), 4);
    assert!(rows[..2].iter().all(|r| r.contains_key("Method/penalty_multiplier")), "{rows:?}");
    assert!(rows[2..].iter().all(|r| !r.contains_key("Method/penalty_multiplier")), "{rows:?}");
    // The other way round forks a fixed-weight run into a supervised one: the supervisor starts
    // fresh and drives the resumed iterations.
    let (code, _, err) = train(&tiny(&runs, 2), &["--run-name", "plain"]);
    assert_eq!(code, 0, "{err}");
    let plain = runs.join("plain/checkpoints/model_2.safetensors");
    let (code, _, err) =
        train(&["method.supervisor.enabled=true".into(), "train.iterations=3".into()], &["--resume", plain.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("supervisor starts fresh"), "{err}");
    let rows = numbers(&runs.join("plain"));
    assert_eq!(rows.len(), 3);
    assert!(rows[..2].iter().all(|r| !r.contains_key("Method/penalty_multiplier")), "{rows:?}");
    let m = rows[2]["Method/penalty_multiplier"].as_f64().unwrap();
    assert!((0.5..=4.0).contains(&m), "{m}");
}

#[test]
fn the_supervisor_waits_for_its_start_iteration() {
    let runs = runs_dir("sup-start");
    let mut sets = tiny(&runs, 4);
    sets.extend(["method.supervisor.enabled=true".into(), "method.supervisor.start_iteration=2".into()]);
    let (code, _, err) = train(&sets, &["--run-name", "s"]);
    assert_eq!(code, 0, "{err}");
    let m: Vec<f64> = numbers(&runs.join("s")).iter().map(|r| r["Method/penalty_multiplier"].as_f64().unwrap()).collect();
    assert_eq!(&m[..2], &[1.0, 1.0], "{m:?}");
    assert!(m[2] != 1.0 && m[3] != 1.0, "{m:?}");
}

#[test]
fn the_supervisor_starts_on_a_plateau_of_the_evaluation_and_a_resume_keeps_the_start() {
    let runs = runs_dir("sup-plateau");
    let with = |n: u64| {
        let mut s = tiny(&runs, n);
        s.extend(
            [
                "method.supervisor.enabled=true",
                "method.supervisor.start_on_plateau=true",
                "train.eval.interval=1",
                "train.eval.robots=2",
                "train.eval.seconds=0.5",
                // Standing from the first evaluation, no speed counts as progress: the plateau is
                // found at the evaluation after iteration 1 + 2.
                "method.supervisor.plateau_min_survival=0",
                "method.supervisor.plateau_min_gain_mps=100",
                "method.supervisor.plateau_iterations=2",
            ]
            .map(String::from),
        );
        s
    };
    let (code, _, err) = train(&with(5), &["--run-name", "straight"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("plateau at iteration 3") && err.contains("apply from iteration 4"), "{err}");
    let rows = numbers(&runs.join("straight"));
    let supervised: Vec<f64> = rows.iter().map(|r| r["Method/supervised"].as_f64().unwrap()).collect();
    assert_eq!(supervised, [0.0, 0.0, 0.0, 1.0, 1.0]);
    let m: Vec<f64> = rows.iter().map(|r| r["Method/penalty_multiplier"].as_f64().unwrap()).collect();
    assert!(m[..3].iter().all(|&v| v == 1.0) && m[3..].iter().all(|&v| v != 1.0), "{m:?}");
    // A resume after the evaluations that stood but before the plateau reads them back from the
    // log and finds it at the same evaluation.
    let (code, _, err) = train(&with(2), &["--run-name", "split"]);
    assert_eq!(code, 0, "{err}");
    let ckpt = runs.join("split/checkpoints/model_2.safetensors");
    let (code, _, err) = train(&["train.iterations=5".into()], &["--resume", ckpt.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let split = numbers(&runs.join("split"));
    let without_eval_time = |rows: &[serde_json::Map<String, serde_json::Value>]| -> Vec<_> {
        rows.iter().map(|r| r.iter().filter(|(k, _)| k.as_str() != "Eval/seconds").map(|(k, v)| (k.clone(), v.clone())).collect::<Vec<_>>()).collect()
    };
    assert_eq!(without_eval_time(&rows), without_eval_time(&split), "2 + resume + 3 iterations equal 5 straight");
    // Without the in-training evaluation there is nothing to read a plateau from.
    let mut no_eval = with(1);
    no_eval.push("train.eval.interval=0".into());
    let (code, _, err) = train(&no_eval, &["--run-name", "bad"]);
    assert_ne!(code, 0);
    assert!(err.contains("method.supervisor.start_on_plateau") && err.contains("train.eval.interval"), "{err}");
    assert!(!runs.join("bad").exists(), "a rejected config leaves no run directory");
    let _ = std::fs::remove_dir_all(&runs);
}

/// A two-phase pipeline in `dir`: phase 1 fresh on a flat tile with the terrain controller,
/// phase 2 from phase 1 on low stairs with both controllers.
fn two_phase_pipeline(dir: &Path) -> PathBuf {
    std::fs::create_dir_all(dir.join("cfg")).unwrap();
    std::fs::write(dir.join("cfg/p1.toml"), "[env.terrain]\nspec = \"flat\"\n[method.terrain_controller]\nenabled = true\n").unwrap();
    std::fs::write(
        dir.join("cfg/p2.toml"),
        "[env.terrain]\nspec = \"stairs:0.12\"\n[method.terrain_controller]\nenabled = true\n[method.supervisor]\nenabled = true\n",
    )
    .unwrap();
    let p = dir.join("pipe.toml");
    std::fs::write(&p, "[[phase]]\nname = \"phase1\"\nconfig = \"cfg/p1.toml\"\niterations = 4\n\n[[phase]]\nname = \"phase2\"\nconfig = \"cfg/p2.toml\"\niterations = 4\n").unwrap();
    p
}

fn pipeline_args(pipe: &Path, runs: &Path) -> Vec<String> {
    let mut args: Vec<String> = vec!["pipeline".into(), "--quiet".into(), "--pipeline".into(), pipe.display().to_string(), "--run-name".into(), "af".into()];
    for s in tiny(runs, 4) {
        if !s.starts_with("train.iterations") {
            args.push("--set".into());
            args.push(s);
        }
    }
    args
}

#[test]
fn a_pipeline_runs_its_phases_and_resumes_after_a_kill_exactly() {
    // Straight through.
    let straight = runs_dir("pipe-straight");
    let pipe = two_phase_pipeline(&straight);
    let args = pipeline_args(&pipe, &straight);
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let (code, _, err) = afrl(&refs);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("phase phase2: starting from") && err.contains("phase1/checkpoints/model_4.safetensors"), "{err}");
    for ph in ["phase1", "phase2"] {
        let run = straight.join("af").join(ph);
        assert!(run.join("checkpoints/model_4.safetensors").is_file(), "{ph}");
        assert!(run.join("config.toml").is_file() && run.join("curve_losses.png").is_file(), "{ph} keeps its own config and curves");
    }
    // Phase 2 logs the terrain controller's coefficients and the supervisor's multipliers.
    let p2 = numbers(&straight.join("af/phase2"));
    assert!(p2[0].contains_key("Method/terrain_orientation_mean") && p2[0].contains_key("Method/penalty_multiplier_p90"), "{:?}", p2[0].keys());
    // The two phases in one chart; a scalar a run lacks is a named error.
    let (a, b) = (straight.join("af/phase1"), straight.join("af/phase2"));
    let png = straight.join("cmp.png");
    let (code, _, err) = afrl(&["compare", a.to_str().unwrap(), b.to_str().unwrap(), "--scalar", "Loss/value_function", "--out", png.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    let (code, _, err) = afrl(&["compare", a.to_str().unwrap(), "--scalar", "No/such", "--out", png.to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(err.contains("no scalar `No/such`"), "{err}");
    // Run again: nothing left to do.
    let (code, _, err) = afrl(&refs);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("phase phase1: done") && err.contains("phase phase2: done"), "{err}");

    // Killed in phase 1 after its first checkpoint, then run again: same numbers.
    let killed = runs_dir("pipe-killed");
    let pipe = two_phase_pipeline(&killed);
    let args = pipeline_args(&pipe, &killed);
    let ck = killed.join("af/phase1/checkpoints/model_2.safetensors");
    let mut child = Command::new(env!("CARGO_BIN_EXE_afrl")).args(&args).stdout(std::process::Stdio::null()).stderr(std::process::Stdio::null()).spawn().unwrap();
    let t0 = std::time::Instant::now();
    while !ck.is_file() && t0.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!killed.join("af/phase2").exists(), "killed during phase 1");
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let (code, _, err) = afrl(&refs);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("phase phase1: resuming from"), "{err}");
    for ph in ["phase1", "phase2"] {
        assert_eq!(numbers(&killed.join("af").join(ph)), numbers(&straight.join("af").join(ph)), "{ph} after the kill");
    }
    let _ = std::fs::remove_dir_all(&straight);
    let _ = std::fs::remove_dir_all(&killed);
}

#[test]
fn init_from_an_exported_actor_fine_tunes_with_a_fresh_critic() {
    let runs = runs_dir("init-actor");
    let walker = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/results/flat-walk/policy.safetensors");
    // A height-scan actor starts from the blind walker: its first layer is widened.
    let mut sets = tiny(&runs, 2);
    sets.push("env.terrain.spec=\"flat\"".into());
    sets.push("env.height_scan.actor=true".into());
    let (code, _, err) = train(&sets, &["--run-name", "i", "--init-from", walker.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("fresh: memory_c.weight_ih_l0") && err.contains("std"), "{err}");
    assert!(err.contains("memory.weight_ih_l0 widened from 47 to 234"), "{err}");
    let _ = std::fs::remove_dir_all(&runs);
}

#[test]
fn a_piped_run_prints_a_line_per_iteration() {
    let runs = runs_dir("piped");
    let mut args: Vec<String> = vec!["train".into(), "--run-name".into(), "p".into()];
    for s in tiny(&runs, 2) {
        args.push("--set".into());
        args.push(s);
    }
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    // No --quiet, but stdout and stderr are pipes here.
    let (code, out, err) = afrl(&refs);
    assert_eq!(code, 0, "{err}");
    assert!(out.lines().any(|l| l.starts_with("it 1 ")) && out.lines().any(|l| l.starts_with("it 2 ")), "{out}");
    let _ = std::fs::remove_dir_all(&runs);
}

#[test]
fn evaluation_during_training_logs_eval_scalars() {
    let runs = runs_dir("eval");
    let mut sets = tiny(&runs, 3);
    sets.extend(["train.eval.interval=2".to_string(), "train.eval.robots=2".into(), "train.eval.seconds=1.0".into(), r#"train.eval.terrains=["plane", "stairs:0.05"]"#.into()]);
    let (code, _, err) = train(&sets, &["--run-name", "e"]);
    assert_eq!(code, 0, "{err}");
    let rows = numbers(&runs.join("e"));
    // Evaluated at iteration 2 and at the end (3), not at 1.
    assert!(!rows[0].contains_key("Eval/plane/survival_rate"));
    for r in &rows[1..] {
        for k in ["Eval/plane/survival_rate", "Eval/plane/mean_vx_mps", "Eval/stairs:0.05/mean_steps_climbed", "Eval/seconds"] {
            assert!(r.contains_key(k), "{k} missing in {:?}", r.keys());
        }
    }
    let bad = train(&[tiny(&runs, 1), vec!["train.eval.interval=1".into(), r#"train.eval.terrains=["stairs:x"]"#.into()]].concat(), &["--run-name", "bad"]);
    assert_ne!(bad.0, 0);
    assert!(bad.2.contains("train.eval.terrains"), "{}", bad.2);
    let _ = std::fs::remove_dir_all(&runs);
}

/// Checkpoints written by session 4's afrl (the env snapshot alone on the flat task; the env
/// snapshot and the supervisor's state in their old framing on the AF-RL terrain task) still
/// resume, and continue exactly as the run that wrote them did.
#[test]
fn checkpoints_of_an_earlier_version_resume_exactly() {
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    for name in ["checkpoint-s4-flat", "checkpoint-s4"] {
        let runs = runs_dir(name);
        let run = runs.join("r");
        std::fs::create_dir_all(run.join("checkpoints")).unwrap();
        let src = fixtures.join(name);
        std::fs::copy(src.join("config.toml"), run.join("config.toml")).unwrap();
        std::fs::copy(src.join("model_1.safetensors"), run.join("checkpoints/model_1.safetensors")).unwrap();
        let scalars = std::fs::read_to_string(src.join("scalars.jsonl")).unwrap();
        std::fs::write(run.join("scalars.jsonl"), format!("{}\n", scalars.lines().next().unwrap())).unwrap();
        let ckpt = run.join("checkpoints/model_1.safetensors");
        let (code, _, err) = train(&[], &["--resume", ckpt.to_str().unwrap()]);
        assert_eq!(code, 0, "{name}: {err}");
        std::fs::write(runs.join("then.jsonl"), &scalars).unwrap();
        let (now, then) = (numbers(&run), numbers_in(&runs.join("then.jsonl")));
        assert_eq!(now.len(), 2, "{name}");
        // Scalars added since (each grid column kind's mean row) are not in the old log; every
        // scalar the original run logged must come back equal.
        let added: Vec<&String> = now[1].keys().filter(|k| !then[1].contains_key(*k)).collect();
        assert!(added.iter().all(|k| k.starts_with("Episode/terrain_level/") || k.starts_with("Episode/fall_rate/")), "{name}: new scalars {added:?}");
        let mut logged_then = now[1].clone();
        logged_then.retain(|k, _| then[1].contains_key(k));
        assert_eq!(logged_then.keys().collect::<Vec<_>>(), then[1].keys().collect::<Vec<_>>(), "{name}");
        // The fixtures were written on another VM. Resumed on an AMD EPYC VM with AVX2, the
        // run's numbers agreed with them to 2e-7 relative, not bit for bit (the floating-point
        // kernels round differently there), so they are compared to 1e-5 relative. Bit-for-bit
        // resumption on one machine is `resume_continues_exactly_where_the_run_stopped`.
        for (k, v) in &logged_then {
            let (a, b) = (v.as_f64().unwrap(), then[1][k].as_f64().unwrap());
            assert!((a - b).abs() <= 1e-5 * a.abs().max(b.abs()) + 1e-12, "{name}: {k} at iteration 2 after the resume is {a}, the original run's {b}");
        }
    }
}

#[test]
fn a_state_phase_goes_on_with_the_robots_and_optimizer_of_the_phase_before() {
    // Episodes of 15 policy steps; phase 1 ends after 8 of them.
    let run = |carry: &str| {
        let dir = runs_dir(&format!("pipe-carry-{carry}"));
        std::fs::create_dir_all(dir.join("cfg")).unwrap();
        std::fs::write(dir.join("cfg/p1.toml"), "[env]\nepisode_length_s = 0.3\n").unwrap();
        std::fs::write(dir.join("cfg/p2.toml"), "[env]\nepisode_length_s = 0.3\n[method.supervisor]\nenabled = true\n").unwrap();
        let p = dir.join("pipe.toml");
        std::fs::write(&p, format!("[[phase]]\nname = \"phase1\"\nconfig = \"cfg/p1.toml\"\niterations = 1\n\n[[phase]]\nname = \"phase2\"\nconfig = \"cfg/p2.toml\"\niterations = 2\ncarry = \"{carry}\"\n")).unwrap();
        let args = pipeline_args(&p, &dir);
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, _, err) = afrl(&refs);
        assert_eq!(code, 0, "{err}");
        (dir, refs.iter().map(|s| s.to_string()).collect::<Vec<_>>(), err)
    };
    let (state, args, err) = run("state");
    assert!(err.contains("starting from the whole state of") && err.contains("continuing the whole state of"), "{err}");
    let rows = numbers(&state.join("af/phase2"));
    assert_eq!(rows.iter().map(|r| r["iteration"].as_u64().unwrap()).collect::<Vec<_>>(), [1, 2], "the phase counts from 0");
    assert!(rows[0].contains_key("Method/penalty_multiplier"), "the supervisor switched on");
    // The robots went on: episodes begun in phase 1 end in phase 2's first iteration (steps
    // 9-16). Started from the weights alone, every robot begins anew and none is done by step 8.
    let len = rows[0]["Train/mean_episode_length"].as_f64().unwrap();
    assert!(len > 8.0, "{len}");
    let (weights, _, err) = run("weights");
    assert!(!err.contains("whole state"), "{err}");
    assert!(!numbers(&weights.join("af/phase2"))[0].contains_key("Train/mean_episode_length"));
    // Run again: done.
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let (code, _, err) = afrl(&refs);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("phase phase2: done"), "{err}");
    // A first phase has nothing to carry unless it names a checkpoint.
    std::fs::write(state.join("bad.toml"), "[[phase]]\nname = \"p\"\nconfig = \"cfg/p1.toml\"\niterations = 1\ncarry = \"state\"\n").unwrap();
    let (code, _, err) = afrl(&["pipeline", "--pipeline", state.join("bad.toml").to_str().unwrap(), "--run-name", "x", "--check"]);
    assert_ne!(code, 0);
    assert!(err.contains("needs a checkpoint to start from"), "{err}");
    let _ = std::fs::remove_dir_all(&state);
    let _ = std::fs::remove_dir_all(&weights);
}

/// `--continue-from` with the source run's seeds continues its random streams (two forks are
/// the same run); with other seeds it forks a replicate: new streams, as repeatable as any run.
/// Without `--config` a fork takes its source run's config: the forks below do not repeat the
/// source's reward scale, which the snapshot would refuse to see changed.
#[test]
fn a_fork_with_another_seed_is_a_repeatable_replicate() {
    let runs = runs_dir("fork-seed");
    let (code, _, err) = train(&[tiny(&runs, 2), vec!["env.rewards.scales.alive=0.3".into()]].concat(), &["--run-name", "r"]);
    assert_eq!(code, 0, "{err}");
    let ckpt = runs.join("r/checkpoints/model_2.safetensors");
    let ckpt = ckpt.to_str().unwrap();
    let fork = |name: &str, seed: Option<u64>| {
        let mut sets = tiny(&runs, 2);
        if let Some(s) = seed {
            sets.push(format!("train.seed={s}"));
            sets.push(format!("ppo.seed={s}"));
        }
        let (code, _, err) = train(&sets, &["--continue-from", ckpt, "--run-name", name]);
        assert_eq!(code, 0, "{err}");
        (numbers(&runs.join(name)), err)
    };
    let (same_a, err_a) = fork("same-a", None);
    let (same_b, _) = fork("same-b", None);
    assert!(!err_a.contains("new random streams"), "{err_a}");
    assert_eq!(same_a, same_b);
    let (other_a, err) = fork("other-a", Some(7));
    let (other_b, _) = fork("other-b", Some(7));
    assert!(err.contains("new random streams from train.seed = 7 and ppo.seed = 7"), "{err}");
    assert_eq!(other_a, other_b);
    assert_ne!(other_a, same_a);
}
