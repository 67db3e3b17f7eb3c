use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct BenchEnvArgs {
    /// Number of robots.
    #[arg(long, default_value_t = 1024)]
    robots: usize,
    /// Worker threads (0 = all logical CPUs).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Policy steps to time (each loop).
    #[arg(long, default_value_t = 100)]
    steps: usize,
    /// Physics time step (s).
    #[arg(long)]
    sim_dt: Option<f64>,
    /// Physics steps per policy step.
    #[arg(long)]
    decimation: Option<usize>,
    /// Env config file (TOML); defaults to the built-in G1 env config. Keys it leaves out take
    /// the env's own defaults: one model per robot, not the G1 task's 16 shared bucket models on
    /// the plane (`--shared-buckets 16` compares those).
    #[arg(long)]
    config: Option<PathBuf>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Also time the env on this terrain spec, next to flat ground.
    #[arg(long)]
    terrain: Option<String>,
    /// Also time the bare loop on MuJoCo's batch API (mjb_apply), and on rayon over data of one shared model.
    #[arg(long)]
    batch_api: bool,
    /// Also time the env with the robots' friction and added mass drawn per bucket of robots
    /// (`domain_rand.buckets = N`), a bucket's robots sharing one MuJoCo model, against
    /// per-robot draws and model copies (alternating, `--reps` times each).
    #[arg(long)]
    shared_buckets: Option<usize>,
    /// Repetitions of each side of `--shared-buckets` and of `--policy`.
    #[arg(long, default_value_t = 3)]
    reps: usize,
    /// With `--terrain`: also step flat ground and the terrain with this policy's actions
    /// (deterministic; its inference is not timed), alternating `--reps` times, so that both
    /// sides simulate walking robots as training does rather than robots that tip and lie.
    #[arg(long)]
    policy: Option<PathBuf>,
    /// With `--policy`: also step the terrain with its stairs as solid slabs with vertical
    /// risers (`terrain.stairs = "boxes"`), alternating with the other two.
    #[arg(long)]
    boxes: bool,
    /// With `--policy`: also step the terrain with each robot's heightfield window sized to the
    /// heights inside it (`terrain.tight_window = true`), alternating with the others; with
    /// `--boxes` too, one more side has both.
    #[arg(long)]
    tight_window: bool,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Per-robot draws on own model copies against bucketed draws on shared models, alternating
/// so that a change in machine load hits both sides alike.
fn compare_sharing(cfg: &afrl_sim::config::EnvConfig, buckets: usize, a: &BenchEnvArgs) -> Result<serde_json::Value> {
    let mut own_cfg = cfg.clone();
    own_cfg.share_models = false;
    own_cfg.domain_rand.buckets = 0;
    let mut shared_cfg = cfg.clone();
    shared_cfg.share_models = true;
    shared_cfg.domain_rand.buckets = buckets;
    let models = afrl_sim::VecEnv::new(shared_cfg.clone(), a.robots, a.seed)?.num_shared_models();
    let (mut own, mut shared, mut own_cpu, mut shared_cpu) = (vec![], vec![], vec![], vec![]);
    for _ in 0..a.reps.max(1) {
        let (w, c) = afrl_sim::bench::bench_env_timed(own_cfg.clone(), a.robots, a.steps, a.seed)?;
        own.push(w);
        own_cpu.push(c);
        let (w, c) = afrl_sim::bench::bench_env_timed(shared_cfg.clone(), a.robots, a.steps, a.seed)?;
        shared.push(w);
        shared_cpu.push(c);
    }
    Ok(serde_json::json!({
        "buckets": buckets,
        "shared_models": models,
        "own_models_transitions_per_s": own,
        "shared_models_transitions_per_s": shared,
        "shared_over_own": mean(&shared) / mean(&own),
        "own_models_transitions_per_cpu_s": own_cpu,
        "shared_models_transitions_per_cpu_s": shared_cpu,
        "shared_over_own_cpu": mean(&shared_cpu) / mean(&own_cpu),
    }))
}

/// Flat ground against `terrain`, both stepped with `policy`'s actions, alternating.
fn compare_driven(cfg: &afrl_sim::config::EnvConfig, terrain: &str, policy: &std::path::Path, a: &BenchEnvArgs) -> Result<serde_json::Value> {
    let actor = afrl_policy::Actor::load(policy)?;
    let mut flat = cfg.clone();
    flat.terrain.spec = "plane".into();
    let mut rough = cfg.clone();
    rough.terrain.spec = terrain.to_string();
    rough.terrain.stairs = afrl_sim::ground::StairsGeometry::Heightfield;
    rough.terrain.tight_window = false;
    // Each side is (JSON name, config); the first two are always stepped.
    let mut sides = vec![("flat", flat), ("terrain", rough.clone())];
    if a.boxes {
        let mut c = rough.clone();
        c.terrain.stairs = afrl_sim::ground::StairsGeometry::Boxes;
        sides.push(("boxes", c));
    }
    if a.tight_window {
        let mut c = rough.clone();
        c.terrain.tight_window = true;
        sides.push(("tight_window", c));
    }
    // Both, as `configs/g1-terrain.toml` trains: the heightfield under the slabs is lowered to
    // each tile's floor, so a tight window can shrink even around a pyramid of slabs.
    if a.boxes && a.tight_window {
        let mut c = rough;
        c.terrain.stairs = afrl_sim::ground::StairsGeometry::Boxes;
        c.terrain.tight_window = true;
        sides.push(("boxes_tight_window", c));
    }
    for (_, c) in sides.iter_mut() {
        crate::play::fit_height_scan(c, &actor);
        crate::play::check_actor(c, &actor, &policy.display().to_string())?;
        c.validate()?;
    }
    let (mut wall, mut cpu, mut physics) = (vec![vec![]; sides.len()], vec![vec![]; sides.len()], vec![vec![]; sides.len()]);
    for _ in 0..a.reps.max(1) {
        for (k, (_, c)) in sides.iter().enumerate() {
            let mut p = afrl_policy::BatchPolicy::new(actor.clone(), a.robots);
            let mut act = |env: &afrl_sim::VecEnv, out: &mut [f32]| {
                p.reset(env.dones());
                p.act(env.obs(), out).expect("the actor's sizes were checked");
            };
            let r = afrl_sim::bench::bench_env_driven(c.clone(), a.robots, a.steps, a.seed, &mut act)?;
            wall[k].push(r.transitions_per_s);
            cpu[k].push(r.transitions_per_cpu_s);
            physics[k].push(r.physics_us_per_transition);
        }
    }
    let mut v = serde_json::json!({ "policy": policy.display().to_string() });
    for (k, (name, _)) in sides.iter().enumerate() {
        v[format!("{name}_transitions_per_s")] = wall[k].clone().into();
        v[format!("{name}_transitions_per_cpu_s")] = cpu[k].clone().into();
        v[format!("{name}_physics_us_per_transition")] = physics[k].clone().into();
        if k > 0 {
            v[format!("{name}_over_flat")] = (mean(&wall[k]) / mean(&wall[0])).into();
            v[format!("{name}_over_flat_cpu")] = (mean(&cpu[k]) / mean(&cpu[0])).into();
            // The side's rate if afrl's own env work were free there: flat's whole CPU time
            // against this side's MuJoCo time alone, a ceiling for `_over_flat_cpu`.
            v[format!("{name}_over_flat_cpu_ceiling")] = (1e6 / mean(&cpu[0]) / mean(&physics[k])).into();
        }
        if k > 1 {
            v[format!("{name}_over_heightfield")] = (mean(&wall[k]) / mean(&wall[1])).into();
        }
    }
    Ok(v)
}

pub fn run(a: BenchEnvArgs) -> Result<()> {
    let mut cfg = crate::config_file::env_config(a.config.as_deref())?;
    cfg.threads = a.threads;
    if let Some(dt) = a.sim_dt {
        cfg.sim.dt = dt;
    }
    if let Some(d) = a.decimation {
        cfg.sim.decimation = d;
    }
    cfg.validate()?;
    let terrain = match &a.terrain {
        Some(spec) => {
            let mut tc = cfg.clone();
            tc.terrain.spec = spec.clone();
            tc.validate()?;
            Some(afrl_sim::bench::bench_env_only(tc, a.robots, a.steps, a.seed)?)
        }
        None => None,
    };
    let driven = match (&a.policy, &a.terrain) {
        (Some(_), None) => anyhow::bail!("--policy compares flat ground with a terrain: give --terrain SPEC too"),
        (None, _) if a.boxes || a.tight_window => anyhow::bail!("--boxes and --tight-window add a side to --policy's comparison: give --terrain SPEC --policy P too"),
        (Some(p), Some(spec)) => Some(compare_driven(&cfg, spec, p, &a)?),
        _ => None,
    };
    let sharing = match a.shared_buckets {
        Some(0) => anyhow::bail!("--shared-buckets must be at least 1"),
        Some(b) if cfg.terrain.parsed_spec()? != afrl_terrain::TerrainSpec::Plane => {
            anyhow::bail!("--shared-buckets {b}: models are shared only on the plane (each terrain robot's model holds its heightfield window); this config's terrain is `{}`", cfg.terrain.spec)
        }
        Some(b) => Some(compare_sharing(&cfg, b, &a)?),
        None => None,
    };
    let r = afrl_sim::bench::bench_env(cfg, a.robots, a.steps, a.seed, a.batch_api)?;
    if a.json {
        let mut v = serde_json::to_value(&r)?;
        if let (Some(spec), Some(t)) = (&a.terrain, terrain) {
            v["terrain"] = spec.clone().into();
            v["terrain_env_transitions_per_s"] = t.into();
            v["terrain_over_flat"] = (t / r.env_transitions_per_s).into();
        }
        if let Some(c) = &sharing {
            v["model_sharing"] = c.clone();
        }
        if let Some(d) = &driven {
            v["driven"] = d.clone();
        }
        println!("{v}");
    } else {
        if let Some(c) = &sharing {
            println!(
                "{} buckets, {} shared models: env {:.2} x per-robot copies in wall time, {:.2} x in CPU time (own {:?}, shared {:?} transitions/s)",
                c["buckets"], c["shared_models"], c["shared_over_own"].as_f64().unwrap_or(f64::NAN), c["shared_over_own_cpu"].as_f64().unwrap_or(f64::NAN), c["own_models_transitions_per_s"], c["shared_models_transitions_per_s"]
            );
        }
        if let (Some(spec), Some(t)) = (&a.terrain, terrain) {
            println!("on {spec}: env {t:.0} transitions/s ({:.2} x flat)", t / r.env_transitions_per_s);
        }
        if let (Some(spec), Some(d)) = (&a.terrain, &driven) {
            println!(
                "driven by {}: {spec} {:.2} x flat in wall time, {:.2} x in CPU time (flat {}, terrain {} transitions/s)",
                d["policy"], d["terrain_over_flat"].as_f64().unwrap_or(f64::NAN), d["terrain_over_flat_cpu"].as_f64().unwrap_or(f64::NAN), d["flat_transitions_per_s"], d["terrain_transitions_per_s"]
            );
            if let Some(x) = d["tight_window_over_flat"].as_f64() {
                println!(
                    "  {spec} with tight windows: {x:.2} x flat, {:.2} x the full-range windows ({} transitions/s)",
                    d["tight_window_over_heightfield"].as_f64().unwrap_or(f64::NAN),
                    d["tight_window_transitions_per_s"]
                );
            }
            if let Some(x) = d["boxes_over_flat"].as_f64() {
                println!(
                    "  {spec} with stairs as slabs: {x:.2} x flat, {:.2} x the heightfield stairs ({} transitions/s)",
                    d["boxes_over_heightfield"].as_f64().unwrap_or(f64::NAN),
                    d["boxes_transitions_per_s"]
                );
            }
            if let Some(x) = d["boxes_tight_window_over_flat"].as_f64() {
                println!(
                    "  {spec} with slabs and tight windows: {x:.2} x flat, {:.2} x the heightfield stairs ({} transitions/s)",
                    d["boxes_tight_window_over_heightfield"].as_f64().unwrap_or(f64::NAN),
                    d["boxes_tight_window_transitions_per_s"]
                );
            }
            let us = |name: &str| d[format!("{name}_physics_us_per_transition")].as_array().map(|v| v.iter().filter_map(|x| x.as_f64()).sum::<f64>() / v.len().max(1) as f64);
            for name in ["terrain", "tight_window", "boxes", "boxes_tight_window"] {
                if let (Some(t), Some(f)) = (us(name), us("flat")) {
                    println!(
                        "  MuJoCo's stepping, {name}: {t:.1} us per transition against flat's {f:.1} us ({:.2} x); with afrl's own env work free there, at most {:.2} x flat in CPU time",
                        t / f, d[format!("{name}_over_flat_cpu_ceiling")].as_f64().unwrap_or(f64::NAN)
                    );
                }
            }
        }
        println!(
            "{} robots, {} threads, dt {} x {}: env {:.0} transitions/s, bare MuJoCo {:.0} transitions/s ({:.0} physics steps/s), ratio {:.3}",
            r.robots, r.threads, r.sim_dt, r.decimation, r.env_transitions_per_s, r.raw_physics_transitions_per_s, r.raw_physics_steps_per_s, r.ratio
        );
        if let Some(b) = r.mjb_apply_transitions_per_s {
            println!("bare loop on MuJoCo's batch API (mjb_apply): {b:.0} transitions/s");
        }
        if let Some(b) = r.shared_model_transitions_per_s {
            println!("bare loop on rayon over data of one shared model: {b:.0} transitions/s");
        }
    }
    Ok(())
}
