//! Deployment as users run it: `afrl export --format onnx` checked in tract, `afrl sim2sim` with a
//! deploy YAML on real MuJoCo, and the errors for bad input.
use afrl_policy::{Actor, Linear, Lstm};
use std::path::{Path, PathBuf};
use std::process::Command;

fn afrl(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_afrl")).args(args).output().expect("run afrl");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into(), String::from_utf8_lossy(&out.stderr).into())
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("afrl-deploy-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(rel)
}

fn walker() -> PathBuf {
    repo("docs/results/flat-walk/policy.safetensors")
}

fn json(s: &str) -> serde_json::Value {
    serde_json::from_str(s.lines().last().unwrap_or("")).unwrap_or_else(|e| panic!("not JSON ({e}): {s}"))
}

/// A deterministic pseudo-random actor of the given shape.
fn actor(inputs: usize, hidden: Option<usize>, seed: u32) -> Actor {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed as u64);
    let mut next = |n: usize, amp: f32| -> Vec<f32> { (0..n).map(|_| amp * rng.random_range(-1.0f32..1.0)).collect() };
    let memory = hidden.map(|h| Lstm { weight_ih: next(4 * h * inputs, 0.3), weight_hh: next(4 * h * h, 0.3), bias_ih: next(4 * h, 0.2), bias_hh: next(4 * h, 0.2), inputs, hidden: h });
    let first_in = hidden.unwrap_or(inputs);
    let layers = vec![
        Linear { weight: next(32 * first_in, 0.4), bias: next(32, 0.1), inputs: first_in, outputs: 32 },
        Linear { weight: next(12 * 32, 0.4), bias: next(12, 0.1), inputs: 32, outputs: 12 },
    ];
    Actor { memory, layers }
}

fn write_actor(a: &Actor, name: &str) -> PathBuf {
    let p = tmp(name);
    std::fs::write(&p, a.to_safetensors()).unwrap();
    p
}

#[test]
fn onnx_export_agrees_with_afrl_inference_in_tract_over_a_rollout() {
    // The trained walker, a height-scan LSTM actor (234 inputs) and a feed-forward actor.
    let scan = write_actor(&actor(47 + 187, Some(16), 3), "scan.safetensors");
    let mlp = write_actor(&actor(47, None, 4), "mlp.safetensors");
    for (policy, lstm) in [(walker(), 64), (scan, 16), (mlp, 0)] {
        let out = tmp(&format!("{}.onnx", policy.file_stem().unwrap().to_string_lossy()));
        let (code, stdout, stderr) = afrl(&["export", "--policy", policy.to_str().unwrap(), "--format", "onnx", "--out", out.to_str().unwrap(), "--json"]);
        assert_eq!(code, 0, "{stderr}");
        let r = json(&stdout);
        assert_eq!(r["check_steps"], 1000);
        assert_eq!(r["lstm_hidden"], lstm);
        let d = r["max_abs_action_diff"].as_f64().unwrap();
        assert!(d <= 1e-5, "{}: tract and afrl differ by {d}", policy.display());
        // The file is real ONNX protobuf: it starts with ir_version (field 1, varint) = 8.
        let bytes = std::fs::read(&out).unwrap();
        assert_eq!(&bytes[..2], &[0x08, 0x08]);
    }
}

#[test]
fn sim2sim_walks_the_walker_in_afrl_mjcf_with_unitree_loop_and_onnx_matches() {
    let yaml = repo("configs/deploy/g1-afrl-mjcf.yaml");
    let (code, stdout, stderr) = afrl(&["sim2sim", "--deploy-yaml", yaml.to_str().unwrap(), "--seconds", "10", "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let r = json(&stdout);
    assert_eq!(r["fell"], false, "{stdout}");
    assert_eq!(r["sim_dt"], 0.002);
    assert_eq!(r["decimation"], 10);
    let dx = r["mean_dx_m"].as_f64().unwrap();
    assert!(dx > 3.0, "the walker walks at 0.5 m/s in Unitree's loop: dx {dx}");

    let onnx = tmp("walker-sim2sim.onnx");
    let (code, _, stderr) = afrl(&["export", "--policy", walker().to_str().unwrap(), "--format", "onnx", "--out", onnx.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let (code, stdout, stderr) = afrl(&["sim2sim", "--deploy-yaml", yaml.to_str().unwrap(), "--policy", onnx.to_str().unwrap(), "--seconds", "10", "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let o = json(&stdout);
    assert_eq!(o["fell"], false);
    let dx_onnx = o["mean_dx_m"].as_f64().unwrap();
    assert!((dx - dx_onnx).abs() < 0.05, "ONNX and safetensors walk alike: {dx} vs {dx_onnx}");
}

#[test]
fn sim2sim_box_stairs_report_steps() {
    let yaml = repo("configs/deploy/g1-afrl-mjcf.yaml");
    // A policy that holds the default pose falls at the first riser or before; the walker climbs
    // at most a few box steps: either way the steps are counted on real boxes.
    let (code, stdout, stderr) = afrl(&["sim2sim", "--deploy-yaml", yaml.to_str().unwrap(), "--terrain", "stairs:0.1", "--seconds", "6", "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let r = json(&stdout);
    assert_eq!(r["terrain"], "stairs:0.1 (boxes)");
    let steps = r["mean_steps_climbed"].as_f64().unwrap();
    let dz = r["mean_dz_m"].as_f64().unwrap();
    assert!((dz - 0.1 * steps).abs() < 1e-9);
    assert!(steps >= 1.0, "the walker reaches the first box step (it starts 0.5 m ahead): {stdout}");
    let (code, stdout, _) = afrl(&["sim2sim", "--deploy-yaml", yaml.to_str().unwrap(), "--terrain", "stairs-down:0.05", "--seconds", "4", "--json"]);
    assert_eq!(code, 0);
    assert!(json(&stdout)["mean_steps_climbed"].as_f64().unwrap() <= 0.0);
    let (code, _, stderr) = afrl(&["sim2sim", "--deploy-yaml", yaml.to_str().unwrap(), "--terrain", "slope:0.3"]);
    assert_ne!(code, 0);
    assert!(stderr.contains("no box version"), "{stderr}");
}

/// The height scan sim2sim gives a scan policy finds the ground through the robot's own geoms:
/// on a plane every point reads the same, and none reads the clip value of a ray that never
/// reached the ground (under the pelvis of afrl's G1 a ray passes a dozen visual geoms).
#[test]
fn sim2sim_height_scan_sees_the_plane_under_the_robot() {
    let yaml = repo("configs/deploy/g1-afrl-mjcf.yaml");
    let scan = write_actor(&actor(47 + 187, Some(16), 5), "scan-sim2sim.safetensors");
    let csv = tmp("scan-obs.csv");
    let (code, _, stderr) = afrl(&["sim2sim", "--deploy-yaml", yaml.to_str().unwrap(), "--policy", scan.to_str().unwrap(), "--terrain", "plane", "--seconds", "1", "--obs-csv", csv.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut rows = 0;
    for line in text.lines() {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        assert_eq!(v.len(), 1 + 47 + 187);
        let scan = &v[48..];
        let (lo, hi) = scan.iter().fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        assert!(hi - lo < 1e-4, "t = {}: scan from {lo} to {hi} on a plane", v[0]);
        assert!(hi < 4.999, "t = {}: a ray missed the ground ({hi})", v[0]);
        rows += 1;
    }
    assert!(rows >= 5, "{rows} policy steps written");
}

#[test]
fn sim2sim_trials_start_apart_and_trial_zero_is_unitrees_start() {
    let yaml = repo("configs/deploy/g1-afrl-mjcf.yaml");
    let y = yaml.to_str().unwrap();
    let (code, one, stderr) = afrl(&["sim2sim", "--deploy-yaml", y, "--terrain", "stairs:0.1", "--seconds", "3", "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let (code, three, stderr) = afrl(&["sim2sim", "--deploy-yaml", y, "--terrain", "stairs:0.1", "--seconds", "3", "--trials", "3", "--seed", "7", "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let (one, three) = (json(&one), json(&three));
    let trials = three["per_trial"].as_array().unwrap();
    assert_eq!(trials.len(), 3);
    assert_eq!(three["robots"], 3);
    // Trial 0 is the single run, number for number.
    assert_eq!(trials[0]["start"]["dx"], 0.0);
    assert_eq!(trials[0]["dx_m"], one["mean_dx_m"], "{three}");
    assert_eq!(trials[0]["fell"], one["fell"]);
    // The others start elsewhere, within the stated ranges, and the rates are over trials.
    for t in &trials[1..] {
        let s = &t["start"];
        let (dx, dy, yaw) = (s["dx"].as_f64().unwrap(), s["dy"].as_f64().unwrap(), s["yaw"].as_f64().unwrap());
        assert!(dx != 0.0 && dx.abs() <= 0.155 && dy.abs() <= 0.3 && yaw.abs() <= 0.2, "{s}");
    }
    assert_ne!(trials[1]["dx_m"], trials[2]["dx_m"]);
    let falls = trials.iter().filter(|t| t["fell"] == true).count();
    assert_eq!(three["falls"], falls);
    assert!((three["survival_rate"].as_f64().unwrap() - (1.0 - falls as f64 / 3.0)).abs() < 1e-12);
    let steps: f64 = trials.iter().map(|t| t["steps_climbed"].as_f64().unwrap()).sum::<f64>() / 3.0;
    assert!((three["mean_steps_climbed"].as_f64().unwrap() - steps).abs() < 1e-12);
    let (code, _, stderr) = afrl(&["sim2sim", "--deploy-yaml", y, "--trials", "0"]);
    assert_ne!(code, 0);
    assert!(stderr.contains("--trials"), "{stderr}");
}

#[test]
fn sim2sim_names_bad_input() {
    let good = std::fs::read_to_string(repo("configs/deploy/g1-afrl-mjcf.yaml")).unwrap();
    let walker_abs = walker().canonicalize().unwrap();
    let good = good.replace("../../docs/results/flat-walk/policy.safetensors", walker_abs.to_str().unwrap());
    let case = |name: &str, text: &str, extra: &[&str]| -> String {
        let p = tmp(name);
        std::fs::write(&p, text).unwrap();
        let mut args = vec!["sim2sim", "--deploy-yaml", p.to_str().unwrap(), "--seconds", "1"];
        args.extend_from_slice(extra);
        let (code, _, stderr) = afrl(&args);
        assert_ne!(code, 0, "{name} must fail");
        stderr
    };
    let no_kps: String = good.lines().filter(|l| !l.starts_with("kps:")).collect::<Vec<_>>().join("\n");
    assert!(case("no-kps.yaml", &no_kps, &[]).contains("kps"), "missing key named");
    let short = good.replace("kds: [2, 2, 2, 4, 2, 2, 2, 2, 2, 4, 2, 2]", "kds: [2, 2, 2]");
    let e = case("short.yaml", &short, &[]);
    assert!(e.contains("kds") && e.contains("12"), "{e}");
    let obs = good.replace("num_obs: 47", "num_obs: 45");
    assert!(case("obs.yaml", &obs, &[]).contains("num_obs"));
    // A model that is not a floating base with 12 actuated hinges.
    let one_hinge = tmp("one-hinge.xml");
    std::fs::write(&one_hinge, r#"<mujoco><worldbody><geom type="plane" size="1 1 .1"/><body pos="0 0 1"><freejoint/><geom size=".1"/><body><joint name="j" type="hinge"/><geom size=".05"/></body></body></worldbody><actuator><motor joint="j" name="m"/></actuator></mujoco>"#).unwrap();
    let e = case("model.yaml", &good, &["--xml", one_hinge.to_str().unwrap()]);
    assert!(e.contains("nq = 8") && e.contains("nu = 1"), "{e}");
    // A policy of the wrong input size.
    let wide = write_actor(&actor(50, Some(8), 5), "wide.safetensors");
    let e = case("policy.yaml", &good, &["--policy", wide.to_str().unwrap()]);
    assert!(e.contains("expects 50 observations"), "{e}");
    // A path with Unitree's placeholder and no variable set.
    let placeholder = good.replace(walker_abs.to_str().unwrap(), "{LEGGED_GYM_ROOT_DIR}/deploy/pre_train/g1/motion.pt");
    let p = tmp("placeholder.yaml");
    std::fs::write(&p, placeholder).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_afrl")).args(["sim2sim", "--deploy-yaml", p.to_str().unwrap()]).env_remove("LEGGED_GYM_ROOT_DIR").output().unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && e.contains("LEGGED_GYM_ROOT_DIR"), "{e}");
}
