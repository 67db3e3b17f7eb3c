//! The learner actually learns: an LSTM policy on the point-mass task (the actor sees no
//! velocity, so it must use its memory to stop on the goal).
mod common;
use afrl_ppo::envs::PointMass;
use afrl_ppo::{Learner, PolicyConfig, PpoConfig};

const ENVS: usize = 64;
const EPISODE: u32 = 50;

fn config() -> PpoConfig {
    PpoConfig {
        num_steps_per_env: 25,
        seed: 4,
        policy: PolicyConfig { rnn_hidden_size: 32, actor_hidden_dims: vec![32], critic_hidden_dims: vec![32], init_noise_std: 0.8, ..PolicyConfig::default() },
        ..PpoConfig::default()
    }
}

fn evaluate(l: &Learner) -> f32 {
    common::evaluate_point_mass(l, EPISODE)
}

#[test]
fn lstm_ppo_learns_point_mass() {
    let mut env = PointMass::new(ENVS, EPISODE, 1);
    let mut l = Learner::for_env(config(), &env).unwrap();
    let untrained = evaluate(&l);
    for i in 0..120 {
        let s = l.iterate(&mut env).unwrap();
        if i % 10 == 0 {
            eprintln!("it {} ret {:?} len {:?} vloss {:.3} kl {:.4} lr {:.2e} std {:.3} collect {:.3}s update {:.3}s", s.iteration, s.mean_episode_return, s.mean_episode_length, s.update.value_loss, s.update.kl, s.update.learning_rate, s.mean_std, s.collect_seconds, s.update_seconds);
        }
    }
    let trained = evaluate(&l);
    eprintln!("untrained {untrained:.2} trained {trained:.2}");
    // Doing nothing scores about -52 (mean start-goal distance 1.04 m for 50 steps); reaching
    // the goal at 2 m/s² and stopping on it scores about -7.
    assert!(untrained < -40.0, "untrained return {untrained} is suspiciously good");
    assert!(trained > -12.0, "trained return {trained} (untrained {untrained}): the task was not learned");
}

/// The MLP variant (selected by config) learns the same task; without memory it cannot see
/// its velocity, so it is held to a looser bar.
#[test]
fn mlp_ppo_learns_point_mass() {
    let mut env = PointMass::new(ENVS, EPISODE, 1);
    let mut cfg = config();
    cfg.policy.arch = afrl_ppo::Arch::Mlp;
    cfg.policy.actor_hidden_dims = vec![64, 64];
    cfg.policy.critic_hidden_dims = vec![64, 64];
    let mut l = Learner::for_env(cfg, &env).unwrap();
    let untrained = evaluate(&l);
    for _ in 0..120 {
        l.iterate(&mut env).unwrap();
    }
    let trained = evaluate(&l);
    eprintln!("mlp: untrained {untrained:.2} trained {trained:.2}");
    assert!(trained > untrained + 30.0, "trained return {trained} (untrained {untrained}): the task was not learned");
}
