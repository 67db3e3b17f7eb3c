//! `afrl eval`: the paper's success rate (section 4.2) over several seeded trials, next to a
//! traversal rate that does not count a robot that stands still.

use crate::play::{self, Conditions};
use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use std::path::PathBuf;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ConditionSet {
    /// No domain randomization, observation noise or pushes (reset noise stays, so that trials
    /// with different seeds differ).
    Nominal,
    /// The config's training randomization (friction, added mass, pushes), observation noise and
    /// reset noise.
    Randomized,
}

#[derive(Args)]
pub struct EvalArgs {
    /// Actor as safetensors (rsl_rl names or an afrl checkpoint).
    #[arg(long)]
    policy: PathBuf,
    /// Terrain spec (plane, flat, stairs:0.15, stairs-down:0.10, slope:0.3, ...).
    #[arg(long, default_value = "plane")]
    terrain: String,
    #[arg(long, default_value_t = 100)]
    robots: usize,
    #[arg(long, default_value_t = 10)]
    trials: usize,
    /// Seed of the first trial; trial k uses seed + k.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Command vx,vy,wz (m/s, m/s, rad/s).
    #[arg(long, default_value = "0.5,0,0", allow_hyphen_values = true)]
    cmd: String,
    /// Seconds per trial (the paper: 20 s = 1000 policy steps).
    #[arg(long, default_value_t = 20.0)]
    seconds: f64,
    #[arg(long, value_enum, default_value_t = ConditionSet::Nominal)]
    conditions: ConditionSet,
    /// Env config (TOML) to start from (its randomization is what `randomized` keeps).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Stairs as `heightfield` ramps or as solid `boxes` with vertical risers; default: the
    /// config's (`terrain.stairs`, heightfield).
    #[arg(long, value_parser = play::parse_stairs)]
    stairs: Option<afrl_sim::ground::StairsGeometry>,
    /// Worker threads (0 = all logical CPUs).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Print a Markdown table row.
    #[arg(long)]
    md: bool,
}

#[derive(Debug, serde::Serialize)]
struct Trial {
    seed: u64,
    success_rate: f64,
    traversal_rate: f64,
    tracking_error_mps: f64,
    mean_vx_mps: f64,
    mean_steps_climbed: Option<f64>,
}

/// Rise of a single stairs tile (None for other terrains).
/// Steps a robot spawned on a pyramid-stairs tile can reach walking out of it: the rings between
/// the central platform and the tile's edge.
fn reachable_steps(cfg: &afrl_sim::EnvConfig) -> f64 {
    let g = &cfg.terrain.generator;
    (((g.tile_size - g.platform_size) / 2.0) / g.step_width).floor().max(1.0)
}

/// SHA-256 (first 16 hex digits) of the files' contents, in order (a policy, then its config:
/// the cache keys of `report` and `ablate` depend on that order).
fn fingerprint_files(files: &[&std::path::Path]) -> Result<String> {
    use sha2::Digest;
    let mut h = sha2::Sha256::new();
    for &p in files {
        h.update(std::fs::read(p).with_context(|| format!("cannot read {}", p.display()))?);
        h.update([0u8]);
    }
    Ok(h.finalize().iter().take(8).map(|b| format!("{b:02x}")).collect())
}

/// Evaluation reports kept in a JSON file by a caller's key, so that a rerun (of `ablate`,
/// `report`) evaluates only what is new. Written after every new entry, so a kill loses nothing.
pub struct EvalCache {
    path: PathBuf,
    entries: std::collections::BTreeMap<String, serde_json::Value>,
}

impl EvalCache {
    /// The cache at `path`; a missing or unreadable file starts it empty.
    pub fn open(path: PathBuf) -> Self {
        let entries = std::fs::read_to_string(&path).ok().and_then(|s| serde_json::from_str(&s).ok()).unwrap_or_default();
        Self { path, entries }
    }

    /// The report under `key` for the policy and config files as they are now, evaluating
    /// `spec` (after printing `what`) when there is none. The key is extended by a fingerprint of
    /// the files' contents, so a policy retrained into the same path is evaluated again instead
    /// of being shown with its predecessor's numbers.
    pub fn get_or_evaluate(&mut self, key: &str, spec: &EvalSpec, what: &str) -> Result<&serde_json::Value> {
        let files: Vec<&std::path::Path> = std::iter::once(spec.policy.as_path()).chain(spec.config.as_deref()).collect();
        self.get_or_compute(key, &files, what, || evaluate(spec))
    }

    /// The same for any measurement whose result depends on `files` (policy, configs, models):
    /// `compute` runs only when nothing is stored under `key` and those files' contents.
    pub fn get_or_compute(&mut self, key: &str, files: &[&std::path::Path], what: &str, compute: impl FnOnce() -> Result<serde_json::Value>) -> Result<&serde_json::Value> {
        let key = &format!("{key}|{}", fingerprint_files(files)?);
        if !self.entries.contains_key(key) {
            eprintln!("evaluating {what}");
            let r = compute().map_err(|e| e.context(format!("evaluating {what}")))?;
            self.entries.insert(key.to_string(), r);
            std::fs::write(&self.path, serde_json::to_string_pretty(&self.entries)?)?;
        }
        Ok(&self.entries[key])
    }
}

/// One evaluation: a policy on a terrain over seeded trials.
#[derive(Clone, Debug)]
pub struct EvalSpec {
    pub policy: PathBuf,
    pub terrain: String,
    pub robots: usize,
    pub trials: usize,
    pub seed: u64,
    pub cmd: [f64; 3],
    pub seconds: f64,
    pub conditions: ConditionSet,
    pub config: Option<PathBuf>,
    /// Overrides the config's `terrain.stairs`.
    pub stairs: Option<afrl_sim::ground::StairsGeometry>,
    pub threads: usize,
}

/// The evaluation report (the JSON `afrl eval --json` prints).
pub fn evaluate(a: &EvalSpec) -> Result<serde_json::Value> {
    if a.trials == 0 {
        bail!("--trials must be at least 1");
    }
    let cmd = a.cmd;
    let conditions = match a.conditions {
        ConditionSet::Nominal => Conditions { randomize: false, noise: false, reset_noise: true },
        ConditionSet::Randomized => Conditions { randomize: true, noise: true, reset_noise: true },
    };
    let (mut cfg, actor) = play::prepare(a.config.as_deref(), &a.policy, conditions, Some(&a.terrain), cmd, a.seconds, a.robots, None, None, a.threads)?;
    if let Some(s) = a.stairs {
        cfg.terrain.stairs = s;
    }
    let commanded = cmd[0].hypot(cmd[1]) * a.seconds;
    let steps_total = reachable_steps(&cfg);
    let mut trials = Vec::new();
    for k in 0..a.trials {
        let seed = a.seed + k as u64;
        let r = play::evaluate(cfg.clone(), actor.clone(), a.robots, a.seconds, cmd, seed)?;
        let step = play::stairs_step_height(&a.terrain);
        // A traversal: no fall, and half the commanded distance covered (on stairs: half the
        // reachable steps climbed, or descended); reaching the terrain's edge counts as covered.
        let traversed = r
            .per_robot
            .iter()
            .filter(|o| {
                !o.fell
                    && (o.edge_reached
                        || match step {
                            Some(h) => (o.dz_m / h).abs() >= 0.5 * steps_total,
                            None => o.distance_m >= 0.5 * commanded,
                        })
            })
            .count();
        trials.push(Trial {
            seed,
            success_rate: r.survival_rate,
            traversal_rate: traversed as f64 / a.robots as f64,
            tracking_error_mps: r.tracking_error_mps,
            mean_vx_mps: r.mean_vx_mps,
            mean_steps_climbed: r.mean_steps_climbed,
        });
    }
    let stat = |f: &dyn Fn(&Trial) -> f64| {
        let v: Vec<f64> = trials.iter().map(f).collect();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt();
        (m, sd)
    };
    let (sm, ss) = stat(&|t| t.success_rate);
    let (tm, ts) = stat(&|t| t.traversal_rate);
    let (em, _) = stat(&|t| t.tracking_error_mps);
    let (vm, _) = stat(&|t| t.mean_vx_mps);
    let report = serde_json::json!({
        "policy": a.policy,
        "terrain": a.terrain,
        "robots": a.robots,
        "trials": a.trials,
        "seconds": a.seconds,
        "command": cmd,
        "conditions": a.conditions,
        "stairs": cfg.terrain.stairs,
        "criterion": { "min_base_height_m": cfg.evaluation.min_base_height, "max_tilt_rad": cfg.evaluation.max_tilt },
        "traversal": if play::stairs_step_height(&a.terrain).is_some() { format!("no fall and >= half of the {steps_total} reachable steps") } else { format!("no fall and >= {:.2} m covered", 0.5 * commanded) },
        "success_rate_mean": sm,
        "success_rate_std": ss,
        "traversal_rate_mean": tm,
        "traversal_rate_std": ts,
        "tracking_error_mps_mean": em,
        "mean_vx_mps": vm,
        "per_trial": trials,
    });
    Ok(report)
}

pub fn run(a: EvalArgs) -> Result<()> {
    let spec = EvalSpec {
        policy: a.policy.clone(),
        terrain: a.terrain.clone(),
        robots: a.robots,
        trials: a.trials,
        seed: a.seed,
        cmd: play::parse_cmd(&a.cmd)?,
        seconds: a.seconds,
        conditions: a.conditions,
        config: a.config.clone(),
        stairs: a.stairs,
        threads: a.threads,
    };
    let report = evaluate(&spec)?;
    let f = |k: &str| report[k].as_f64().unwrap_or(f64::NAN);
    let (sm, ss, tm, ts, vm, em) = (f("success_rate_mean"), f("success_rate_std"), f("traversal_rate_mean"), f("traversal_rate_std"), f("mean_vx_mps"), f("tracking_error_mps_mean"));
    if a.json {
        println!("{report}");
    }
    if a.md {
        println!("| {} | {:?} | {:.1} ± {:.1} % | {:.1} ± {:.1} % | {:.3} | {:.3} |", a.terrain, a.conditions, 100.0 * sm, 100.0 * ss, 100.0 * tm, 100.0 * ts, vm, em);
    }
    if !a.json && !a.md {
        println!(
            "{} on {} ({:?}, {} trials x {} robots, {} s): success {:.1} ± {:.1} %, traversal {:.1} ± {:.1} %, vx {:.3} m/s, tracking error {:.3} m/s",
            a.policy.display(),
            a.terrain,
            a.conditions,
            a.trials,
            a.robots,
            a.seconds,
            100.0 * sm,
            100.0 * ss,
            100.0 * tm,
            100.0 * ts,
            vm,
            em
        );
    }
    Ok(())
}

#[cfg(test)]
mod cache_tests {
    use super::fingerprint_files;

    #[test]
    fn the_fingerprint_follows_the_files_contents_not_their_paths() {
        let dir = std::env::temp_dir().join(format!("afrl-fingerprint-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (p, c) = (dir.join("policy.safetensors"), dir.join("config.toml"));
        std::fs::write(&p, b"weights of the first run").unwrap();
        std::fs::write(&c, b"[env]").unwrap();
        let first = fingerprint_files(&[p.as_path(), c.as_path()]).unwrap();
        assert_eq!(first, fingerprint_files(&[p.as_path(), c.as_path()]).unwrap());
        assert_ne!(first, fingerprint_files(&[p.as_path()]).unwrap(), "the config is part of it");
        std::fs::write(&p, b"weights of a retrained run").unwrap();
        assert_ne!(first, fingerprint_files(&[p.as_path(), c.as_path()]).unwrap(), "a retrained policy at the same path is another entry");
        assert!(fingerprint_files(&[dir.join("missing").as_path()]).unwrap_err().to_string().contains("missing"));
    }
}
