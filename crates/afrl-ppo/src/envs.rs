//! A tiny vectorised control task for tests and examples: a 2-D point mass must reach a random
//! goal and stay there. The actor sees only the offset to the goal, not the velocity, so
//! damping the motion needs memory (the LSTM); the critic also sees the velocity.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use crate::runner::{Observations, StepResult, VecEnv};

pub const DT: f32 = 0.1;

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PointMass {
    n: usize,
    pub episode_steps: u32,
    pos: Vec<[f32; 2]>,
    vel: Vec<[f32; 2]>,
    goal: Vec<[f32; 2]>,
    t: Vec<u32>,
    rng: Pcg64,
}

impl PointMass {
    pub fn new(n: usize, episode_steps: u32, seed: u64) -> Self {
        let mut s = Self {
            n,
            episode_steps,
            pos: vec![[0.0; 2]; n],
            vel: vec![[0.0; 2]; n],
            goal: vec![[0.0; 2]; n],
            t: vec![0; n],
            rng: Pcg64::seed_from_u64(seed),
        };
        for e in 0..n {
            s.reset_one(e);
        }
        // Stagger episode ends so that rollouts contain segments of every length.
        for e in 0..n {
            s.t[e] = s.rng.random_range(0..episode_steps);
        }
        s
    }

    fn reset_one(&mut self, e: usize) {
        let mut r = || self.rng.random_range(-1.0f32..1.0);
        self.pos[e] = [r(), r()];
        self.vel[e] = [0.0, 0.0];
        self.goal[e] = [r(), r()];
        self.t[e] = 0;
    }

    fn observe(&self) -> Observations {
        let mut obs = Vec::with_capacity(self.n * 2);
        let mut critic_obs = Vec::with_capacity(self.n * 4);
        for e in 0..self.n {
            let d = [self.goal[e][0] - self.pos[e][0], self.goal[e][1] - self.pos[e][1]];
            obs.extend_from_slice(&d);
            critic_obs.extend_from_slice(&[d[0], d[1], self.vel[e][0], self.vel[e][1]]);
        }
        Observations { obs, critic_obs }
    }
}

impl VecEnv for PointMass {
    fn num_envs(&self) -> usize {
        self.n
    }
    fn num_obs(&self) -> usize {
        2
    }
    fn num_critic_obs(&self) -> usize {
        4
    }
    fn num_actions(&self) -> usize {
        2
    }

    fn reset(&mut self) -> Observations {
        for e in 0..self.n {
            self.reset_one(e);
        }
        self.observe()
    }

    /// The task is symmetric under x -> -x: offsets, velocities and forces flip their x.
    fn mirror(&self) -> Option<crate::MirrorMaps> {
        let flip_x = |n: usize| crate::SignedMap { index: (0..n).collect(), sign: (0..n).map(|i| if i % 2 == 0 { -1.0 } else { 1.0 }).collect() };
        Some(crate::MirrorMaps { obs: flip_x(2), critic_obs: flip_x(4), actions: flip_x(2) })
    }

    fn step(&mut self, actions: &[f32]) -> StepResult {
        let n = self.n;
        let mut rewards = vec![0.0; n];
        let mut dones = vec![false; n];
        let mut time_outs = vec![false; n];
        let mut dist_sum = 0.0;
        let mut finished = 0;
        for e in 0..n {
            for k in 0..2 {
                let f = actions[e * 2 + k].clamp(-1.0, 1.0);
                self.vel[e][k] += 2.0 * f * DT;
                self.pos[e][k] += self.vel[e][k] * DT;
            }
            let d = ((self.goal[e][0] - self.pos[e][0]).powi(2) + (self.goal[e][1] - self.pos[e][1]).powi(2)).sqrt();
            rewards[e] = -d;
            self.t[e] += 1;
            let out = self.pos[e].iter().any(|p| p.abs() > 2.0);
            if out {
                // Leaving the arena is a failure: the remaining steps' worst reward, at once.
                rewards[e] = -2.0 * (self.episode_steps - self.t[e] + 1) as f32;
            }
            if out || self.t[e] >= self.episode_steps {
                dones[e] = true;
                time_outs[e] = !out;
                dist_sum += d;
                finished += 1;
                self.reset_one(e);
            }
        }
        let o = self.observe();
        let extras = if finished > 0 { vec![("final_distance".to_string(), dist_sum / finished as f32)] } else { Vec::new() };
        StepResult { obs: o.obs, critic_obs: o.critic_obs, rewards, dones, time_outs, extras }
    }

    fn save_state(&self) -> Option<Vec<u8>> {
        serde_json::to_vec(self).ok()
    }

    fn load_state(&mut self, state: &[u8]) -> Result<(), String> {
        *self = serde_json::from_slice(state).map_err(|e| e.to_string())?;
        Ok(())
    }
}
