//! The mirror maps against the model and real MuJoCo: involutions, joint signs from the MJCF's
//! axes, real observations of a mirrored state, and a mirrored trajectory.
use afrl_sim::model::{self, ModelOptions, DEFAULT_POSE, JOINT_NAMES, NUM_DOF};
use afrl_sim::symmetry::{Mirror, JOINT_MIRROR_SIGN};
use afrl_sim::{mj, EnvConfig, VecEnv, NUM_ACTIONS};

fn nominal() -> EnvConfig {
    let mut c = EnvConfig::default().for_evaluation();
    c.init.joint_scale = [1.0, 1.0];
    c.init.base_velocity = 0.0;
    c.threads = 1;
    c
}

#[test]
fn every_map_is_an_involution() {
    for (a, c) in [(false, false), (false, true), (true, true)] {
        let m = Mirror::g1(a, c, 17, 11);
        for p in [&m.actor_obs, &m.critic_obs, &m.actions] {
            let x: Vec<f32> = (0..p.len()).map(|i| i as f32 * 0.37 - 3.0).collect();
            let (mut y, mut z) = (vec![0.0; p.len()], vec![0.0; p.len()]);
            p.apply(&x, &mut y);
            p.apply(&y, &mut z);
            assert_eq!(x, z, "mirroring twice is the identity");
            assert_ne!(x, y, "and once is not");
        }
        assert_eq!(m.actor_obs.len(), 47 + if a { 187 } else { 0 });
        assert_eq!(m.critic_obs.len(), 50 + if c { 187 } else { 0 });
    }
    // The scan's y index reverses: point (ix, iy) <- (ix, 10 - iy).
    let m = Mirror::g1(true, false, 17, 11);
    assert_eq!(m.actor_obs.index[47 + 3 * 11 + 2], 47 + 3 * 11 + 8);
}

/// Joint axes in the world at the default pose.
fn joint_axes() -> Vec<[f64; 3]> {
    let m = mujoco_rs::prelude::MjModel::from_xml_string(&model::g1_mjcf(&ModelOptions::default())).unwrap();
    let mut d = mj::Data::new(m.into());
    let ids: Vec<usize> = JOINT_NAMES.iter().map(|n| mj::name2id(d.model(), mj::OBJ_JOINT, n).unwrap()).collect();
    for (i, &j) in ids.iter().enumerate() {
        let adr = d.model().jnt_qposadr()[j] as usize;
        d.qpos_mut()[adr] = DEFAULT_POSE[i];
    }
    mj::forward(&mut d);
    let njnt = d.model().ffi().njnt as usize;
    // SAFETY: xaxis holds 3 numbers per joint of this model.
    let xaxis = unsafe { std::slice::from_raw_parts(d.ffi().xaxis, 3 * njnt) };
    ids.iter().map(|&j| [xaxis[3 * j], xaxis[3 * j + 1], xaxis[3 * j + 2]]).collect()
}

#[test]
fn joint_signs_follow_the_mjcf_axes() {
    let axes = joint_axes();
    for j in 0..6 {
        let (l, r) = (axes[j], axes[6 + j]);
        // A hinge about a, reflected by M = diag(1, -1, 1), turns about -M a.
        let ml = [l[0], -l[1], l[2]];
        let sign = -(ml[0] * r[0] + ml[1] * r[1] + ml[2] * r[2]);
        assert!((sign.abs() - 1.0).abs() < 1e-6, "{}: axes of the pair are mirror images", JOINT_NAMES[j]);
        assert_eq!(sign.round() as f32, JOINT_MIRROR_SIGN[j], "{}", JOINT_NAMES[j]);
    }
}

/// A lively state and its mirror image, as (qpos, qvel) of the free base plus 12 joints.
fn state_and_mirror() -> ((Vec<f64>, Vec<f64>), (Vec<f64>, Vec<f64>)) {
    let joints: Vec<f64> = (0..NUM_DOF).map(|i| DEFAULT_POSE[i] + 0.15 * ((i as f64 * 1.7).sin())).collect();
    let jvel: Vec<f64> = (0..NUM_DOF).map(|i| 0.8 * ((i as f64 * 2.3).cos())).collect();
    // Base: a small roll, pitch and yaw; moving forward and sideways, turning.
    let (r, p, y) = (0.05f64, -0.04f64, 0.3f64);
    let (cr, sr, cp, sp, cy, sy) = ((r / 2.0).cos(), (r / 2.0).sin(), (p / 2.0).cos(), (p / 2.0).sin(), (y / 2.0).cos(), (y / 2.0).sin());
    let q = [cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy];
    let mut qpos = vec![0.2, 0.3, 0.79, q[0], q[1], q[2], q[3]];
    qpos.extend(&joints);
    let mut qvel = vec![0.3, 0.1, -0.05, 0.2, -0.1, 0.4];
    qvel.extend(&jvel);
    // Mirror: position (x, -y, z), quaternion (w, -x, y, -z), local angular velocity
    // (-wx, wy, -wz), legs swapped with the joint signs.
    let mut mpos = vec![qpos[0], -qpos[1], qpos[2], q[0], -q[1], q[2], -q[3]];
    let mut mvel = vec![qvel[0], -qvel[1], qvel[2], -qvel[3], qvel[4], -qvel[5]];
    for leg in 0..2 {
        for j in 0..6 {
            let from = 6 * (1 - leg) + j;
            mpos.push(JOINT_MIRROR_SIGN[j] as f64 * joints[from]);
            mvel.push(JOINT_MIRROR_SIGN[j] as f64 * jvel[from]);
        }
    }
    // The free joint's linear velocity is in the world frame, its angular one in the body's.
    ((qpos, qvel), (mpos, mvel))
}

/// Largest |mirror(a) - b| over the entries that are not the gait clock (both robots run the
/// same clock; the mirror of the clock is the other leg's, half a period away).
fn mirror_gap(map: &afrl_sim::symmetry::SignedPermutation, a: &[f32], b: &[f32], clock: std::ops::Range<usize>) -> f32 {
    let mut m = vec![0.0; a.len()];
    map.apply(a, &mut m);
    m.iter().zip(b).enumerate().filter(|(i, _)| !clock.contains(i)).map(|(_, (x, y))| (x - y).abs()).fold(0.0, f32::max)
}

#[test]
fn a_mirrored_state_observes_the_mirrored_observation_and_moves_as_the_mirror_image() {
    let cfg = nominal();
    let mirror = Mirror::for_config(&cfg);
    let mut env = VecEnv::new(cfg, 2, 3).unwrap();
    env.set_fixed_command(Some([0.5, 0.0, 0.0]));
    let ((q, v), (mq, mv)) = state_and_mirror();
    env.set_robot_state(0, &q, &v).unwrap();
    env.set_robot_state(1, &mq, &mv).unwrap();
    let (no, nc) = (env.num_obs(), env.num_critic_obs());
    let clock = 45..47;
    let gap = mirror_gap(&mirror.actor_obs, &env.obs()[..no], &env.obs()[no..], clock.clone());
    assert!(gap < 1e-5, "observations of mirrored states are mirror images: {gap}");
    let gap = mirror_gap(&mirror.critic_obs, &env.critic_obs()[..nc], &env.critic_obs()[nc..], 48..50);
    assert!(gap < 1e-5, "critic observations too: {gap}");
    // The same open-loop actions, mirrored for the second robot, for 0.3 s of physics.
    let mut worst = 0.0f32;
    for t in 0..15 {
        let a: Vec<f32> = (0..NUM_ACTIONS).map(|i| 0.3 * ((t as f32 * 0.4 + i as f32).sin())).collect();
        let mut ma = vec![0.0; NUM_ACTIONS];
        mirror.actions.apply(&a, &mut ma);
        let mut both = a.clone();
        both.extend(&ma);
        env.step(&both).unwrap();
        assert!(!env.dones()[0] && !env.dones()[1], "both still in their episode at step {t}");
        worst = worst.max(mirror_gap(&mirror.actor_obs, &env.obs()[..no], &env.obs()[no..], clock.clone()));
    }
    // The model is left-right symmetric up to the pelvis inertia's sub-millimetre offsets in the
    // public description, so the two trajectories stay mirror images to well under a percent.
    assert!(worst < 2e-3, "mirrored trajectory diverged: {worst}");
    eprintln!("largest mirror gap over 15 policy steps: {worst:e}");
    // The check can tell: the same actions (not mirrored) for both robots break the symmetry.
    env.set_robot_state(0, &q, &v).unwrap();
    env.set_robot_state(1, &mq, &mv).unwrap();
    let mut broken = 0.0f32;
    for t in 0..15 {
        let a: Vec<f32> = (0..NUM_ACTIONS).map(|i| 0.3 * ((t as f32 * 0.4 + i as f32).sin())).collect();
        let both: Vec<f32> = a.iter().chain(a.iter()).copied().collect();
        env.step(&both).unwrap();
        broken = broken.max(mirror_gap(&mirror.actor_obs, &env.obs()[..no], &env.obs()[no..], clock.clone()));
    }
    assert!(broken > 100.0 * worst.max(1e-5), "unmirrored actions: gap {broken}");
}
