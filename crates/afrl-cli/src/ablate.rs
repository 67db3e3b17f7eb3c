//! `afrl ablate`: the ablation study of the paper's section 5 (Figure 9, Tables 10-11) as one
//! resumable command. Every variant is trained for every seed (as `afrl pipeline` runs, one
//! after another or `--jobs` side by side), each final policy is evaluated with `afrl eval`'s
//! protocol, and the results are written: `ablation.json`, `ablation.md` (success tables and
//! convergence speed), and the Figure-9 style curves (mean and min-max band over seeds, against
//! iterations and against wall time). Rerun after a kill: finished training phases and
//! evaluations are skipped, the interrupted phase resumes from its last checkpoint.

use crate::eval::{ConditionSet, EvalCache, EvalSpec};
use afrl_method::phases::{checkpoint_path, PhaseSpec, PipelineFile};
use anyhow::{bail, Context, Result};
use clap::Args;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct AblateArgs {
    /// Ablation file (TOML): seeds, [[variant]] tables, [eval], [level]; see configs/ablation.toml.
    #[arg(long)]
    config: PathBuf,
    /// Directory name under runs/ (rerun with the same name to resume).
    #[arg(long, default_value = "ablation")]
    run_name: String,
    /// Training runs side by side (each with one env thread); 1 runs them one after another.
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Override one config value in every variant's every phase (e.g. train.num_robots=512).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Check the file, the variants' configs and their budgets, then exit.
    #[arg(long)]
    check: bool,
    /// Skip training: evaluate and report what the runs have so far (unfinished runs are
    /// reported from their latest checkpoint and marked so).
    #[arg(long)]
    report_only: bool,
    /// Where ablation.json, ablation.md and the figures go (default: the run directory).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Only these of the file's seeds, e.g. `--seeds 1 --report-only` to report the seeds
    /// finished so far while the others still train.
    #[arg(long, value_delimiter = ',')]
    seeds: Vec<u64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct AblationFile {
    seeds: Vec<u64>,
    /// --set overrides for every variant (the user's --set come after these).
    #[serde(default)]
    sets: Vec<String>,
    variant: Vec<Variant>,
    eval: EvalTable,
    level: Level,
    /// Variant the others' convergence speed is divided by (default: the first).
    #[serde(default)]
    reference: Option<String>,
    /// More logged scalars drawn like Figure 9 against iterations (e.g. the stairs column's
    /// terrain row), each into `curve-NAME.png`.
    #[serde(default)]
    curves: Vec<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Variant {
    name: String,
    /// A pipeline file (several phases) ...
    #[serde(default)]
    pipeline: Option<PathBuf>,
    /// ... or one training config with its iterations.
    #[serde(default)]
    config: Option<PathBuf>,
    #[serde(default)]
    iterations: Option<u64>,
    /// Extra --set overrides of this variant.
    #[serde(default)]
    sets: Vec<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EvalTable {
    terrains: Vec<String>,
    #[serde(default = "default_robots")]
    robots: usize,
    #[serde(default = "default_trials")]
    trials: usize,
    #[serde(default = "default_seconds")]
    seconds: f64,
    #[serde(default)]
    conditions: Conditions,
}

#[derive(Debug, Default, Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum Conditions {
    #[default]
    Nominal,
    Randomized,
}

/// The convergence criterion: the first iteration at which a logged scalar reaches a threshold.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Level {
    scalar: String,
    threshold: f64,
    /// Moving average over this many logged values before comparing (1: raw).
    #[serde(default = "default_window")]
    window: usize,
}

fn default_robots() -> usize {
    100
}
fn default_trials() -> usize {
    3
}
fn default_seconds() -> f64 {
    20.0
}
fn default_window() -> usize {
    1
}

/// One variant resolved to phases, with its transition budget.
struct Plan {
    name: String,
    pipeline: PipelineFile,
    pipeline_path: PathBuf,
    sets: Vec<String>,
    transitions: u64,
    /// (earlier variant, phases): this variant's first phases are that variant's, trained once
    /// per seed and shared (same configs, iterations and overrides).
    shares: Option<(usize, usize)>,
}

fn load(path: &Path, user_sets: &[String], root: &Path) -> Result<(AblationFile, Vec<Plan>)> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let f: AblationFile = toml::from_str(&text).map_err(|e| anyhow::anyhow!("ablation file {}: {}", path.display(), e.to_string().trim_end()))?;
    let base = path.parent().unwrap_or(Path::new("."));
    if f.seeds.is_empty() || f.variant.is_empty() || f.eval.terrains.is_empty() {
        bail!("ablation file {}: needs at least one seed, one [[variant]] and one [eval] terrain", path.display());
    }
    if f.level.window == 0 {
        bail!("ablation file {}: level.window must be at least 1", path.display());
    }
    let mut names = std::collections::HashSet::new();
    let mut plans = Vec::new();
    for v in &f.variant {
        if v.name.is_empty() || v.name.contains('/') || v.name.starts_with('.') || !names.insert(v.name.clone()) {
            bail!("variant name `{}` must be a plain, unique directory name", v.name);
        }
        let (pipeline, pipeline_path) = match (&v.pipeline, &v.config, v.iterations) {
            (Some(p), None, None) => {
                let p = base.join(p);
                (PipelineFile::load(&p)?, p)
            }
            (None, Some(c), Some(it)) => {
                // One phase: a generated pipeline file in the run directory, so the run
                // resumes exactly like a pipeline.
                let config = std::fs::canonicalize(base.join(c)).with_context(|| format!("variant `{}`: config {}", v.name, base.join(c).display()))?;
                let p = PipelineFile { phase: vec![PhaseSpec { name: "train".into(), config, iterations: it, init_from: None, carry: Default::default() }] };
                let file = root.join(format!("{}.pipeline.toml", v.name));
                (p, file)
            }
            _ => bail!("variant `{}`: give either `pipeline`, or `config` and `iterations`", v.name),
        };
        let mut sets = f.sets.clone();
        sets.extend(v.sets.iter().cloned());
        sets.extend(user_sets.iter().cloned());
        let mut transitions = 0;
        for ph in &pipeline.phase {
            let cfg = crate::config_file::load_with_sets(Some(&ph.config), &sets).with_context(|| format!("variant `{}`, phase `{}`", v.name, ph.name))?;
            transitions += ph.iterations * (cfg.train.num_robots * cfg.ppo.num_steps_per_env) as u64;
        }
        // The longest run of leading phases identical to an earlier variant's.
        let shares = plans
            .iter()
            .enumerate()
            .filter(|(_, q): &(usize, &Plan)| q.sets == sets)
            .map(|(u, q)| (u, q.pipeline.phase.iter().zip(&pipeline.phase).take_while(|(a, b)| a == b).count()))
            .filter(|&(_, k)| k > 0)
            .max_by_key(|&(_, k)| k);
        plans.push(Plan { name: v.name.clone(), pipeline, pipeline_path, sets, transitions, shares });
    }
    if let Some(r) = &f.reference {
        if !plans.iter().any(|p| &p.name == r) {
            bail!("reference `{r}` is not a variant");
        }
    }
    Ok((f, plans))
}

pub fn run(a: AblateArgs) -> Result<()> {
    if a.jobs == 0 {
        bail!("--jobs must be at least 1");
    }
    if a.run_name.is_empty() || a.run_name.contains('/') || a.run_name.starts_with('.') {
        bail!("--run-name `{}` must be a plain directory name", a.run_name);
    }
    let root = PathBuf::from("runs").join(&a.run_name);
    let (mut file, plans) = load(&a.config, &a.sets, &root)?;
    if !a.seeds.is_empty() {
        if let Some(s) = a.seeds.iter().find(|s| !file.seeds.contains(s)) {
            bail!("--seeds: seed {s} is not one of {}'s seeds {:?}", a.config.display(), file.seeds);
        }
        file.seeds.retain(|s| a.seeds.contains(s));
    }
    let budget = plans[0].transitions;
    for p in &plans {
        let shared = p.shares.map_or(String::new(), |(u, k)| format!(", first {k} phase(s) shared with {}", plans[u].name));
        println!("variant {:<28} {} phase(s), {:.1}M transitions{shared}", p.name, p.pipeline.phase.len(), p.transitions as f64 / 1e6);
    }
    if let Some(p) = plans.iter().find(|p| p.transitions != budget) {
        bail!("variant `{}` trains {} transitions, `{}` {}: an ablation compares variants under the same budget", p.name, p.transitions, plans[0].name, budget);
    }
    if a.check {
        println!("{}: {} variants x {} seeds, budget {:.1}M transitions each, valid", a.config.display(), plans.len(), file.seeds.len(), budget as f64 / 1e6);
        return Ok(());
    }
    std::fs::create_dir_all(&root)?;
    if !a.report_only {
        train_all(&plans, &file.seeds, &root, a.jobs)?;
    }
    let results = evaluate_all(&file, &plans, &root)?;
    let out = a.out.clone().unwrap_or_else(|| root.clone());
    std::fs::create_dir_all(&out)?;
    report(&file, &plans, &results, &out, budget, &a)?;
    Ok(())
}

/// `curve-Episode-terrain_level-stairs.png` for `Episode/terrain_level/stairs`.
pub fn curve_file(scalar: &str) -> String {
    let name: String = scalar.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' || c == '.' { c } else { '-' }).collect();
    format!("curve-{name}.png")
}

fn seed_dir(root: &Path, variant: &str, seed: u64) -> PathBuf {
    root.join(variant).join(format!("seed{seed}"))
}

/// Runs every (variant, seed) pipeline as a child `afrl pipeline`, `jobs` at a time; each
/// child's output goes to its seed directory's `train.log`.
fn train_all(plans: &[Plan], seeds: &[u64], root: &Path, jobs: usize) -> Result<()> {
    let exe = std::env::current_exe()?;
    for p in plans {
        if !p.pipeline_path.is_file() || p.pipeline_path.starts_with(root) {
            std::fs::write(&p.pipeline_path, toml::to_string(&p.pipeline)?)?;
        }
    }
    // Seed-major: an ablation stopped part-way has whole seeds of every variant to compare,
    // not all seeds of the first variants and none of the last.
    let mut queue = Vec::new();
    for &s in seeds {
        for p in plans {
            queue.push((p, s));
        }
    }
    // A variant that shares leading phases waits for the variant that trains them (same seed).
    let index = |name: &str| plans.iter().position(|p| p.name == name).unwrap();
    let mut done: std::collections::HashSet<(usize, u64)> = std::collections::HashSet::new();
    let mut running: Vec<(String, (usize, u64), std::process::Child)> = Vec::new();
    let mut failed = Vec::new();
    let mut waiting: Vec<(&Plan, u64)> = queue;
    while !waiting.is_empty() || !running.is_empty() {
        while running.len() < jobs {
            let ready = waiting.iter().position(|(p, s)| p.shares.is_none_or(|(u, _)| done.contains(&(u, *s))));
            let Some(k) = ready else { break };
            let (p, seed) = waiting.remove(k);
            let dir = seed_dir(root, &p.name, seed);
            std::fs::create_dir_all(&dir)?;
            if let Some((u, phases)) = p.shares {
                for ph in &p.pipeline.phase[..phases] {
                    let link = dir.join(&ph.name);
                    if std::fs::symlink_metadata(&link).is_err() {
                        let target = PathBuf::from("../..").join(&plans[u].name).join(format!("seed{seed}")).join(&ph.name);
                        std::os::unix::fs::symlink(&target, &link).with_context(|| format!("linking {} to {}", link.display(), target.display()))?;
                        eprintln!("{} seed {seed}: phase {} shared with {}", p.name, ph.name, plans[u].name);
                    }
                }
            }
            let dir = seed_dir(root, &p.name, seed);
            std::fs::create_dir_all(&dir)?;
            let log = std::fs::OpenOptions::new().create(true).append(true).open(dir.join("train.log"))?;
            let mut cmd = std::process::Command::new(&exe);
            cmd.args(["pipeline", "--pipeline"]).arg(&p.pipeline_path).args(["--run-name", &format!("seed{seed}"), "--quiet"]);
            let mut sets = p.sets.clone();
            sets.push(format!("train.runs_dir={:?}", root.join(&p.name).display().to_string()));
            sets.push(format!("train.seed={seed}"));
            sets.push(format!("ppo.seed={seed}"));
            if jobs > 1 {
                sets.push("env.threads=1".into());
                cmd.env("RAYON_NUM_THREADS", "1");
            }
            for s in &sets {
                cmd.args(["--set", s]);
            }
            let child = cmd.stdout(log.try_clone()?).stderr(log).spawn().with_context(|| format!("starting {} seed {seed}", p.name))?;
            eprintln!("training {} seed {seed} (log: {})", p.name, dir.join("train.log").display());
            running.push((format!("{} seed {seed}", p.name), (index(&p.name), seed), child));
        }
        if running.is_empty() {
            // What still waits depends on a run that failed.
            for (p, s) in waiting.drain(..) {
                failed.push(format!("{} seed {s} (its shared phases did not train)", p.name));
            }
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(500));
        let mut k = 0;
        while k < running.len() {
            if let Some(status) = running[k].2.try_wait()? {
                let (name, job, _) = running.remove(k);
                if status.success() {
                    eprintln!("{name}: trained");
                    done.insert(job);
                } else {
                    eprintln!("{name}: training failed ({status}); see its train.log");
                    failed.push(name);
                }
            } else {
                k += 1;
            }
        }
        if crate::train::stop_requested() {
            // Ctrl-C reached the children too (same process group); they checkpoint and exit.
            for (_, _, c) in running.iter_mut() {
                let _ = c.wait();
            }
            bail!("stopped; run the same command again to resume");
        }
    }
    if !failed.is_empty() {
        bail!("training failed for: {}", failed.join(", "));
    }
    Ok(())
}

/// One seed of one variant: where its policy is, how far it got, its curves and evaluation.
struct SeedResult {
    seed: u64,
    run_dir: PathBuf,
    finished: bool,
    wall_time_s: f64,
    /// (global iteration, wall time s, scalar row) over all phases.
    rows: Vec<(f64, f64, serde_json::Map<String, serde_json::Value>)>,
    eval: BTreeMap<String, serde_json::Value>,
}

fn evaluate_all(file: &AblationFile, plans: &[Plan], root: &Path) -> Result<BTreeMap<String, Vec<SeedResult>>> {
    let mut all = BTreeMap::new();
    for p in plans {
        let mut seeds = Vec::new();
        for &seed in &file.seeds {
            let dir = seed_dir(root, &p.name, seed);
            let (mut rows, mut it0, mut t0) = (Vec::new(), 0.0, 0.0);
            let mut policy = None;
            // The env config of the phase the policy comes from (its observation settings).
            let mut policy_cfg = None;
            let mut finished = true;
            for ph in &p.pipeline.phase {
                let pdir = dir.join(&ph.name);
                let scalars = afrl_runlog::read_jsonl(&pdir.join("scalars.jsonl")).unwrap_or_default();
                let mut last = (0.0, 0.0);
                for r in scalars {
                    let (Some(i), Some(t)) = (r.get("iteration").and_then(|v| v.as_f64()), r.get("Train/wall_time_s").and_then(|v| v.as_f64())) else { continue };
                    last = (i, t);
                    rows.push((it0 + i, t0 + t, r));
                }
                it0 += last.0;
                t0 += last.1;
                let done = checkpoint_path(&pdir, ph.iterations);
                if done.is_file() {
                    policy = Some(done);
                    policy_cfg = Some(pdir.join("config.toml"));
                } else {
                    finished = false;
                    if let afrl_method::phases::PhaseState::Started { checkpoint, .. } = afrl_method::phases::phase_state(&pdir) {
                        policy = Some(checkpoint);
                        policy_cfg = Some(pdir.join("config.toml"));
                    }
                    break;
                }
            }
            let mut eval = BTreeMap::new();
            if let Some(policy) = &policy {
                // Evaluations are cached next to the run, keyed by policy file and terrain.
                let mut cache = EvalCache::open(dir.join("eval.json"));
                for terrain in &file.eval.terrains {
                    let key = format!("{}|{terrain}|{}x{}x{}|{:?}", policy.display(), file.eval.robots, file.eval.trials, file.eval.seconds, file.eval.conditions);
                    let spec = EvalSpec {
                        policy: policy.clone(),
                        terrain: terrain.clone(),
                        robots: file.eval.robots,
                        trials: file.eval.trials,
                        seed: 0,
                        cmd: [0.5, 0.0, 0.0],
                        seconds: file.eval.seconds,
                        conditions: match file.eval.conditions {
                            Conditions::Nominal => ConditionSet::Nominal,
                            Conditions::Randomized => ConditionSet::Randomized,
                        },
                        config: policy_cfg.clone().filter(|c| c.is_file()),
                        stairs: None,
                        threads: 0,
                    };
                    let r = cache.get_or_evaluate(&key, &spec, &format!("{} seed {seed} on {terrain}", p.name))?;
                    eval.insert(terrain.clone(), r.clone());
                }
            }
            seeds.push(SeedResult { seed, run_dir: dir, finished: finished && policy.is_some(), wall_time_s: t0, rows, eval });
        }
        all.insert(p.name.clone(), seeds);
    }
    Ok(all)
}

fn moving_mean(v: &[f64], w: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(v.len());
    let mut sum = 0.0;
    for i in 0..v.len() {
        sum += v[i];
        if i >= w {
            sum -= v[i - w];
        }
        out.push(sum / (i + 1).min(w) as f64);
    }
    out
}

/// First (iteration, wall time) at which the smoothed scalar reaches the threshold.
fn time_to_level(s: &SeedResult, level: &Level) -> Option<(f64, f64)> {
    let pts: Vec<(f64, f64, f64)> = s.rows.iter().filter_map(|(i, t, r)| Some((*i, *t, r.get(&level.scalar)?.as_f64()?))).collect();
    let smooth = moving_mean(&pts.iter().map(|p| p.2).collect::<Vec<_>>(), level.window);
    pts.iter().zip(smooth).find(|(_, v)| *v >= level.threshold).map(|(p, _)| (p.0, p.1))
}

/// How a seed's logged values are smoothed before the band is drawn.
#[derive(Clone, Copy)]
enum Smooth {
    /// Moving mean over this many logged values (the level's own window for the level's scalar,
    /// so the curve crosses the threshold where the table says).
    Values(usize),
    /// Mean of the values logged in the last this many iterations: dense scalars are averaged,
    /// a sparse one (an evaluation every 50 iterations) is drawn as it is.
    Iterations(f64),
}

/// Mean and min-max over seeds of a scalar, each seed's values smoothed first, on a common grid
/// of `x` (iteration or wall time).
fn band(seeds: &[SeedResult], scalar: &str, smooth: Smooth, by_wall: bool, label: &str) -> Option<afrl_plot::Band> {
    let curves: Vec<Vec<(f64, f64)>> = seeds
        .iter()
        .map(|s| {
            let pts: Vec<(f64, f64, f64)> = s.rows.iter().filter_map(|(i, t, r)| Some((*i, if by_wall { *t / 60.0 } else { *i }, r.get(scalar)?.as_f64()?))).collect();
            let values: Vec<f64> = pts.iter().map(|p| p.2).collect();
            let sm = match smooth {
                Smooth::Values(w) => moving_mean(&values, w),
                Smooth::Iterations(span) => (0..pts.len())
                    .map(|k| {
                        let from = pts[..=k].partition_point(|p| p.0 <= pts[k].0 - span);
                        values[from..=k].iter().sum::<f64>() / (k + 1 - from) as f64
                    })
                    .collect(),
            };
            pts.iter().zip(sm).map(|(p, v)| (p.1, v)).collect()
        })
        .filter(|c: &Vec<(f64, f64)>| !c.is_empty())
        .collect();
    if curves.is_empty() {
        return None;
    }
    // The common grid: up to where the shortest curve ends, 200 points.
    let end = curves.iter().map(|c| c.last().unwrap().0).fold(f64::INFINITY, f64::min);
    let start = curves.iter().map(|c| c[0].0).fold(f64::NEG_INFINITY, f64::max);
    if !(end > start) {
        return None;
    }
    let at = |c: &[(f64, f64)], x: f64| -> f64 {
        let k = c.partition_point(|p| p.0 < x).min(c.len() - 1);
        if k == 0 {
            return c[0].1;
        }
        let (a, b) = (c[k - 1], c[k]);
        if b.0 == a.0 { b.1 } else { a.1 + (b.1 - a.1) * (x - a.0) / (b.0 - a.0) }
    };
    let mut mean = Vec::new();
    let mut lohi = Vec::new();
    for j in 0..=200 {
        let x = start + (end - start) * j as f64 / 200.0;
        let v: Vec<f64> = curves.iter().map(|c| at(c, x)).collect();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        mean.push((x, m));
        lohi.push((x, v.iter().copied().fold(f64::INFINITY, f64::min), v.iter().copied().fold(f64::NEG_INFINITY, f64::max)));
    }
    Some(afrl_plot::Band { label: format!("{label} ({} seeds)", curves.len()), mean, band: lohi })
}

fn report(file: &AblationFile, plans: &[Plan], results: &BTreeMap<String, Vec<SeedResult>>, out: &Path, budget: u64, a: &AblateArgs) -> Result<()> {
    let reference = file.reference.clone().unwrap_or_else(|| plans[0].name.clone());
    let mean = |v: &[f64]| if v.is_empty() { None } else { Some(v.iter().sum::<f64>() / v.len() as f64) };
    let mut variants = serde_json::Map::new();
    let mut md = String::new();
    md.push_str(&format!(
        "# Ablation `{}`\n\nCommand: `afrl ablate --config {} --run-name {}{}`; budget {:.1}M transitions per run; seeds {:?}; evaluation: {} robots x {} trials x {} s, {:?}, command 0.5 m/s.\n\n",
        a.run_name,
        a.config.display(),
        a.run_name,
        a.sets.iter().map(|s| format!(" --set {s}")).chain((!a.seeds.is_empty()).then(|| format!(" --seeds {}", a.seeds.iter().map(u64::to_string).collect::<Vec<_>>().join(",")))).collect::<String>(),
        budget as f64 / 1e6,
        file.seeds,
        file.eval.robots,
        file.eval.trials,
        file.eval.seconds,
        file.eval.conditions
    ));
    md.push_str("## Success rate (paper's criterion) / traversal rate, mean over seeds (each seed's success rate in brackets)\n\n| variant | seeds done |");
    for t in &file.eval.terrains {
        md.push_str(&format!(" {t} |"));
    }
    md.push_str("\n|---|---|");
    md.push_str(&"---|".repeat(file.eval.terrains.len()));
    md.push('\n');
    let mut speed_rows = Vec::new();
    for p in plans {
        let seeds = &results[&p.name];
        md.push_str(&format!("| {} | {}/{} |", p.name, seeds.iter().filter(|s| s.finished).count(), seeds.len()));
        for t in &file.eval.terrains {
            let get = |k: &str| seeds.iter().filter_map(|s| s.eval.get(t)?.get(k)?.as_f64()).collect::<Vec<_>>();
            let success = get("success_rate_mean");
            match (mean(&success), mean(&get("traversal_rate_mean"))) {
                // Each seed's success as well: with three seeds, whether two variants overlap is
                // what the table can say.
                (Some(sr), Some(tr)) => md.push_str(&format!(
                    " {:.0} % / {:.0} % ({}) |",
                    100.0 * sr,
                    100.0 * tr,
                    success.iter().map(|v| format!("{:.0}", 100.0 * v)).collect::<Vec<_>>().join(", ")
                )),
                _ => md.push_str(" – |"),
            }
        }
        md.push('\n');
        let levels: Vec<Option<(f64, f64)>> = seeds.iter().map(|s| time_to_level(s, &file.level)).collect();
        speed_rows.push((p.name.clone(), levels.clone()));
        let seed_json: Vec<serde_json::Value> = seeds
            .iter()
            .zip(&levels)
            .map(|(s, l)| {
                serde_json::json!({
                    "seed": s.seed,
                    "run_dir": s.run_dir,
                    "finished": s.finished,
                    "wall_time_s": s.wall_time_s,
                    "eval": s.eval.iter().map(|(t, r)| (t.clone(), serde_json::json!({ "success_rate_mean": r["success_rate_mean"], "traversal_rate_mean": r["traversal_rate_mean"] }))).collect::<serde_json::Map<_, _>>(),
                    "iterations_to_level": l.map(|x| x.0),
                    "wall_time_to_level_s": l.map(|x| x.1),
                })
            })
            .collect();
        let config = p.pipeline.phase.iter().map(|ph| ph.config.display().to_string()).collect::<Vec<_>>();
        variants.insert(p.name.clone(), serde_json::json!({ "config": config, "sets": p.sets, "seeds": seed_json }));
    }
    md.push_str(&format!("\n## Convergence speed: first iteration with {} ≥ {} ({}-value mean)\n\n| variant | iterations (per seed) | wall time min (per seed) | iterations / {reference}'s | wall time / {reference}'s |\n|---|---|---|---|---|\n", file.level.scalar, file.level.threshold, file.level.window));
    let ref_levels = speed_rows.iter().find(|r| r.0 == reference).map(|r| r.1.clone()).unwrap_or_default();
    let reached = |v: &[Option<(f64, f64)>], k: usize| v.iter().filter_map(|l| l.map(|x| if k == 0 { x.0 } else { x.1 })).collect::<Vec<_>>();
    let (ri, rt) = (mean(&reached(&ref_levels, 0)), mean(&reached(&ref_levels, 1)));
    for (name, levels) in &speed_rows {
        let fmt = |k: usize, scale: f64| levels.iter().map(|l| l.map_or("not reached".to_string(), |x| if k == 0 { format!("{:.0}", x.0) } else { format!("{:.1}", x.1 / scale) })).collect::<Vec<_>>().join(", ");
        let ratio = |m: Option<f64>, r: Option<f64>| match (m, r) {
            (Some(m), Some(r)) if levels.iter().all(|l| l.is_some()) && r > 0.0 => format!("{:.2}", m / r),
            _ => "–".into(),
        };
        md.push_str(&format!("| {name} | {} | {} | {} | {} |\n", fmt(0, 1.0), fmt(1, 60.0), ratio(mean(&reached(levels, 0)), ri), ratio(mean(&reached(levels, 1)), rt)));
    }
    md.push_str("\nA ratio is given only when every seed of the variant reached the level (and the reference's did); with few seeds it is an indication, not a measurement of a speed-up.\n");
    for (by_wall, file_name, xl) in [(false, "figure9-iterations.png", "iteration"), (true, "figure9-wall-time.png", "wall time (min)")] {
        let bands: Vec<afrl_plot::Band> = plans.iter().filter_map(|p| band(&results[&p.name], "Train/mean_reward", Smooth::Iterations(25.0), by_wall, &p.name)).collect();
        if bands.is_empty() {
            md.push_str(&format!("\n({file_name}: no episode has ended in any run yet, so there is no return to plot.)\n"));
        } else {
            afrl_plot::band_chart(&out.join(file_name), &afrl_plot::Chart::new("Mean episode return (25-it. mean; band: min-max over seeds)", xl, "return"), &bands)?;
            md.push_str(&format!("\n![{file_name}]({file_name})\n"));
        }
    }
    for scalar in &file.curves {
        let bands: Vec<afrl_plot::Band> = plans.iter().filter_map(|p| band(&results[&p.name], scalar, Smooth::Iterations(25.0), false, &p.name)).collect();
        let file_name = curve_file(scalar);
        if bands.is_empty() {
            md.push_str(&format!("\n({file_name}: no run has logged `{scalar}`.)\n"));
        } else {
            afrl_plot::band_chart(&out.join(&file_name), &afrl_plot::Chart::new(&format!("{scalar} (25-it. mean; band: min-max over seeds)"), "iteration", scalar), &bands)?;
            md.push_str(&format!("\n![{file_name}]({file_name})\n"));
        }
    }
    let bands: Vec<afrl_plot::Band> = plans.iter().filter_map(|p| band(&results[&p.name], &file.level.scalar, Smooth::Values(file.level.window), true, &p.name)).collect();
    if !bands.is_empty() {
        let title = format!("{} against wall time (level {})", file.level.scalar, file.level.threshold);
        afrl_plot::band_chart(&out.join("convergence.png"), &afrl_plot::Chart::new(&title, "wall time (min)", &file.level.scalar), &bands)?;
        md.push_str("\n![convergence.png](convergence.png)\n");
    }
    let json = serde_json::json!({
        "budget_transitions": budget,
        "machine": crate::train::machine_description(),
        "command": format!("afrl ablate --config {} --run-name {}", a.config.display(), a.run_name),
        "level": { "scalar": file.level.scalar, "threshold": file.level.threshold, "window": file.level.window },
        "reference": reference,
        "variants": variants,
    });
    std::fs::write(out.join("ablation.json"), serde_json::to_string_pretty(&json)?)?;
    std::fs::write(out.join("ablation.md"), md)?;
    println!("wrote {} and {}", out.join("ablation.json").display(), out.join("ablation.md").display());
    Ok(())
}
