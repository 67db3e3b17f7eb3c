//! Robots on MuJoCo heightfield terrain: geometry, spawning, height scan, leaving, curriculum.
use afrl_sim::config::*;
use afrl_sim::{VecEnv, NUM_ACTIONS, NUM_CRITIC_OBS, NUM_OBS};

mod common;
use common::on;

fn zeros(env: &VecEnv) -> Vec<f32> {
    vec![0.0; env.num_robots() * NUM_ACTIONS]
}

#[test]
fn mujoco_heightfield_matches_the_terrain_heights() {
    let env = VecEnv::new(on("straight-stairs:0.12"), 1, 0).unwrap();
    let t = env.ground().terrain.as_ref().unwrap();
    let o = env.robot_origin(0);
    let mut checked = 0;
    for dx in [-3.0, -2.0, 1.5, 2.2, 3.1, 4.4] {
        for dy in [-3.0, -1.5, 1.5, 2.5] {
            let (x, y) = (o[0] + dx, o[1] + dy);
            let want = t.height_at(x, y).unwrap();
            // Only compare on flat parts (not on a riser), where the surface is exact.
            let flat = [-0.06, 0.06].iter().all(|&e| (t.height_at(x + e, y).unwrap() - want).abs() < 1e-9);
            if !flat {
                continue;
            }
            let got = env.raycast_ground(0, x, y);
            assert!((got - want).abs() < 1e-4, "at ({x:.2}, {y:.2}): MuJoCo {got}, terrain {want}");
            checked += 1;
        }
    }
    assert!(checked > 10, "{checked}");
}

#[test]
fn robots_spawn_on_their_tile_and_stand_on_it() {
    let mut cfg = on("stairs-down:0.15");
    cfg.episode_length_s = 1.0;
    let mut env = VecEnv::new(cfg, 1, 0).unwrap();
    let o = env.robot_origin(0);
    let top = env.ground().height(o[0], o[1]);
    assert!(top > 0.5, "stairs-down spawns on the high platform: {top}");
    assert!((env.base_state(0).pos[2] - (top + 0.8)).abs() < 1e-9);
    for _ in 0..8 {
        env.step(&zeros(&env)).unwrap();
    }
    let z = env.base_state(0).pos[2] - top;
    assert!((z - 0.784).abs() < 0.015, "standing height above the platform {z}");
}

#[test]
fn height_scan_reads_flat_ground_and_stairs() {
    let mut cfg = on("flat");
    cfg.height_scan.actor = true;
    cfg.height_scan.critic = true;
    let mut env = VecEnv::new(cfg, 1, 0).unwrap();
    assert_eq!(env.num_obs(), NUM_OBS + 187);
    assert_eq!(env.num_critic_obs(), NUM_CRITIC_OBS + 187);
    env.step(&zeros(&env)).unwrap();
    let z = env.base_state(0).pos[2];
    let want = ((z - 0.5 - 0.0).clamp(-1.0, 1.0) * 5.0) as f32;
    let scan = &env.obs()[NUM_OBS..];
    assert!(scan.iter().all(|&v| (v - want).abs() < 1e-5), "flat scan {want}: {:?}", &scan[..5]);
    assert_eq!(&env.critic_obs()[NUM_CRITIC_OBS..], scan);

    // On straight stairs rising along +x, the 17 scan rows along x step by 0.12 m x 5 where a
    // riser lies between them.
    let mut cfg = on("straight-stairs:0.12");
    cfg.height_scan.actor = true;
    let mut env = VecEnv::new(cfg, 1, 0).unwrap();
    let o = env.robot_origin(0);
    env.set_base_position(0, [o[0] + 3.0, o[1], o[2] + 1.5]);
    env.step(&zeros(&env)).unwrap();
    let scan = &env.obs()[NUM_OBS..];
    let column: Vec<f32> = (0..17).map(|i| scan[i * 11 + 5]).collect();
    let mut steps = 0;
    for w in column.windows(2) {
        let d = w[0] - w[1];
        if d.abs() > 1e-4 {
            assert!((d - 0.6).abs() < 1e-3 || w[1] <= -4.999 || w[0] >= 4.999, "scan step {d}: {column:?}");
            steps += 1;
        }
    }
    assert!(steps >= 3, "{column:?}");
}

#[test]
fn a_robot_that_leaves_the_terrain_is_reset() {
    let mut env = VecEnv::new(on("flat"), 1, 0).unwrap();
    let b = env.ground().terrain.as_ref().unwrap().bounds();
    env.set_base_position(0, [b[2] - 0.5, 4.0, 0.8]);
    env.step(&zeros(&env)).unwrap();
    assert!(env.dones()[0] && env.time_outs()[0], "leaving is a time-out, not a failure");
    let p = env.base_state(0).pos;
    assert!(env.ground().inside(p[0], p[1], 2.0), "back on the terrain: {p:?}");
}

#[test]
fn the_heightfield_window_follows_the_robot() {
    let mut cfg = on("grid");
    cfg.terrain.curriculum = CurriculumMode::None;
    let mut env = VecEnv::new(cfg, 1, 3).unwrap();
    let o = env.robot_origin(0);
    // Jump 5.5 m: beyond the 12 m window's safety margin, so it must move with the robot.
    let (x, y) = (o[0] + 5.5, o[1] + 0.3);
    env.set_base_position(0, [x, y, env.ground().height(x, y) + 1.0]);
    env.step(&zeros(&env)).unwrap();
    let p = env.base_state(0).pos;
    let t = env.ground().terrain.as_ref().unwrap();
    for (dx, dy) in [(2.5, 0.0), (0.0, 2.5), (-1.5, -2.0)] {
        let (qx, qy) = (p[0] + dx, p[1] + dy);
        let want = t.height_at(qx, qy).unwrap();
        let flat = [-0.06, 0.06].iter().all(|&e| (t.height_at(qx + e, qy).unwrap() - want).abs() < 1e-9 && (t.height_at(qx, qy + e).unwrap() - want).abs() < 1e-9);
        if flat {
            assert!((env.raycast_ground(0, qx, qy) - want).abs() < 1e-4);
        }
    }
}

#[test]
fn game_curriculum_moves_robots_up_and_down() {
    let mut cfg = on("grid");
    cfg.episode_length_s = 0.1;
    cfg.terrain.max_init_level = 4;
    let mut env = VecEnv::new(cfg, 2, 1).unwrap();
    env.set_fixed_command(Some([1.0, 0.0, 0.0]));
    let before = env.terrain_levels();
    // Robot 0 "walks" 5 m (more than half a tile); robot 1 stays, though commanded 1 m/s.
    let o = env.robot_origin(0);
    env.set_base_position(0, [o[0] + 5.0, o[1], env.ground().height(o[0] + 5.0, o[1]) + 0.8]);
    for _ in 0..5 {
        env.step(&zeros(&env)).unwrap();
    }
    let after = env.terrain_levels();
    assert_eq!(after[0], before[0] + 1, "{before:?} -> {after:?}");
    assert_eq!(after[1], before[1].saturating_sub(1), "{before:?} -> {after:?}");
}

#[test]
fn linear_curriculum_puts_every_robot_on_the_trainers_row() {
    let mut cfg = on("grid");
    cfg.terrain.curriculum = CurriculumMode::Linear;
    cfg.episode_length_s = 0.1;
    let mut env = VecEnv::new(cfg, 4, 0).unwrap();
    assert!(env.terrain_levels().iter().all(|&l| l == 0));
    env.set_linear_level(6);
    for _ in 0..5 {
        env.step(&zeros(&env)).unwrap();
    }
    assert!(env.terrain_levels().iter().all(|&l| l == 6), "{:?}", env.terrain_levels());
}

#[test]
fn a_saved_env_on_terrain_continues_bit_for_bit() {
    let mut cfg = EnvConfig::default();
    cfg.terrain.spec = "grid".into();
    cfg.threads = 1;
    continues_bit_for_bit(cfg.clone());
    // With the stairs as slabs, and with tight windows.
    let mut slabs = cfg.clone();
    slabs.terrain.stairs = afrl_sim::ground::StairsGeometry::Boxes;
    continues_bit_for_bit(slabs);
    let mut tight = cfg;
    tight.terrain.tight_window = true;
    continues_bit_for_bit(tight);
}

/// A restored env saves the same snapshot, has the same ground around robot 0, and gives the same
/// observations, rewards and terrain rows for 60 steps.
fn continues_bit_for_bit(cfg: EnvConfig) {
    let a: Vec<f32> = (0..36).map(|i| ((i * 5 % 11) as f32 - 5.0) * 0.08).collect();
    let mut env = VecEnv::new(cfg.clone(), 3, 5).unwrap();
    for _ in 0..20 {
        env.step(&a).unwrap();
    }
    let snap = env.save_state();
    let mut other = VecEnv::new(cfg, 3, 6).unwrap();
    other.load_state(&snap).unwrap();
    assert!(other.save_state() == snap, "a restored env saves the same snapshot");
    let o = env.robot_origin(0);
    for (dx, dy) in [(0.5, 0.5), (1.0, -2.0), (-2.0, 1.5), (3.0, 3.0)] {
        assert_eq!(env.raycast_ground(0, o[0] + dx, o[1] + dy), other.raycast_ground(0, o[0] + dx, o[1] + dy), "{dx} {dy}");
    }
    for k in 0..60 {
        env.step(&a).unwrap();
        other.step(&a).unwrap();
        assert_eq!(env.obs(), other.obs(), "step {k}");
        assert_eq!(env.rewards(), other.rewards(), "step {k}");
    }
    assert_eq!(env.terrain_levels(), other.terrain_levels());
}


/// Steps an env on `spec` and a copy whose reward differs by `change`, with the same actions, and
/// checks at every step, for every robot still up, that the reward differs by exactly
/// scale × dt × Σ over swing feet of `delta(ground, foot, h − t)`, with `h` the foot's height over
/// the ground under it and `t` the swing target. Returns the foot-steps in swing.
fn check_swing_reward_change(spec: &str, robots: usize, change: impl Fn(&mut EnvConfig), mut delta: impl FnMut(&afrl_sim::ground::Ground, [f64; 3], f64) -> f64) -> usize {
    let actions: Vec<f32> = (0..robots * NUM_ACTIONS).map(|i| ((i * 5 % 11) as f32 - 5.0) * 0.1).collect();
    let mut plain_cfg = on(spec);
    plain_cfg.rewards.only_positive = false;
    let mut changed_cfg = plain_cfg.clone();
    change(&mut changed_cfg);
    let (target, scale, dt) = (plain_cfg.rewards.feet_swing_height_target, plain_cfg.rewards.scales.feet_swing_height, plain_cfg.sim.policy_dt());
    let mut plain = VecEnv::new(plain_cfg, robots, 5).unwrap();
    let mut changed = VecEnv::new(changed_cfg, robots, 5).unwrap();
    let mut swing_steps = 0;
    for _ in 0..80 {
        plain.step(&actions).unwrap();
        changed.step(&actions).unwrap();
        for r in 0..robots {
            if plain.dones()[r] {
                continue;
            }
            let (feet, forces) = (plain.foot_positions(r), plain.foot_forces(r));
            let mut want = 0.0;
            for k in 0..2 {
                if forces[k].iter().map(|f| f * f).sum::<f64>().sqrt() > 1.0 {
                    continue;
                }
                swing_steps += 1;
                let off = feet[k][2] - plain.ground().height(feet[k][0], feet[k][1]) - target;
                want += delta(plain.ground(), feet[k], off);
            }
            let got = (changed.rewards()[r] - plain.rewards()[r]) as f64;
            assert!((got - scale * dt * want).abs() < 1e-5, "{spec}, robot {r}: reward changed by {got}, expected {}", scale * dt * want);
        }
    }
    assert!(swing_steps > 10, "{spec}: the feet swung ({swing_steps} foot-steps)");
    swing_steps
}

/// feet_swing_height with `feet_swing_height_adds_rise`: on a stairs-up tile the target is the
/// flat target plus the rise, so the reward changes by exactly scale × dt × Σ over swing feet of
/// ((h − t − rise)² − (h − t)²); on tiles without a rise to climb it is the plain reward.
#[test]
fn the_swing_target_adds_the_rise_of_stairs_up() {
    for (spec, rise) in [("stairs:0.15", 0.15), ("straight-stairs:0.12", 0.12), ("stairs-down:0.15", 0.0), ("flat", 0.0)] {
        check_swing_reward_change(spec, 2, |c| c.rewards.feet_swing_height_adds_rise = true, |_, _, off| (off - rise).powi(2) - off.powi(2));
    }
}

/// feet_swing_height with `feet_swing_clearance_radius`: a swing foot is measured from the
/// highest ground within the radius, so the reward changes by exactly scale × dt × Σ over swing
/// feet of ((z − top − t)² − (z − under − t)²), and on flat ground not at all.
#[test]
fn the_swing_clearance_is_taken_over_the_highest_ground_near_the_foot() {
    // A radius that reaches past the edge of the 3 m central platform the robots spawn on.
    let radius = 1.6;
    for spec in ["stairs:0.15", "flat"] {
        let mut raised = 0;
        check_swing_reward_change(spec, 4, |c| c.rewards.feet_swing_clearance_radius = radius, |g, [x, y, _], off| {
            let under = g.height(x, y);
            let top = afrl_sim::rewards::highest_ground_near(|x, y| g.height(x, y), x, y, radius);
            raised += (top > under) as usize;
            // h − top − t = off − (top − under)
            (off - (top - under)).powi(2) - off.powi(2)
        });
        if spec == "flat" {
            assert_eq!(raised, 0);
        } else {
            assert!(raised > 0, "{spec}: no swing foot came within {radius} m of a riser");
        }
    }
}

/// A data-parallel process's share of the robots: robot `first + j` of a share is robot
/// `first + j` of the whole population (terrain tile, start row, randomization, noise,
/// commands), step after step, whatever the split.
#[test]
fn a_share_of_the_robots_is_that_part_of_the_whole_population() {
    let mut cfg = EnvConfig::default();
    cfg.terrain.spec = "grid".into();
    cfg.threads = 1;
    let (total, seed) = (8, 7);
    let mut whole = VecEnv::new(cfg.clone(), total, seed).unwrap();
    let mut part = VecEnv::new_share(cfg.clone(), total, 4..8, seed).unwrap();
    assert_eq!(part.num_robots(), 4);
    let actions: Vec<f32> = (0..total * NUM_ACTIONS).map(|i| ((i * 3 % 7) as f32 - 3.0) * 0.1).collect();
    let no = whole.num_obs();
    for step in 0..40 {
        whole.step(&actions).unwrap();
        part.step(&actions[4 * NUM_ACTIONS..]).unwrap();
        assert_eq!(&whole.obs()[4 * no..], part.obs(), "step {step}");
        assert_eq!(&whole.rewards()[4..], part.rewards(), "step {step}");
    }
    for j in 0..4 {
        assert_eq!(whole.robot_origin(4 + j), part.robot_origin(j));
        assert_eq!(whole.friction(4 + j), part.friction(j));
    }
    let e = VecEnv::new_share(cfg, total, 6..10, seed).err().unwrap().to_string();
    assert!(e.contains("6..10") && e.contains("population of 8"), "{e}");
}

/// A tight window (`terrain.tight_window`) carries the terrain's heights exactly, spans only the
/// heights inside it, and has the bounds MuJoCo's compiler gives a heightfield of its size (a
/// saved env with it continues bit for bit: `a_saved_env_on_terrain_continues_bit_for_bit`).
#[test]
fn a_tight_window_is_the_terrain_within_its_own_range() {
    let mut cfg = on("grid");
    cfg.terrain.curriculum = CurriculumMode::None;
    cfg.terrain.tight_window = true;
    let mut loose = cfg.clone();
    loose.terrain.tight_window = false;
    // 8 robots: two per column, so some stand on the flat and slope columns.
    let (env, other) = (VecEnv::new(cfg.clone(), 8, 3).unwrap(), VecEnv::new(loose, 8, 3).unwrap());
    let t = env.ground().terrain.as_ref().unwrap();
    let (lo, hi) = t.min_max();
    let mut tighter = 0;
    for r in 0..8 {
        let m = env.robot_data(r).model();
        let g = afrl_sim::mj::name2id(m, afrl_sim::mj::OBJ_GEOM, "terrain").unwrap();
        let size = m.hfield_size()[0];
        tighter += (size[2] < 0.5 * (hi - lo) as f64) as usize;
        let xml = format!(r#"<mujoco><asset><hfield name="terrain" nrow="5" ncol="5" size="{} {} {} {}"/></asset><worldbody><body name="terrain_window" mocap="true"><geom name="terrain" type="hfield" hfield="terrain"/></body></worldbody></mujoco>"#, size[0], size[1], size[2], size[3]);
        let fresh = afrl_sim::mj::compile(&xml).unwrap();
        let b = afrl_sim::mj::name2id(m, afrl_sim::mj::OBJ_BODY, "terrain_window").unwrap();
        let close = |a: [f64; 6], b: [f64; 6]| a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-12);
        assert!(close(m.geom_aabb()[g], fresh.geom_aabb()[0]), "robot {r}: {:?} against {:?}", m.geom_aabb()[g], fresh.geom_aabb()[0]);
        assert!((m.geom_rbound()[g] - fresh.geom_rbound()[0]).abs() < 1e-9, "robot {r}");
        assert!((m.geom_size()[g][2] - fresh.geom_size()[0][2]).abs() < 1e-12, "robot {r}");
        assert!(close(m.bvh_aabb()[m.body_bvhadr()[b] as usize], fresh.bvh_aabb()[0]), "robot {r}");
        let o = env.robot_origin(r);
        for (dx, dy) in [(0.3, 0.2), (1.7, -2.1), (-2.6, 1.4), (3.5, 3.2), (-4.0, -4.5)] {
            let (x, y) = (o[0] + dx, o[1] + dy);
            let want = t.height_at(x, y).unwrap();
            let flat = [-0.06, 0.06].iter().all(|&e| (t.height_at(x + e, y).unwrap() - want).abs() < 1e-9 && (t.height_at(x, y + e).unwrap() - want).abs() < 1e-9);
            if flat {
                assert!((env.raycast_ground(r, x, y) - want).abs() < 1e-4, "robot {r} at ({x:.2}, {y:.2})");
                assert!((env.raycast_ground(r, x, y) - other.raycast_ground(r, x, y)).abs() < 1e-5);
            }
        }
    }
    assert!(tighter >= 4, "{tighter} of 8 windows span less than half the grid's {} m", hi - lo);
}
