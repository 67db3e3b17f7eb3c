//! Checkpoints (safetensors): weights under their PyTorch names, Adam moments, iteration,
//! learning rate, RNG and rollout state; and the actor-only export in rsl_rl's layout.

use std::collections::HashMap;
use std::fs::{self, File};
use std::io::Write;
use std::path::Path;

use safetensors::tensor::{Dtype, SafeTensors, TensorView};

use crate::inference::Memory;
use crate::runner::{Learner, RolloutState, VecEnv};
use crate::PpoError;

const FORMAT: &str = "afrl-ppo-checkpoint-1";
const NOT_A_CHECKPOINT: &str = "not an afrl-ppo training checkpoint";

/// How many data-parallel processes wrote a checkpoint (1 for files that do not say).
pub fn checkpoint_processes(buf: &[u8]) -> Result<usize, String> {
    let (_, header) = SafeTensors::read_metadata(buf).map_err(|e| e.to_string())?;
    match header.metadata().as_ref().and_then(|m| m.get("processes")) {
        None => Ok(1),
        Some(v) => v.parse().map_err(|_| format!("checkpoint metadata processes `{v}` is malformed")),
    }
}

fn bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn floats(t: &TensorView) -> Result<Vec<f32>, PpoError> {
    if t.dtype() != Dtype::F32 {
        return Err(PpoError::Checkpoint(format!("tensor has dtype {:?}, expected F32", t.dtype())));
    }
    Ok(t.data().chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect())
}

/// Writes `data` to `path` so that a reader sees the old file or the complete new one, never a
/// torn write: a temp file in the same directory (tempfile), fsync, rename over the old one,
/// fsync of the directory.
pub fn write_atomic(path: &Path, data: &[u8]) -> Result<(), PpoError> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if path.file_name().is_none() {
        return Err(PpoError::Checkpoint(format!("{} is not a file path", path.display())));
    }
    let io = |e: std::io::Error| PpoError::Checkpoint(format!("writing {}: {e}", path.display()));
    let mut tmp = tempfile::NamedTempFile::new_in(dir).map_err(io)?;
    tmp.write_all(data).map_err(io)?;
    tmp.as_file().sync_all().map_err(io)?;
    tmp.persist(path).map_err(|e| io(e.error))?;
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

struct Tensors {
    list: Vec<(String, Dtype, Vec<usize>, Vec<u8>)>,
}

impl Tensors {
    fn f32(&mut self, name: impl Into<String>, shape: Vec<usize>, v: &[f32]) {
        self.list.push((name.into(), Dtype::F32, shape, bytes(v)));
    }

    fn serialize(&self, meta: HashMap<String, String>) -> Result<Vec<u8>, PpoError> {
        let views: Vec<(String, TensorView)> = self
            .list
            .iter()
            .map(|(n, d, s, b)| TensorView::new(*d, s.clone(), b).map(|v| (n.clone(), v)))
            .collect::<Result<_, _>>()
            .map_err(|e| PpoError::Checkpoint(e.to_string()))?;
        safetensors::serialize(views, Some(meta)).map_err(|e| PpoError::Checkpoint(e.to_string()))
    }
}

fn push_memory(t: &mut Tensors, prefix: &str, m: &Option<Memory>) {
    if let Some(m) = m {
        let n = m.h.len() / m.hidden;
        t.f32(format!("rollout.{prefix}.h"), vec![n, m.hidden], &m.h);
        t.f32(format!("rollout.{prefix}.c"), vec![n, m.hidden], &m.c);
    }
}

fn read_memory(st: &SafeTensors, prefix: &str, hidden: usize) -> Result<Option<Memory>, PpoError> {
    match (st.tensor(&format!("rollout.{prefix}.h")), st.tensor(&format!("rollout.{prefix}.c"))) {
        (Ok(h), Ok(c)) => Ok(Some(Memory { hidden, h: floats(&h)?, c: floats(&c)? })),
        _ => Ok(None),
    }
}

/// What `Learner::load_weights` did with each tensor.
#[derive(Debug, Default, Clone)]
pub struct InitReport {
    pub loaded: Vec<String>,
    /// Left at their fresh initialization (the critic, when the file is an actor alone).
    pub fresh: Vec<String>,
    /// (name, input columns in the file, input columns here): the rest were zeroed.
    pub widened: Vec<(String, usize, usize)>,
}

impl Learner {
    fn weight_tensors(&self, t: &mut Tensors, indices: &[usize]) {
        for &i in indices {
            let p = &self.spec.params[i];
            t.f32(p.name.clone(), p.shape.clone(), self.spec.slice(&self.params, i));
        }
    }

    /// Full training state. With `env` (and an environment that supports snapshots) the
    /// rollout continues exactly where it stopped after `load_checkpoint`.
    pub fn save_checkpoint<E: VecEnv + ?Sized>(&self, path: &Path, env: Option<&E>) -> Result<(), PpoError> {
        write_atomic(path, &self.checkpoint_bytes(env, 1)?)
    }

    /// `save_checkpoint`'s file contents; `processes` is recorded, so that a run of K
    /// data-parallel processes resumes only with K (each holds its own robots' state).
    pub fn checkpoint_bytes<E: VecEnv + ?Sized>(&self, env: Option<&E>, processes: usize) -> Result<Vec<u8>, PpoError> {
        let mut t = Tensors { list: Vec::new() };
        let all: Vec<usize> = (0..self.spec.params.len()).collect();
        self.weight_tensors(&mut t, &all);
        for p in &self.spec.params {
            let r = p.offset..p.offset + p.len;
            t.f32(format!("optimizer.exp_avg.{}", p.name), p.shape.clone(), &self.adam.exp_avg[r.clone()]);
            t.f32(format!("optimizer.exp_avg_sq.{}", p.name), p.shape.clone(), &self.adam.exp_avg_sq[r]);
        }
        let mut meta = HashMap::new();
        meta.insert("format".into(), FORMAT.into());
        meta.insert("iteration".into(), self.iteration.to_string());
        meta.insert("learning_rate".into(), format!("{:e}", self.learning_rate));
        meta.insert("optimizer.step".into(), self.adam.step.to_string());
        meta.insert("rng".into(), serde_json::to_string(&self.rng).map_err(|e| PpoError::Checkpoint(e.to_string()))?);
        meta.insert("config".into(), serde_json::to_string(&self.cfg).map_err(|e| PpoError::Checkpoint(e.to_string()))?);
        meta.insert("processes".into(), processes.to_string());
        let env_state = env.and_then(|e| e.save_state());
        if let (Some(ro), Some(state)) = (&self.rollout, env_state) {
            let n = self.num_envs;
            t.f32("rollout.obs", vec![n, self.spec.dims.num_obs], &ro.obs);
            t.f32("rollout.critic_obs", vec![n, self.spec.dims.num_critic_obs], &ro.critic_obs);
            push_memory(&mut t, "memory", &ro.mem_a);
            push_memory(&mut t, "memory_c", &ro.mem_c);
            t.f32("rollout.episode_return", vec![n], &ro.episode_return);
            t.f32("rollout.episode_length", vec![n], &ro.episode_length);
            t.list.push(("env.state".into(), Dtype::U8, vec![state.len()], state));
        }
        t.serialize(meta)
    }

    /// Loads weights only (`--init-from`): optimizer, iteration and RNG stay fresh.
    ///
    /// The file may be a full checkpoint or an exported actor (rsl_rl names, as written by
    /// `export_actor` or by rsl_rl/unitree_rl_gym): then the critic keeps its fresh weights.
    /// A first-layer input weight with fewer input columns than this model's (a blind actor
    /// initializing one that also sees the height scan, which is appended after the
    /// proprioceptive inputs) is copied into the first columns and the new ones are zero, so
    /// the loaded policy acts exactly as before until training gives the new inputs weight.
    pub fn load_weights(&mut self, path: &Path) -> Result<InitReport, PpoError> {
        let buf = read(path)?;
        let st = SafeTensors::deserialize(&buf).map_err(|e| PpoError::Checkpoint(e.to_string()))?;
        let mut actor = self.spec.actor_param_indices();
        actor.push(self.spec.std);
        let critic: Vec<usize> = (0..self.spec.params.len()).filter(|i| !actor.contains(i)).collect();
        let present = |i: &usize| st.tensor(&self.spec.params[*i].name).is_ok();
        let with_critic = critic.iter().any(present);
        if with_critic && !critic.iter().all(present) {
            let missing: Vec<&str> = critic.iter().filter(|i| !present(i)).map(|&i| self.spec.params[i].name.as_str()).collect();
            return Err(PpoError::Checkpoint(format!("{} has part of a critic: missing {}", path.display(), missing.join(", "))));
        }
        let mut report = InitReport::default();
        let mut params = self.params.clone();
        let inputs = [self.spec.dims.num_obs, self.spec.dims.num_critic_obs];
        for (i, p) in self.spec.params.iter().enumerate() {
            // rsl_rl's and unitree_rl_gym's deployable actors carry no `std`: it then starts
            // from the config's init_noise_std.
            if (!with_critic && critic.contains(&i)) || (i == self.spec.std && st.tensor(&p.name).is_err()) {
                report.fresh.push(p.name.clone());
                continue;
            }
            let t = st.tensor(&p.name).map_err(|_| PpoError::Checkpoint(format!("{} lacks tensor {}", path.display(), p.name)))?;
            let data = floats(&t)?;
            let dst = &mut params[p.offset..p.offset + p.len];
            let first_layer = p.name.ends_with("weight_ih_l0") || p.name.ends_with(".0.weight");
            let shape = t.shape();
            if shape == p.shape.as_slice() {
                dst.copy_from_slice(&data);
            } else if first_layer && p.shape.len() == 2 && shape.len() == 2 && shape[0] == p.shape[0] && shape[1] < p.shape[1] && inputs.contains(&p.shape[1]) {
                let (rows, have, want) = (p.shape[0], shape[1], p.shape[1]);
                for r in 0..rows {
                    dst[r * want..r * want + have].copy_from_slice(&data[r * have..(r + 1) * have]);
                    dst[r * want + have..(r + 1) * want].fill(0.0);
                }
                report.widened.push((p.name.clone(), have, want));
            } else {
                return Err(PpoError::Checkpoint(format!("{} has shape {:?}, the model expects {:?}", p.name, shape, p.shape)));
            }
            report.loaded.push(p.name.clone());
        }
        self.params = params;
        Ok(report)
    }

    fn read_params(&self, st: &SafeTensors, prefix: &str) -> Result<Vec<f32>, PpoError> {
        let mut out = vec![0.0f32; self.spec.total];
        for p in &self.spec.params {
            let name = format!("{prefix}{}", p.name);
            let t = st.tensor(&name).map_err(|_| PpoError::Checkpoint(format!("missing tensor {name}")))?;
            if t.shape() != p.shape.as_slice() {
                return Err(PpoError::Checkpoint(format!("{name} has shape {:?}, the model expects {:?}", t.shape(), p.shape)));
            }
            out[p.offset..p.offset + p.len].copy_from_slice(&floats(&t)?);
        }
        Ok(out)
    }

    /// Restores everything `save_checkpoint` wrote. If the checkpoint carries an environment
    /// snapshot and `env` is given, the environment is restored too and the next iteration
    /// continues the same rollout; otherwise the next iteration starts with a reset.
    pub fn load_checkpoint<E: VecEnv + ?Sized>(&mut self, path: &Path, env: Option<&mut E>) -> Result<(), PpoError> {
        let buf = read(path)?;
        self.load_checkpoint_bytes(&buf, env, 1).map_err(|e| match e {
            PpoError::Checkpoint(m) if m == NOT_A_CHECKPOINT => PpoError::Checkpoint(format!("{} is not an afrl-ppo training checkpoint", path.display())),
            PpoError::Checkpoint(m) => PpoError::Checkpoint(format!("{}: {m}", path.display())),
            e => e,
        })
    }

    /// `load_checkpoint` from the file's bytes, as one of `processes` data-parallel processes
    /// (its part of their checkpoint): refused unless the checkpoint was written by as many.
    pub fn load_checkpoint_bytes<E: VecEnv + ?Sized>(&mut self, buf: &[u8], env: Option<&mut E>, processes: usize) -> Result<(), PpoError> {
        let written_by = checkpoint_processes(buf).map_err(PpoError::Checkpoint)?;
        if written_by != processes {
            let how = if written_by == 1 { "a single process, without mpirun".to_string() } else { format!("`mpirun -n {written_by}`") };
            let plural = if written_by == 1 { "" } else { "es" };
            return Err(PpoError::Checkpoint(format!("written by {written_by} data-parallel process{plural}, not {processes}; resume it with {how} (each process holds its own robots)")));
        }
        let (_, header) = SafeTensors::read_metadata(&buf).map_err(|e| PpoError::Checkpoint(e.to_string()))?;
        let meta = header.metadata().clone().unwrap_or_default();
        if meta.get("format").map(String::as_str) != Some(FORMAT) {
            return Err(PpoError::Checkpoint(NOT_A_CHECKPOINT.into()));
        }
        let get = |k: &str| meta.get(k).ok_or_else(|| PpoError::Checkpoint(format!("checkpoint metadata lacks {k}")));
        let parse_err = |k: &str| PpoError::Checkpoint(format!("checkpoint metadata {k} is malformed"));
        let st = SafeTensors::deserialize(&buf).map_err(|e| PpoError::Checkpoint(e.to_string()))?;
        let params = self.read_params(&st, "")?;
        let m = self.read_params(&st, "optimizer.exp_avg.")?;
        let v = self.read_params(&st, "optimizer.exp_avg_sq.")?;
        let iteration = get("iteration")?.parse().map_err(|_| parse_err("iteration"))?;
        let lr = get("learning_rate")?.parse().map_err(|_| parse_err("learning_rate"))?;
        let step = get("optimizer.step")?.parse().map_err(|_| parse_err("optimizer.step"))?;
        let rng = serde_json::from_str(get("rng")?).map_err(|_| parse_err("rng"))?;
        let mut rollout = None;
        if let (Some(env), Ok(state)) = (env, st.tensor("env.state")) {
            let f = |name: &str| st.tensor(name).map_err(|_| PpoError::Checkpoint(format!("missing {name}"))).and_then(|t| floats(&t));
            let ro = RolloutState {
                obs: f("rollout.obs")?,
                critic_obs: f("rollout.critic_obs")?,
                mem_a: read_memory(&st, "memory", self.spec.actor.hidden())?,
                mem_c: read_memory(&st, "memory_c", self.spec.critic.hidden())?,
                episode_return: f("rollout.episode_return")?,
                episode_length: f("rollout.episode_length")?,
            };
            if ro.obs.len() != self.num_envs * self.spec.dims.num_obs {
                return Err(PpoError::Checkpoint("checkpoint was written with a different number of environments".into()));
            }
            env.load_state(state.data()).map_err(PpoError::Env)?;
            rollout = Some(ro);
        }
        self.params = params;
        self.adam.exp_avg = m;
        self.adam.exp_avg_sq = v;
        self.adam.step = step;
        self.iteration = iteration;
        self.learning_rate = lr;
        self.rng = rng;
        self.rollout = rollout;
        Ok(())
    }

    /// The actor alone with rsl_rl / unitree_rl_gym tensor names (`memory.*`, `actor.*`, `std`).
    pub fn export_actor(&self, path: &Path) -> Result<(), PpoError> {
        write_atomic(path, &self.actor_safetensors()?)
    }

    /// `export_actor`'s file contents.
    pub fn actor_safetensors(&self) -> Result<Vec<u8>, PpoError> {
        let mut t = Tensors { list: Vec::new() };
        let mut idx = self.spec.actor_param_indices();
        idx.push(self.spec.std);
        self.weight_tensors(&mut t, &idx);
        let mut meta = HashMap::new();
        meta.insert("format".into(), "rsl_rl-actor".into());
        meta.insert("arch".into(), format!("{:?}", self.spec.arch).to_lowercase());
        meta.insert("num_obs".into(), self.spec.dims.num_obs.to_string());
        meta.insert("num_actions".into(), self.spec.dims.num_actions.to_string());
        meta.insert("activation".into(), "elu".into());
        t.serialize(meta)
    }
}

/// A file's bytes; a `.gz` file (as checkpoints are committed) is decompressed, so that one
/// can start from it as it is.
fn read(path: &Path) -> Result<Vec<u8>, PpoError> {
    let bytes = fs::read(path).map_err(|e| PpoError::Checkpoint(format!("reading {}: {e}", path.display())))?;
    if !path.extension().is_some_and(|e| e == "gz") {
        return Ok(bytes);
    }
    let mut out = Vec::new();
    std::io::Read::read_to_end(&mut flate2::read::GzDecoder::new(&bytes[..]), &mut out)
        .map_err(|e| PpoError::Checkpoint(format!("decompressing {}: {e}", path.display())))?;
    Ok(out)
}
