//! Symmetry augmentation: a rollout plus its mirror image. The environment supplies the maps
//! (for the G1, `afrl_sim::symmetry`); the learner knows only signed permutations.
//!
//! Each environment's trajectory gets a mirrored twin: observations, critic observations,
//! actions and the old policy's mean pass through the maps; rewards, dones, values, returns and
//! advantages are the original's (a mirrored world earns the same). A twin's action was, in
//! effect, drawn from the mirrored behaviour policy N(M mu, M sigma), under which it is exactly
//! as likely as the original action under N(mu, sigma): the twin keeps the original's old
//! log-probability (rsl_rl's choice), so its PPO ratio is a true importance weight. Two other
//! choices failed (`docs/learner.md`): the density under N(M mu, sigma) gave ratios that
//! overflowed once the G1's left and right stds drifted apart, and the current policy's own density for
//! the mirrored history destabilized even the point-mass task. The learning rate adapts to the
//! KL of the collected transitions only (`MiniBatch::twin`). An LSTM has no mirrored hidden
//! state, so a twin whose trajectory started in the previous rollout starts from the
//! original's stored state — the approximation this method makes for recurrent policies.

use crate::inference::Memory;
use crate::storage::Storage;

/// y[i] = sign[i] · x[index[i]].
#[derive(Clone, Debug, PartialEq)]
pub struct SignedMap {
    pub index: Vec<usize>,
    pub sign: Vec<f32>,
}

impl SignedMap {
    pub fn len(&self) -> usize {
        self.index.len()
    }

    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    pub fn apply(&self, x: &[f32], y: &mut [f32]) {
        for (i, (&k, &s)) in self.index.iter().zip(&self.sign).enumerate() {
            y[i] = s * x[k];
        }
    }
}

/// The three maps a mirrored transition needs.
#[derive(Clone, Debug, PartialEq)]
pub struct MirrorMaps {
    pub obs: SignedMap,
    pub critic_obs: SignedMap,
    pub actions: SignedMap,
}

impl MirrorMaps {
    pub fn check(&self, num_obs: usize, num_critic_obs: usize, num_actions: usize) -> Result<(), String> {
        for (name, m, n) in [("observation", &self.obs, num_obs), ("critic observation", &self.critic_obs, num_critic_obs), ("action", &self.actions, num_actions)] {
            if m.len() != n || m.sign.len() != n || m.index.iter().any(|&k| k >= n) {
                return Err(format!("the {name} mirror map has {} entries for {n} values", m.len()));
            }
        }
        Ok(())
    }
}

/// Every `map.len()`-wide row of `rows` through `map`.
pub fn mirror_rows(map: &SignedMap, rows: &[f32]) -> Vec<f32> {
    let n = map.len();
    let mut out = vec![0.0; rows.len()];
    for (x, y) in rows.chunks_exact(n).zip(out.chunks_exact_mut(n)) {
        map.apply(x, y);
    }
    out
}

/// Interleaves `a` and `b` by environment: env 2e is a's e, env 2e+1 is b's e.
fn interleave<T: Copy>(a: &[T], b: &[T], steps: usize, envs: usize, width: usize) -> Vec<T> {
    let mut out = Vec::with_capacity(2 * a.len());
    for t in 0..steps {
        for e in 0..envs {
            let r = (t * envs + e) * width..(t * envs + e + 1) * width;
            out.extend_from_slice(&a[r.clone()]);
            out.extend_from_slice(&b[r]);
        }
    }
    out
}

fn twin_memory(m: &Option<Memory>) -> Option<Memory> {
    m.as_ref().map(|m| {
        let hd = m.hidden;
        let dup = |v: &[f32]| v.chunks_exact(hd).flat_map(|r| r.iter().chain(r.iter()).copied().collect::<Vec<_>>()).collect();
        Memory { hidden: hd, h: dup(&m.h), c: dup(&m.c) }
    })
}

impl Storage {
    /// This rollout with a mirrored twin after every environment (2 × envs environments), so
    /// each recurrent mini-batch holds originals and their mirror images together.
    pub fn with_mirror(&self, maps: &MirrorMaps) -> Storage {
        let (t, n, a) = (self.steps, self.envs, self.num_actions);
        let m_actions = mirror_rows(&maps.actions, &self.actions);
        let m_mu = mirror_rows(&maps.actions, &self.mu);
        let same = |v: &[f32]| interleave(v, v, t, n, 1);
        Storage {
            steps: t,
            envs: 2 * n,
            num_obs: self.num_obs,
            num_critic_obs: self.num_critic_obs,
            num_actions: a,
            obs: interleave(&self.obs, &mirror_rows(&maps.obs, &self.obs), t, n, self.num_obs),
            critic_obs: interleave(&self.critic_obs, &mirror_rows(&maps.critic_obs, &self.critic_obs), t, n, self.num_critic_obs),
            actions: interleave(&self.actions, &m_actions, t, n, a),
            rewards: same(&self.rewards),
            dones: interleave(&self.dones, &self.dones, t, n, 1),
            values: same(&self.values),
            log_prob: same(&self.log_prob),
            mu: interleave(&self.mu, &m_mu, t, n, a),
            sigma: self.sigma.clone(),
            returns: same(&self.returns),
            advantages: same(&self.advantages),
            mem_a0: twin_memory(&self.mem_a0),
            mem_c0: twin_memory(&self.mem_c0),
            mirrored: true,
            mirror_loss: None,
            padded_segments: self.padded_segments,
        }
    }
}

