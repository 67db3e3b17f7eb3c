//! The project's own MJCF of the Unitree G1 with 12 leg joints.
//!
//! Kinematics, masses, inertias, joint ranges and effort limits are those of Unitree's 12-DoF
//! description; collision shapes are primitives: four small spheres under each foot (as in
//! Unitree's MJCF, so contact geometry matches the public deploy model) and capsules/boxes for the
//! legs and trunk so that those can touch the ground (trunk contact terminates an episode; hip and
//! knee contact is penalized).

/// Number of actuated joints.
pub const NUM_DOF: usize = 12;

/// DoF order used everywhere (actions, observations, gains).
pub const JOINT_NAMES: [&str; NUM_DOF] = [
    "left_hip_pitch_joint",
    "left_hip_roll_joint",
    "left_hip_yaw_joint",
    "left_knee_joint",
    "left_ankle_pitch_joint",
    "left_ankle_roll_joint",
    "right_hip_pitch_joint",
    "right_hip_roll_joint",
    "right_hip_yaw_joint",
    "right_knee_joint",
    "right_ankle_pitch_joint",
    "right_ankle_roll_joint",
];

/// Default joint pose q0 (rad).
pub const DEFAULT_POSE: [f64; NUM_DOF] = [-0.1, 0.0, 0.0, 0.3, -0.2, 0.0, -0.1, 0.0, 0.0, 0.3, -0.2, 0.0];
/// PD stiffness (N m / rad).
pub const KP: [f64; NUM_DOF] = [100.0, 100.0, 100.0, 150.0, 40.0, 40.0, 100.0, 100.0, 100.0, 150.0, 40.0, 40.0];
/// PD damping (N m s / rad).
pub const KD: [f64; NUM_DOF] = [2.0, 2.0, 2.0, 4.0, 2.0, 2.0, 2.0, 2.0, 2.0, 4.0, 2.0, 2.0];
/// Effort limits (N m); torques are clipped to these.
pub const EFFORT_LIMIT: [f64; NUM_DOF] = [88.0, 139.0, 88.0, 139.0, 50.0, 50.0, 88.0, 139.0, 88.0, 139.0, 50.0, 50.0];
/// Joint ranges (rad), as Unitree's MJCF writes them (its 0.5236 is a rounded limit, not π/6).
#[allow(clippy::approx_constant)]
pub const JOINT_RANGE: [[f64; 2]; NUM_DOF] = [
    [-2.5307, 2.8798],
    [-0.5236, 2.9671],
    [-2.7576, 2.7576],
    [-0.087267, 2.8798],
    [-0.87267, 0.5236],
    [-0.2618, 0.2618],
    [-2.5307, 2.8798],
    [-2.9671, 0.5236],
    [-2.7576, 2.7576],
    [-0.087267, 2.8798],
    [-0.87267, 0.5236],
    [-0.2618, 0.2618],
];
/// Joint velocity limits (rad/s), from the description; informational (not enforced by MuJoCo).
pub const VELOCITY_LIMIT: [f64; NUM_DOF] = [32.0, 20.0, 32.0, 20.0, 37.0, 37.0, 32.0, 20.0, 32.0, 20.0, 37.0, 37.0];

/// Height of the pelvis origin at spawn (m).
pub const SPAWN_HEIGHT: f64 = 0.8;

/// The joint-space PD law of the public G1 stack, with the motor's effort limit: the torque
/// for joint `i` driven toward `target` (rad) from angle `q` and velocity `qd`.
#[inline]
pub fn pd_torque(i: usize, kp: f64, kd: f64, target: f64, q: f64, qd: f64) -> f64 {
    (kp * (target - q) - kd * qd).clamp(-EFFORT_LIMIT[i], EFFORT_LIMIT[i])
}

/// Bodies whose ground contact ends a training episode.
pub const TERMINATION_BODIES: [&str; 1] = ["pelvis"];
/// Bodies whose ground contact is counted by the `collision` penalty.
pub const PENALIZED_BODIES: [&str; 6] = [
    "left_hip_pitch_link",
    "left_hip_roll_link",
    "left_hip_yaw_link",
    "right_hip_pitch_link",
    "right_hip_roll_link",
    "right_hip_yaw_link",
];
/// Knee links are penalized too (legged_gym's G1 penalizes "hip" and "knee" bodies).
pub const PENALIZED_KNEES: [&str; 2] = ["left_knee_link", "right_knee_link"];
/// Feet (contact reward terms, swing height, air time).
pub const FOOT_BODIES: [&str; 2] = ["left_ankle_roll_link", "right_ankle_roll_link"];

/// Friction of the robot's geoms (sliding, torsional, rolling) before randomization; a floor
/// pair carries it as MuJoCo's five numbers (sliding and rolling twice).
pub const ROBOT_FRICTION: [f64; 3] = [1.0, 0.005, 0.0001];

/// The robot's geoms that touch the ground, in the order MuJoCo numbers them.
pub fn collision_geoms() -> Vec<String> {
    let mut names: Vec<String> = ["pelvis_box", "torso_box", "head"].map(String::from).to_vec();
    for side in ["left", "right"] {
        names.extend(["hip_pitch", "hip_roll", "hip_yaw", "knee"].map(|l| format!("{side}_{l}_capsule")));
        names.extend((0..4).map(|k| format!("{side}_sole_{k}")));
    }
    names
}

/// Physical options of the generated model.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelOptions {
    /// Physics time step (s).
    pub timestep: f64,
    /// Sliding friction of the floor.
    pub floor_friction: f64,
    /// MuJoCo's `iterations`, `ls_iterations` and `tolerance`; the defaults are MuJoCo's own,
    /// and `SimConfig`'s defaults are taken from here.
    pub solver_iterations: usize,
    pub solver_ls_iterations: usize,
    pub solver_tolerance: f64,
}

impl Default for ModelOptions {
    fn default() -> Self {
        Self { timestep: 0.005, floor_friction: 1.0, solver_iterations: 100, solver_ls_iterations: 50, solver_tolerance: 1e-8 }
    }
}

/// One leg's numbers; the right leg mirrors y.
struct Side {
    name: &'static str,
    /// +1 left, -1 right.
    s: f64,
    hip_roll_range: [f64; 2],
    // Principal-axis frames and inertias differ slightly between the legs in Unitree's MJCF.
    hip_pitch_iquat: [f64; 4],
    hip_roll_iquat: [f64; 4],
    hip_yaw_iquat: [f64; 4],
    knee_iquat: [f64; 4],
    knee_inertia: [f64; 3],
    foot_iquat: [f64; 4],
}

#[allow(clippy::approx_constant)] // Unitree's rounded hip-roll limit
const LEFT: Side = Side {
    name: "left",
    s: 1.0,
    hip_roll_range: [-0.5236, 2.9671],
    hip_pitch_iquat: [0.954862, 0.293964, 0.0302556, 0.030122],
    hip_roll_iquat: [0.977808, -1.97119e-05, 0.205576, -0.0403793],
    hip_yaw_iquat: [0.600598, 0.15832, 0.223482, 0.751181],
    knee_iquat: [0.923418, -0.0327699, 0.0158246, 0.382067],
    knee_inertia: [0.0113804, 0.0112778, 0.00146458],
    foot_iquat: [-0.000481092, 0.728482, -0.000618967, 0.685065],
};

#[allow(clippy::approx_constant)] // Unitree's rounded hip-roll limit
const RIGHT: Side = Side {
    name: "right",
    s: -1.0,
    hip_roll_range: [-2.9671, 0.5236],
    hip_pitch_iquat: [0.954862, -0.293964, 0.0302556, -0.030122],
    hip_roll_iquat: [0.977808, 1.97119e-05, 0.205576, 0.0403793],
    hip_yaw_iquat: [0.751181, 0.223482, 0.15832, 0.600598],
    knee_iquat: [0.923439, 0.0345276, 0.0116333, -0.382012],
    knee_inertia: [0.011374, 0.0112843, 0.00146452],
    foot_iquat: [0.000481092, 0.728482, 0.000618967, 0.685065],
};

fn q(v: [f64; 4]) -> String {
    format!("{} {} {} {}", v[0], v[1], v[2], v[3])
}

fn leg(side: &Side) -> String {
    let n = side.name;
    let s = side.s;
    let y = |v: f64| v * s;
    let [rlo, rhi] = side.hip_roll_range;
    // Contact spheres of the sole, at Unitree's positions.
    let sole: String = [(-0.05, 0.025), (-0.05, -0.025), (0.12, 0.03), (0.12, -0.03)]
        .iter()
        .enumerate()
        .map(|(k, (x, yy))| format!(r#"<geom name="{n}_sole_{k}" class="sole" pos="{x} {yy} -0.03"/>"#))
        .collect::<Vec<_>>()
        .join("\n                  ");
    format!(
        r#"
      <body name="{n}_hip_pitch_link" pos="0 {hp_y} -0.1027">
        <inertial pos="0.002741 {hp_cy} -0.02606" quat="{hp_q}" mass="1.35" diaginertia="0.00181517 0.00153422 0.00116212"/>
        <joint name="{n}_hip_pitch_joint" axis="0 1 0" range="-2.5307 2.8798" actuatorfrcrange="-88 88"/>
        <geom name="{n}_hip_pitch_capsule" class="limb" type="capsule" size="0.045" fromto="0 {hp_g0} 0 0 {hp_g1} -0.03"/>
        <body name="{n}_hip_roll_link" pos="0 {hr_y} -0.030465" quat="0.996179 0 -0.0873386 0">
          <inertial pos="0.029812 {hr_cy} -0.087934" quat="{hr_q}" mass="1.52" diaginertia="0.00254986 0.00241169 0.00148755"/>
          <joint name="{n}_hip_roll_joint" axis="1 0 0" range="{rlo} {rhi}" actuatorfrcrange="-139 139"/>
          <geom name="{n}_hip_roll_capsule" class="limb" type="capsule" size="0.05" fromto="0.01 0 -0.03 0.025 0 -0.1"/>
          <body name="{n}_hip_yaw_link" pos="0.025001 0 -0.12412">
            <inertial pos="-0.057709 {hy_cy} -0.15078" quat="{hy_q}" mass="1.702" diaginertia="0.00776166 0.00717575 0.00160139"/>
            <joint name="{n}_hip_yaw_joint" axis="0 0 1" range="-2.7576 2.7576" actuatorfrcrange="-88 88"/>
            <geom name="{n}_hip_yaw_capsule" class="limb" type="capsule" size="0.05" fromto="-0.01 0 -0.04 -0.07 {hy_g} -0.16"/>
            <body name="{n}_knee_link" pos="-0.078273 {kn_y} -0.17734" quat="0.996179 0 0.0873386 0">
              <inertial pos="0.005457 {kn_cy} -0.12074" quat="{kn_q}" mass="1.932" diaginertia="{kn_i}"/>
              <joint name="{n}_knee_joint" axis="0 1 0" range="-0.087267 2.8798" actuatorfrcrange="-139 139"/>
              <geom name="{n}_knee_capsule" class="limb" type="capsule" size="0.04" fromto="0 0 -0.04 0 0 -0.24"/>
              <body name="{n}_ankle_pitch_link" pos="0 {ap_y} -0.30001">
                <inertial pos="-0.007269 0 0.011137" quat="0.603053 0.369225 0.369225 0.603053" mass="0.074" diaginertia="1.89e-05 1.40805e-05 6.9195e-06"/>
                <joint name="{n}_ankle_pitch_joint" axis="0 1 0" range="-0.87267 0.5236" actuatorfrcrange="-50 50"/>
                <body name="{n}_ankle_roll_link" pos="0 0 -0.017558">
                  <inertial pos="0.026505 0 -0.016425" quat="{ft_q}" mass="0.608" diaginertia="0.00167218 0.0016161 0.000217621"/>
                  <joint name="{n}_ankle_roll_joint" axis="1 0 0" range="-0.2618 0.2618" actuatorfrcrange="-50 50"/>
                  <geom class="visual" type="box" size="0.09 0.035 0.012" pos="0.035 0 -0.022"/>
                  {sole}
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>"#,
        hp_y = y(0.064452),
        hp_cy = y(0.047791),
        hp_q = q(side.hip_pitch_iquat),
        hp_g0 = y(0.02),
        hp_g1 = y(0.05),
        hr_y = y(0.052),
        hr_cy = y(-0.001045),
        hr_q = q(side.hip_roll_iquat),
        hy_cy = y(-0.010981),
        hy_q = q(side.hip_yaw_iquat),
        hy_g = y(0.0),
        kn_y = y(0.0021489),
        kn_cy = y(0.003964),
        kn_q = q(side.knee_iquat),
        kn_i = format!("{} {} {}", side.knee_inertia[0], side.knee_inertia[1], side.knee_inertia[2]),
        ap_y = y(-9.4445e-05),
        ft_q = q(side.foot_iquat),
    )
}

/// The MJCF text of the G1 on a flat floor.
pub fn g1_mjcf(opts: &ModelOptions) -> String {
    let plane = crate::ground::Ground::plane();
    let (assets, ground) = plane.mjcf(opts.floor_friction);
    g1_mjcf_with_ground(opts, &assets, &ground, plane.paired_floor())
}

/// The MJCF text of the G1 with the given world geometry (floor, heightfield, ...) in place of the
/// flat plane.
///
/// With `paired_floor = None`, MuJoCo's broad phase finds the contacts: world geoms must use
/// contype 1 / conaffinity 2 to collide with the robot, and priority 0 so that the robot's
/// (randomized) friction governs the contact.
///
/// With `paired_floor = Some(geom)`, the robot's geoms touch only that world geom, through one
/// explicit contact pair each, and have no contype or conaffinity. MuJoCo's broad phase then
/// has no robot body to sweep (it swept them every step, only to drop every robot-robot pair),
/// which saves a few per cent of a step on the plane. The pairs carry the contact parameters the
/// broad phase would give (the robot geom's, by its priority), so the contacts are the same to
/// the bit (tests/model.rs); a pair's friction is its own, so friction randomization writes the
/// pairs too. World geoms added later find no robot geom: `afrl sim2sim` gives the paired geoms
/// a contype bit when it adds its box stairs.
pub fn g1_mjcf_with_ground(opts: &ModelOptions, assets: &str, ground: &str, paired_floor: Option<&str>) -> String {
    let (robot_collision, contact) = match paired_floor {
        None => (r#"contype="2" conaffinity="1""#, String::new()),
        Some(floor) => {
            let [slide, spin, roll] = ROBOT_FRICTION;
            let pairs: String = collision_geoms()
                .iter()
                .map(|g| format!(r#"<pair geom1="{floor}" geom2="{g}" condim="3" friction="{slide} {slide} {spin} {roll} {roll}"/>"#))
                .collect::<Vec<_>>()
                .join("\n    ");
            (r#"contype="0" conaffinity="0""#, format!("<contact>\n    {pairs}\n  </contact>"))
        }
    };
    let actuators: String = JOINT_NAMES
        .iter()
        .zip(EFFORT_LIMIT)
        .map(|(j, e)| format!(r#"<motor name="{j}" joint="{j}" ctrlrange="-{e} {e}"/>"#))
        .collect::<Vec<_>>()
        .join("\n    ");
    format!(
        r#"<mujoco model="afrl_g1_12dof">
  <compiler angle="radian"/>
  <!-- nativeccd off: convex-heightfield contacts then use libccd's MPR. With MuJoCo's native
       CCD, the 5 mm foot spheres get side-wall contacts from the neighbouring prism at every
       5 cm cell boundary of a heightfield, horizontal and in opposing pairs, which trip a walker
       within 3 m on a flat heightfield (issue 8). Only ground-heightfield pairs use CCD here;
       plane contacts are analytic and unchanged.
       island off: the robot is one kinematic tree, so all its constraints form a single island;
       MuJoCo's island discovery (on by default) then costs a few per cent of every step and
       changes no number (tests/model.rs). -->
  <option timestep="{ts}" iterations="{iterations}" ls_iterations="{ls_iterations}" tolerance="{tolerance:e}"><flag nativeccd="disable" island="disable"/></option>
  <size memory="1M"/>
  <asset>
    {assets}
  </asset>
  <default>
    <joint damping="0.001" armature="0.01" frictionloss="0.1"/>
    <!-- Robot geoms collide only with the world (contype 2 & world conaffinity 2, or explicit
         pairs with the floor), never with each other; priority 1 makes the robot's own friction
         the contact friction, so friction randomization per robot is real. -->
    <geom {robot_collision} priority="1" friction="{slide} {spin} {roll}" rgba="0.6 0.6 0.65 1"/>
    <default class="sole"><geom type="sphere" size="0.005" rgba="0.2 0.2 0.2 1"/></default>
    <default class="limb"><geom rgba="0.5 0.5 0.55 1"/></default>
    <default class="visual"><geom contype="0" conaffinity="0" group="1" rgba="0.25 0.25 0.3 1"/></default>
  </default>
  <worldbody>
    {ground}
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <body name="pelvis" pos="0 0 {spawn}">
      <inertial pos="0.0144905 0.000151462 0.144068" quat="0.999881 -0.000505543 -0.0154276 0.000328408" mass="17.7349" diaginertia="0.552723 0.454092 0.211762"/>
      <freejoint name="floating_base_joint"/>
      <site name="imu" pos="0 0 0"/>
      <geom name="pelvis_box" type="box" size="0.06 0.1 0.05" pos="0 0 -0.02"/>
      <geom name="torso_box" type="box" size="0.08 0.11 0.15" pos="0 0 0.2"/>
      <geom name="head" type="sphere" size="0.07" pos="0 0 0.43"/>
      {left}
      {right}
    </body>
  </worldbody>
  {contact}
  <actuator>
    {actuators}
  </actuator>
</mujoco>
"#,
        ts = opts.timestep,
        slide = ROBOT_FRICTION[0],
        spin = ROBOT_FRICTION[1],
        roll = ROBOT_FRICTION[2],
        iterations = opts.solver_iterations,
        ls_iterations = opts.solver_ls_iterations,
        tolerance = opts.solver_tolerance,
        spawn = SPAWN_HEIGHT,
        left = leg(&LEFT),
        right = leg(&RIGHT),
    )
}
