//! The G1 model against the numbers of Unitree's 12-DoF description (facts sheet).
use afrl_sim::mj;
use afrl_sim::model::*;

fn g1(timestep: f64) -> mj::Data {
    let m = mj::compile(&g1_mjcf(&ModelOptions { timestep, ..Default::default() })).unwrap();
    mj::Data::new(m.into())
}

fn joint_addr(d: &mj::Data) -> (Vec<usize>, Vec<usize>) {
    let mv = mj::ModelView(d.model());
    let ids: Vec<usize> = JOINT_NAMES.iter().map(|n| mj::name2id(d.model(), mj::OBJ_JOINT, n).unwrap()).collect();
    (
        ids.iter().map(|&j| mv.jnt_qposadr()[j] as usize).collect(),
        ids.iter().map(|&j| mv.jnt_dofadr()[j] as usize).collect(),
    )
}

/// Pelvis height when the lowest sole sphere touches z = 0, from kinematics alone.
fn kinematic_height(pose: &[f64; NUM_DOF]) -> f64 {
    let mut d = g1(0.005);
    let (qadr, _) = joint_addr(&d);
    {
        let mut w = mj::view_mut(&mut d);
        w.qpos()[2] = 0.0;
        for i in 0..NUM_DOF {
            w.qpos()[qadr[i]] = pose[i];
        }
    }
    mj::forward(&mut d);
    let v = mj::view(&d);
    let mv = mj::ModelView(d.model());
    let lowest = (0..mv.geom_type().len())
        .filter(|&g| mv.geom_type()[g] == 2 && mv.geom_size()[3 * g] < 0.01) // sole spheres
        .map(|g| v.geom_xpos()[3 * g + 2] - mv.geom_size()[3 * g])
        .fold(f64::INFINITY, f64::min);
    -lowest
}

#[test]
fn total_mass_matches_unitree() {
    let m = mj::compile(&g1_mjcf(&ModelOptions::default())).unwrap();
    let mass = mj::total_mass(&m);
    assert!((mass - 32.1).abs() < 0.1, "total mass {mass}");
}

#[test]
fn standing_height_in_default_pose_is_0784() {
    let z = kinematic_height(&DEFAULT_POSE);
    assert!((z - 0.784).abs() < 0.01, "default pose pelvis height {z}");
    let z0 = kinematic_height(&[0.0; NUM_DOF]);
    assert!((z0 - 0.792).abs() < 0.01, "zero pose pelvis height {z0}");
}

/// Dropped from the spawn height and held by the PD controller in the default pose, the robot
/// lands on its soles and stands at the kinematic height (less a little contact penetration)
/// before the weak ankles let it tip, as Unitree's robot would without a policy.
#[test]
fn pd_hold_lands_at_standing_height() {
    for ts in [0.005, 0.002] {
        let mut d = g1(ts);
        let (qadr, vadr) = joint_addr(&d);
        {
            let mut w = mj::view_mut(&mut d);
            for i in 0..NUM_DOF {
                w.qpos()[qadr[i]] = DEFAULT_POSE[i];
            }
        }
        for _ in 0..(0.25 / ts) as usize {
            let v = mj::view(&d);
            let tau: Vec<f64> = (0..NUM_DOF)
                .map(|i| (KP[i] * (DEFAULT_POSE[i] - v.qpos()[qadr[i]]) - KD[i] * v.qvel()[vadr[i]]).clamp(-EFFORT_LIMIT[i], EFFORT_LIMIT[i]))
                .collect();
            mj::view_mut(&mut d).ctrl().copy_from_slice(&tau);
            mj::step(&mut d);
        }
        let z = mj::view(&d).qpos()[2];
        assert!((z - 0.784).abs() < 0.012, "dt {ts}: pelvis height after landing {z}");
    }
}

#[test]
fn joint_order_ranges_and_effort_limits_match_the_sheet() {
    let d = g1(0.005);
    let mv = mj::ModelView(d.model());
    for (i, name) in JOINT_NAMES.iter().enumerate() {
        let j = mj::name2id(d.model(), mj::OBJ_JOINT, name).unwrap();
        // Joint 0 is the free joint; the actuated joints follow in DoF order.
        assert_eq!(j, i + 1, "{name} out of order");
        assert_eq!(&mv.jnt_range()[2 * j..2 * j + 2], &JOINT_RANGE[i], "{name} range");
        assert_eq!(mv.actuator_ctrlrange()[2 * i], -EFFORT_LIMIT[i], "{name} effort");
        assert_eq!(mv.actuator_ctrlrange()[2 * i + 1], EFFORT_LIMIT[i], "{name} effort");
    }
    let expected_effort = [88.0, 139.0, 88.0, 139.0, 50.0, 50.0];
    assert_eq!(&EFFORT_LIMIT[..6], &expected_effort);
    assert_eq!(&EFFORT_LIMIT[6..], &expected_effort);
    assert_eq!(JOINT_RANGE[1], [-0.5236, 2.9671]);
    assert_eq!(JOINT_RANGE[7], [-2.9671, 0.5236]);
}

#[test]
fn leg_masses_match_the_sheet() {
    let d = g1(0.005);
    let mv = mj::ModelView(d.model());
    let leg: f64 = ["hip_pitch_link", "hip_roll_link", "hip_yaw_link", "knee_link", "ankle_pitch_link", "ankle_roll_link"]
        .iter()
        .map(|b| mv.body_mass()[mj::name2id(d.model(), mj::OBJ_BODY, &format!("left_{b}")).unwrap()])
        .sum();
    assert!((leg - 7.186).abs() < 1e-9, "left leg {leg}");
    let pelvis = mv.body_mass()[mj::name2id(d.model(), mj::OBJ_BODY, "pelvis").unwrap()];
    assert_eq!(pelvis, 17.7349);
}

/// The solver settings reach the compiled model, and their defaults are MuJoCo's own (so that
/// every earlier run's physics is unchanged).
#[test]
fn solver_settings_reach_the_model_and_default_to_mujocos() {
    let plain = mj::compile(r#"<mujoco><worldbody><body><freejoint/><geom size="0.1"/></body></worldbody></mujoco>"#).unwrap();
    let ours = mj::compile(&g1_mjcf(&ModelOptions::default())).unwrap();
    let (p, o) = (&plain.ffi().opt, &ours.ffi().opt);
    assert_eq!((o.iterations, o.ls_iterations), (p.iterations, p.ls_iterations));
    assert_eq!(o.tolerance.to_bits(), p.tolerance.to_bits());
    let opts = ModelOptions { solver_iterations: 7, solver_ls_iterations: 9, solver_tolerance: 1e-6, ..Default::default() };
    let fewer = mj::compile(&g1_mjcf(&opts)).unwrap();
    let f = &fewer.ffi().opt;
    assert_eq!((f.iterations, f.ls_iterations, f.tolerance), (7, 9, 1e-6));
}

/// Steps the G1 of the MJCF `xml` for `steps` physics steps with PD targets that jump at random
/// every 4 steps and a reset whenever the pelvis falls below 0.45 m, so that it lands, stumbles
/// and falls again and again. Returns the bits of qpos and qvel after every step and the number
/// of steps that had contacts.
fn kicked_trajectory(xml: &str, steps: usize) -> (Vec<u64>, usize) {
    let mut d = mj::Data::new(mj::compile(xml).unwrap().into());
    let (qadr, vadr) = joint_addr(&d);
    let qpos0: Vec<f64> = mj::view(&d).qpos().to_vec();
    let mut lcg: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut uniform = move || {
        lcg = lcg.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (lcg >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let (mut bits, mut touching) = (Vec::new(), 0);
    let mut target = DEFAULT_POSE;
    for t in 0..steps {
        if t % 4 == 0 {
            for (i, q) in target.iter_mut().enumerate() {
                *q = DEFAULT_POSE[i] + 0.6 * uniform();
            }
        }
        let v = mj::view(&d);
        if v.qpos()[2] < 0.45 {
            let mut w = mj::view_mut(&mut d);
            w.qpos().copy_from_slice(&qpos0);
            w.qvel().iter_mut().for_each(|x| *x = 0.0);
            w.qpos()[0] = 0.4 * uniform();
        }
        let v = mj::view(&d);
        let tau: Vec<f64> = (0..NUM_DOF)
            .map(|i| pd_torque(i, KP[i], KD[i], target[i], v.qpos()[qadr[i]], v.qvel()[vadr[i]]))
            .collect();
        mj::view_mut(&mut d).ctrl().copy_from_slice(&tau);
        mj::step(&mut d);
        let v = mj::view(&d);
        touching += usize::from(!v.contacts().is_empty());
        bits.extend(v.qpos().iter().chain(v.qvel().iter()).map(|x| x.to_bits()));
    }
    (bits, touching)
}

/// The model leaves MuJoCo's constraint-island discovery off (a robot is one kinematic tree, so
/// there is one island at most), and the physics is the same to the bit as with it on: on the
/// plane, and on a heightfield with a box on it, through falls and resets.
#[test]
fn island_discovery_is_off_and_changes_no_number() {
    let ours = mj::compile(&g1_mjcf(&ModelOptions::default())).unwrap();
    assert_ne!(ours.ffi().opt.disableflags & mujoco_rs::mujoco_c::mjtDisableBit::mjDSBL_ISLAND as i32, 0);
    let elevation: Vec<String> = (0..21 * 21).map(|k| if k % 21 > 12 { "1" } else { "0" }.to_string()).collect();
    let assets = format!(r#"<hfield name="t" nrow="21" ncol="21" size="2 2 0.1 0.1" elevation="{}"/>"#, elevation.join(" "));
    let rough = r#"<geom type="hfield" hfield="t" pos="0 0 -0.1" contype="1" conaffinity="2"/><geom type="box" size="0.15 1 0.06" pos="0.35 0 0.06" contype="1" conaffinity="2"/>"#;
    let grounds = [g1_mjcf(&ModelOptions::default()), g1_mjcf_with_ground(&ModelOptions::default(), &assets, rough, None)];
    for (name, xml) in ["plane", "heightfield and box"].iter().zip(&grounds) {
        let with_islands = xml.replace(r#" island="disable""#, "");
        assert_ne!(&with_islands, xml, "{name}: the flag is in the MJCF");
        let (off, touching) = kicked_trajectory(xml, 3000);
        let (on, _) = kicked_trajectory(&with_islands, 3000);
        assert!(touching > 1500, "{name}: only {touching} steps with contacts");
        assert!(off == on, "{name}: island discovery changed the trajectory");
        // The comparison sees a change of the physics: explicit instead of implicit joint
        // damping (0.001 N m s/rad) is one.
        let explicit_damping = xml.replace(r#" island="disable""#, r#" island="disable" eulerdamp="disable""#);
        assert!(kicked_trajectory(&explicit_damping, 3000).0 != off, "{name}: a physics change went unseen");
    }
}

/// On the plane the robot's geoms meet the floor through explicit contact pairs, one per geom,
/// and MuJoCo's broad phase has no robot body to sweep; the physics is the same to the bit as
/// with the broad phase finding the same contacts.
#[test]
fn floor_pairs_give_the_broad_phases_contacts_to_the_bit() {
    let paired = mj::compile(&g1_mjcf(&ModelOptions::default())).unwrap();
    let mv = mj::ModelView(&paired);
    assert_eq!(paired.ffi().npair as usize, collision_geoms().len());
    let robot_geoms: Vec<usize> = (0..mv.geom_type().len()).filter(|&g| mv.geom_bodyid()[g] != 0).collect();
    assert!(robot_geoms.iter().all(|&g| paired.geom_contype()[g] == 0 && paired.geom_conaffinity()[g] == 0), "a robot geom would enter the broad phase");
    // Every robot geom that can touch anything is in a pair: the non-visual ones.
    assert_eq!(robot_geoms.iter().filter(|&&g| paired.geom_group()[g] == 0).count(), collision_geoms().len());

    let (assets, floor) = afrl_sim::ground::Ground::plane().mjcf(1.0);
    let swept = g1_mjcf_with_ground(&ModelOptions::default(), &assets, &floor, None);
    let (with_pairs, touching) = kicked_trajectory(&g1_mjcf(&ModelOptions::default()), 3000);
    let (with_broad_phase, _) = kicked_trajectory(&swept, 3000);
    assert!(touching > 1500, "only {touching} steps with contacts");
    assert!(with_pairs == with_broad_phase, "the floor pairs changed the trajectory");
}
