//! The vectorised-environment contract and the `Learner` (rsl_rl's OnPolicyRunner + PPO).

use std::time::Instant;

use burn::tensor::Device;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;

use crate::config::{Arch, PpoConfig, Symmetry};
use crate::mirror::MirrorMaps;
use crate::graph::LstmImpl;
use crate::inference::{net_step, Memory};
use crate::linalg::join_halves;
use crate::params::{Dims, ModelSpec};
use crate::collective::{Collective, Solo};
use crate::ppo::{update_with, Adam, UpdateStats};
use crate::storage::Storage;
use crate::PpoError;

/// Observations after a reset (row-major `[num_envs × width]`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Observations {
    pub obs: Vec<f32>,
    pub critic_obs: Vec<f32>,
}

/// What one environment step returns. Environments reset themselves where `dones` is set and
/// return the first observation of the new episode in that row.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepResult {
    pub obs: Vec<f32>,
    pub critic_obs: Vec<f32>,
    pub rewards: Vec<f32>,
    /// Episode ended (termination or time-out).
    pub dones: Vec<bool>,
    /// Subset of `dones` that ended by the time limit (bootstrapped, not failures).
    pub time_outs: Vec<bool>,
    /// Named scalar episode statistics (e.g. per-term reward sums of the episodes that ended in
    /// this step); averaged over the steps of an iteration where they appear.
    pub extras: Vec<(String, f32)>,
}

/// A batch of environments stepped together.
pub trait VecEnv {
    fn num_envs(&self) -> usize;
    fn num_obs(&self) -> usize;
    fn num_critic_obs(&self) -> usize;
    fn num_actions(&self) -> usize;
    /// Resets every environment.
    fn reset(&mut self) -> Observations;
    /// Applies `actions` (`[num_envs × num_actions]`).
    fn step(&mut self, actions: &[f32]) -> StepResult;
    /// Opaque snapshot of the environment for exact resumption (`None`: not supported, the
    /// learner then resets the environment after loading a checkpoint, as rsl_rl does).
    fn save_state(&self) -> Option<Vec<u8>> {
        None
    }
    fn load_state(&mut self, _state: &[u8]) -> Result<(), String> {
        Err("this environment cannot restore a snapshot".into())
    }
    /// Left-right mirror maps of the observations and actions (`ppo.symmetry = "augment"` or
    /// `"mirror-loss"`).
    fn mirror(&self) -> Option<MirrorMaps> {
        None
    }
}

/// Statistics of one iteration.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct IterationStats {
    pub iteration: u64,
    pub update: UpdateStats,
    pub mean_std: f32,
    /// Mean undiscounted return / length of the episodes that ended during this iteration.
    pub mean_episode_return: Option<f32>,
    pub mean_episode_length: Option<f32>,
    pub episodes: usize,
    /// Mean reward per transition of this iteration.
    pub mean_step_reward: f32,
    pub extras: Vec<(String, f32)>,
    pub transitions: usize,
    pub collect_seconds: f64,
    pub update_seconds: f64,
    pub transitions_per_second: f64,
}

/// Rollout-side state that survives across iterations.
#[derive(Clone, Debug, PartialEq)]
pub struct RolloutState {
    pub obs: Vec<f32>,
    pub critic_obs: Vec<f32>,
    pub mem_a: Option<Memory>,
    pub mem_c: Option<Memory>,
    pub episode_return: Vec<f32>,
    pub episode_length: Vec<f32>,
}

pub struct Learner {
    pub cfg: PpoConfig,
    pub spec: ModelSpec,
    pub num_envs: usize,
    pub params: Vec<f32>,
    pub adam: Adam,
    pub learning_rate: f32,
    pub iteration: u64,
    pub rng: Pcg64,
    pub rollout: Option<RolloutState>,
    pub storage: Storage,
    pub device: Device,
    /// Fused CPU kernel by default; the burn-composed LSTM where the graph runs on a GPU.
    pub lstm_impl: LstmImpl,
}

/// The autodiff device of the learner: burn's pure-Rust CPU backend, or CUDA with `--features cuda`.
pub fn default_device() -> (Device, LstmImpl) {
    (default_autodiff_device(), if cfg!(feature = "cuda") { LstmImpl::Burn } else { LstmImpl::Fused })
}

fn default_autodiff_device() -> Device {
    #[cfg(feature = "cuda")]
    {
        Device::cuda(0).autodiff()
    }
    #[cfg(not(feature = "cuda"))]
    {
        Device::flex().autodiff()
    }
}

/// The learner's stream on process `rank` from `seed` (rank 0 draws from `seed` itself).
fn rank_stream(seed: u64, rank: usize) -> Pcg64 {
    Pcg64::seed_from_u64(seed ^ (rank as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15))
}

impl Learner {
    pub fn new(cfg: PpoConfig, dims: Dims, num_envs: usize) -> Result<Self, PpoError> {
        cfg.validate_for(num_envs)?;
        let mut spec = ModelSpec::new(dims, &cfg.policy)?;
        spec.backward_matmul = cfg.backward_precision;
        let mut rng = Pcg64::seed_from_u64(cfg.seed);
        let params = spec.init(&mut rng);
        let storage = Storage::new(cfg.num_steps_per_env, num_envs, dims.num_obs, dims.num_critic_obs, dims.num_actions);
        let (device, lstm_impl) = default_device();
        Ok(Self {
            device,
            lstm_impl,
            adam: Adam::new(spec.total),
            learning_rate: cfg.learning_rate,
            iteration: 0,
            rng,
            rollout: None,
            storage,
            params,
            spec,
            num_envs,
            cfg,
        })
    }

    /// Learner sized for `env`.
    pub fn for_env<E: VecEnv + ?Sized>(cfg: PpoConfig, env: &E) -> Result<Self, PpoError> {
        let dims = Dims { num_obs: env.num_obs(), num_critic_obs: env.num_critic_obs(), num_actions: env.num_actions() };
        Self::new(cfg, dims, env.num_envs())
    }

    fn check_env<E: VecEnv + ?Sized>(&self, env: &E) -> Result<(), PpoError> {
        let d = self.spec.dims;
        let got = (env.num_envs(), env.num_obs(), env.num_critic_obs(), env.num_actions());
        let want = (self.num_envs, d.num_obs, d.num_critic_obs, d.num_actions);
        if got != want {
            return Err(PpoError::Env(format!("environment has (envs, obs, critic obs, actions) = {got:?}, learner expects {want:?}")));
        }
        Ok(())
    }

    fn fresh_rollout(&self, o: Observations) -> RolloutState {
        let n = self.num_envs;
        let mem = |h: usize| (self.spec.arch == Arch::Lstm).then(|| Memory::zeros(n, h));
        RolloutState {
            obs: o.obs,
            critic_obs: o.critic_obs,
            mem_a: mem(self.spec.actor.hidden()),
            mem_c: mem(self.spec.critic.hidden()),
            episode_return: vec![0.0; n],
            episode_length: vec![0.0; n],
        }
    }

    /// Current std of the action distribution.
    pub fn std(&self) -> &[f32] {
        self.spec.slice(&self.params, self.spec.std)
    }

    /// One iteration: collect `num_steps_per_env` transitions per environment, then update.
    pub fn iterate<E: VecEnv + ?Sized>(&mut self, env: &mut E) -> Result<IterationStats, PpoError> {
        self.iterate_with(env, &Solo)
    }

    /// [`Learner::iterate`] as one of `comm`'s processes, each stepping its own environments:
    /// the update is the one a single process would make on all of them, and the returned
    /// episode statistics and transitions are totals over the processes (the extras are
    /// merged on process 0 only).
    #[allow(clippy::needless_range_loop)]
    pub fn iterate_with<E: VecEnv + ?Sized>(&mut self, env: &mut E, comm: &dyn Collective) -> Result<IterationStats, PpoError> {
        self.check_env(env)?;
        let t0 = Instant::now();
        let mut ro = match self.rollout.take() {
            Some(r) => r,
            None => {
                let o = env.reset();
                self.check_obs(&o.obs, &o.critic_obs)?;
                self.fresh_rollout(o)
            }
        };
        let (n, a) = (self.num_envs, self.spec.dims.num_actions);
        let (spec, p) = (&self.spec, &self.params);
        let sigma = spec.slice(p, spec.std).to_vec();
        self.storage.sigma.copy_from_slice(&sigma);
        self.storage.mem_a0 = ro.mem_a.clone();
        self.storage.mem_c0 = ro.mem_c.clone();
        let mut finished_ret = 0.0f64;
        let mut finished_len = 0.0f64;
        let mut episodes = 0usize;
        let mut reward_sum = 0.0f64;
        let mut extras: Vec<(String, f64, usize)> = Vec::new();
        let mut actions = vec![0.0f32; n * a];
        let mut log_prob = vec![0.0f32; n];
        let half_log_2pi = 0.5 * (2.0 * std::f32::consts::PI).ln();
        let log_norm: f32 = sigma.iter().map(|s| s.ln() + half_log_2pi).sum();
        for t in 0..self.cfg.num_steps_per_env {
            let (obs, cobs, ma, mc) = (&ro.obs, &ro.critic_obs, &mut ro.mem_a, &mut ro.mem_c);
            let (mu, values) = join_halves(|| net_step(spec, p, &spec.actor, obs, n, ma.as_mut()), || net_step(spec, p, &spec.critic, cobs, n, mc.as_mut()));
            for e in 0..n {
                let mut lp = -log_norm;
                for j in 0..a {
                    let z: f32 = StandardNormal.sample(&mut self.rng);
                    actions[e * a + j] = mu[e * a + j] + sigma[j] * z;
                    lp -= 0.5 * z * z;
                }
                log_prob[e] = lp;
            }
            self.storage.add(t, &ro.obs, &ro.critic_obs, &actions, &values, &log_prob, &mu);
            let step = env.step(&actions);
            self.check_step(&step)?;
            let row = t * n;
            for e in 0..n {
                let r = step.rewards[e];
                reward_sum += r as f64;
                ro.episode_return[e] += r;
                ro.episode_length[e] += 1.0;
                // Time-outs are not failures: fold the value of the state into the reward.
                let boot = if step.time_outs[e] { self.cfg.gamma * values[e] } else { 0.0 };
                self.storage.rewards[row + e] = r + boot;
                self.storage.dones[row + e] = step.dones[e];
                if step.dones[e] {
                    finished_ret += ro.episode_return[e] as f64;
                    finished_len += ro.episode_length[e] as f64;
                    episodes += 1;
                    ro.episode_return[e] = 0.0;
                    ro.episode_length[e] = 0.0;
                }
            }
            for (k, v) in step.extras {
                match extras.iter_mut().find(|x| x.0 == k) {
                    Some(x) => {
                        x.1 += v as f64;
                        x.2 += 1;
                    }
                    None => extras.push((k, v as f64, 1)),
                }
            }
            if let Some(m) = ro.mem_a.as_mut() {
                m.reset_done(&step.dones);
            }
            if let Some(m) = ro.mem_c.as_mut() {
                m.reset_done(&step.dones);
            }
            ro.obs = step.obs;
            ro.critic_obs = step.critic_obs;
        }
        // Bootstrap value of the state after the rollout, from a copy of the critic's memory: the
        // next iteration processes this same observation again as its first step (rsl_rl v1.0.2
        // advances the stored state here, so its critic sees that observation twice).
        let mut mem_c = ro.mem_c.clone();
        let last_values = net_step(spec, p, &spec.critic, &ro.critic_obs, n, mem_c.as_mut());
        self.storage.compute_returns_with(&last_values, self.cfg.gamma, self.cfg.lam, comm);
        let collect_seconds = t0.elapsed().as_secs_f64();

        let t1 = Instant::now();
        let mirrored;
        let batch = match self.cfg.symmetry {
            Symmetry::None => &self.storage,
            Symmetry::Augment => {
                let maps = env.mirror().ok_or_else(|| PpoError::Env("ppo.symmetry = \"augment\" needs an environment that provides mirror maps".into()))?;
                let d = self.spec.dims;
                maps.check(d.num_obs, d.num_critic_obs, d.num_actions).map_err(PpoError::Env)?;
                mirrored = self.storage.with_mirror(&maps);
                &mirrored
            }
            Symmetry::MirrorLoss => {
                if self.storage.mirror_loss.is_none() {
                    let maps = env.mirror().ok_or_else(|| PpoError::Env("ppo.symmetry = \"mirror-loss\" needs an environment that provides mirror maps".into()))?;
                    let d = self.spec.dims;
                    maps.check(d.num_obs, d.num_critic_obs, d.num_actions).map_err(PpoError::Env)?;
                    self.storage.mirror_loss = Some(maps);
                }
                &self.storage
            }
        };
        let upd = update_with(&self.spec, &mut self.params, &mut self.adam, &mut self.learning_rate, batch, &self.cfg, &self.device, self.lstm_impl, &mut self.rng, comm)?;
        let update_seconds = t1.elapsed().as_secs_f64();
        self.rollout = Some(ro);
        self.iteration += 1;
        let mut totals = [finished_ret, finished_len, episodes as f64, reward_sum, (n * self.cfg.num_steps_per_env) as f64];
        comm.sum_f64(&mut totals);
        let [finished_ret, finished_len, episodes, reward_sum, transitions] = totals;
        let (episodes, transitions) = (episodes as usize, transitions as usize);
        if comm.size() > 1 {
            extras = merge_extras(comm, &extras);
        }
        let std = self.std();
        Ok(IterationStats {
            iteration: self.iteration,
            update: upd,
            mean_std: std.iter().sum::<f32>() / std.len() as f32,
            mean_episode_return: (episodes > 0).then(|| (finished_ret / episodes as f64) as f32),
            mean_episode_length: (episodes > 0).then(|| (finished_len / episodes as f64) as f32),
            episodes,
            mean_step_reward: (reward_sum / transitions as f64) as f32,
            extras: extras.into_iter().map(|(k, s, c)| (k, (s / c as f64) as f32)).collect(),
            transitions,
            collect_seconds,
            update_seconds,
            transitions_per_second: transitions as f64 / (collect_seconds + update_seconds),
        })
    }

    /// Draws the action noise of process `rank` from its own stream (process 0 keeps the
    /// seed's, so one process trains exactly as without MPI).
    pub fn set_noise_stream(&mut self, rank: usize) {
        if rank > 0 {
            self.rng = rank_stream(self.cfg.seed, rank);
        }
    }

    /// A new stream for the action noise and the mini-batch order from `seed`, e.g. for a
    /// replicate forked from a checkpoint (whose stream it would otherwise continue); on
    /// process `rank` as `set_noise_stream`.
    pub fn reseed(&mut self, seed: u64, rank: usize) {
        self.rng = rank_stream(seed ^ 0x5eed_f0e4_0000_0001, rank);
    }

    /// Process 0's weights on every process (a fresh or `--init-from` start).
    pub fn broadcast_weights(&mut self, comm: &dyn Collective) {
        comm.broadcast_f32(&mut self.params);
    }

    fn check_obs(&self, obs: &[f32], critic_obs: &[f32]) -> Result<(), PpoError> {
        let d = self.spec.dims;
        if obs.len() != self.num_envs * d.num_obs || critic_obs.len() != self.num_envs * d.num_critic_obs {
            return Err(PpoError::Env(format!(
                "observation buffers have {} / {} values, expected {} / {}",
                obs.len(),
                critic_obs.len(),
                self.num_envs * d.num_obs,
                self.num_envs * d.num_critic_obs
            )));
        }
        Ok(())
    }

    fn check_step(&self, s: &StepResult) -> Result<(), PpoError> {
        self.check_obs(&s.obs, &s.critic_obs)?;
        let n = self.num_envs;
        if s.rewards.len() != n || s.dones.len() != n || s.time_outs.len() != n {
            return Err(PpoError::Env(format!("rewards/dones/time_outs must have {n} entries")));
        }
        Ok(())
    }

    /// Deterministic actions (the mean) for `obs`, advancing `mem` — what a deployed policy does.
    pub fn act_inference(&self, obs: &[f32], mem: Option<&mut Memory>) -> Vec<f32> {
        let n = obs.len() / self.spec.dims.num_obs;
        net_step(&self.spec, &self.params, &self.spec.actor, obs, n, mem)
    }
}

/// Every process's (name, sum, count) extras summed by name on process 0.
fn merge_extras(comm: &dyn Collective, local: &[(String, f64, usize)]) -> Vec<(String, f64, usize)> {
    let mine = serde_json::to_vec(local).expect("extras serialize");
    let mut merged = local.to_vec();
    for (k, part) in comm.gather_bytes(&mine).into_iter().enumerate().skip(1) {
        let theirs: Vec<(String, f64, usize)> = serde_json::from_slice(&part).unwrap_or_else(|e| panic!("extras from process {k}: {e}"));
        for (name, sum, count) in theirs {
            match merged.iter_mut().find(|x| x.0 == name) {
                Some(x) => {
                    x.1 += sum;
                    x.2 += count;
                }
                None => merged.push((name, sum, count)),
            }
        }
    }
    merged
}

