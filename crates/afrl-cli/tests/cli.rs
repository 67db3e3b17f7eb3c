//! The `afrl` binary as users run it: real MuJoCo, real files, exit codes and messages.
use std::path::PathBuf;
use std::process::Command;

fn afrl(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_afrl")).args(args).output().expect("run afrl");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into(), String::from_utf8_lossy(&out.stderr).into())
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("afrl-cli-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// A G1-shaped LSTM actor whose output is always zero: the PD controller just holds the
/// default pose, which cannot balance the robot. Each test gets its own file, since tests run in
/// parallel and one must never read another's half-written file.
fn zero_policy(tag: &str) -> PathBuf {
    let p = tmp(&format!("zero-{tag}.safetensors"));
    let shapes: [(&str, Vec<usize>); 8] = [
        ("memory.weight_ih_l0", vec![256, 47]),
        ("memory.weight_hh_l0", vec![256, 64]),
        ("memory.bias_ih_l0", vec![256]),
        ("memory.bias_hh_l0", vec![256]),
        ("actor.0.weight", vec![32, 64]),
        ("actor.0.bias", vec![32]),
        ("actor.2.weight", vec![12, 32]),
        ("actor.2.bias", vec![12]),
    ];
    let data: Vec<(String, Vec<usize>, Vec<f32>)> =
        shapes.iter().map(|(n, s)| (n.to_string(), s.clone(), vec![0.0; s.iter().product()])).collect();
    let refs: Vec<(String, Vec<usize>, &[f32])> = data.iter().map(|(n, s, d)| (n.clone(), s.clone(), d.as_slice())).collect();
    std::fs::write(&p, afrl_policy::write_f32_safetensors(&refs)).unwrap();
    p
}

#[test]
fn play_reports_json_and_a_non_balancing_policy_falls() {
    let p = zero_policy("play");
    let (code, out, err) = afrl(&["play", "--policy", p.to_str().unwrap(), "--cmd", "0.5,0,0", "--seconds", "3", "--robots", "4", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["robots"], 4);
    assert!((v["seconds"].as_f64().unwrap() - 3.0).abs() < 1e-9);
    assert_eq!(v["survival_rate"].as_f64().unwrap(), 0.0, "holding the default pose tips over: {v}");
    for k in ["mean_dx_m", "mean_vx_mps", "tracking_error_mps"] {
        assert!(v[k].as_f64().unwrap().is_finite(), "{k}: {v}");
    }
    // Deterministic: the same run gives the same numbers, also at the deploy timing.
    let (_, out2, _) = afrl(&["play", "--policy", p.to_str().unwrap(), "--seconds", "3", "--robots", "4", "--json"]);
    assert_eq!(out, out2);
    let (code, out3, err) = afrl(&["play", "--policy", p.to_str().unwrap(), "--seconds", "1", "--robots", "2", "--sim-dt", "0.002", "--decimation", "10", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v3: serde_json::Value = serde_json::from_str(out3.trim()).unwrap();
    assert_eq!(v3["sim_dt"], 0.002);
    assert_eq!(v3["decimation"], 10);
    let (code, text, _) = afrl(&["play", "--policy", p.to_str().unwrap(), "--seconds", "1", "--robots", "2"]);
    assert_eq!(code, 0);
    assert!(text.contains("survival"), "{text}");
}

#[test]
fn bad_policy_files_are_named_errors_not_panics() {
    let missing = tmp("nope.safetensors");
    let (code, _, err) = afrl(&["play", "--policy", missing.to_str().unwrap(), "--seconds", "1"]);
    assert_ne!(code, 0);
    assert!(err.contains("nope.safetensors") && !err.contains("panicked"), "{err}");
    let junk = tmp("junk.safetensors");
    std::fs::write(&junk, b"\x08\x00\x00\x00\x00\x00\x00\x00{garbage").unwrap();
    let (code, _, err) = afrl(&["play", "--policy", junk.to_str().unwrap(), "--seconds", "1"]);
    assert_ne!(code, 0);
    assert!(err.contains("not a valid safetensors") && !err.contains("panicked"), "{err}");
    // Right format, wrong tensor names.
    let wrong = tmp("wrong.safetensors");
    let d = vec![0.0f32; 12];
    std::fs::write(&wrong, afrl_policy::write_f32_safetensors(&[("policy.weight".to_string(), vec![12], &d[..])])).unwrap();
    let (code, _, err) = afrl(&["play", "--policy", wrong.to_str().unwrap(), "--seconds", "1"]);
    assert_ne!(code, 0);
    assert!(err.contains("actor.0.weight"), "{err}");
}

#[test]
fn config_errors_name_the_key() {
    let p = zero_policy("config");
    let unknown = tmp("unknown.toml");
    std::fs::write(&unknown, "[env.rewards.scales]\ntracking_lin_vell = 1.0\n").unwrap();
    let (code, _, err) = afrl(&["play", "--policy", p.to_str().unwrap(), "--config", unknown.to_str().unwrap(), "--seconds", "1"]);
    assert_ne!(code, 0);
    assert!(err.contains("tracking_lin_vell") && err.contains("unknown.toml"), "{err}");
    let range = tmp("range.toml");
    std::fs::write(&range, "[env.domain_rand]\nfriction_range = [1.25, 0.1]\n").unwrap();
    let (code, _, err) = afrl(&["play", "--policy", p.to_str().unwrap(), "--config", range.to_str().unwrap(), "--seconds", "1"]);
    assert_ne!(code, 0);
    assert!(err.contains("domain_rand.friction_range"), "{err}");
    let solver = tmp("solver.toml");
    std::fs::write(&solver, "[env.sim]\nsolver_iterations = 0\n").unwrap();
    let (code, _, err) = afrl(&["play", "--policy", p.to_str().unwrap(), "--config", solver.to_str().unwrap(), "--seconds", "1"]);
    assert_ne!(code, 0);
    assert!(err.contains("sim.solver_iterations"), "{err}");
    let (code, _, err) = afrl(&["bench", "env", "--robots", "2", "--steps", "1", "--decimation", "0"]);
    assert_ne!(code, 0);
    assert!(err.contains("sim.decimation"), "{err}");
    let (code, _, err) = afrl(&["play", "--policy", p.to_str().unwrap(), "--cmd", "0.5,zero,0"]);
    assert_ne!(code, 0);
    assert!(err.contains("zero"), "{err}");
    // The shipped config files parse and validate (every table), and build their env; the
    // pipeline files (configs/pipelines/) name existing, valid phase configs.
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    let mut dirs = vec![root];
    let mut checked = 0;
    while let Some(d) = dirs.pop() {
        for f in std::fs::read_dir(d).unwrap() {
            let f = f.unwrap().path();
            if f.is_dir() {
                dirs.push(f);
                continue;
            }
            let parent = f.parent().unwrap();
            let (code, _, err) = if parent.ends_with("pipelines") {
                afrl(&["pipeline", "--check", "--pipeline", f.to_str().unwrap(), "--run-name", "check"])
            } else if parent.ends_with("ablations") {
                afrl(&["ablate", "--check", "--config", f.to_str().unwrap()])
            } else if parent.ends_with("reports") {
                afrl(&["report", "--check", "--config", f.to_str().unwrap()])
            } else if parent.ends_with("deploy") {
                afrl(&["sim2sim", "--deploy-yaml", f.to_str().unwrap(), "--seconds", "0.1"])
            } else {
                afrl(&["bench", "env", "--config", f.to_str().unwrap(), "--robots", "1", "--steps", "1"])
            };
            assert_eq!(code, 0, "{}: {err}", f.display());
            checked += 1;
        }
    }
    assert!(checked >= 15, "{checked} config files");
}

#[test]
fn bench_env_reports_both_throughputs() {
    let (code, out, err) = afrl(&["bench", "env", "--robots", "8", "--steps", "5", "--threads", "1", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    for k in ["env_transitions_per_s", "raw_physics_transitions_per_s", "ratio"] {
        assert!(v[k].as_f64().unwrap() > 0.0, "{k}: {v}");
    }
    assert_eq!(v["threads"], 1);
}

/// `--policy` steps flat ground and the terrain with the walker's actions; without a terrain
/// there is nothing to compare, which the error says.
#[test]
fn bench_env_with_a_policy_compares_flat_and_terrain_driven_by_it() {
    let w = walker();
    let (code, out, err) = afrl(&["bench", "env", "--robots", "4", "--steps", "3", "--threads", "1", "--terrain", "stairs:0.1", "--policy", w.to_str().unwrap(), "--reps", "1", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    let d = &v["driven"];
    for k in ["terrain_over_flat", "terrain_over_flat_cpu"] {
        assert!(d[k].as_f64().unwrap() > 0.0, "{k}: {v}");
    }
    assert_eq!(d["flat_transitions_per_s"].as_array().unwrap().len(), 1, "{v}");
    let (code, _, err) = afrl(&["bench", "env", "--robots", "4", "--steps", "3", "--policy", w.to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(err.contains("--terrain"), "{err}");
}

#[test]
fn terrain_reports_requested_and_measured_and_draws_png() {
    let (code, out, err) = afrl(&["terrain", "--spec", "stairs:0.15", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    let t = &v["tiles"][0];
    assert_eq!(t["kind"], "stairs");
    assert_eq!(t["requested"], 0.15);
    assert!((t["measured"].as_f64().unwrap() - 0.15).abs() < 1e-6, "{t}");
    assert!(v["memory_bytes"].as_u64().unwrap() > 0 && v["build_seconds"].as_f64().unwrap() >= 0.0);
    let png = tmp("grid.png");
    let (code, out, err) = afrl(&["terrain", "--spec", "grid", "--out", png.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["tiles"].as_array().unwrap().len(), 40);
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    let (code, _, err) = afrl(&["terrain", "--spec", "ladder:0.1"]);
    assert_ne!(code, 0);
    assert!(err.contains("unknown terrain kind `ladder`"), "{err}");
}

#[test]
fn play_on_terrain_reports_height_gained() {
    let p = zero_policy("terrain");
    let (code, out, err) = afrl(&["play", "--policy", p.to_str().unwrap(), "--terrain", "stairs:0.1", "--seconds", "1", "--robots", "2", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["terrain"], "stairs:0.1");
    assert!(v["mean_steps_climbed"].as_f64().is_some(), "{v}");
    let (code, _, err) = afrl(&["play", "--policy", p.to_str().unwrap(), "--terrain", "stairs:x", "--seconds", "1"]);
    assert_ne!(code, 0);
    assert!(err.contains("terrain.spec"), "{err}");
}

/// `--trace` writes every robot's rows until its fall, the last one marked, and changes nothing
/// in the report; a trace path that cannot be created is a named error.
#[test]
fn play_trace_records_each_robot_until_it_falls() {
    let p = zero_policy("trace");
    let trace = tmp("trace.csv");
    let args = ["play", "--policy", p.to_str().unwrap(), "--terrain", "stairs:0.1", "--seconds", "3", "--robots", "3", "--json"];
    let (code, plain, err) = afrl(&args);
    assert_eq!(code, 0, "{err}");
    let mut with_trace = args.to_vec();
    with_trace.extend(["--trace", trace.to_str().unwrap()]);
    let (code, traced, err) = afrl(&with_trace);
    assert_eq!(code, 0, "{err}");
    assert_eq!(plain, traced, "tracing does not change the run");
    let text = std::fs::read_to_string(&trace).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[..3], ["robot", "t", "x"]);
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    for r in 0..3 {
        let mine: Vec<&Vec<f64>> = rows.iter().filter(|row| row[0] == r as f64).collect();
        // The zero policy falls within 3 s: rows up to the fall, the last one marked ended.
        assert!(mine.len() > 5 && mine.len() < 150, "robot {r}: {} rows", mine.len());
        assert_eq!(mine.last().unwrap()[col("ended")], 1.0);
        assert!(mine[..mine.len() - 1].iter().all(|row| row[col("ended")] == 0.0));
        assert!(mine.windows(2).all(|w| w[1][col("t")] > w[0][col("t")]));
        // At the start the feet stand on the tile: ankle origins a few cm above the ground.
        let first = mine[0];
        assert!(first[col("l_clear")] > 0.0 && first[col("l_clear")] < 0.1, "{first:?}");
    }
    let (code, _, err) = afrl(&["play", "--policy", p.to_str().unwrap(), "--seconds", "1", "--robots", "1", "--trace", "/nonexistent-dir/t.csv"]);
    assert_ne!(code, 0);
    assert!(err.contains("trace file /nonexistent-dir/t.csv"), "{err}");
}

#[test]
fn bench_learner_reports_update_and_inference_time() {
    let (code, out, err) = afrl(&["bench", "learner", "--robots", "8", "--steps", "4", "--threads", "1", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert!(v["update_seconds"].as_f64().unwrap() > 0.0, "{v}");
    assert!(v["inference_seconds_per_iteration"].as_f64().unwrap() > 0.0, "{v}");
    assert_eq!(v["robots"], 8);
    assert_eq!(v["symmetry"], "none");
    // Both symmetry modes run with the G1's mirror maps.
    for mode in ["augment", "mirror-loss"] {
        let (code, out, err) = afrl(&["bench", "learner", "--robots", "8", "--steps", "4", "--threads", "1", "--symmetry", mode, "--json"]);
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
        assert_eq!(v["symmetry"], mode, "{v}");
        assert!(v["update_seconds"].as_f64().unwrap() > 0.0, "{v}");
    }
    // Short episodes: padded segments hold more sequences than whole rollouts (one per robot).
    let seqs = |padded: bool| {
        let mut args = vec!["bench", "learner", "--robots", "16", "--steps", "8", "--threads", "1", "--episode-steps", "3", "--json"];
        if padded {
            args.push("--padded");
        }
        let (code, out, err) = afrl(&args);
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
        assert_eq!(v["padded"], padded, "{v}");
        v["sequences_per_epoch"].as_u64().unwrap()
    };
    assert_eq!(seqs(false), 16);
    assert!(seqs(true) > 16);
    let (code, _, err) = afrl(&["bench", "learner", "--robots", "8", "--steps", "4", "--episode-steps", "0.5", "--json"]);
    assert_ne!(code, 0);
    assert!(err.contains("--episode-steps") && !err.contains("panicked"), "{err}");
}

#[test]
fn export_refuses_files_without_an_actor() {
    let wrong = tmp("no-actor.safetensors");
    let d = vec![0.0f32; 4];
    std::fs::write(&wrong, afrl_policy::write_f32_safetensors(&[("critic.0.weight".to_string(), vec![2, 2], &d[..])])).unwrap();
    let out = tmp("out.safetensors");
    let (code, _, err) = afrl(&["export", "--policy", wrong.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(err.contains("actor.0.weight") && !out.exists(), "{err}");
}

/// The committed flat walker.
fn walker() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/results/flat-walk/policy.safetensors")
}

#[test]
fn play_fits_the_walk_on_a_single_tile_and_reports_the_edge_of_a_grid() {
    let w = walker();
    let p = w.to_str().unwrap();
    // A single tile gets a border wide enough for 20 s at 0.5 m/s: the walker walks it all.
    let (code, out, err) = afrl(&["play", "--policy", p, "--terrain", "flat", "--cmd", "0.5,0,0", "--seconds", "20", "--robots", "2", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["survival_rate"], 1.0, "{out}");
    assert_eq!(v["edge_reached"], 0, "{out}");
    assert!(v["border_m"].as_f64().unwrap() >= 12.0, "{out}");
    assert!(v["mean_dx_m"].as_f64().unwrap() > 7.5, "{out}");
    // A one-tile grid keeps its 4 m border: the walker reaches the edge (7 m) before 20 s,
    // which is reported as such, not as a fall.
    let cfg = tmp("one-tile-grid.toml");
    std::fs::write(&cfg, "[env.terrain.generator]\nnum_rows = 1\ncolumns = [{kind = \"flat\", range = [0.0, 0.0]}]\n").unwrap();
    let (code, out, err) =
        afrl(&["play", "--policy", p, "--config", cfg.to_str().unwrap(), "--terrain", "grid", "--cmd", "0.5,0,0", "--seconds", "20", "--robots", "2", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["edge_reached"], 2, "{out}");
    assert_eq!(v["falls"], 0, "{out}");
    assert_eq!(v["survival_rate"], 1.0, "{out}");
    let dx = v["mean_dx_m"].as_f64().unwrap();
    assert!(dx > 6.0 && dx < 7.5, "stopped at the edge: {out}");
}

#[test]
fn eval_reports_success_and_traversal_over_seeded_trials() {
    let w = walker();
    let p = w.to_str().unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec!["eval", "--policy", p, "--robots", "3", "--trials", "2", "--seconds", "6", "--json"];
        args.extend_from_slice(extra);
        let (code, out, err) = afrl(&args);
        assert_eq!(code, 0, "{err}");
        serde_json::from_str::<serde_json::Value>(&out).unwrap()
    };
    let v = run(&[]);
    assert_eq!(v["success_rate_mean"], 1.0, "{v}");
    assert_eq!(v["traversal_rate_mean"], 1.0, "the walker covers half of 3 m in 6 s: {v}");
    assert_eq!(v["per_trial"].as_array().unwrap().len(), 2);
    assert_eq!(run(&[]), v, "the same seed gives the same numbers");
    let other = run(&["--seed", "5"]);
    assert_ne!(other["per_trial"][0]["mean_vx_mps"], v["per_trial"][0]["mean_vx_mps"], "trials differ by seed");
    // Commanded 2 m/s, the walker stays upright more often than it covers half of 12 m
    // (measured: success 0.83, traversal 0.17, vx 0.78 m/s): lagging is not a traversal.
    let fast = run(&["--cmd", "2.0,0,0"]);
    assert!(fast["traversal_rate_mean"].as_f64().unwrap() < fast["success_rate_mean"].as_f64().unwrap(), "{fast}");
    // A policy that cannot balance fails both.
    let z = zero_policy("eval");
    let (code, out, err) = afrl(&["eval", "--policy", z.to_str().unwrap(), "--robots", "2", "--trials", "1", "--seconds", "4", "--json"]);
    assert_eq!(code, 0, "{err}");
    let zv: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(zv["success_rate_mean"], 0.0, "{zv}");
    let (code, _, err) = afrl(&["eval", "--policy", p, "--trials", "0"]);
    assert_ne!(code, 0);
    assert!(err.contains("--trials"), "{err}");
}
