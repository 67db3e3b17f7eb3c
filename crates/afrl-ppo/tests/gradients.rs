//! The burn graph's loss gradient against central finite differences of the same loss.
mod common;

use afrl_ppo::graph::{ppo_loss, Graph, LstmImpl};
use afrl_ppo::{Arch, ModelSpec, PpoConfig};
use burn::tensor::Device;
use common::*;
use rand::SeedableRng;
use rand_pcg::Pcg64;

fn check(arch: Arch, imp: LstmImpl) {
    let spec = ModelSpec::new(DIMS, &tiny_policy(arch)).unwrap();
    let mut rng = Pcg64::seed_from_u64(3);
    let params = spec.init(&mut rng);
    let storage = filled_storage(&spec, &params, 6, 4, 11);
    let mb = if arch == Arch::Lstm { storage.recurrent_batch(0..4) } else { storage.flat_batch(&(0..24).collect::<Vec<_>>()) };
    // A wide clip range keeps the surrogate and value terms away from their kinks, where
    // finite differences are meaningless; the clipping itself is covered by `clipping_zeroes_gradient`.
    let cfg = PpoConfig { clip_param: 0.9, ..PpoConfig::default() };
    let ad = Device::flex().autodiff();
    let plain = Device::flex();
    let g = Graph::with_lstm(&spec, &params, &ad, true, imp);
    let grads = g.gradients(&spec, &ppo_loss(&g, &spec, &mb, &cfg).total);
    let loss_at = |p: &[f32]| -> f64 {
        let g = Graph::with_lstm(&spec, p, &plain, false, imp);
        afrl_ppo::graph::to_vec(ppo_loss(&g, &spec, &mb, &cfg).total)[0] as f64
    };
    let worst = assert_matches_finite_differences(&spec, &params, &grads, loss_at, &format!("{arch:?} {imp:?}"));
    let nonzero = grads.iter().filter(|g| g.abs() > 1e-4).count();
    assert!(nonzero > spec.total / 2, "most gradients should be non-zero ({nonzero} of {})", spec.total);
    eprintln!("{arch:?} {imp:?}: {} parameters, worst relative error {worst:.2e}", spec.total);
}

/// The mirror loss's target (the mirror of the original mean) is held fixed: finite differences
/// of the loss with the target frozen at its value match the analytic gradient.
#[test]
fn mirror_loss_gradient_matches_finite_differences_of_the_same_loss() {
    for (arch, imp) in [(Arch::Lstm, LstmImpl::Burn), (Arch::Lstm, LstmImpl::Fused), (Arch::Mlp, LstmImpl::Burn)] {
        check_mirror_target_fixed(arch, imp);
    }
}

fn check_mirror_target_fixed(arch: Arch, imp: LstmImpl) {
    let spec = ModelSpec::new(DIMS, &tiny_policy(arch)).unwrap();
    let mut rng = Pcg64::seed_from_u64(3);
    let params = spec.init(&mut rng);
    let storage = filled_storage(&spec, &params, 6, 4, 11);
    let plain_mb = if arch == Arch::Lstm { storage.recurrent_batch(0..4) } else { storage.flat_batch(&(0..24).collect::<Vec<_>>()) };
    let mut mb = plain_mb.clone();
    mb.add_mirror(&tiny_maps());
    let coef = 5.0f32;
    let cfg = PpoConfig { clip_param: 0.9, mirror_loss_coef: coef, ..PpoConfig::default() };
    let ad = Device::flex().autodiff();
    let plain = Device::flex();
    let g = Graph::with_lstm(&spec, &params, &ad, true, imp);
    let loss = ppo_loss(&g, &spec, &mb, &cfg);
    assert!(loss.mirror.unwrap() > 1e-4, "an untrained tiny policy is not symmetric: mirror loss {:?}", loss.mirror);
    let grads = g.gradients(&spec, &loss.total);
    // The frozen target: the mirror of the mean at `params`.
    let maps = tiny_maps();
    let target = afrl_ppo::mirror::mirror_rows(&maps.actions, &loss.mu);
    let loss_at = |p: &[f32]| -> f64 {
        let g = Graph::with_lstm(&spec, p, &plain, false, imp);
        let base = afrl_ppo::graph::to_vec(ppo_loss(&g, &spec, &plain_mb, &cfg).total)[0] as f64;
        // The mirrored pass at p: the mean on the mirrored observations, rows as in the batch.
        let g2 = Graph::with_lstm(&spec, p, &plain, false, imp);
        let mut mmb = plain_mb.clone();
        mmb.obs = mb.mirror_obs.clone();
        let mu_m = ppo_loss(&g2, &spec, &mmb, &cfg).mu;
        let mse = mu_m.iter().zip(&target).map(|(a, b)| ((a - b) as f64).powi(2)).sum::<f64>() / target.len() as f64;
        base + coef as f64 * mse
    };
    let worst = assert_matches_finite_differences(&spec, &params, &grads, loss_at, &format!("{arch:?} {imp:?} mirror loss"));
    // And the mirror term changes the gradient (it is not silently dropped).
    let g0 = Graph::with_lstm(&spec, &params, &ad, true, imp);
    let plain_grads = g0.gradients(&spec, &ppo_loss(&g0, &spec, &plain_mb, &cfg).total);
    let diff = grads.iter().zip(&plain_grads).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
    assert!(diff > 1e-3, "the mirror loss should move the actor's gradient (max change {diff})");
    eprintln!("{arch:?} {imp:?} mirror loss: worst relative error {worst:.2e}, max gradient change {diff:.3}");
}

/// Every parameter's analytic gradient against central differences of `loss_at`; returns the
/// worst relative error.
fn assert_matches_finite_differences(spec: &ModelSpec, params: &[f32], grads: &[f32], loss_at: impl Fn(&[f32]) -> f64, what: &str) -> f64 {
    let eps = 2e-3f32;
    let mut worst = 0.0f64;
    for i in 0..spec.total {
        let mut p = params.to_vec();
        p[i] += eps;
        let up = loss_at(&p);
        p[i] -= 2.0 * eps;
        let down = loss_at(&p);
        let fd = (up - down) / (2.0 * eps as f64);
        let an = grads[i] as f64;
        let err = (fd - an).abs() / (1e-2 + an.abs().max(fd.abs()));
        assert!(err < 2e-2, "{what} param {i} ({}): autodiff {an} vs finite differences {fd}", spec.params.iter().find(|s| (s.offset..s.offset + s.len).contains(&i)).unwrap().name);
        worst = worst.max(err);
    }
    worst
}

#[test]
fn lstm_loss_gradient_matches_finite_differences() {
    check(Arch::Lstm, LstmImpl::Burn);
}

#[test]
fn fused_lstm_loss_gradient_matches_finite_differences() {
    check(Arch::Lstm, LstmImpl::Fused);
}

#[test]
fn mlp_loss_gradient_matches_finite_differences() {
    check(Arch::Mlp, LstmImpl::Burn);
}

/// The fused kernels and the burn-composed networks agree on loss and every gradient at G1
/// sizes, for the LSTM and the MLP family.
#[test]
fn fused_networks_equal_burn_networks() {
    for arch in [Arch::Lstm, Arch::Mlp] {
        fused_vs_burn(arch);
    }
}

/// The same with the mirror loss on: its extra actor pass, which the fused path runs as two
/// halves of the batch's sequences, agrees between the two paths for batches of 8, 7 and 1
/// environments (their sequences are cut at episode ends, so the counts vary).
#[test]
fn fused_networks_equal_burn_networks_with_the_mirror_loss() {
    for envs in [4..12, 4..11, 4..5] {
        fused_vs_burn_with(Arch::Lstm, true, envs);
    }
}

fn fused_vs_burn(arch: Arch) {
    fused_vs_burn_with(arch, false, 4..12);
}

fn fused_vs_burn_with(arch: Arch, mirror_loss: bool, envs: std::ops::Range<usize>) {
    let dims = afrl_ppo::Dims { num_obs: 47, num_critic_obs: 50, num_actions: 12 };
    let policy = afrl_ppo::PolicyConfig { arch, ..afrl_ppo::PolicyConfig::default() };
    let spec = ModelSpec::new(dims, &policy).unwrap();
    let mut rng = Pcg64::seed_from_u64(8);
    let params = spec.init(&mut rng);
    let storage = filled_storage(&spec, &params, 24, 16, 4);
    let mut mb = if arch == Arch::Lstm { storage.recurrent_batch(envs) } else { storage.flat_batch(&(0..200).collect::<Vec<_>>()) };
    if mirror_loss {
        // Any signed permutations do for the comparison: reverse the inputs, flip some signs.
        let map = |n: usize| afrl_ppo::SignedMap { index: (0..n).rev().collect(), sign: (0..n).map(|i| if i % 3 == 0 { -1.0 } else { 1.0 }).collect() };
        mb.add_mirror(&afrl_ppo::MirrorMaps { obs: map(47), critic_obs: map(50), actions: map(12) });
    }
    let cfg = PpoConfig::default();
    let ad = Device::flex().autodiff();
    let run = |imp| {
        let g = Graph::with_lstm(&spec, &params, &ad, true, imp);
        let l = ppo_loss(&g, &spec, &mb, &cfg);
        (l.surrogate, l.value, l.mu.clone(), l.mirror, g.gradients(&spec, &l.total))
    };
    let (s1, v1, mu1, m1, g1) = run(LstmImpl::Burn);
    let (s2, v2, mu2, m2, g2) = run(LstmImpl::Fused);
    assert_eq!(m1.is_some(), mirror_loss);
    if let (Some(a), Some(b)) = (m1, m2) {
        assert!((a - b).abs() < 1e-5 * (1.0 + a.abs()), "mirror loss {a} vs {b}");
    }
    assert!((s1 - s2).abs() < 1e-5 && (v1 - v2).abs() < 1e-5 * (1.0 + v1.abs()), "losses {s1} {v1} vs {s2} {v2}");
    for (a, b) in mu1.iter().zip(&mu2) {
        assert!((a - b).abs() < 1e-5, "mu {a} vs {b}");
    }
    let scale = g1.iter().fold(0.0f32, |m, x| m.max(x.abs()));
    for (i, (a, b)) in g1.iter().zip(&g2).enumerate() {
        assert!((a - b).abs() <= 1e-4 * scale, "{arch:?} grad {i}: burn {a} vs fused {b} (max {scale})");
    }
}

/// Where the ratio leaves [1-ε, 1+ε] in the direction that favours the policy, the surrogate
/// stops pushing: only the value and entropy terms move the actor then.
#[test]
fn clipping_zeroes_gradient() {
    let spec = ModelSpec::new(DIMS, &tiny_policy(Arch::Mlp)).unwrap();
    let mut rng = Pcg64::seed_from_u64(5);
    let params = spec.init(&mut rng);
    let mut storage = filled_storage(&spec, &params, 4, 2, 1);
    // Old log-probs far below the new ones with positive advantages: every ratio ≫ 1 + ε.
    storage.log_prob.iter_mut().for_each(|l| *l = -50.0);
    storage.advantages.iter_mut().for_each(|a| *a = 1.0);
    let mb = storage.flat_batch(&(0..8).collect::<Vec<_>>());
    let cfg = PpoConfig { entropy_coef: 0.0, ..PpoConfig::default() };
    let ad = Device::flex().autodiff();
    let g = Graph::new(&spec, &params, &ad, true);
    let grads = g.gradients(&spec, &ppo_loss(&g, &spec, &mb, &cfg).total);
    for &i in &spec.actor_param_indices() {
        let s = spec.slice(&grads, i);
        assert!(s.iter().all(|&x| x == 0.0), "{} should get no gradient when clipped: {s:?}", spec.params[i].name);
    }
    let critic_w = spec.slice(&grads, spec.critic.layers[0].weight);
    assert!(critic_w.iter().any(|&x| x != 0.0), "the value loss still trains the critic");
}

/// Whole rollouts with the state zeroed at episode ends (`recurrent_batch`) give the loss, the
/// new means and every gradient of rsl_rl's padded segments (`padded_batch`), on both paths and
/// with the mirror loss's extra pass, for a rollout where most robots fall at least once.
#[test]
fn rollouts_with_resets_equal_padded_segments() {
    let dims = afrl_ppo::Dims { num_obs: 47, num_critic_obs: 50, num_actions: 12 };
    let spec = ModelSpec::new(dims, &afrl_ppo::PolicyConfig::default()).unwrap();
    let mut rng = Pcg64::seed_from_u64(21);
    let params = spec.init(&mut rng);
    let (steps, envs) = (24, 16);
    let mut storage = filled_storage(&spec, &params, steps, envs, 5);
    use rand::Rng;
    for d in storage.dones.iter_mut() {
        *d = rng.random_bool(0.08);
    }
    storage.dones[envs + 3] = true; // an episode of one step...
    storage.dones[2 * envs + 3] = true; // ...followed by another
    let last: Vec<f32> = (0..envs).map(|e| e as f32 * 0.1).collect();
    storage.compute_returns(&last, 0.99, 0.95);
    let cfg = PpoConfig::default();
    let ad = Device::flex().autodiff();
    for mirror_loss in [false, true] {
        for imp in [LstmImpl::Burn, LstmImpl::Fused] {
            let batches = [storage.recurrent_batch(2..14), storage.padded_batch(2..14)];
            let (whole, padded) = (&batches[0], &batches[1]);
            assert!(whole.resets.iter().filter(|&&r| r).count() >= 10, "fixture must reset often");
            assert!(padded.n_seq > whole.n_seq + 10 && whole.n_seq == 12, "padded {} vs whole {}", padded.n_seq, whole.n_seq);
            assert_eq!(whole.len(), padded.len());
            let run = |mb: &afrl_ppo::storage::MiniBatch| {
                let mut mb = mb.clone();
                if mirror_loss {
                    let map = |n: usize| afrl_ppo::SignedMap { index: (0..n).rev().collect(), sign: (0..n).map(|i| if i % 3 == 0 { -1.0 } else { 1.0 }).collect() };
                    mb.add_mirror(&afrl_ppo::MirrorMaps { obs: map(47), critic_obs: map(50), actions: map(12) });
                }
                let g = Graph::with_lstm(&spec, &params, &ad, true, imp);
                let l = ppo_loss(&g, &spec, &mb, &cfg);
                (l.surrogate, l.value, l.mu.clone(), l.mirror, g.gradients(&spec, &l.total))
            };
            let (s1, v1, mu1, m1, g1) = run(whole);
            let (s2, v2, mu2, m2, g2) = run(padded);
            let what = format!("{imp:?}, mirror loss {mirror_loss}");
            assert!((s1 - s2).abs() < 1e-6 && (v1 - v2).abs() < 1e-6 * (1.0 + v1.abs()), "{what}: losses {s1} {v1} vs {s2} {v2}");
            if let (Some(a), Some(b)) = (m1, m2) {
                assert!((a - b).abs() < 1e-6 * (1.0 + a.abs()), "{what}: mirror loss {a} vs {b}");
            }
            for (a, b) in mu1.iter().zip(&mu2) {
                assert!((a - b).abs() < 1e-5, "{what}: mu {a} vs {b}");
            }
            let scale = g1.iter().fold(0.0f32, |m, x| m.max(x.abs()));
            for (i, (a, b)) in g1.iter().zip(&g2).enumerate() {
                assert!((a - b).abs() <= 1e-5 * scale, "{what}: grad {i}: whole {a} vs padded {b} (max {scale})");
            }
        }
    }
}

/// `backward_precision = "bf16"` (AMX tiles where the CPU has them, else rounded inputs on the
/// f32 kernel) leaves the forward in f32, so the losses and means are the f32 ones to the bit,
/// and gives the f32 gradients to bf16's precision, with episode resets inside the rollouts and
/// the twins' mirrored half. A wrong index in the tiled backward (the padded step inputs, the
/// per-step weight gradients) is off by the size of the gradient itself, not by a few parts in
/// a thousand.
/// At the G1's sizes: a model, a 24-step rollout of `envs` robots with random episode ends and
/// its returns, and the same rollout with mirrored twins (a made-up signed map: every vector
/// reversed, every third entry negated).
fn g1_rollout_with_twins(envs: usize) -> (ModelSpec, Vec<f32>, afrl_ppo::storage::Storage, afrl_ppo::storage::Storage) {
    use rand::Rng;
    let dims = afrl_ppo::Dims { num_obs: 47, num_critic_obs: 50, num_actions: 12 };
    let spec = ModelSpec::new(dims, &afrl_ppo::PolicyConfig::default()).unwrap();
    let mut rng = Pcg64::seed_from_u64(33);
    let params = spec.init(&mut rng);
    let mut storage = filled_storage(&spec, &params, 24, envs, 9);
    for d in storage.dones.iter_mut() {
        *d = rng.random_bool(0.03);
    }
    let last: Vec<f32> = (0..envs).map(|e| e as f32 * 0.01).collect();
    storage.compute_returns(&last, 0.99, 0.95);
    let map = |n: usize| afrl_ppo::SignedMap { index: (0..n).rev().collect(), sign: (0..n).map(|i| if i % 3 == 0 { -1.0 } else { 1.0 }).collect() };
    let twins = storage.with_mirror(&afrl_ppo::MirrorMaps { obs: map(47), critic_obs: map(50), actions: map(12) });
    (spec, params, storage, twins)
}

#[test]
fn bf16_backward_keeps_the_f32_loss_and_gives_its_gradients_to_bf16_precision() {
    eprintln!("AMX tiles: {}", afrl_ppo::amx_available());
    let envs = 96;
    let (f32_spec, params, _, twins) = g1_rollout_with_twins(envs);
    let mut bf16_spec = f32_spec.clone();
    bf16_spec.backward_matmul = afrl_ppo::MatmulPrecision::Bf16;
    let mb = twins.recurrent_batch(0..2 * envs);
    let cfg = PpoConfig::default();
    let ad = Device::flex().autodiff();
    let run = |spec: &ModelSpec| {
        let g = Graph::with_lstm(spec, &params, &ad, true, LstmImpl::Fused);
        let l = ppo_loss(&g, spec, &mb, &cfg);
        (l.surrogate, l.value, l.mu.clone(), g.gradients(spec, &l.total))
    };
    let (s1, v1, mu1, g1) = run(&f32_spec);
    let (s2, v2, mu2, g2) = run(&bf16_spec);
    assert!(s1 == s2 && v1 == v2, "losses {s1} {v1} against bf16 {s2} {v2}");
    assert!(mu1 == mu2, "the forward's means changed");
    for p in &f32_spec.params {
        let (a, b) = (&g1[p.offset..p.offset + p.len], &g2[p.offset..p.offset + p.len]);
        let norm = a.iter().map(|x| x * x).sum::<f32>().sqrt();
        let gap = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f32>().sqrt();
        if norm > 0.0 {
            assert!(gap <= 5e-2 * norm, "{}: gradient differs by {gap:.3e} against its norm {norm:.3e}", p.name);
        }
        eprintln!("{}: relative gap {:.2e}", p.name, gap / norm.max(1e-30));
    }
}

/// `mirror_critic = false`: the actor learns on the twins exactly as with `true`, and the critic
/// learns on the collected transitions alone, i.e. as it would from the batch without twins.
/// Both with the fused kernels (each network in halves) and with burn's ops.
#[test]
fn a_critic_without_twins_learns_on_the_collected_transitions_only() {
    let (spec, params, storage, twins) = g1_rollout_with_twins(16);
    // The second quarter of the robots, with their twins: robots 4..8 are envs 8..16 of the twins.
    let (with_twins, originals) = (twins.recurrent_batch(8..16), storage.recurrent_batch(4..8));
    let both = PpoConfig { symmetry: afrl_ppo::Symmetry::Augment, ..PpoConfig::default() };
    let actor_only = PpoConfig { mirror_critic: false, ..both.clone() };
    let ad = Device::flex().autodiff();
    let grads = |imp: LstmImpl, mb: &afrl_ppo::storage::MiniBatch, cfg: &PpoConfig| {
        let g = Graph::with_lstm(&spec, &params, &ad, true, imp);
        let l = ppo_loss(&g, &spec, mb, cfg);
        (l.value, g.gradients(&spec, &l.total))
    };
    for imp in [LstmImpl::Fused, LstmImpl::Burn] {
        let (v_both, g_both) = grads(imp, &with_twins, &both);
        let (v_actor_only, g_actor_only) = grads(imp, &with_twins, &actor_only);
        let (v_plain, g_plain) = grads(imp, &originals, &PpoConfig::default());
        assert!((v_actor_only - v_plain).abs() <= 1e-6 * v_plain.abs(), "{imp:?}: value loss {v_actor_only} against {v_plain} without twins");
        assert!(v_actor_only != v_both, "{imp:?}: the twins' value loss did not change");
        for p in &spec.params {
            let r = p.offset..p.offset + p.len;
            let critic = p.name.starts_with("memory_c") || p.name.starts_with("critic");
            let (want, got) = if critic { (&g_plain[r.clone()], &g_actor_only[r]) } else { (&g_both[r.clone()], &g_actor_only[r]) };
            let norm = want.iter().map(|x| x * x).sum::<f32>().sqrt();
            let gap = want.iter().zip(got).map(|(x, y)| (x - y) * (x - y)).sum::<f32>().sqrt();
            assert!(gap <= 1e-5 * norm.max(1e-12), "{imp:?} {}: gap {gap:.3e} against norm {norm:.3e}", p.name);
            if critic {
                let other = &g_both[p.offset..p.offset + p.len];
                let apart = want.iter().zip(other).map(|(x, y)| (x - y) * (x - y)).sum::<f32>().sqrt();
                assert!(apart > 1e-3 * norm, "{imp:?} {}: the twins do not move the critic's gradient ({apart:.3e})", p.name);
            }
        }
    }
}
