//! The stability supervisor on the real G1 env, with the walking policy trained in
//! docs/results/flat-walk.md.
use afrl_method::{StabilitySupervisor, SupervisorConfig};
use afrl_sim::config::{DomainRandConfig, EnvConfig};
use afrl_sim::{RewardTerm, VecEnv, NUM_ACTIONS};

fn walker() -> afrl_policy::Actor {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/results/flat-walk/policy.safetensors");
    afrl_policy::Actor::load(&p).unwrap()
}

fn nominal() -> EnvConfig {
    let mut c = EnvConfig::default().for_evaluation();
    c.init.joint_scale = [1.0, 1.0];
    c.init.base_velocity = 0.0;
    c.domain_rand = DomainRandConfig::nominal();
    c.threads = 1;
    c
}

/// Runs `steps` policy steps; `noise` > 0 adds alternating +-noise to every action (a robot
/// shaking its joints at 25 Hz). Returns mean stability index and mean multiplier over the last
/// half, and the mean vibration measure.
fn run(robots: usize, steps: usize, noise: f32, cmd: [f64; 3]) -> (f64, f64, StabilitySupervisor, VecEnv) {
    run_told(robots, steps, noise, cmd, 0.0)
}

#[test]
fn smooth_walking_on_target_relaxes_and_shaking_triggers_the_safety_lock() {
    let (s_walk, m_walk, _, env) = run(2, 200, 0.0, [0.4, 0.0, 0.0]);
    println!("walking: stability {s_walk:.3} multiplier {m_walk:.3}");
    assert!(env.fell().iter().all(|f| !f));
    let (s_shake, m_shake, _, _) = run(2, 200, 1.5, [0.4, 0.0, 0.0]);
    println!("shaking: stability {s_shake:.3} multiplier {m_shake:.3}");
    assert!(s_walk > 0.7, "a smooth walking gait is High stability: {s_walk}");
    assert!(s_shake < 0.3, "joints shaking at 25 Hz are Low stability: {s_shake}");
    // Walking near the command the error swings with the gait through ZE and NS/PS, so the
    // multiplier sits between Small (0.85) and Medium (2.25).
    assert!(m_walk < 2.0, "on target and smooth: relaxed penalties, got {m_walk}");
    assert!((m_shake - 3.6499934652725914).abs() < 0.05, "the safety lock gives the largest multiplier, got {m_shake}");
}

#[test]
fn lagging_behind_the_command_raises_the_multiplier() {
    // Commanded 3 m/s, far beyond what the robot walks: the error saturates at PB -> Large
    // (Rule 1), although the gait stays smooth.
    let (s_fast, m_fast, sup, _) = run(1, 100, 0.0, [3.0, 0.0, 0.0]);
    println!("commanded 3 m/s: stability {s_fast:.3} multiplier {m_fast:.3}");
    assert!(s_fast > 0.5 && m_fast > 3.4, "stability {s_fast}, multiplier {m_fast}");
    assert_eq!(sup.velocity_error([2.0, 0.0, 0.0], [0.5, 0.0, 0.0]), 1.0);
    assert_eq!(sup.velocity_error([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]), 0.0);
    assert!((sup.velocity_error([0.5, 0.0, 0.0], [0.6, 0.0, 0.0]) + 0.1).abs() < 1e-12);
}

#[test]
fn the_multiplier_reaches_the_env_penalties() {
    let (_, _, sup, env) = run(2, 30, 1.5, [0.4, 0.0, 0.0]);
    for i in 0..2 {
        assert_eq!(env.penalty_multiplier(i), sup.multipliers()[i]);
        assert!(env.penalty_multiplier(i) > 3.0);
    }
    assert!(afrl_sim::config::RewardConfig::default().multiplied_terms.contains(&RewardTerm::ActionRate));
}

#[test]
fn bad_config_is_named() {
    let env = VecEnv::new(nominal(), 1, 0).unwrap();
    let e = StabilitySupervisor::new(SupervisorConfig { vibration_ref: 0.0, ..Default::default() }, &env).err().unwrap().to_string();
    assert!(e.contains("`vibration_ref`"), "{e}");
    let e = StabilitySupervisor::new(SupervisorConfig { fll: "/nonexistent.fll".into(), ..Default::default() }, &env).err().unwrap().to_string();
    assert!(e.contains("/nonexistent.fll"), "{e}");
}

/// Standard normal samples from a fixed-seed generator (xorshift + Box–Muller), so the
/// calibration is reproducible without an RNG dependency.
struct Gauss(u64);
impl Gauss {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn next(&mut self) -> f32 {
        let (u, v) = (self.uniform(), self.uniform());
        ((-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()) as f32
    }
}

/// The walker with PPO-style Gaussian exploration noise of std `sigma` on every action; the
/// supervisor is told the noise level. Returns the mean raw vibration measure over the second
/// half, the mean stability index and the mean multiplier.
fn explore(sigma: f32, tell_std: bool) -> (f64, f64, f64) {
    let robots = 4;
    let mut env = VecEnv::new(nominal(), robots, 0).unwrap();
    env.set_fixed_command(Some([0.4, 0.0, 0.0]));
    let mut sup = StabilitySupervisor::new(SupervisorConfig { enabled: true, ..Default::default() }, &env).unwrap();
    if tell_std {
        sup.set_action_std(sigma as f64);
    }
    let mut pol = afrl_policy::BatchPolicy::new(walker(), robots);
    let mut a = vec![0.0f32; robots * NUM_ACTIONS];
    let mut g = Gauss(0x9e3779b97f4a7c15);
    let (mut v, mut s, mut m, mut n) = (0.0, 0.0, 0.0, 0);
    for k in 0..300 {
        pol.act(env.obs(), &mut a).unwrap();
        a.iter_mut().for_each(|x| *x += sigma * g.next());
        env.step(&a).unwrap();
        pol.reset(env.dones());
        sup.update(&mut env, true).unwrap();
        if k >= 150 {
            v += sup.vibration_means().0;
            let (si, mi) = sup.means();
            s += si;
            m += mi;
            n += 1;
        }
    }
    (v / n as f64, s / n as f64, m / n as f64)
}

#[test]
fn exploration_noise_is_discounted_but_a_shaking_robot_still_locks() {
    // Calibration of the noise share of the vibration measure (printed for docs/method.md):
    // v(sigma) = v0 + k sigma^2 with k = noise_vibration_per_std2.
    let mut rows = Vec::new();
    for sigma in [0.0f32, 0.2, 0.4, 0.8] {
        let (v, s_raw, m_raw) = explore(sigma, false);
        let (_, s_disc, m_disc) = explore(sigma, true);
        println!("sigma {sigma}: vibration {v:.0}, raw index {s_raw:.3} (multiplier {m_raw:.2}), discounted index {s_disc:.3} (multiplier {m_disc:.2})");
        rows.push((sigma, v, s_raw, s_disc));
    }
    let v0 = rows[0].1;
    for &(sigma, v, _, _) in &rows[1..] {
        println!("sigma {sigma}: (v - v0) / sigma^2 = {:.0}", (v - v0) / (sigma * sigma) as f64);
    }
    // Noise alone makes the raw index read "shaking" ...
    assert!(rows[2].2 < 0.5, "raw index at sigma 0.4: {}", rows[2].2);
    // ... the discounted one keeps the walker High-stability at the noise levels PPO trains with
    // (up to the default initial std, 0.8).
    for &(sigma, _, _, s_disc) in &rows {
        assert!(s_disc > 0.7, "discounted index at sigma {sigma}: {s_disc}");
    }
    // The 25 Hz shake is not explained by the noise level, so Rule 5's lock still fires even
    // when the supervisor is told sigma = 0.4 (more than the shake's share).
    let (s_shake, m_shake, _, _) = run_told(2, 200, 1.5, [0.4, 0.0, 0.0], 0.4);
    println!("shaking at 25 Hz, told sigma 0.4: index {s_shake:.3} multiplier {m_shake:.2}");
    assert!(s_shake < 0.3 && (m_shake - 3.6499934652725914).abs() < 0.05, "shaking: {s_shake} {m_shake}");
}

/// As `run`, with the supervisor told that the exploration noise has std `told`.
fn run_told(robots: usize, steps: usize, noise: f32, cmd: [f64; 3], told: f64) -> (f64, f64, StabilitySupervisor, VecEnv) {
    let mut env = VecEnv::new(nominal(), robots, 0).unwrap();
    env.set_fixed_command(Some(cmd));
    let mut sup = StabilitySupervisor::new(SupervisorConfig { enabled: true, ..Default::default() }, &env).unwrap();
    sup.set_action_std(told);
    let mut pol = afrl_policy::BatchPolicy::new(walker(), robots);
    let mut a = vec![0.0f32; robots * NUM_ACTIONS];
    let (mut s_sum, mut m_sum, mut n) = (0.0, 0.0, 0);
    for k in 0..steps {
        pol.act(env.obs(), &mut a).unwrap();
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        a.iter_mut().for_each(|x| *x += sign * noise);
        env.step(&a).unwrap();
        pol.reset(env.dones());
        sup.update(&mut env, true).unwrap();
        if k >= steps / 2 {
            let (s, m) = sup.means();
            s_sum += s;
            m_sum += m;
            n += 1;
        }
    }
    (s_sum / n as f64, m_sum / n as f64, sup, env)
}
