//! Shared fixtures: a tiny model and a filled storage with episode ends in it.
#![allow(dead_code)]

use afrl_ppo::config::PolicyConfig;
use afrl_ppo::inference::Memory;
use afrl_ppo::storage::Storage;
use afrl_ppo::{Arch, Dims, ModelSpec};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

pub const DIMS: Dims = Dims { num_obs: 3, num_critic_obs: 4, num_actions: 2 };

pub fn tiny_policy(arch: Arch) -> PolicyConfig {
    PolicyConfig { arch, rnn_hidden_size: 5, actor_hidden_dims: vec![4], critic_hidden_dims: vec![3, 4], init_noise_std: 0.8 }
}

pub fn rand_vec(rng: &mut Pcg64, n: usize, scale: f32) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(-scale..scale)).collect()
}

/// Storage of `envs × steps` random transitions; env 1 ends episodes at steps 1 and 3, env 2 at
/// the last step, so segments of several lengths (and length 1) occur.
pub fn filled_storage(spec: &ModelSpec, params: &[f32], steps: usize, envs: usize, seed: u64) -> Storage {
    let mut rng = Pcg64::seed_from_u64(seed);
    let d = spec.dims;
    let mut s = Storage::new(steps, envs, d.num_obs, d.num_critic_obs, d.num_actions);
    s.obs = rand_vec(&mut rng, steps * envs * d.num_obs, 1.0);
    s.critic_obs = rand_vec(&mut rng, steps * envs * d.num_critic_obs, 1.0);
    s.actions = rand_vec(&mut rng, steps * envs * d.num_actions, 1.0);
    s.mu = rand_vec(&mut rng, steps * envs * d.num_actions, 0.3);
    s.rewards = rand_vec(&mut rng, steps * envs, 1.0);
    s.values = rand_vec(&mut rng, steps * envs, 1.0);
    s.log_prob = rand_vec(&mut rng, steps * envs, 0.5).iter().map(|x| x - 2.0).collect();
    for (t, e) in [(1, 1), (3, 1), (steps - 1, 2)] {
        if e < envs {
            s.dones[t * envs + e] = true;
        }
    }
    s.sigma = spec.slice(params, spec.std).iter().map(|x| x * 1.1).collect();
    if spec.arch == Arch::Lstm {
        let m = |rng: &mut Pcg64, h: usize| Memory { hidden: h, h: rand_vec(rng, envs * h, 0.5), c: rand_vec(rng, envs * h, 0.5) };
        s.mem_a0 = Some(m(&mut rng, spec.actor.hidden()));
        s.mem_c0 = Some(m(&mut rng, spec.critic.hidden()));
    }
    let last = rand_vec(&mut rng, envs, 1.0);
    s.compute_returns(&last, 0.99, 0.95);
    s
}

/// Mean return of complete point-mass evaluation episodes (256 robots, seed 99) with the
/// deterministic (mean) action.
pub fn evaluate_point_mass(l: &afrl_ppo::Learner, episode: u32) -> f32 {
    use afrl_ppo::VecEnv;
    let mut env = afrl_ppo::envs::PointMass::new(256, episode, 99);
    let mut o = env.reset();
    let mut mem = l.spec.actor.lstm.as_ref().map(|h| Memory::zeros(256, h.hidden));
    let (mut total, mut alive) = (vec![0.0f32; 256], vec![true; 256]);
    for _ in 0..episode {
        let a = l.act_inference(&o.obs, mem.as_mut());
        let s = env.step(&a);
        for e in 0..256 {
            if alive[e] {
                total[e] += s.rewards[e];
                alive[e] = !s.dones[e];
            }
        }
        o.obs = s.obs;
    }
    total.iter().sum::<f32>() / 256.0
}


/// Mirror maps for [`DIMS`]: a signed permutation of each kind (not symmetric data; for the
/// mirror loss's gradients only).
pub fn tiny_maps() -> afrl_ppo::MirrorMaps {
    use afrl_ppo::SignedMap;
    afrl_ppo::MirrorMaps {
        obs: SignedMap { index: vec![1, 0, 2], sign: vec![1.0, 1.0, -1.0] },
        critic_obs: SignedMap { index: vec![1, 0, 2, 3], sign: vec![1.0, 1.0, -1.0, 1.0] },
        actions: SignedMap { index: vec![1, 0], sign: vec![-1.0, 1.0] },
    }
}
