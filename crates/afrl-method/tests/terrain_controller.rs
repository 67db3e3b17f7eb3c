//! The terrain controller in the loop: each robot's five scales are the FLL engine's outputs for
//! the step height of the tile under it, they reach the reward, and they follow the robot.
use afrl_fuzzy::controllers::{TerrainLevels, TERRAIN_CONTROLLER_FLL, TERRAIN_OUTPUTS};
use afrl_method::{TerrainController, TerrainControllerConfig};
use afrl_sim::config::*;
use afrl_sim::{RewardTerm, VecEnv};

fn on(spec: &str) -> EnvConfig {
    let mut c = EnvConfig::default().for_evaluation();
    c.terrain.spec = spec.into();
    c.threads = 1;
    c
}

fn enabled() -> TerrainControllerConfig {
    TerrainControllerConfig { enabled: true, ..TerrainControllerConfig::default() }
}

/// The engine's five outputs for a step height, evaluated on their own.
fn engine_outputs(step_height: f64) -> Vec<f64> {
    let mut e = afrl_fuzzy::engine_from_fll(TERRAIN_CONTROLLER_FLL).unwrap();
    let level = TerrainLevels::default().level(step_height);
    let mut out = vec![0.0; e.outputs().len()];
    e.evaluate(&[level], &mut out);
    TERRAIN_OUTPUTS.iter().map(|n| out[e.output_index(n).unwrap()]).collect()
}

fn robot_scales(env: &VecEnv, robot: usize) -> Vec<f64> {
    TERRAIN_OUTPUTS.iter().map(|n| env.robot_reward_scale(robot, RewardTerm::from_name(n).unwrap())).collect()
}

#[test]
fn each_robots_scales_are_the_engines_outputs_for_its_step_height() {
    for h in [0.05, 0.10, 0.15, 0.20] {
        let mut env = VecEnv::new(on(&format!("stairs:{h}")), 2, 0).unwrap();
        let before = robot_scales(&env, 0);
        let mut tc = TerrainController::new(enabled(), &env).unwrap();
        tc.update(&mut env).unwrap();
        let want = engine_outputs(h);
        for r in 0..2 {
            assert_eq!(robot_scales(&env, r), want, "step height {h}, robot {r}");
        }
        assert_ne!(before, want, "the config's scales differ from the controller's");
        // Higher steps: weaker vertical-velocity penalty (Table 7's lin_vel_z rises toward -0.1).
        if h > 0.05 {
            assert!(want[0] > engine_outputs(h - 0.05)[0], "{h}: {want:?}");
        }
    }
}

#[test]
fn the_reward_uses_the_robots_own_scales() {
    let h = 0.15;
    let actions: Vec<f32> = (0..24).map(|i| ((i * 7 % 13) as f32 - 6.0) * 0.05).collect();
    let mut with_tc = VecEnv::new(on(&format!("stairs:{h}")), 2, 3).unwrap();
    let mut tc = TerrainController::new(enabled(), &with_tc).unwrap();
    tc.update(&mut with_tc).unwrap();
    // The same scales set for the whole task instead of per robot give the same rewards.
    let mut task_wide = VecEnv::new(on(&format!("stairs:{h}")), 2, 3).unwrap();
    for (n, v) in TERRAIN_OUTPUTS.iter().zip(engine_outputs(h)) {
        task_wide.set_reward_scale(RewardTerm::from_name(n).unwrap(), v);
    }
    let mut plain = VecEnv::new(on(&format!("stairs:{h}")), 2, 3).unwrap();
    let mut differ = false;
    for _ in 0..30 {
        with_tc.step(&actions).unwrap();
        task_wide.step(&actions).unwrap();
        plain.step(&actions).unwrap();
        assert_eq!(with_tc.rewards(), task_wide.rewards());
        differ |= with_tc.rewards() != plain.rewards();
    }
    assert!(differ, "the controller's scales change the reward");
}

#[test]
fn the_scales_follow_the_robot_onto_another_tile() {
    let mut cfg = on("grid");
    cfg.terrain.curriculum = CurriculumMode::None;
    let mut env = VecEnv::new(cfg, 8, 1).unwrap();
    let mut tc = TerrainController::new(enabled(), &env).unwrap();
    tc.update(&mut env).unwrap();
    // Robot 0 is in the first column (stairs); its spawn tile's step height sets its scales.
    let o = env.robot_origin(0);
    let tile = env.tile_at(o[0], o[1]).unwrap().clone();
    let h = tile.kind.step_height().expect("column 0 is stairs");
    assert_eq!(robot_scales(&env, 0), engine_outputs(h));
    // Moved onto the flat column (the fourth), it gets the no-step coefficients.
    let (x, y) = (o[0], 3.5 * 8.0);
    env.set_base_position(0, [x, y, env.ground().height(x, y) + 0.8]);
    assert!(matches!(env.tile_at(x, y).unwrap().kind, afrl_terrain::TileKind::Flat));
    tc.update(&mut env).unwrap();
    assert_eq!(robot_scales(&env, 0), engine_outputs(0.0));
    let stats = tc.stats();
    assert!(stats.iter().all(|(m, s)| m.is_finite() && *s >= 0.0));
}

#[test]
fn no_terrain_and_bad_values_are_named_errors() {
    let env = VecEnv::new(on("plane"), 1, 0).unwrap();
    let e = TerrainController::new(enabled(), &env).err().unwrap().to_string();
    assert!(e.contains("needs a terrain"), "{e}");
    let env = VecEnv::new(on("flat"), 1, 0).unwrap();
    let e = TerrainController::new(TerrainControllerConfig { metres_per_level: 0.0, ..enabled() }, &env).err().unwrap().to_string();
    assert!(e.contains("`metres_per_level`"), "{e}");
}

#[test]
fn per_robot_scales_survive_a_snapshot() {
    let mut env = VecEnv::new(on("stairs:0.12"), 2, 4).unwrap();
    let mut tc = TerrainController::new(enabled(), &env).unwrap();
    tc.update(&mut env).unwrap();
    let snap = env.save_state();
    let mut other = VecEnv::new(on("stairs:0.12"), 2, 9).unwrap();
    other.load_state(&snap).unwrap();
    assert_eq!(robot_scales(&other, 1), engine_outputs(0.12));
    let a = vec![0.1f32; 24];
    for _ in 0..10 {
        env.step(&a).unwrap();
        other.step(&a).unwrap();
        assert_eq!(env.rewards(), other.rewards());
    }
}

#[test]
fn a_term_left_out_keeps_the_configs_scale() {
    let mut env = VecEnv::new(on("stairs:0.15"), 2, 0).unwrap();
    let kept = env.reward_scale(RewardTerm::FeetSwingHeight);
    let four: Vec<RewardTerm> = ["lin_vel_z", "orientation", "hip_pos", "feet_air_time"].iter().map(|n| RewardTerm::from_name(n).unwrap()).collect();
    let mut tc = TerrainController::new(TerrainControllerConfig { terms: four, ..enabled() }, &env).unwrap();
    tc.update(&mut env).unwrap();
    let want = engine_outputs(0.15);
    for r in 0..2 {
        let got = robot_scales(&env, r);
        assert_eq!(&got[..4], &want[..4], "robot {r}: the four terms are the engine's");
        assert_eq!(got[4], kept, "robot {r}: feet_swing_height keeps the config's scale");
    }
    assert_ne!(want[4], kept);
    assert_eq!(tc.stats()[4], (kept, 0.0), "the log shows the scale in use");
    let e = TerrainController::new(TerrainControllerConfig { terms: vec![RewardTerm::Alive], ..enabled() }, &env).err().unwrap().to_string();
    assert!(e.contains("`terms`") && e.contains("alive"), "{e}");
}
