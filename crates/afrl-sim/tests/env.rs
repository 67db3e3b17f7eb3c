//! Each convention of the public G1 setup, tested on its own against real MuJoCo physics.
use afrl_sim::config::*;
use afrl_sim::model::{DEFAULT_POSE, EFFORT_LIMIT};
use afrl_sim::{RewardTerm, VecEnv, ALL_TERMS, NUM_ACTIONS, NUM_CRITIC_OBS, NUM_OBS};

/// Nominal robot, no noise, default pose at reset, sampled commands.
fn quiet() -> EnvConfig {
    let mut c = EnvConfig::default();
    c.noise.enabled = false;
    c.domain_rand = DomainRandConfig::nominal();
    c.init.joint_scale = [1.0, 1.0];
    c.init.base_velocity = 0.0;
    c.threads = 1;
    c
}

fn zeros(env: &VecEnv) -> Vec<f32> {
    vec![0.0; env.num_robots() * NUM_ACTIONS]
}

#[test]
fn observation_layout_matches_the_sheet() {
    let mut env = VecEnv::new(quiet(), 2, 1).unwrap();
    env.set_fixed_command(Some([0.5, -0.25, 0.4]));
    env.set_base_velocity(0, [0.3, -0.2, 0.1], [0.4, -0.8, 1.2]);
    env.step(&zeros(&env)).unwrap();
    let o = &env.obs()[..NUM_OBS];
    let c = &env.critic_obs()[..NUM_CRITIC_OBS];
    let b = env.base_state(0);
    for k in 0..3 {
        assert!((o[k] as f64 - 0.25 * b.ang_vel[k]).abs() < 1e-5, "ang vel {k}");
        assert!((o[3 + k] as f64 - b.gravity[k]).abs() < 1e-5, "gravity {k}");
        assert!((c[k] as f64 - 2.0 * b.lin_vel[k]).abs() < 1e-5, "critic lin vel {k}");
    }
    assert!(b.gravity[2] < -0.9, "upright robot sees gravity along -z: {:?}", b.gravity);
    assert_eq!(&o[6..9], &[1.0, -0.5, 0.1]);
    let q = env.dof_pos(0);
    for i in 0..12 {
        assert!((o[9 + i] as f64 - (q[i] - DEFAULT_POSE[i])).abs() < 1e-5);
        assert_eq!(o[33 + i], 0.0, "previous action");
    }
    // One policy step after reset: phase = 0.02 / 0.8.
    let ph = 2.0 * std::f64::consts::PI * 0.02 / 0.8;
    assert!((o[45] as f64 - ph.sin()).abs() < 1e-6 && (o[46] as f64 - ph.cos()).abs() < 1e-6);
    assert_eq!(&c[3..], o, "noise-free critic repeats the actor observation after lin vel");
}

#[test]
fn previous_action_and_joint_velocity_are_observed_scaled() {
    let mut env = VecEnv::new(quiet(), 1, 1).unwrap();
    let a: Vec<f32> = (0..12).map(|i| 0.1 * i as f32 - 0.5).collect();
    env.step(&a).unwrap();
    assert_eq!(&env.obs()[33..45], &a[..]);
    let a2: Vec<f32> = vec![150.0; 12];
    env.step(&a2).unwrap();
    assert!(env.obs()[33..45].iter().all(|&x| x == 100.0), "actions clipped to +-100");
    // Huge targets saturate every motor at its effort limit.
    let t = env.torques(0);
    for i in 0..12 {
        assert!((t[i].abs() - EFFORT_LIMIT[i]).abs() < 1e-9, "joint {i} torque {}", t[i]);
    }
}

#[test]
fn gait_phase_advances_with_episode_time_and_legs_are_offset() {
    let mut env = VecEnv::new(quiet(), 1, 3).unwrap();
    for k in 1..=30 {
        env.step(&zeros(&env)).unwrap();
        if env.dones()[0] {
            break;
        }
        let p = (k as f64 * 0.02 % 0.8) / 0.8;
        let o = env.obs();
        assert!((o[45] as f64 - (2.0 * std::f64::consts::PI * p).sin()).abs() < 1e-5, "step {k}");
    }
}

#[test]
fn training_noise_is_uniform_with_the_sheet_amplitudes_and_actor_only() {
    let mut cfg = quiet();
    cfg.noise.enabled = true;
    let mut env = VecEnv::new(cfg, 64, 5).unwrap();
    env.step(&zeros(&env)).unwrap();
    let amp = |k: usize| match k {
        0..=2 => 0.2 * 0.25,
        3..=5 => 0.05,
        9..=20 => 0.01,
        21..=32 => 1.5 * 0.05,
        _ => 0.0,
    };
    let mut max_seen = [0.0f64; NUM_OBS];
    for r in 0..64 {
        let o = &env.obs()[r * NUM_OBS..(r + 1) * NUM_OBS];
        let c = &env.critic_obs()[r * NUM_CRITIC_OBS + 3..(r + 1) * NUM_CRITIC_OBS];
        for k in 0..NUM_OBS {
            let d = (o[k] - c[k]).abs() as f64;
            assert!(d <= amp(k) + 1e-6, "obs {k}: noise {d} above {}", amp(k));
            max_seen[k] = max_seen[k].max(d);
        }
    }
    for k in 0..NUM_OBS {
        if amp(k) > 0.0 {
            assert!(max_seen[k] > 0.5 * amp(k), "obs {k} looks noise-free");
        } else {
            assert_eq!(max_seen[k], 0.0, "obs {k} must be noise-free");
        }
    }
}

#[test]
fn commands_follow_ranges_zeroing_and_heading_mode() {
    let mut cfg = quiet();
    cfg.commands.resampling_time_s = 0.02; // resample at every step
    let mut env = VecEnv::new(cfg, 200, 11).unwrap();
    env.step(&zeros(&env)).unwrap();
    let (mut zeroed, mut moving) = (0, 0);
    for i in 0..200 {
        let c = env.command(i);
        let n = (c[0] * c[0] + c[1] * c[1]).sqrt();
        assert!(c[0].abs() <= 1.0 && c[1].abs() <= 1.0 && c[2].abs() <= 1.0);
        if n == 0.0 {
            zeroed += 1;
        } else {
            assert!(n > 0.2, "planar command {n} should have been zeroed");
            moving += 1;
        }
    }
    // P(|v| < 0.2) for v uniform on [-1,1]^2 is pi*0.04/4 ~ 3%.
    assert!(zeroed >= 1 && moving > 150, "zeroed {zeroed}, moving {moving}");
    // Heading mode: yaw rate = clip(0.5 * wrap(target - heading), -1, 1), heading 0 at start.
    let mut cfg = quiet();
    cfg.commands.heading = [2.5, 2.5];
    let mut env = VecEnv::new(cfg, 1, 1).unwrap();
    env.step(&zeros(&env)).unwrap();
    let heading = afrl_sim::math::heading(env.base_state(0).quat);
    let want = (0.5 * afrl_sim::math::wrap_to_pi(2.5 - heading)).clamp(-1.0, 1.0);
    assert!((env.command(0)[2] - want).abs() < 1e-9, "{} vs {want}", env.command(0)[2]);
    assert!(want > 1.0 - 1e-9, "large heading error saturates at 1");
}

#[test]
fn episodes_time_out_without_failure_and_report_term_sums() {
    let mut cfg = quiet();
    cfg.episode_length_s = 0.2; // 10 policy steps
    cfg.rewards.only_positive = false;
    let mut env = VecEnv::new(cfg, 3, 2).unwrap();
    for k in 1..=10 {
        env.step(&zeros(&env)).unwrap();
        if k < 10 {
            assert!(env.dones().iter().all(|d| !d), "step {k}");
        }
    }
    assert!(env.dones().iter().all(|&d| d) && env.time_outs().iter().all(|&t| t));
    assert_eq!(env.finished_episodes().len(), 3);
    for e in env.finished_episodes() {
        assert_eq!(e.length, 10);
        assert!(e.time_out);
        let s: f64 = e.term_sums.iter().sum();
        assert!((s - e.total_reward).abs() < 1e-9, "terms {s} vs return {}", e.total_reward);
        let alive = e.term_sums[RewardTerm::Alive.index()];
        assert!((alive - 10.0 * 0.15 * 0.02).abs() < 1e-12, "alive {alive}");
    }
    assert!(env.obs().iter().step_by(NUM_OBS).count() == 3);
}

#[test]
fn steps_clipped_at_zero_are_counted_per_episode() {
    // A penalty-only reward (alive negative, nothing positive) is below zero at every step, so
    // with the clip every step is clipped; a reward with nothing negative is clipped at none.
    let run = |alive: f64, only_positive: bool| {
        let mut cfg = quiet();
        cfg.episode_length_s = 0.2; // 10 policy steps
        cfg.rewards.only_positive = only_positive;
        let terms: serde_json::Map<_, _> =
            ALL_TERMS.iter().map(|t| (t.name().to_string(), serde_json::json!(if *t == RewardTerm::Alive { alive } else { 0.0 }))).collect();
        cfg.rewards.scales = serde_json::from_value(terms.into()).unwrap();
        let mut env = VecEnv::new(cfg, 2, 3).unwrap();
        for _ in 0..10 {
            env.step(&zeros(&env)).unwrap();
        }
        let eps = env.finished_episodes();
        assert_eq!(eps.len(), 2);
        eps.iter().map(|e| (e.clipped_steps, e.total_reward)).collect::<Vec<_>>()
    };
    assert!(run(-1.0, true).iter().all(|&(c, r)| c == 10 && r == 0.0), "{:?}", run(-1.0, true));
    assert!(run(-1.0, false).iter().all(|&(c, r)| c == 0 && r < 0.0));
    assert!(run(1.0, true).iter().all(|&(c, r)| c == 0 && r > 0.0));
}

#[test]
fn a_robot_that_tips_over_terminates_and_the_eval_rule_fires_first() {
    // With zero actions the PD controller cannot balance the robot: it tips forward.
    let run = |rule: TerminationRule| {
        let mut cfg = quiet();
        cfg.termination.rule = rule;
        let mut env = VecEnv::new(cfg, 1, 4).unwrap();
        let mut first_fell = None;
        for k in 1..=200 {
            env.step(&zeros(&env)).unwrap();
            if env.fell()[0] && first_fell.is_none() {
                first_fell = Some(k);
            }
            if env.dones()[0] {
                assert!(!env.time_outs()[0]);
                return (k, first_fell);
            }
        }
        panic!("robot never terminated");
    };
    let (train_end, fell_at) = run(TerminationRule::Training);
    let (eval_end, _) = run(TerminationRule::Evaluation);
    assert!(fell_at.unwrap() <= train_end);
    assert!(eval_end < train_end, "eval criterion (0.5 rad) ends at {eval_end}, training at {train_end}");
    assert_eq!(Some(eval_end), fell_at);
}

#[test]
fn penalty_multiplier_scales_exactly_the_configured_terms() {
    let run = |m: f32| {
        let mut cfg = quiet();
        cfg.rewards.only_positive = false;
        cfg.episode_length_s = 0.4;
        let mut env = VecEnv::new(cfg, 2, 9).unwrap();
        env.set_penalty_multipliers(&[m, 1.0]).unwrap();
        let a: Vec<f32> = (0..24).map(|i| ((i * 7 % 5) as f32 - 2.0) * 0.3).collect();
        for _ in 0..20 {
            env.step(&a).unwrap();
        }
        env.finished_episodes().to_vec()
    };
    let one = run(1.0);
    let three = run(3.0);
    let cfg = RewardConfig::default();
    for t in ALL_TERMS {
        let (a, b) = (one[0].term_sums[t.index()], three[0].term_sums[t.index()]);
        if cfg.multiplied_terms.contains(&t) {
            assert!((b - 3.0 * a).abs() <= 1e-9 * a.abs().max(1.0), "{}: {a} -> {b}", t.name());
        } else {
            assert_eq!(a, b, "{} must not be multiplied", t.name());
        }
        assert_eq!(one[1].term_sums[t.index()], three[1].term_sums[t.index()], "other robot unaffected");
    }
    assert!(one[0].term_sums[RewardTerm::ActionRate.index()] < 0.0);
    let mut env = VecEnv::new(quiet(), 2, 0).unwrap();
    assert!(env.set_penalty_multipliers(&[1.0]).is_err());
    assert!(env.set_penalty_multipliers(&[1.0, f32::NAN]).unwrap_err().to_string().contains("robot 1"));
}

#[test]
fn friction_really_differs_per_robot() {
    let mut cfg = quiet();
    cfg.domain_rand.randomize_friction = true;
    cfg.domain_rand.friction_range = [0.05, 1.25];
    cfg.domain_rand.friction_combine = FrictionCombine::Robot;
    // Find a seed whose two robots got clearly different frictions.
    let (mut env, lo, hi) = (0..50)
        .find_map(|seed| {
            let env = VecEnv::new(cfg.clone(), 2, seed).unwrap();
            let (f0, f1) = (env.friction(0), env.friction(1));
            (f0.min(f1) < 0.15 && f0.max(f1) > 1.0).then(|| if f0 < f1 { (env, 0, 1) } else { (env, 1, 0) })
        })
        .unwrap();
    assert!(env.friction(lo) >= 0.05 && env.friction(hi) <= 1.25);
    // Let both land, then shove both sideways identically and compare how far they slide.
    env.set_fixed_command(Some([0.0, 0.0, 0.0]));
    for _ in 0..10 {
        env.step(&zeros(&env)).unwrap();
    }
    let foot_y = |env: &VecEnv, r: usize| env.foot_positions(r)[0][1] + env.foot_positions(r)[1][1];
    let y0 = [foot_y(&env, lo), foot_y(&env, hi)];
    for r in [lo, hi] {
        env.set_base_velocity(r, [0.0, 1.5, 0.0], [0.0; 3]);
    }
    for _ in 0..8 {
        env.step(&zeros(&env)).unwrap();
    }
    let slide_lo = (foot_y(&env, lo) - y0[0]) / 2.0;
    let slide_hi = (foot_y(&env, hi) - y0[1]) / 2.0;
    assert!(slide_lo > slide_hi + 0.01, "low friction {} slid {slide_lo}, high friction {} slid {slide_hi}", env.friction(lo), env.friction(hi));
}

/// Every contact a robot makes has the friction its randomization drew, on the plane (where
/// the floor's contact pairs carry it) as on terrain (where the robot geom's priority does).
#[test]
fn each_contact_has_the_robots_drawn_friction() {
    for terrain in ["plane", "stairs:0.1"] {
        let mut cfg = quiet();
        cfg.terrain.spec = terrain.into();
        cfg.domain_rand.randomize_friction = true;
        let mut env = VecEnv::new(cfg, 4, 3).unwrap();
        for _ in 0..15 {
            env.step(&zeros(&env)).unwrap();
        }
        let mut contacts = 0;
        for r in 0..4 {
            let f = env.contact_friction(r);
            for c in afrl_sim::mj::view(env.robot_data(r)).contacts() {
                assert_eq!(c.friction[..2], [f, f], "{terrain}, robot {r}");
                contacts += 1;
            }
        }
        let distinct: std::collections::BTreeSet<u64> = (0..4).map(|r| env.contact_friction(r).to_bits()).collect();
        assert!(contacts >= 16 && distinct.len() == 4, "{terrain}: {contacts} contacts, {} frictions", distinct.len());
    }
}

#[test]
fn added_base_mass_differs_per_robot_within_range() {
    let mut cfg = quiet();
    cfg.domain_rand.randomize_base_mass = true;
    let env = VecEnv::new(cfg, 16, 3).unwrap();
    let m: Vec<f64> = (0..16).map(|i| env.added_mass(i)).collect();
    assert!(m.iter().all(|&x| (-1.0..=3.0).contains(&x)));
    assert!(m.iter().cloned().fold(f64::MIN, f64::max) - m.iter().cloned().fold(f64::MAX, f64::min) > 1.0);
}

#[test]
fn pushes_set_the_base_velocity_every_interval() {
    let mut cfg = quiet();
    cfg.domain_rand.push_robots = true;
    cfg.domain_rand.push_interval_s = 0.1; // every 5 policy steps
    let mut env = VecEnv::new(cfg, 8, 1).unwrap();
    let mut speeds = vec![];
    for _ in 0..5 {
        env.step(&zeros(&env)).unwrap();
        speeds.push((0..8).map(|i| env.base_state(i).lin_vel_world[0].abs()).fold(0.0, f64::max));
    }
    assert!(speeds[3] < 0.3, "before the push: {speeds:?}");
    assert!(speeds[4] > 0.3, "pushed at step 5: {speeds:?}");
}

#[test]
fn injected_fault_resets_the_robot_and_no_nan_leaves_the_env() {
    let mut env = VecEnv::new(quiet(), 3, 0).unwrap();
    env.step(&zeros(&env)).unwrap();
    env.inject_fault(1);
    env.step(&zeros(&env)).unwrap();
    assert_eq!(env.fault_resets(), 1);
    assert!(env.dones()[1] && !env.time_outs()[1] && !env.dones()[0]);
    assert!(env.obs().iter().chain(env.critic_obs()).chain(env.rewards()).all(|x| x.is_finite()));
    assert_eq!(env.episode_step(1), 0);
    // A NaN action is a fault too, not a crash.
    let mut a = zeros(&env);
    a[5] = f32::NAN;
    env.step(&a).unwrap();
    assert_eq!(env.fault_resets(), 2);
    assert!(env.obs().iter().all(|x| x.is_finite()));
    assert!(env.step(&[0.0; 5]).unwrap_err().to_string().contains("expected 36 action values"));
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let run = |threads: usize| {
        let mut cfg = EnvConfig::default(); // full randomization and noise
        cfg.threads = threads;
        let mut env = VecEnv::new(cfg, 6, 42).unwrap();
        let a: Vec<f32> = (0..72).map(|i| ((i % 7) as f32 - 3.0) * 0.1).collect();
        for _ in 0..30 {
            env.step(&a).unwrap();
        }
        (env.obs().to_vec(), env.rewards().to_vec())
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn deploy_timing_dt_0002_decimation_10_runs_at_50hz() {
    let mut cfg = quiet();
    cfg.sim.dt = 0.002;
    cfg.sim.decimation = 10;
    cfg.episode_length_s = 0.1;
    let mut env = VecEnv::new(cfg, 1, 0).unwrap();
    for _ in 0..5 {
        env.step(&zeros(&env)).unwrap();
    }
    assert!(env.time_outs()[0], "5 steps of 0.02 s make the 0.1 s episode");
    assert!(env.base_state(0).pos[2] > 0.7);
}

#[test]
fn standing_robot_feels_its_weight_on_the_feet() {
    let mut cfg = quiet();
    cfg.episode_length_s = 0.4;
    cfg.rewards.only_positive = false;
    let mut env = VecEnv::new(cfg, 1, 0).unwrap();
    for _ in 0..10 {
        env.step(&zeros(&env)).unwrap();
    }
    let f = env.foot_forces(0);
    let weight = afrl_sim::mj::total_mass(&afrl_sim::env::build_model(&quiet()).unwrap()) * 9.81;
    let fz = f[0][2] + f[1][2];
    assert!(f[0][2] > 50.0 && f[1][2] > 50.0, "both feet carry load: {f:?}");
    assert!((fz - weight).abs() < 0.15 * weight, "feet carry {fz} N of {weight} N");
    // Steps 11..20 (phase 0.275..0.5): left in stance (phase < 0.55), right swinging; with both
    // feet down only the left matches, so `contact` pays 1 per step.
    for _ in 0..10 {
        env.step(&zeros(&env)).unwrap();
    }
    let e = env.finished_episodes()[0].clone();
    assert!(e.time_out);
    let late_contact = e.term_sums[RewardTerm::Contact.index()] / (0.18 * 0.02);
    assert!(late_contact >= 10.0 && late_contact <= 20.0, "contact count {late_contact}");
}

#[test]
fn a_saved_env_continues_bit_for_bit() {
    let mut cfg = EnvConfig::default(); // randomization, noise, pushes
    cfg.domain_rand.push_interval_s = 0.2;
    cfg.threads = 2;
    let a: Vec<f32> = (0..48).map(|i| ((i * 5 % 11) as f32 - 5.0) * 0.08).collect();
    let mut env = VecEnv::new(cfg.clone(), 4, 3).unwrap();
    for _ in 0..15 {
        env.step(&a).unwrap();
    }
    let snap = env.save_state();
    let mut straight = vec![];
    for _ in 0..40 {
        env.step(&a).unwrap();
        straight.push((env.obs().to_vec(), env.rewards().to_vec(), env.dones().to_vec()));
    }
    // A fresh env from another seed, restored from the snapshot, follows the same path.
    let mut other = VecEnv::new(cfg.clone(), 4, 99).unwrap();
    other.load_state(&snap).unwrap();
    for (k, want) in straight.iter().enumerate() {
        other.step(&a).unwrap();
        assert_eq!(&(other.obs().to_vec(), other.rewards().to_vec(), other.dones().to_vec()), want, "step {k}");
    }
    let mut wrong = VecEnv::new(cfg, 3, 3).unwrap();
    assert!(wrong.load_state(&snap).unwrap_err().contains("robots"));
    assert!(wrong.load_state(b"garbage").is_err());
}

#[test]
fn friction_combines_with_the_ground_like_physx_by_default() {
    let mut cfg = quiet();
    cfg.domain_rand.randomize_friction = true;
    let env = VecEnv::new(cfg.clone(), 8, 2).unwrap();
    for i in 0..8 {
        assert!((env.contact_friction(i) - 0.5 * (env.friction(i) + 1.0)).abs() < 1e-12);
        assert!(env.contact_friction(i) >= 0.55 - 1e-12);
    }
    cfg.sim.ground_friction = 0.6;
    cfg.domain_rand.friction_combine = FrictionCombine::Robot;
    let env = VecEnv::new(cfg, 8, 2).unwrap();
    assert!((0..8).all(|i| env.contact_friction(i) == env.friction(i)));
}

/// Full randomization drawn per bucket of robots.
fn bucketed(n: usize, share: bool) -> EnvConfig {
    let mut cfg = EnvConfig::default();
    cfg.domain_rand.buckets = n;
    cfg.domain_rand.push_interval_s = 0.2;
    cfg.share_models = share;
    cfg.threads = 2;
    cfg
}

#[test]
fn a_bucket_is_a_block_of_robots_with_one_draw_and_one_shared_model() {
    let env = VecEnv::new(bucketed(4, true), 64, 5).unwrap();
    let key = |i: usize| (env.contact_friction(i).to_bits(), env.added_mass(i).to_bits());
    let model = |i: usize| env.robot_data(i).model() as *const _;
    for i in 0..64 {
        let b = i / 16;
        assert_eq!(key(i), key(16 * b), "robot {i} has its bucket's draw");
        assert_eq!(model(i), model(16 * b), "robot {i} steps its bucket's model");
        if b > 0 {
            assert_ne!(key(i), key(0), "buckets draw apart");
            assert_ne!(model(i), model(0));
        }
    }
    assert_eq!(env.num_shared_models(), 4);
    let dr = &env.config().domain_rand;
    for i in 0..64 {
        let m = env.added_mass(i);
        assert!(m >= dr.added_mass_range[0] && m <= dr.added_mass_range[1]);
    }
    // A robot's bucket follows from its index in the population, however it is split.
    let part = VecEnv::new_share(bucketed(4, true), 64, 24..40, 5).unwrap();
    for j in 0..16 {
        assert_eq!((part.contact_friction(j).to_bits(), part.added_mass(j).to_bits()), key(24 + j), "robot {}", 24 + j);
    }
    assert_eq!(part.num_shared_models(), 2);
    assert_eq!(VecEnv::new(bucketed(4, false), 64, 5).unwrap().num_shared_models(), 0);
    // Per-robot draws on the plane share nothing but equal draws (the nominal robot's).
    assert_eq!(VecEnv::new(bucketed(0, true), 8, 5).unwrap().num_shared_models(), 8);
    assert_eq!(VecEnv::new(quiet(), 8, 5).unwrap().num_shared_models(), 1);
}

#[test]
fn shared_models_change_no_number_and_snapshots_cross_between_the_two() {
    let a: Vec<f32> = (0..16 * 12).map(|i| ((i * 7 % 13) as f32 - 6.0) * 0.07).collect();
    let run = |share: bool, steps: usize| {
        let mut env = VecEnv::new(bucketed(3, share), 16, 11).unwrap();
        let mut path = vec![];
        for _ in 0..steps {
            env.step(&a).unwrap();
            path.push((env.obs().to_vec(), env.rewards().to_vec(), env.dones().to_vec()));
        }
        (env, path)
    };
    let (mut own, own_path) = run(false, 60);
    let (shared, shared_path) = run(true, 60);
    assert_eq!(shared.num_shared_models(), 3);
    assert_eq!(own_path, shared_path, "the same physics with shared and own models");
    // A snapshot of the shared env continues bit for bit in an env of own models, and back.
    let snap = shared.save_state();
    let mut own_next = vec![];
    for _ in 0..30 {
        own.step(&a).unwrap();
        own_next.push((own.obs().to_vec(), own.rewards().to_vec()));
    }
    let mut other = VecEnv::new(bucketed(3, false), 16, 99).unwrap();
    other.load_state(&snap).unwrap();
    let mut back = VecEnv::new(bucketed(3, true), 16, 98).unwrap();
    back.load_state(&other.save_state()).unwrap();
    for (k, want) in own_next.iter().enumerate() {
        other.step(&a).unwrap();
        back.step(&a).unwrap();
        assert_eq!(&(other.obs().to_vec(), other.rewards().to_vec()), want, "own, step {k}");
        assert_eq!(&(back.obs().to_vec(), back.rewards().to_vec()), want, "shared, step {k}");
    }
    assert_eq!(back.num_shared_models(), 3, "the other seed's unused models are dropped");
}

/// The physics time is the robots' MuJoCo stepping per thread: positive after steps, within the
/// wall time of those steps, and taken once.
#[test]
fn physics_seconds_are_part_of_the_steps_and_taken_once() {
    let mut c = quiet();
    c.threads = 2;
    let mut env = VecEnv::new(c, 6, 0).unwrap();
    let t0 = std::time::Instant::now();
    for _ in 0..20 {
        env.step(&zeros(&env)).unwrap();
    }
    let wall = t0.elapsed().as_secs_f64();
    let physics = env.take_physics_seconds();
    assert!(physics > 0.0 && physics <= wall, "physics {physics} s in {wall} s of steps");
    assert_eq!(env.take_physics_seconds(), 0.0);
}
