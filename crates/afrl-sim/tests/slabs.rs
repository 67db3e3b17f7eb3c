//! Stairs as solid slabs (`terrain.stairs = "boxes"`): the boxes MuJoCo collides with are the
//! terrain's steps with vertical risers, around the robot wherever it walks, and a robot stands
//! on them.
use afrl_sim::config::*;
use afrl_sim::ground::{slab_body_mjcf, StairsGeometry, SLAB_BODY};
use afrl_sim::{VecEnv, NUM_ACTIONS};

mod common;

fn on(spec: &str, stairs: StairsGeometry) -> EnvConfig {
    let mut c = common::on(spec);
    c.terrain.stairs = stairs;
    c
}

fn zeros(env: &VecEnv) -> Vec<f32> {
    vec![0.0; env.num_robots() * NUM_ACTIONS]
}

/// `write_slabs` gives a placed box the size, bounding sphere and bounding boxes that MuJoCo's
/// compiler gives a slab body compiled with that size.
#[test]
fn a_placed_slab_has_the_bounding_volumes_mujoco_compiles() {
    let env = VecEnv::new(on("stairs:0.15", StairsGeometry::Boxes), 1, 0).unwrap();
    let m = env.robot_data(0).model();
    let ids = |m: &mujoco_rs::prelude::MjModel, k: usize| {
        let name = format!("{SLAB_BODY}{k}");
        (afrl_sim::mj::name2id(m, afrl_sim::mj::OBJ_GEOM, &name).unwrap(), afrl_sim::mj::name2id(m, afrl_sim::mj::OBJ_BODY, &name).unwrap())
    };
    let nodes = |m: &mujoco_rs::prelude::MjModel, b: usize| {
        let adr = m.body_bvhadr()[b] as usize;
        (adr..adr + m.body_bvhnum()[b] as usize).map(|n| (m.bvh_nodeid()[n] >= 0, m.bvh_aabb()[n])).collect::<Vec<_>>()
    };
    let mut placed = 0;
    for k in 0..env.ground().slab_slots {
        let (g, b) = ids(m, k);
        let half = m.geom_size()[g];
        if half[0] <= 0.02 {
            continue;
        }
        placed += 1;
        let xml = format!("<mujoco><worldbody>{}</worldbody></mujoco>", slab_body_mjcf(k, [1.0, 2.0, 3.0], half, 1.0));
        let fresh = afrl_sim::mj::compile(&xml).unwrap();
        let (fg, fb) = ids(&fresh, k);
        assert_eq!(m.geom_aabb()[g], fresh.geom_aabb()[fg], "slab {k}");
        assert!((m.geom_rbound()[g] - fresh.geom_rbound()[fg]).abs() < 1e-12, "slab {k}");
        // The leaves of the point keep their own box; the rest must be the box's.
        let (ours, theirs) = (nodes(m, b), nodes(&fresh, fb));
        assert_eq!(ours.len(), theirs.len());
        for (o, t) in ours.iter().zip(&theirs) {
            if !(o.0 && o.1[3] < 0.01) {
                assert_eq!(o.1, t.1, "slab {k}: {ours:?} against {theirs:?}");
            }
        }
        assert_eq!(m.body_geomnum()[b], 2, "a two-geom body takes MuJoCo's bounding-box tests");
    }
    assert!(placed >= 8, "{placed} of {} boxes carry slabs", env.ground().slab_slots);
}

/// Rays straight down hit the terrain's height everywhere around the robot, and next to a
/// riser they hit the step the point is on: a wall, where the heightfield has a ramp.
#[test]
fn the_slabs_are_the_steps_with_vertical_risers() {
    for spec in ["stairs:0.15", "stairs-down:0.15"] {
        let boxes = VecEnv::new(on(spec, StairsGeometry::Boxes), 1, 0).unwrap();
        let ramps = VecEnv::new(on(spec, StairsGeometry::Heightfield), 1, 0).unwrap();
        let t = boxes.ground().terrain.as_ref().unwrap();
        let o = boxes.robot_origin(0);
        let (mut checked, mut near_riser, mut ramp_differs) = (0, 0, 0);
        for a in 0..60 {
            for b in 0..7 {
                // Points up to 1.9 m from the spawn point, off the sample lines.
                let (x, y) = (o[0] - 1.9 + a as f64 * 0.0633, o[1] - 1.5 + b as f64 * 0.47 + 0.013);
                // The step a point is on: its nearest sample's height.
                let (i, j) = (((x - t.x0) / t.h).round() as usize, ((y - t.y0) / t.h).round() as usize);
                let want = t.heights[j * t.nx + i] as f64;
                let got = boxes.raycast_ground(0, x, y);
                assert!((got - want).abs() < 1e-6, "{spec} at ({x:.3}, {y:.3}): slabs {got}, step {want}");
                checked += 1;
                let riser = [(1, 0), (0, 1)].iter().any(|&(di, dj)| (t.heights[(j + dj) * t.nx + i + di] - t.heights[(j - dj) * t.nx + i - di]).abs() > 0.1);
                if riser {
                    near_riser += 1;
                    ramp_differs += ((ramps.raycast_ground(0, x, y) - want).abs() > 0.01) as usize;
                }
            }
        }
        assert!(checked == 420 && near_riser >= 20, "{spec}: {near_riser} points next to a riser");
        assert!(ramp_differs >= near_riser / 4, "{spec}: the heightfield's ramps differ from the step at {ramp_differs} of {near_riser}");
    }
}

/// On the top platform of stairs-down, where the heightfield underneath is lowered to the
/// tile's floor 1.2 m below, the robot stands at its standing height on the slab.
#[test]
fn a_robot_stands_on_the_slabs() {
    let mut cfg = on("stairs-down:0.15", StairsGeometry::Boxes);
    cfg.episode_length_s = 1.0;
    let mut env = VecEnv::new(cfg, 1, 0).unwrap();
    let o = env.robot_origin(0);
    let top = env.ground().height(o[0], o[1]);
    assert!(top > 0.5, "{top}");
    let mut lowest = f64::MAX;
    for _ in 0..10 {
        env.step(&zeros(&env)).unwrap();
        lowest = lowest.min(env.base_state(0).pos[2] - top);
    }
    assert!(lowest > 0.76, "the base sank to {lowest} above the slab");
    assert!(!env.dones()[0], "fell");
}

/// Moved 1.7 m and then 3.9 m from its spawn on the grid's stairs, the robot carries the slabs
/// around its new place (a saved env on slabs continues bit for bit:
/// `terrain_env.rs`, `a_saved_env_on_terrain_continues_bit_for_bit`).
#[test]
fn the_slabs_follow_the_robot() {
    let mut cfg = on("grid", StairsGeometry::Boxes);
    cfg.terrain.curriculum = CurriculumMode::None;
    let mut env = VecEnv::new(cfg.clone(), 1, 3).unwrap();
    // The stairs column's robot: column 0 of the grid (robots fill the columns in blocks).
    let o = env.robot_origin(0);
    let t = env.ground().terrain.as_ref().unwrap().clone();
    assert_eq!(t.tile_at(o[0], o[1]).unwrap().kind.name(), "stairs");
    for jump in [[1.6, 0.4], [3.0, -2.5]] {
        let (x, y) = (o[0] + jump[0], o[1] + jump[1]);
        env.set_base_position(0, [x, y, t.height_at(x, y).unwrap() + 1.0]);
        env.step(&zeros(&env)).unwrap();
        let p = env.base_state(0).pos;
        let mut checked = 0;
        for (dx, dy) in [(0.0, 0.0), (0.9, 0.0), (0.0, -0.9), (-0.7, 0.7), (0.6, 0.8), (-0.95, -0.95)] {
            let (qx, qy) = (p[0] + dx + 0.013, p[1] + dy + 0.013);
            let (i, j) = (((qx - t.x0) / t.h).round() as usize, ((qy - t.y0) / t.h).round() as usize);
            let want = t.heights[j * t.nx + i] as f64;
            let got = env.raycast_ground(0, qx, qy);
            assert!((got - want).abs() < 1e-6, "after {jump:?}: at ({qx:.2}, {qy:.2}) slabs {got}, step {want}");
            checked += 1;
        }
        assert_eq!(checked, 6);
    }
}

/// A terrain without stairs tiles carries no slab boxes, and the plane ignores the setting.
#[test]
fn terrains_without_stairs_carry_no_boxes() {
    for spec in ["slope:0.3", "plane"] {
        let env = VecEnv::new(on(spec, StairsGeometry::Boxes), 1, 0).unwrap();
        assert_eq!(env.ground().slab_slots, 0, "{spec}");
        assert!(afrl_sim::mj::name2id(env.robot_data(0).model(), afrl_sim::mj::OBJ_BODY, &format!("{SLAB_BODY}0")).is_err(), "{spec}");
    }
}
