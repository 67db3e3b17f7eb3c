//! GAE, time-out bootstrapping and advantage normalisation against a hand computation.
use afrl_ppo::storage::Storage;

#[test]
fn gae_matches_hand_computation() {
    // one robot, three steps, episode ends after step 1
    let mut s = Storage::new(3, 1, 1, 1, 1);
    s.rewards = vec![1.0, 2.0, 3.0];
    s.values = vec![0.5, 0.25, 1.0];
    s.dones = vec![false, true, false];
    let (g, l) = (0.9f32, 0.8f32);
    s.compute_returns(&[2.0], g, l);
    let d2 = 3.0 + g * 2.0 - 1.0;
    let a2 = d2;
    let d1 = 2.0 - 0.25; // done: no bootstrap, trace cut
    let a1 = d1;
    let d0 = 1.0 + g * 0.25 - 0.5;
    let a0 = d0 + g * l * a1;
    let ret = [a0 + 0.5, a1 + 0.25, a2 + 1.0];
    for (r, w) in s.returns.iter().zip(ret) {
        assert!((r - w).abs() < 1e-6, "{:?} vs {ret:?}", s.returns);
    }
    let adv = [a0, a1, a2];
    let mean = adv.iter().sum::<f32>() / 3.0;
    let std = (adv.iter().map(|a| (a - mean).powi(2)).sum::<f32>() / 2.0).sqrt();
    for (x, a) in s.advantages.iter().zip(adv) {
        assert!((x - (a - mean) / (std + 1e-8)).abs() < 1e-5);
    }
}

#[test]
fn kl_and_adaptive_lr_follow_rsl_rl() {
    use afrl_ppo::ppo::{adapt_lr, mean_kl};
    use afrl_ppo::PpoConfig;
    // identical distributions: only rsl_rl's 1e-5 inside the log remains
    let kl = mean_kl(&[0.1, 0.2], &[0.5, 0.5], &[0.1, 0.2], &[0.5, 0.5]);
    assert!((kl - 2.0 * (1.0f32 + 1e-5).ln()).abs() < 1e-6, "{kl}");
    // a shifted mean: (Δμ)² / (2σ²) per dimension
    let kl = mean_kl(&[0.0], &[0.5], &[0.5], &[0.5]);
    assert!((kl - (0.25 / 0.5 + (1.0f32 + 1e-5).ln())).abs() < 1e-5, "{kl}");
    let c = PpoConfig::default();
    assert_eq!(adapt_lr(1e-3, 0.03, &c), 1e-3 / 1.5);
    assert_eq!(adapt_lr(1e-3, 0.004, &c), 1e-3 * 1.5);
    assert_eq!(adapt_lr(1e-3, 0.01, &c), 1e-3);
    assert_eq!(adapt_lr(1e-5, 1.0, &c), 1e-5);
    assert_eq!(adapt_lr(9e-3, 0.0001, &c), 1e-2);
}
