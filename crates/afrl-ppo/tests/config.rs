//! Defaults equal the facts sheet; unknown keys and bad values are rejected by name.
use afrl_ppo::{Arch, PpoConfig, Schedule};

#[test]
fn defaults_are_the_g1_settings() {
    let c: PpoConfig = toml::from_str("").unwrap();
    assert_eq!(c, PpoConfig::default());
    assert_eq!((c.num_steps_per_env, c.num_learning_epochs, c.num_mini_batches), (24, 5, 4));
    assert_eq!((c.gamma, c.lam, c.clip_param), (0.99, 0.95, 0.2));
    assert_eq!((c.value_loss_coef, c.entropy_coef, c.max_grad_norm), (1.0, 0.01, 1.0));
    assert!(c.use_clipped_value_loss);
    assert_eq!((c.learning_rate, c.schedule, c.desired_kl, c.min_lr, c.max_lr), (1e-3, Schedule::Adaptive, 0.01, 1e-5, 1e-2));
    assert_eq!(c.policy.arch, Arch::Lstm);
    assert_eq!((c.policy.rnn_hidden_size, c.policy.actor_hidden_dims.clone(), c.policy.critic_hidden_dims.clone()), (64, vec![32], vec![32]));
    assert_eq!(c.policy.init_noise_std, 0.8);
    c.validate_for(4096).unwrap();
}

#[test]
fn unknown_keys_are_rejected() {
    let e = toml::from_str::<PpoConfig>("clip_parm = 0.3").unwrap_err().to_string();
    assert!(e.contains("clip_parm"), "{e}");
    let e = toml::from_str::<PpoConfig>("[policy]\nhidden = 3").unwrap_err().to_string();
    assert!(e.contains("hidden"), "{e}");
}

#[test]
fn bad_values_name_their_key() {
    let c: PpoConfig = toml::from_str("gamma = 1.5\n[policy]\narch = \"mlp\"").unwrap();
    assert_eq!(c.policy.arch, Arch::Mlp);
    let e = c.validate().unwrap_err().to_string();
    assert!(e.contains("`gamma`") && e.contains("1.5"), "{e}");
    let c = PpoConfig { learning_rate: 0.5, ..PpoConfig::default() };
    assert!(c.validate().unwrap_err().to_string().contains("`learning_rate`"));
    let e = PpoConfig::default().validate_for(10).unwrap_err().to_string();
    assert!(e.contains("`num_mini_batches`") && e.contains("10"), "{e}");
}

#[test]
fn a_critic_without_twins_needs_the_twins() {
    let c: PpoConfig = toml::from_str("mirror_critic = false").unwrap();
    let e = c.validate().unwrap_err().to_string();
    assert!(e.contains("mirror_critic") && e.contains("augment"), "{e}");
    let c: PpoConfig = toml::from_str("mirror_critic = false\nsymmetry = \"augment\"").unwrap();
    c.validate().unwrap();
}
