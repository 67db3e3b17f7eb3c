//! Two-phase training (paper section 5.4): phase 1 on flat ground and low steps, phase 2 from
//! phase 1's weights on 0.10–0.20 m steps with both controllers. A pipeline file lists the
//! phases; each phase is an ordinary training run in its own directory, so a pipeline that is
//! run again after a kill at any point decides from the directories what to do next.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// `[[phase]]` tables of a pipeline file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PipelineFile {
    pub phase: Vec<PhaseSpec>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PhaseSpec {
    /// Directory name of the phase's run under the pipeline's directory.
    pub name: String,
    /// Training config of the phase (TOML), relative to the pipeline file.
    pub config: PathBuf,
    /// PPO iterations of this phase (the phase's own count, from 0).
    pub iterations: u64,
    /// Weights to start from: a checkpoint or exported actor, relative to the pipeline file.
    /// Phases after the first start from the previous phase's final checkpoint unless this is
    /// set; the first starts fresh unless it is set.
    #[serde(default)]
    pub init_from: Option<PathBuf>,
    /// What the phase takes from the checkpoint it starts from: its weights (fresh optimizer,
    /// robots and curriculum; the paper's phase 2), or its whole state (the run goes on under
    /// this phase's config, e.g. with the fuzzy controllers switched on).
    #[serde(default)]
    pub carry: Carry,
}

#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Carry {
    #[default]
    Weights,
    State,
}

#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error("pipeline {path}: {reason}")]
    Invalid { path: String, reason: String },
}

impl PipelineFile {
    pub fn load(path: &Path) -> Result<Self, PipelineError> {
        let bad = |reason: String| PipelineError::Invalid { path: path.display().to_string(), reason };
        let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
        let mut p: PipelineFile = toml::from_str(&text).map_err(|e| bad(e.to_string().trim_end().to_string()))?;
        if p.phase.is_empty() {
            return Err(bad("no [[phase]] tables".into()));
        }
        let base = path.parent().unwrap_or(Path::new("."));
        let mut names = std::collections::HashSet::new();
        for ph in p.phase.iter_mut() {
            if ph.name.is_empty() || ph.name.contains('/') || ph.name.starts_with('.') || !names.insert(ph.name.clone()) {
                return Err(bad(format!("phase name `{}` must be a plain, unique directory name", ph.name)));
            }
            if ph.iterations == 0 {
                return Err(bad(format!("phase `{}`: iterations must be at least 1", ph.name)));
            }
            ph.config = base.join(&ph.config);
            if !ph.config.is_file() {
                return Err(bad(format!("phase `{}`: config {} does not exist", ph.name, ph.config.display())));
            }
            if ph.carry == Carry::State && ph.init_from.is_none() && names.len() == 1 {
                return Err(bad(format!("phase `{}`: carry = \"state\" needs a checkpoint to start from (a previous phase, or init_from)", ph.name)));
            }
            if let Some(i) = ph.init_from.as_mut() {
                *i = base.join(&*i);
                if !i.is_file() {
                    return Err(bad(format!("phase `{}`: init_from {} does not exist", ph.name, i.display())));
                }
            }
        }
        Ok(p)
    }
}

/// What a phase's run directory says about it.
#[derive(Clone, Debug, PartialEq)]
pub enum PhaseState {
    /// No run yet.
    New,
    /// A run with checkpoints; the latest is at this iteration.
    Started { latest: u64, checkpoint: PathBuf },
    /// A run that was created but killed before its first checkpoint.
    Empty,
}

/// The next thing to do for a phase.
#[derive(Clone, Debug, PartialEq)]
pub enum PhaseAction {
    /// Start the run, from these weights (or fresh).
    Start { init_from: Option<PathBuf> },
    /// Continue from this checkpoint.
    Resume { checkpoint: PathBuf },
    /// Finished: its final checkpoint exists.
    Done { checkpoint: PathBuf },
}

/// Checkpoint file of iteration `it` in a run directory (afrl train's layout).
pub fn checkpoint_path(run: &Path, it: u64) -> PathBuf {
    run.join("checkpoints").join(format!("model_{it}.safetensors"))
}

/// Iterations of the checkpoints in a run directory, ascending (none if it has no
/// checkpoints directory).
pub fn checkpoint_iterations(run: &Path) -> Vec<u64> {
    let mut its: Vec<u64> = std::fs::read_dir(run.join("checkpoints"))
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| e.file_name().to_str()?.strip_prefix("model_")?.strip_suffix(".safetensors")?.parse::<u64>().ok())
        .collect();
    its.sort_unstable();
    its
}

/// Reads a phase's run directory.
pub fn phase_state(run: &Path) -> PhaseState {
    if !run.join("config.toml").is_file() {
        return PhaseState::New;
    }
    match checkpoint_iterations(run).last().copied() {
        Some(it) => PhaseState::Started { latest: it, checkpoint: checkpoint_path(run, it) },
        None => PhaseState::Empty,
    }
}

/// Decides what to do with phase `k`, given its state and, for a later phase, the previous
/// phase's final checkpoint.
pub fn next_action(spec: &PhaseSpec, state: &PhaseState, previous_final: Option<&Path>) -> PhaseAction {
    match state {
        PhaseState::Started { latest, checkpoint } if *latest >= spec.iterations => PhaseAction::Done { checkpoint: checkpoint.clone() },
        PhaseState::Started { checkpoint, .. } => PhaseAction::Resume { checkpoint: checkpoint.clone() },
        PhaseState::New | PhaseState::Empty => PhaseAction::Start { init_from: spec.init_from.clone().or_else(|| previous_final.map(Path::to_path_buf)) },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(it: u64) -> PhaseSpec {
        PhaseSpec { name: "p".into(), config: "c.toml".into(), iterations: it, init_from: None, carry: Carry::Weights }
    }

    #[test]
    fn each_directory_state_leads_to_the_right_action() {
        let d = std::env::temp_dir().join(format!("afrl-phases-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        assert_eq!(phase_state(&d), PhaseState::New);
        let prev = PathBuf::from("prev/model_10.safetensors");
        assert_eq!(next_action(&spec(20), &PhaseState::New, Some(&prev)), PhaseAction::Start { init_from: Some(prev.clone()) });
        std::fs::create_dir_all(d.join("checkpoints")).unwrap();
        std::fs::write(d.join("config.toml"), "").unwrap();
        assert_eq!(phase_state(&d), PhaseState::Empty);
        assert_eq!(next_action(&spec(20), &PhaseState::Empty, None), PhaseAction::Start { init_from: None });
        for it in [5, 15] {
            std::fs::write(checkpoint_path(&d, it), "").unwrap();
        }
        let s = phase_state(&d);
        assert_eq!(s, PhaseState::Started { latest: 15, checkpoint: checkpoint_path(&d, 15) });
        assert_eq!(next_action(&spec(20), &s, Some(&prev)), PhaseAction::Resume { checkpoint: checkpoint_path(&d, 15) });
        assert_eq!(next_action(&spec(15), &s, None), PhaseAction::Done { checkpoint: checkpoint_path(&d, 15) });
        let own = PhaseSpec { init_from: Some("walker.safetensors".into()), ..spec(20) };
        assert_eq!(next_action(&own, &PhaseState::New, Some(&prev)), PhaseAction::Start { init_from: Some("walker.safetensors".into()) });
        std::fs::remove_dir_all(&d).unwrap();
    }
}
