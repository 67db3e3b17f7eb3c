//! Phase timings of one PPO gradient step at G1 sizes (development aid):
//! `RAYON_NUM_THREADS=2 cargo run --release -p afrl-ppo --example profile_update -- 4096`
use std::time::Instant;

use afrl_ppo::params::Dims;

/// The sizes of afrl's G1 task (47 actor, 50 critic observations, 12 actions); the learner itself
/// knows no robot.
const G1_DIMS: Dims = Dims { num_obs: 47, num_critic_obs: 50, num_actions: 12 };
use afrl_ppo::graph::{ppo_loss, Graph};
use afrl_ppo::inference::Memory;
use afrl_ppo::lstm;
use afrl_ppo::ppo::clip_grad_norm;
use afrl_ppo::{Learner, PpoConfig};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

fn main() {
    let robots: usize = std::env::args().nth(1).map(|a| a.parse().unwrap()).unwrap_or(4096);
    let mut l = Learner::new(PpoConfig::default(), G1_DIMS, robots).unwrap();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
    let s = &mut l.storage;
    for x in s.obs.iter_mut().chain(s.critic_obs.iter_mut()).chain(s.actions.iter_mut()) {
        *x = rng.sample(StandardNormal);
    }
    for i in 0..s.dones.len() {
        s.dones[i] = rng.random_bool(1.0 / 500.0);
        s.log_prob[i] = -10.0;
    }
    s.sigma.fill(0.8);
    s.mem_a0 = Some(Memory::zeros(robots, 64));
    s.mem_c0 = Some(Memory::zeros(robots, 64));
    s.compute_returns(&vec![0.0; robots], 0.99, 0.95);
    let t = Instant::now();
    let mb = l.storage.recurrent_batch(0..robots / 4);
    println!("batch build {:?} (n_seq {})", t.elapsed(), mb.n_seq);
    let spec = &l.spec;
    for _ in 0..3 {
        let t0 = Instant::now();
        let g = Graph::with_lstm(spec, &l.params, &l.device, true, l.lstm_impl);
        let t1 = Instant::now();
        let loss = ppo_loss(&g, spec, &mb, &l.cfg);
        let t2 = Instant::now();
        let mut grads = g.gradients(spec, &loss.total);
        let t3 = Instant::now();
        clip_grad_norm(&mut grads, 1.0);
        l.adam.update(&mut l.params, &grads, 1e-3);
        let t4 = Instant::now();
        let tape = lstm::forward(spec, &l.params, spec.actor.lstm.as_ref().unwrap(), &mb.obs, mb.t_len, mb.n_seq, None, None, &mb.resets);
        let t5 = Instant::now();
        let d = vec![1e-3f32; tape.output().len()];
        let mut gg = vec![0.0; spec.total];
        lstm::backward(spec, &l.params, spec.actor.lstm.as_ref().unwrap(), &tape, &mb.obs, &d, &mut gg);
        let t6 = Instant::now();
        println!("graph {:?} loss(fwd) {:?} backward {:?} adam {:?} | actor lstm fwd {:?} bwd {:?}", t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t6 - t5);
    }
}
