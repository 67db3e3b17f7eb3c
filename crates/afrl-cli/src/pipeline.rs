//! `afrl pipeline`: the phases of a pipeline file (afrl-method's `phases`), each an `afrl train`
//! run in `RUNS/NAME/PHASE/`. Run again after a kill, it skips finished phases, resumes the
//! interrupted one from its latest checkpoint and starts the rest from the previous phase.

use crate::train::{self, TrainArgs};
use afrl_method::phases::{next_action, phase_state, Carry, PhaseAction, PhaseState, PipelineFile};
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct PipelineArgs {
    /// Pipeline file (TOML): [[phase]] tables with name, config, iterations and, optionally,
    /// init_from (see configs/pipelines/af-rl-stairs.toml).
    #[arg(long)]
    pipeline: PathBuf,
    /// Directory name under train.runs_dir of the first phase's config; run it again with the
    /// same name to resume.
    #[arg(long)]
    run_name: String,
    /// Override one config value in every phase, e.g. --set train.num_robots=256
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// No progress bars (one line per iteration instead).
    #[arg(long)]
    quiet: bool,
    /// Only check the pipeline file and every phase's config (with the --set overrides), then
    /// exit.
    #[arg(long)]
    check: bool,
}

pub fn run(a: PipelineArgs) -> Result<()> {
    let p = PipelineFile::load(&a.pipeline)?;
    if a.run_name.is_empty() || a.run_name.contains('/') || a.run_name.starts_with('.') {
        bail!("--run-name `{}` must be a plain directory name", a.run_name);
    }
    let first = crate::config_file::load_with_sets(Some(&p.phase[0].config), &a.sets)?;
    if a.check {
        for spec in &p.phase {
            crate::config_file::load_with_sets(Some(&spec.config), &a.sets).with_context(|| format!("phase {}", spec.name))?;
        }
        println!("{}: {} phases, configs valid", a.pipeline.display(), p.phase.len());
        return Ok(());
    }
    let root = PathBuf::from(&first.train.runs_dir).join(&a.run_name);
    std::fs::create_dir_all(&root).with_context(|| format!("creating {}", root.display()))?;
    let mut previous_final: Option<PathBuf> = None;
    for spec in &p.phase {
        let dir = root.join(&spec.name);
        let state = phase_state(&dir);
        if state == PhaseState::Empty {
            // Killed before its first checkpoint: nothing to resume; keep what it wrote aside.
            let aside = root.join(format!("{}.incomplete-{}", spec.name, std::process::id()));
            std::fs::rename(&dir, &aside).with_context(|| format!("moving {} aside", dir.display()))?;
            eprintln!("phase {}: no checkpoint yet, starting again (old files in {})", spec.name, aside.display());
        }
        // The user's overrides first; the phase's directory and length win over them.
        let mut sets = a.sets.clone();
        sets.push(format!("train.runs_dir={}", toml_string(&root.display().to_string())));
        sets.push(format!("train.iterations={}", spec.iterations));
        let args = match next_action(spec, &phase_state(&dir), previous_final.as_deref()) {
            PhaseAction::Done { checkpoint } => {
                eprintln!("phase {}: done ({})", spec.name, checkpoint.display());
                previous_final = Some(checkpoint);
                continue;
            }
            PhaseAction::Resume { checkpoint } => {
                eprintln!("phase {}: resuming from {}", spec.name, checkpoint.display());
                // The run's own config.toml already holds the phase's config and sets.
                TrainArgs { resume: Some(checkpoint), quiet: a.quiet, ..Default::default() }
            }
            PhaseAction::Start { init_from } => {
                let state = spec.carry == Carry::State;
                eprintln!("phase {}: starting{}", spec.name, init_from.as_ref().map_or(String::new(), |i| format!(" from {}{}", if state { "the whole state of " } else { "" }, i.display())));
                let (init_from, continue_from) = if state { (None, init_from) } else { (init_from, None) };
                TrainArgs { config: Some(spec.config.clone()), sets, run_name: Some(spec.name.clone()), init_from, continue_from, quiet: a.quiet, ..Default::default() }
            }
        };
        train::run(args).with_context(|| format!("phase {}", spec.name))?;
        previous_final = Some(afrl_method::phases::checkpoint_path(&dir, spec.iterations));
    }
    println!("{}", serde_json::json!({ "pipeline": a.pipeline, "run": root, "phases": p.phase.iter().map(|s| root.join(&s.name)).collect::<Vec<_>>() }));
    Ok(())
}

/// A TOML string literal for a --set value.
fn toml_string(s: &str) -> String {
    format!("{:?}", s)
}
