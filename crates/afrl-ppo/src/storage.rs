//! Rollout storage, GAE and the mini-batch generators.
//!
//! Layout is time-major: transition `(t, e)` lives at row `t·E + e`.

use rand::seq::SliceRandom;
use rayon::prelude::*;
use rand::Rng;

use crate::inference::Memory;
use crate::mirror::{mirror_rows, MirrorMaps, SignedMap};

#[derive(Clone, Debug, PartialEq)]
pub struct Storage {
    pub steps: usize,
    pub envs: usize,
    pub num_obs: usize,
    pub num_critic_obs: usize,
    pub num_actions: usize,
    pub obs: Vec<f32>,
    pub critic_obs: Vec<f32>,
    pub actions: Vec<f32>,
    /// Rewards with time-outs already bootstrapped.
    pub rewards: Vec<f32>,
    /// Episode ended after this transition (termination or time-out).
    pub dones: Vec<bool>,
    pub values: Vec<f32>,
    pub log_prob: Vec<f32>,
    pub mu: Vec<f32>,
    /// The std is state independent and fixed during collection, so one row serves all.
    pub sigma: Vec<f32>,
    pub returns: Vec<f32>,
    pub advantages: Vec<f32>,
    /// Recurrent states at the first step of the rollout (later segment starts follow a reset,
    /// where the state is zero by construction).
    pub mem_a0: Option<Memory>,
    pub mem_c0: Option<Memory>,
    /// Odd environments are the mirrored twins of the even ones (`Storage::with_mirror`).
    pub mirrored: bool,
    /// Maps of the mirror loss (`ppo.symmetry = "mirror-loss"`): every mini-batch then also
    /// carries its observations mirrored.
    pub mirror_loss: Option<MirrorMaps>,
    /// Recurrent mini-batches as rsl_rl's padded segments (`padded_batch`) instead of whole
    /// rollouts (`recurrent_batch`): the same loss, for `afrl bench learner --padded`.
    pub padded_segments: bool,
}

/// One mini-batch, ready for the loss. Recurrent batches are time-major sequences
/// (`t_len × n_seq` rows); `rows[k]` is the row of the batch's k-th transition.
#[derive(Clone, Debug, PartialEq)]
pub struct MiniBatch {
    pub t_len: usize,
    pub n_seq: usize,
    pub obs: Vec<f32>,
    pub critic_obs: Vec<f32>,
    pub mem_a: Option<(Vec<f32>, Vec<f32>)>,
    pub mem_c: Option<(Vec<f32>, Vec<f32>)>,
    /// `[t_len × n_seq]`: the recurrent state entering step t of sequence s is zero (an episode
    /// began there). Empty: no resets inside the sequences (padded segments, feed-forward batches).
    pub resets: Vec<bool>,
    pub rows: Vec<i64>,
    pub actions: Vec<f32>,
    pub old_log_prob: Vec<f32>,
    pub advantages: Vec<f32>,
    pub returns: Vec<f32>,
    pub values: Vec<f32>,
    pub old_mu: Vec<f32>,
    pub old_sigma: Vec<f32>,
    /// Per transition: a mirrored twin (empty: none are). The KL that adapts the learning rate
    /// is measured on the collected transitions only; a twin's old mean is the mirror of its
    /// original's, not the old policy's own output, so it would read as change.
    pub twin: Vec<bool>,
    /// `obs` mirrored row by row, and the action map, for the mirror loss (empty / None: off).
    pub mirror_obs: Vec<f32>,
    pub action_map: Option<SignedMap>,
}

impl MiniBatch {
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Adds what the mirror loss needs: the observations mirrored, and the action map.
    pub fn add_mirror(&mut self, maps: &MirrorMaps) {
        // Padding rows are zeros, and a signed permutation keeps them zeros.
        self.mirror_obs = mirror_rows(&maps.obs, &self.obs);
        self.action_map = Some(maps.actions.clone());
    }
}

/// A contiguous piece of one environment's rollout inside one episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Segment {
    pub env: usize,
    pub start: usize,
    pub len: usize,
}

/// Splits the rollouts of `envs` at episode ends (rsl_rl's `split_and_pad_trajectories`).
pub fn segments(dones: &[bool], steps: usize, num_envs: usize, envs: std::ops::Range<usize>) -> Vec<Segment> {
    let mut out = Vec::new();
    for e in envs {
        let mut start = 0;
        for t in 0..steps {
            if dones[t * num_envs + e] || t + 1 == steps {
                out.push(Segment { env: e, start, len: t + 1 - start });
                start = t + 1;
            }
        }
    }
    out
}

impl Storage {
    pub fn new(steps: usize, envs: usize, num_obs: usize, num_critic_obs: usize, num_actions: usize) -> Self {
        let n = steps * envs;
        Self {
            steps,
            envs,
            num_obs,
            num_critic_obs,
            num_actions,
            obs: vec![0.0; n * num_obs],
            critic_obs: vec![0.0; n * num_critic_obs],
            actions: vec![0.0; n * num_actions],
            rewards: vec![0.0; n],
            dones: vec![false; n],
            values: vec![0.0; n],
            log_prob: vec![0.0; n],
            mu: vec![0.0; n * num_actions],
            sigma: vec![0.0; num_actions],
            returns: vec![0.0; n],
            advantages: vec![0.0; n],
            mem_a0: None,
            mem_c0: None,
            mirrored: false,
            mirror_loss: None,
            padded_segments: false,
        }
    }

    fn row(v: &mut [f32], t: usize, width: usize, envs: usize) -> &mut [f32] {
        &mut v[t * envs * width..(t + 1) * envs * width]
    }

    /// Stores step `t`'s observations, actions and policy outputs.
    #[allow(clippy::too_many_arguments)]
    pub fn add(&mut self, t: usize, obs: &[f32], critic_obs: &[f32], actions: &[f32], values: &[f32], log_prob: &[f32], mu: &[f32]) {
        let e = self.envs;
        Self::row(&mut self.obs, t, self.num_obs, e).copy_from_slice(obs);
        Self::row(&mut self.critic_obs, t, self.num_critic_obs, e).copy_from_slice(critic_obs);
        Self::row(&mut self.actions, t, self.num_actions, e).copy_from_slice(actions);
        Self::row(&mut self.values, t, 1, e).copy_from_slice(values);
        Self::row(&mut self.log_prob, t, 1, e).copy_from_slice(log_prob);
        Self::row(&mut self.mu, t, self.num_actions, e).copy_from_slice(mu);
    }

    /// Environments `envs` of a filled storage, as the storage of a process that stepped only
    /// those (what data-parallel processes each hold of one rollout).
    pub fn share(&self, envs: std::ops::Range<usize>) -> Storage {
        let (n, k) = (self.envs, envs.len());
        let rows = |w: usize, v: &[f32]| -> Vec<f32> { (0..self.steps).flat_map(|t| v[(t * n + envs.start) * w..(t * n + envs.end) * w].to_vec()).collect() };
        let mem = |m: &Option<Memory>| {
            m.as_ref().map(|m| Memory { hidden: m.hidden, h: m.h[envs.start * m.hidden..envs.end * m.hidden].to_vec(), c: m.c[envs.start * m.hidden..envs.end * m.hidden].to_vec() })
        };
        Storage {
            steps: self.steps,
            envs: k,
            num_obs: self.num_obs,
            num_critic_obs: self.num_critic_obs,
            num_actions: self.num_actions,
            obs: rows(self.num_obs, &self.obs),
            critic_obs: rows(self.num_critic_obs, &self.critic_obs),
            actions: rows(self.num_actions, &self.actions),
            rewards: rows(1, &self.rewards),
            dones: (0..self.steps).flat_map(|t| self.dones[t * n + envs.start..t * n + envs.end].to_vec()).collect(),
            values: rows(1, &self.values),
            log_prob: rows(1, &self.log_prob),
            mu: rows(self.num_actions, &self.mu),
            sigma: self.sigma.clone(),
            returns: rows(1, &self.returns),
            advantages: rows(1, &self.advantages),
            mem_a0: mem(&self.mem_a0),
            mem_c0: mem(&self.mem_c0),
            mirrored: self.mirrored && envs.start % 2 == 0,
            mirror_loss: self.mirror_loss.clone(),
            padded_segments: self.padded_segments,
        }
    }

    /// GAE(γ, λ) as rsl_rl: a done cuts both the bootstrap and the advantage trace. Advantages are
    /// then normalised over the whole batch (rsl_rl v1.0.2), with the unbiased std.
    pub fn compute_returns(&mut self, last_values: &[f32], gamma: f32, lam: f32) {
        self.compute_returns_with(last_values, gamma, lam, &crate::Solo)
    }

    /// GAE, then advantages normalized with the mean and std over every process's transitions
    /// (two passes, as one process computes them), so K processes normalize like one.
    #[allow(clippy::needless_range_loop)]
    pub fn compute_returns_with(&mut self, last_values: &[f32], gamma: f32, lam: f32, comm: &dyn crate::Collective) {
        let (steps, envs) = (self.steps, self.envs);
        for e in 0..envs {
            let mut adv = 0.0f32;
            for t in (0..steps).rev() {
                let i = t * envs + e;
                let next = if t + 1 == steps { last_values[e] } else { self.values[i + envs] };
                let not_done = if self.dones[i] { 0.0 } else { 1.0 };
                let delta = self.rewards[i] + not_done * gamma * next - self.values[i];
                adv = delta + not_done * gamma * lam * adv;
                self.returns[i] = adv + self.values[i];
            }
        }
        let n = self.returns.len();
        for i in 0..n {
            self.advantages[i] = self.returns[i] - self.values[i];
        }
        let mut first = [self.advantages.iter().map(|&a| a as f64).sum::<f64>(), n as f64];
        comm.sum_f64(&mut first);
        let (mean, count) = (first[0] / first[1], first[1]);
        let mut second = [self.advantages.iter().map(|&a| (a as f64 - mean).powi(2)).sum::<f64>()];
        comm.sum_f64(&mut second);
        let var = second[0] / (count.max(2.0) - 1.0);
        let std = var.sqrt() as f32;
        for a in &mut self.advantages {
            *a = (*a - mean as f32) / (std + 1e-8);
        }
    }

    fn gather_flat(&self, idx: &[usize], mb: &mut MiniBatch) {
        let a = self.num_actions;
        for &i in idx {
            mb.actions.extend_from_slice(&self.actions[i * a..(i + 1) * a]);
            mb.old_mu.extend_from_slice(&self.mu[i * a..(i + 1) * a]);
            mb.old_log_prob.push(self.log_prob[i]);
            mb.advantages.push(self.advantages[i]);
            mb.returns.push(self.returns[i]);
            mb.values.push(self.values[i]);
            if self.mirrored {
                mb.twin.push((i % self.envs) % 2 == 1);
            }
        }
        mb.old_sigma = self.sigma.clone();
    }

    fn empty_batch(t_len: usize, n_seq: usize) -> MiniBatch {
        MiniBatch {
            t_len,
            n_seq,
            obs: Vec::new(),
            critic_obs: Vec::new(),
            mem_a: None,
            mem_c: None,
            resets: Vec::new(),
            rows: Vec::new(),
            actions: Vec::new(),
            old_log_prob: Vec::new(),
            advantages: Vec::new(),
            returns: Vec::new(),
            values: Vec::new(),
            old_mu: Vec::new(),
            old_sigma: Vec::new(),
            twin: Vec::new(),
            mirror_obs: Vec::new(),
            action_map: None,
        }
    }

    /// Recurrent mini-batch over whole environments `envs`: each environment's rollout is one
    /// time-major sequence from the stored state, its state zeroed after every episode end
    /// (`MiniBatch::resets`). The same loss and gradients as rsl_rl's padded segments
    /// (`padded_batch`), without the padding: splitting at episode ends turns an environment
    /// into 1 + (its resets) sequences of `steps` rows each, half of them padding early in
    /// training, when episodes last a few dozen steps. Transitions are listed `(t, e)`.
    pub fn recurrent_batch(&self, envs: std::ops::Range<usize>) -> MiniBatch {
        let (steps, ne) = (self.steps, self.envs);
        let width = envs.len();
        let mut mb = Self::empty_batch(steps, width);
        let (o, c) = (self.num_obs, self.num_critic_obs);
        mb.obs = Vec::with_capacity(steps * width * o);
        mb.critic_obs = Vec::with_capacity(steps * width * c);
        for t in 0..steps {
            let (lo, hi) = (t * ne + envs.start, t * ne + envs.end);
            mb.obs.extend_from_slice(&self.obs[lo * o..hi * o]);
            mb.critic_obs.extend_from_slice(&self.critic_obs[lo * c..hi * c]);
        }
        mb.resets = (0..steps).flat_map(|t| envs.clone().map(move |e| (t, e))).map(|(t, e)| t > 0 && self.dones[(t - 1) * ne + e]).collect();
        let first = |m: &Option<Memory>| {
            m.as_ref().map(|m| {
                let hd = m.hidden;
                (m.h[envs.start * hd..envs.end * hd].to_vec(), m.c[envs.start * hd..envs.end * hd].to_vec())
            })
        };
        mb.mem_a = first(&self.mem_a0);
        mb.mem_c = first(&self.mem_c0);
        mb.rows = (0..(steps * width) as i64).collect();
        let idx: Vec<usize> = (0..steps).flat_map(|t| envs.clone().map(move |e| t * ne + e)).collect();
        self.gather_flat(&idx, &mut mb);
        mb
    }

    /// The same mini-batch as rsl_rl builds it (`split_and_pad_trajectories`): the rollouts split
    /// at episode ends into zero-padded, time-major sequences; each sequence starts from the
    /// stored state (first segment) or zeros (segments that begin after a reset). Kept to check
    /// `recurrent_batch` against. Transitions are listed `(t, e)`.
    pub fn padded_batch(&self, envs: std::ops::Range<usize>) -> MiniBatch {
        let (steps, ne) = (self.steps, self.envs);
        let segs = segments(&self.dones, steps, ne, envs.clone());
        let s = segs.len();
        let mut mb = Self::empty_batch(steps, s);
        mb.obs = vec![0.0; steps * s * self.num_obs];
        mb.critic_obs = vec![0.0; steps * s * self.num_critic_obs];
        // padded row of every (t, e) of this batch
        let width = envs.len();
        let mut row_of = vec![0i64; steps * width];
        for (k, seg) in segs.iter().enumerate() {
            for j in 0..seg.len {
                let t = seg.start + j;
                let src = t * ne + seg.env;
                let dst = j * s + k;
                let (o, c) = (self.num_obs, self.num_critic_obs);
                mb.obs[dst * o..(dst + 1) * o].copy_from_slice(&self.obs[src * o..(src + 1) * o]);
                mb.critic_obs[dst * c..(dst + 1) * c].copy_from_slice(&self.critic_obs[src * c..(src + 1) * c]);
                row_of[t * width + (seg.env - envs.start)] = dst as i64;
            }
        }
        let first = |m: &Option<Memory>| {
            m.as_ref().map(|m| {
                let hd = m.hidden;
                let mut h = vec![0.0; s * hd];
                let mut c = vec![0.0; s * hd];
                for (k, seg) in segs.iter().enumerate() {
                    if seg.start == 0 {
                        h[k * hd..(k + 1) * hd].copy_from_slice(&m.h[seg.env * hd..(seg.env + 1) * hd]);
                        c[k * hd..(k + 1) * hd].copy_from_slice(&m.c[seg.env * hd..(seg.env + 1) * hd]);
                    }
                }
                (h, c)
            })
        };
        mb.mem_a = first(&self.mem_a0);
        mb.mem_c = first(&self.mem_c0);
        mb.rows = row_of;
        let idx: Vec<usize> = (0..steps).flat_map(|t| envs.clone().map(move |e| t * ne + e)).collect();
        self.gather_flat(&idx, &mut mb);
        mb
    }

    /// Feed-forward mini-batch of arbitrary transitions (one-step "sequences").
    pub fn flat_batch(&self, idx: &[usize]) -> MiniBatch {
        let mut mb = Self::empty_batch(1, idx.len());
        for &i in idx {
            mb.obs.extend_from_slice(&self.obs[i * self.num_obs..(i + 1) * self.num_obs]);
            mb.critic_obs.extend_from_slice(&self.critic_obs[i * self.num_critic_obs..(i + 1) * self.num_critic_obs]);
        }
        mb.rows = (0..idx.len() as i64).collect();
        self.gather_flat(idx, &mut mb);
        mb
    }

    /// Mini-batches of one epoch: recurrent ones take `envs / n` whole robots each, in order (as
    /// rsl_rl); feed-forward ones are a random partition of all transitions (as rsl_rl).
    pub fn epoch_batches(&self, recurrent: bool, n: usize, rng: &mut impl Rng) -> Vec<MiniBatch> {
        let mut batches: Vec<MiniBatch> = if recurrent {
            let per = self.envs / n;
            let batch = |r| if self.padded_segments { self.padded_batch(r) } else { self.recurrent_batch(r) };
            (0..n).into_par_iter().map(|k| batch(k * per..(k + 1) * per)).collect()
        } else {
            let total = self.steps * self.envs;
            let mut perm: Vec<usize> = (0..total).collect();
            perm.shuffle(rng);
            let per = total / n;
            (0..n).map(|k| self.flat_batch(&perm[k * per..(k + 1) * per])).collect()
        };
        if let Some(maps) = &self.mirror_loss {
            batches.iter_mut().for_each(|mb| mb.add_mirror(maps));
        }
        batches
    }
}
