//! Symmetry augmentation (`ppo.symmetry = "augment"`) and the mirror loss (`"mirror-loss"`) on
//! the point-mass task, which is symmetric under x -> -x: the mirrored batch is the rollout plus
//! its mirror image; the mirror loss penalizes the gap between the policy and its mirror. Either
//! makes the policy more symmetric while it still learns.
mod common;
use afrl_ppo::envs::PointMass;
use afrl_ppo::inference::Memory;
use afrl_ppo::{Learner, PolicyConfig, PpoConfig, Symmetry, VecEnv};

fn config(symmetry: Symmetry) -> PpoConfig {
    PpoConfig {
        num_steps_per_env: 25,
        seed: 4,
        symmetry,
        policy: PolicyConfig { rnn_hidden_size: 32, actor_hidden_dims: vec![32], critic_hidden_dims: vec![32], init_noise_std: 0.8, ..PolicyConfig::default() },
        ..PpoConfig::default()
    }
}

#[test]
fn a_mirrored_storage_holds_each_trajectory_and_its_twin() {
    let mut env = PointMass::new(8, 20, 1);
    let mut l = Learner::for_env(config(Symmetry::None), &env).unwrap();
    l.iterate(&mut env).unwrap();
    let maps = env.mirror().unwrap();
    let s = &l.storage;
    let m = s.with_mirror(&maps);
    assert_eq!((m.envs, m.steps), (2 * s.envs, s.steps));
    for t in [0, 7, s.steps - 1] {
        for e in 0..s.envs {
            let (src, orig, twin) = (t * s.envs + e, t * m.envs + 2 * e, t * m.envs + 2 * e + 1);
            assert_eq!(m.obs[orig * 2..orig * 2 + 2], s.obs[src * 2..src * 2 + 2]);
            assert_eq!(m.obs[twin * 2..twin * 2 + 2], [-s.obs[src * 2], s.obs[src * 2 + 1]]);
            assert_eq!(m.critic_obs[twin * 4..twin * 4 + 4], [-s.critic_obs[src * 4], s.critic_obs[src * 4 + 1], -s.critic_obs[src * 4 + 2], s.critic_obs[src * 4 + 3]]);
            assert_eq!(m.actions[twin * 2..twin * 2 + 2], [-s.actions[src * 2], s.actions[src * 2 + 1]]);
            assert_eq!(m.mu[twin * 2..twin * 2 + 2], [-s.mu[src * 2], s.mu[src * 2 + 1]]);
            for v in [&m.advantages, &m.returns, &m.values, &m.rewards] {
                assert_eq!(v[orig], v[twin]);
            }
            assert_eq!(m.dones[orig], m.dones[twin]);
            // Under the mirrored behaviour policy the mirrored action is as likely as the original.
            assert_eq!(m.log_prob[twin], s.log_prob[src]);
        }
    }
    // Mirroring the mirror gives the rollout back.
    let back = m.with_mirror(&maps);
    let (t, e) = (3, 2);
    let twin_of_twin = (t * back.envs + 2 * (2 * e + 1) + 1) * 2;
    assert_eq!(back.obs[twin_of_twin..twin_of_twin + 2], s.obs[(t * s.envs + e) * 2..(t * s.envs + e) * 2 + 2]);
}

fn evaluate(l: &Learner) -> f32 {
    common::evaluate_point_mass(l, 50)
}

/// Mean |mu(M o) - M mu(o)| of the first step from a zero memory, over a grid of offsets.
fn asymmetry(l: &Learner) -> f32 {
    let obs: Vec<f32> = (0..21).flat_map(|i| (0..21).flat_map(move |j| [i as f32 * 0.1 - 1.0, j as f32 * 0.1 - 1.0])).collect();
    let n = obs.len() / 2;
    let mirrored: Vec<f32> = obs.chunks(2).flat_map(|o| [-o[0], o[1]]).collect();
    let hidden = l.spec.actor.lstm.as_ref().unwrap().hidden;
    let a = l.act_inference(&obs, Some(&mut Memory::zeros(n, hidden)));
    let b = l.act_inference(&mirrored, Some(&mut Memory::zeros(n, hidden)));
    a.chunks(2).zip(b.chunks(2)).map(|(a, b)| (b[0] + a[0]).abs() + (b[1] - a[1]).abs()).sum::<f32>() / n as f32
}

#[test]
fn augmentation_and_the_mirror_loss_make_the_policy_more_symmetric_and_it_still_learns() {
    let mut results = Vec::new();
    for symmetry in [Symmetry::None, Symmetry::Augment, Symmetry::MirrorLoss] {
        let mut env = PointMass::new(64, 50, 1);
        let mut l = Learner::for_env(config(symmetry), &env).unwrap();
        let before = asymmetry(&l);
        for i in 0..90 {
            let st = l.iterate(&mut env).unwrap();
            if i % 30 == 29 {
                eprintln!("{symmetry:?} it {}: asymmetry {:.4}, return {:.2}, lr {:.2e}, kl {:.4}, std {:.3}", i + 1, asymmetry(&l), evaluate(&l), st.update.learning_rate, st.update.kl, st.mean_std);
            }
        }
        let after = asymmetry(&l);
        let ret = evaluate(&l);
        eprintln!("{symmetry:?}: asymmetry {before:.4} -> {after:.4}, evaluation return {ret:.2}");
        results.push((after, ret));
    }
    let ((plain, plain_ret), (aug, aug_ret), (ml, ml_ret)) = (results[0], results[1], results[2]);
    assert!(aug < 0.5 * plain, "augmented asymmetry {aug} vs plain {plain}");
    assert!(aug_ret > plain_ret - 2.0, "augmented return {aug_ret} vs plain {plain_ret}");
    assert!(ml < 0.5 * plain, "mirror-loss asymmetry {ml} vs plain {plain}");
    assert!(ml_ret > plain_ret - 2.0, "mirror-loss return {ml_ret} vs plain {plain_ret}");
}
