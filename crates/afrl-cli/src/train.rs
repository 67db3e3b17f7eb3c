//! `afrl train`: PPO on the G1 task, writing `runs/NAME/` (resolved config, checkpoints,
//! scalars as JSONL and TensorBoard events, curves, the exported actor).

use crate::config_file::{self, ConfigFile};
use crate::g1_task::G1Task;
use afrl_ppo::{Collective, IterationStats, Learner};
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

#[derive(Args, Clone, Default)]
pub struct TrainArgs {
    /// Config file (TOML with [train], [env], [ppo] tables); default: the built-in G1 flat task.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override one config value, e.g. --set train.iterations=300 --set env.rewards.scales.alive=0.2
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Name of the run directory under train.runs_dir (default: the current Unix time).
    #[arg(long)]
    pub run_name: Option<String>,
    /// Continue the run this checkpoint belongs to (optimizer, RNG and environment restored).
    #[arg(long, conflicts_with = "init_from")]
    pub resume: Option<PathBuf>,
    /// Start a new run from this checkpoint's weights, or from an exported actor's (rsl_rl
    /// layout: the critic and noise std start fresh; a blind actor may initialize one that also
    /// sees the height scan).
    #[arg(long)]
    pub init_from: Option<PathBuf>,
    /// Start a new run from this checkpoint's whole state (weights, optimizer, robots,
    /// curriculum; the new config's env must match the checkpoint's, except reward settings other
    /// than the scales, such as `env.rewards.feet_swing_clearance_radius`), counted from iteration 0
    /// under the new config: e.g. the fuzzy controllers switched on mid-training, in a run
    /// directory of its own (a pipeline phase with `carry = "state"`). Without `--config` the
    /// source run's config is the new one (with `--set` on top). With another
    /// `train.seed` or `ppo.seed` than the source run's, the robots and the learner draw from
    /// new random streams: replicates of one state.
    #[arg(long, conflicts_with_all = ["resume", "init_from"])]
    pub continue_from: Option<PathBuf>,
    /// No progress bar (one line per iteration instead).
    #[arg(long)]
    pub quiet: bool,
}

/// Set by Ctrl-C. One flag and one handler per process, so that runs started one after another
/// in a process (the phases of `afrl pipeline`) all see it.
static STOP: AtomicBool = AtomicBool::new(false);

/// Whether Ctrl-C was pressed (installs the handler on first use).
pub fn stop_requested() -> bool {
    install_ctrlc();
    STOP.load(Ordering::SeqCst)
}

/// "N logical CPUs, OS arch, hostname" of this machine, for result files.
pub fn machine_description() -> String {
    let cpus = std::thread::available_parallelism().map_or(0, |n| n.get());
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").map(|s| s.trim().to_string()).unwrap_or_default();
    let model = std::fs::read_to_string("/proc/cpuinfo").ok().and_then(|c| c.lines().find(|l| l.starts_with("model name")).and_then(|l| l.split(':').nth(1)).map(|s| s.trim().to_string())).unwrap_or_default();
    format!("{cpus} logical CPUs ({model}), {} {}, host {host}, no GPU used", std::env::consts::OS, std::env::consts::ARCH)
}

fn install_ctrlc() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // A second Ctrl-C while the checkpoint is written kills the process the default way.
        let _ = ctrlc::set_handler(|| {
            if STOP.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        });
    });
}

/// A run's directory layout.
pub struct RunDir {
    pub root: PathBuf,
}

impl RunDir {
    pub fn checkpoints(&self) -> PathBuf {
        self.root.join("checkpoints")
    }
    pub fn checkpoint(&self, it: u64) -> PathBuf {
        afrl_method::phases::checkpoint_path(&self.root, it)
    }
    pub fn policy(&self) -> PathBuf {
        self.root.join("policy.safetensors")
    }
}

fn run_dir_of_checkpoint(ckpt: &Path) -> Result<PathBuf> {
    let dir = ckpt.parent().and_then(|p| p.parent()).context("--resume: a checkpoint lives in RUN/checkpoints/")?;
    if !dir.join("config.toml").is_file() {
        bail!("--resume: {} has no config.toml, so {} is not a checkpoint of an afrl run", dir.display(), ckpt.display());
    }
    Ok(dir.to_path_buf())
}

fn scalars(s: &IterationStats, transitions_total: f64, wall_s: f64) -> Vec<(String, f64)> {
    let mut v: Vec<(String, f64)> = vec![
        ("Loss/value_function".into(), s.update.value_loss as f64),
        ("Loss/surrogate".into(), s.update.surrogate_loss as f64),
        ("Loss/entropy".into(), s.update.entropy as f64),
        ("Loss/kl".into(), s.update.kl as f64),
        ("Loss/grad_norm".into(), s.update.grad_norm as f64),
        ("Loss/learning_rate".into(), s.update.learning_rate as f64),
        ("Policy/mean_noise_std".into(), s.mean_std as f64),
        ("Train/mean_step_reward".into(), s.mean_step_reward as f64),
        ("Train/episodes".into(), s.episodes as f64),
        ("Train/transitions".into(), transitions_total),
        ("Train/wall_time_s".into(), wall_s),
        ("Perf/total_fps".into(), s.transitions_per_second),
        ("Perf/collection_time".into(), s.collect_seconds),
        ("Perf/learning_time".into(), s.update_seconds),
    ];
    if let Some(m) = s.update.mirror_loss {
        v.push(("Loss/mirror".into(), m as f64));
    }
    if let Some(r) = s.mean_episode_return {
        v.push(("Train/mean_reward".into(), r as f64));
    }
    if let Some(l) = s.mean_episode_length {
        v.push(("Train/mean_episode_length".into(), l as f64));
    }
    v.extend(s.extras.iter().map(|(k, x)| (k.clone(), *x as f64)));
    v
}

pub fn run(a: TrainArgs) -> Result<()> {
    let comm = crate::processes::world();
    let comm: &dyn Collective = comm.as_ref();
    // Process 0 of a data-parallel job owns the run directory: it checks, writes the config,
    // logs, evaluates and writes checkpoints; the others step their robots and follow.
    let lead = comm.rank() == 0;
    let (root, cfg): (PathBuf, ConfigFile) = if let Some(ckpt) = &a.resume {
        let root = run_dir_of_checkpoint(ckpt)?;
        let cfg = match &a.config {
            Some(c) => config_file::load_train_config(Some(c), &a.sets)?,
            None => config_file::load_saved_run(&root.join("config.toml"), &a.sets)?,
        };
        (root, cfg)
    } else {
        // A fork without --config goes on under its source run's config (and the --sets).
        let cfg = match (&a.config, &a.continue_from) {
            (None, Some(src)) => config_file::load_saved_run(&run_dir_of_checkpoint(src).context("--continue-from")?.join("config.toml"), &a.sets)?,
            (c, _) => config_file::load_train_config(c.as_deref(), &a.sets)?,
        };
        let name = a.run_name.clone().unwrap_or_else(|| {
            std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs().to_string()).unwrap_or_else(|_| "run".into())
        });
        if name.is_empty() || name.contains('/') || name == "." || name == ".." {
            bail!("--run-name `{name}` must be a plain directory name");
        }
        let root = PathBuf::from(&cfg.train.runs_dir).join(&name);
        if lead && root.join("config.toml").exists() {
            bail!("run directory {} already holds a run; pick another --run-name or --resume one of its checkpoints", root.display());
        }
        (root, cfg)
    };
    let run = RunDir { root };
    if lead {
        std::fs::create_dir_all(run.checkpoints()).with_context(|| format!("creating {}", run.checkpoints().display()))?;
        // A previous process killed mid-write may have left a temporary file; it was never a checkpoint.
        for e in std::fs::read_dir(run.checkpoints())?.flatten() {
            if e.path().is_file() && e.path().extension().is_some_and(|x| x != "safetensors") {
                let _ = std::fs::remove_file(e.path());
            }
        }
        // A resumed run's config is rewritten only once its checkpoint has loaded: a resume that
        // fails (say, with a --set the checkpoint's env snapshot rejects) leaves the run as it was.
        if a.resume.is_none() {
            afrl_ppo::checkpoint::write_atomic(&run.root.join("config.toml"), toml::to_string(&cfg)?.as_bytes())?;
        }
    }

    let t = &cfg.train;
    let k = comm.size();
    if t.num_robots % k != 0 {
        bail!("train.num_robots = {} does not split evenly over {k} processes", t.num_robots);
    }
    let share = comm.rank() * t.num_robots / k..(comm.rank() + 1) * t.num_robots / k;
    let env = afrl_sim::VecEnv::new_share(cfg.env.clone(), t.num_robots, share, t.seed)?;
    let supervisor = if cfg.method.supervisor.enabled { Some(afrl_method::StabilitySupervisor::new(cfg.method.supervisor.clone(), &env)?) } else { None };
    let terrain_controller = if cfg.method.terrain_controller.enabled { Some(afrl_method::TerrainController::new(cfg.method.terrain_controller.clone(), &env)?) } else { None };
    let mut task = G1Task::new(env, supervisor, terrain_controller);
    let mut learner = Learner::for_env(cfg.ppo.clone(), &task)?;
    learner.set_noise_stream(comm.rank());
    let (mut transitions_total, mut wall_before) = (0.0f64, 0.0f64);
    // `method.supervisor.start_on_plateau`: the evaluations so far say whether the supervisor
    // has started; a resumed run reads them back from its log.
    let sup_cfg = &cfg.method.supervisor;
    let plateau_rule = (sup_cfg.enabled && sup_cfg.start_on_plateau).then(|| sup_cfg.plateau_rule());
    let plateau_keys = cfg.train.eval.terrains.first().map(|t| (format!("Eval/{t}/survival_rate"), format!("Eval/{t}/mean_vx_mps")));
    let mut plateau = afrl_method::PlateauDetector::default();
    let observe_plateau = |plateau: &mut afrl_method::PlateauDetector, iteration: u64, row: &dyn Fn(&str) -> Option<f64>| {
        if let (Some(rule), Some((survival, speed))) = (&plateau_rule, &plateau_keys) {
            if let (Some(s), Some(v)) = (row(survival), row(speed)) {
                plateau.observe(rule, iteration, s, v);
            }
        }
    };
    if let Some(ckpt) = &a.resume {
        resume(&mut learner, &mut task, ckpt, &run, comm).with_context(|| format!("resuming from {}", ckpt.display()))?;
        if lead {
            afrl_ppo::checkpoint::write_atomic(&run.root.join("config.toml"), toml::to_string(&cfg)?.as_bytes())?;
            // Counters continue from the log, which has one line per finished iteration.
            if let Ok(rows) = afrl_runlog::read_jsonl(&run.root.join("scalars.jsonl")) {
                if let Some(last) = rows.iter().rev().find(|r| r.get("iteration").and_then(|v| v.as_u64()) == Some(learner.iteration)) {
                    transitions_total = last.get("Train/transitions").and_then(|v| v.as_f64()).unwrap_or(0.0);
                    wall_before = last.get("Train/wall_time_s").and_then(|v| v.as_f64()).unwrap_or(0.0);
                }
                for r in &rows {
                    match r.get("iteration").and_then(|v| v.as_u64()) {
                        Some(i) if i <= learner.iteration => observe_plateau(&mut plateau, i, &|k| r.get(k).and_then(|v| v.as_f64())),
                        _ => {}
                    }
                }
            }
            truncate_log_after(&run.root.join("scalars.jsonl"), learner.iteration)?;
        }
    } else if let Some(src) = &a.continue_from {
        let src_run = RunDir { root: run_dir_of_checkpoint(src).context("--continue-from")? };
        task.fork = true;
        resume(&mut learner, &mut task, src, &src_run, comm).with_context(|| format!("continuing from {}", src.display()))?;
        if lead {
            eprintln!("continuing the whole state of {} (its iteration {}) as iteration 0 of {}", src.display(), learner.iteration, run.root.display());
        }
        // Another seed than the source run's makes this a replicate: new random streams from
        // the same state. The same seeds continue the source's streams, as a resume would.
        let src_cfg = config_file::load_saved_run(&src_run.root.join("config.toml"), &[]).context("--continue-from: reading the source run's config")?;
        if (src_cfg.train.seed, src_cfg.ppo.seed) != (t.seed, cfg.ppo.seed) {
            task.env.reseed(t.seed);
            learner.reseed(cfg.ppo.seed, comm.rank());
            if lead {
                eprintln!(
                    "new random streams from train.seed = {} and ppo.seed = {} (the source run had {} and {})",
                    t.seed, cfg.ppo.seed, src_cfg.train.seed, src_cfg.ppo.seed
                );
            }
        }
        // The phase counts its own iterations (schedules, evaluations, checkpoints, the
        // supervisor's start) from here.
        learner.iteration = 0;
    } else {
        if let (Some(init), true) = (&a.init_from, lead) {
            let r = learner.load_weights(init).with_context(|| format!("initializing from {}", init.display()))?;
            eprintln!(
                "initialized from {}: {} tensors loaded{}{}",
                init.display(),
                r.loaded.len(),
                if r.fresh.is_empty() { String::new() } else { format!(", fresh: {}", r.fresh.join(" ")) },
                r.widened.iter().map(|(n, a, b)| format!(", {n} widened from {a} to {b} inputs (new ones zero)")).collect::<String>()
            );
        }
        learner.broadcast_weights(comm);
    }
    let mut log = if lead { Some(afrl_runlog::RunLog::open(&run.root)?) } else { None };

    install_ctrlc();
    let stop = &STOP;
    let start_it = learner.iteration;
    let total = t.iterations;
    if start_it >= total {
        if lead {
            println!("run {} is already at iteration {start_it} of {total}", run.root.display());
        }
        return Ok(());
    }
    // A bar only on a terminal: piped or redirected (`afrl train > train.log`), a run prints a
    // line per iteration, as rsl_rl does, instead of nothing.
    let lines = a.quiet || !std::io::IsTerminal::is_terminal(&std::io::stderr());
    let bar = if lines || !lead { indicatif::ProgressBar::hidden() } else { indicatif::ProgressBar::new(total) };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} it  {msg}  ETA {eta}")
            .unwrap()
            .progress_chars("=> "),
    );
    bar.set_prefix(format!("train {}", run.root.display()));
    bar.set_position(start_it);
    let t0 = Instant::now();
    let mut saved_at = start_it;
    // Only process 0 evaluates; every process must agree on the start.
    let mut plateau_found = plateau_rule.is_some() && comm.any(plateau.found());
    while learner.iteration < total {
        set_linear_curriculum(&mut task, &cfg, learner.iteration);
        task.supervise = learner.iteration >= cfg.method.supervisor.start_iteration && (plateau_rule.is_none() || plateau_found);
        if let Some(sup) = task.supervisor.as_mut() {
            // The rollout's exploration noise, so the stability index can discount it.
            let std = learner.std();
            sup.set_action_std(std.iter().map(|&v| v as f64).sum::<f64>() / std.len() as f64);
        }
        let comm_before = comm.seconds();
        let s = learner.iterate_with(&mut task, comm)?;
        let physics_seconds = task.env.take_physics_seconds();
        transitions_total += s.transitions as f64;
        let wall = wall_before + t0.elapsed().as_secs_f64();
        let interrupted = comm.any(stop.load(Ordering::SeqCst));
        let ev = &cfg.train.eval;
        let evaluated = ev.interval > 0 && (s.iteration % ev.interval == 0 || s.iteration == total);
        if let Some(log) = log.as_mut() {
            let mut row = scalars(&s, transitions_total, wall);
            row.push(("Perf/physics_time".into(), physics_seconds));
            if k > 1 {
                row.push(("Perf/processes".into(), k as f64));
                row.push(("Perf/collective_time".into(), comm.seconds() - comm_before));
            }
            if evaluated {
                row.extend(evaluate_now(&learner, &cfg)?);
                let before = plateau.found();
                observe_plateau(&mut plateau, s.iteration, &|k| row.iter().find(|(name, _)| name == k).map(|(_, v)| *v));
                if plateau.found() && !before {
                    eprintln!(
                        "plateau at iteration {}: standing since iteration {}, no gain over {:.3} m/s (iteration {}) in {} iterations; the supervisor's multipliers apply from iteration {}",
                        s.iteration,
                        plateau.standing_since.unwrap_or(0),
                        plateau.best_mps,
                        plateau.last_progress_at,
                        s.iteration - plateau.last_progress_at,
                        s.iteration + 1
                    );
                }
            }
            if plateau_rule.is_some() {
                row.push(("Method/supervised".into(), task.supervise as u8 as f64));
            }
            log.log(s.iteration, &row)?;
            let msg = format!(
                "{:.0} trans/s  reward {}  ep len {}",
                s.transitions_per_second,
                s.mean_episode_return.map_or("-".into(), |r| format!("{r:.2}")),
                s.mean_episode_length.map_or("-".into(), |l| format!("{l:.0}"))
            );
            if lines {
                println!("it {} {msg}", s.iteration);
            }
            bar.set_message(msg);
            bar.set_position(learner.iteration);
        }
        // A plateau can only be found at an evaluation, and once found it stays found, so the
        // processes need to agree only then (every process knows which iterations evaluate).
        if plateau_rule.is_some() && evaluated && !plateau_found {
            plateau_found = comm.any(plateau.found());
        }
        if learner.iteration % t.save_interval == 0 || learner.iteration == total || interrupted {
            save(&learner, &task, &run, log.as_mut(), t.keep_checkpoints, comm)?;
            saved_at = learner.iteration;
        }
        if interrupted {
            if lead {
                bar.abandon_with_message(format!("interrupted; saved {}", run.checkpoint(saved_at).display()));
                eprintln!("interrupted at iteration {}: resume with --resume {}", learner.iteration, run.checkpoint(saved_at).display());
            }
            std::process::exit(130);
        }
    }
    bar.finish();
    if let Some(log) = log.as_mut() {
        log.flush()?;
        let summary = serde_json::json!({
            "run": run.root,
            "iterations": learner.iteration,
            "transitions": transitions_total,
            "wall_time_s": wall_before + t0.elapsed().as_secs_f64(),
            "policy": run.policy(),
            "checkpoint": run.checkpoint(saved_at),
            "processes": k,
            "backward_precision": learner.spec.backward_matmul,
        });
        println!("{summary}");
    }
    Ok(())
}

/// Where process `p` (≥ 1) of a data-parallel run keeps its part of checkpoint `it`.
fn process_checkpoint(run: &RunDir, it: u64, p: usize) -> PathBuf {
    run.checkpoints().join("processes").join(format!("model_{it}.process_{p}.safetensors"))
}

/// Loads a checkpoint: alone as before; in a job of K, process 0 loads its own part (which
/// checks that K processes wrote it), then reads every other process's part and hands each its
/// own.
fn resume(learner: &mut Learner, task: &mut G1Task, ckpt: &Path, run: &RunDir, comm: &dyn Collective) -> Result<()> {
    let k = comm.size();
    if k == 1 {
        return Ok(learner.load_checkpoint(ckpt, Some(task))?);
    }
    if comm.rank() != 0 {
        let mine = comm.scatter_bytes(None);
        return Ok(learner.load_checkpoint_bytes(&mine, Some(task), k)?);
    }
    let main = std::fs::read(ckpt).with_context(|| format!("reading {}", ckpt.display()))?;
    learner.load_checkpoint_bytes(&main, Some(task), k)?;
    let mut parts = vec![Vec::new()];
    for p in 1..k {
        let path = process_checkpoint(run, learner.iteration, p);
        parts.push(std::fs::read(&path).with_context(|| format!("reading process {p}'s part {}", path.display()))?);
    }
    comm.scatter_bytes(Some(parts));
    Ok(())
}

/// `[train.eval]`: the current deterministic policy on held-out nominal robots, per terrain.
/// Its own wall time is logged as `Eval/seconds` (and is not part of `Train/wall_time_s`'s
/// iteration it follows, which was taken before).
fn evaluate_now(learner: &Learner, cfg: &ConfigFile) -> Result<Vec<(String, f64)>> {
    let t0 = Instant::now();
    let ev = &cfg.train.eval;
    let actor = afrl_policy::Actor::from_bytes(&learner.actor_safetensors()?, "the training policy")?;
    let mut out = Vec::new();
    for spec in &ev.terrains {
        let conditions = crate::play::Conditions { randomize: false, noise: false, reset_noise: true };
        let mut env_cfg = crate::play::evaluation_config(&cfg.env, conditions, Some(spec), ev.command, ev.seconds, None, None, cfg.env.threads)?;
        // Evaluation terrains are single tiles or the grid; the game curriculum's start rows
        // stay as configured.
        env_cfg.terrain.curriculum = cfg.env.terrain.curriculum;
        let r = crate::play::evaluate(env_cfg, actor.clone(), ev.robots, ev.seconds, ev.command, ev.seed)?;
        let k = |name: &str| format!("Eval/{spec}/{name}");
        out.push((k("survival_rate"), r.survival_rate));
        out.push((k("mean_vx_mps"), r.mean_vx_mps));
        out.push((k("tracking_error_mps"), r.tracking_error_mps));
        out.push((k("mean_dz_m"), r.mean_dz_m));
        if let Some(steps) = r.mean_steps_climbed {
            out.push((k("mean_steps_climbed"), steps));
        }
    }
    out.push(("Eval/seconds".into(), t0.elapsed().as_secs_f64()));
    Ok(out)
}

/// The paper's linear-curriculum baseline: the terrain row every robot gets at its next reset
/// rises linearly with the training iteration, from the easiest row to the hardest.
fn set_linear_curriculum(task: &mut G1Task, cfg: &ConfigFile, iteration: u64) {
    if cfg.env.terrain.curriculum != afrl_sim::config::CurriculumMode::Linear {
        return;
    }
    let Some(rows) = task.env.ground().terrain.as_ref().map(|t| t.rows) else { return };
    let span = if cfg.env.terrain.linear_iterations > 0 { cfg.env.terrain.linear_iterations } else { cfg.train.iterations.max(1) };
    let level = ((iteration as f64 / span as f64) * rows as f64).floor() as usize;
    task.env.set_linear_level(level.min(rows - 1));
}

/// Every process's state into one checkpoint: process 0 writes the other processes' parts
/// first and its own file last, so `model_N.safetensors` exists only once all parts do.
fn save(learner: &Learner, task: &G1Task, run: &RunDir, log: Option<&mut afrl_runlog::RunLog>, keep: usize, comm: &dyn Collective) -> Result<()> {
    let it = learner.iteration;
    let parts = comm.gather_bytes(&learner.checkpoint_bytes(Some(task), comm.size())?);
    let Some(log) = log else { return Ok(()) };
    for (p, part) in parts.iter().enumerate().skip(1) {
        let path = process_checkpoint(run, it, p);
        std::fs::create_dir_all(path.parent().expect("in checkpoints/processes"))?;
        afrl_ppo::checkpoint::write_atomic(&path, part)?;
    }
    afrl_ppo::checkpoint::write_atomic(&run.checkpoint(it), &parts[0])?;
    learner.export_actor(&run.policy())?;
    log.flush()?;
    if let Err(e) = crate::curves::write_curves(&run.root) {
        eprintln!("warning: could not draw curves: {e:#}");
    }
    if keep > 0 {
        let its = afrl_method::phases::checkpoint_iterations(&run.root);
        let n = its.len();
        for old in its.into_iter().take(n.saturating_sub(keep + 1)) {
            let _ = std::fs::remove_file(run.checkpoint(old));
            for p in 1..comm.size() {
                let _ = std::fs::remove_file(process_checkpoint(run, old, p));
            }
        }
    }
    Ok(())
}

/// Drops log lines of iterations after `it` (they came from a run that went on past its last
/// checkpoint before it stopped), so a resumed run does not log them twice.
fn truncate_log_after(path: &Path, it: u64) -> Result<()> {
    let Ok(text) = std::fs::read_to_string(path) else { return Ok(()) };
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| serde_json::from_str::<serde_json::Value>(l).ok().and_then(|v| v.get("iteration").and_then(|x| x.as_u64())).is_some_and(|i| i <= it))
        .collect();
    let mut out = kept.join("\n");
    if !out.is_empty() {
        out.push('\n');
    }
    afrl_ppo::checkpoint::write_atomic(path, out.as_bytes())?;
    Ok(())
}
