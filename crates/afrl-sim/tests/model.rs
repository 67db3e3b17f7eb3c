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
