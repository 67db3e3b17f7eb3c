//! `afrl sim2sim`: a policy in a user's MJCF with Unitree's deploy loop, configured by a deploy
//! YAML in the format of unitree_rl_gym's `deploy_mujoco` (xml and policy paths, dt,
//! decimation, PD gains, default angles, scales, command). The loop is theirs step for step:
//! PD torques on every physics step, a policy step after every `control_decimation` physics
//! steps, the observation built from qpos[7:], qvel[6:], the base quaternion and angular
//! velocity, and the gait phase of the physics time with Unitree's 0.8 s period. `--terrain`
//! adds stairs of box geoms (vertical risers) in front of the robot.

use crate::deploy_policy::DeployPolicy;
use crate::play::{parse_cmd, PlayReport};
use afrl_sim::math;
use afrl_terrain::boxes::BoxTerrain;
use anyhow::{bail, Context, Result};
use clap::Args;
use mujoco_rs::prelude::MjModel;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct Sim2SimArgs {
    /// Deploy YAML (Unitree's deploy_mujoco format).
    #[arg(long)]
    deploy_yaml: PathBuf,
    /// Policy to run instead of the YAML's policy_path: afrl checkpoint, rsl_rl safetensors or .onnx.
    #[arg(long)]
    policy: Option<PathBuf>,
    /// MJCF to use instead of the YAML's xml_path (`afrl:g1`: afrl's own G1 model).
    #[arg(long)]
    xml: Option<PathBuf>,
    /// Seconds to simulate (default: the YAML's simulation_duration).
    #[arg(long)]
    seconds: Option<f64>,
    /// Command vx,vy,wz (default: the YAML's cmd_init).
    #[arg(long, allow_hyphen_values = true)]
    cmd: Option<String>,
    /// Terrain built from box geoms: plane, flat, stairs:H, straight-stairs:H, stairs-down:H.
    #[arg(long, default_value = "plane")]
    terrain: String,
    /// Number of steps of a box staircase.
    #[arg(long, default_value_t = 10)]
    stair_steps: usize,
    /// Tread of a box staircase (m); afrl's stairs tiles use 0.31.
    #[arg(long, default_value_t = 0.31)]
    tread: f64,
    /// Distance from the start to the first riser of a box staircase (m): the walk-up a robot
    /// gets before its first step.
    #[arg(long, default_value_t = 0.5)]
    first_riser: f64,
    /// Drop mesh assets and mesh geoms (for descriptions shipped without their mesh files),
    /// keeping the primitive collision geoms.
    #[arg(long)]
    strip_meshes: bool,
    /// Runs from this many starts. Trial 0 is Unitree's (the model's reference pose); each
    /// later trial k shifts the start by seeded offsets (x within half a tread, y ±0.3 m, yaw
    /// ±0.2 rad), so a success rate on box stairs does not rest on one trajectory.
    #[arg(long, default_value_t = 1)]
    trials: usize,
    /// Seed of the start offsets (trial k draws from seed + k).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Write trial 0's observation at every policy step as CSV (time, then the policy's inputs
    /// in order), to compare with what afrl's env gives the same policy.
    #[arg(long)]
    obs_csv: Option<PathBuf>,
}

/// Where a trial starts, relative to the model's reference pose.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
struct Start {
    dx: f64,
    dy: f64,
    yaw: f64,
}

impl Start {
    fn of_trial(k: usize, seed: u64, tread: f64) -> Self {
        use rand::{Rng, SeedableRng};
        if k == 0 {
            return Self::default();
        }
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed.wrapping_add(k as u64));
        let half = 0.5 * tread;
        Self { dx: rng.random_range(-half..=half), dy: rng.random_range(-0.3..=0.3), yaw: rng.random_range(-0.2..=0.2) }
    }
}

/// The keys of Unitree's deploy YAML for the G1 (`deploy/deploy_mujoco/configs/g1.yaml`).
#[derive(Debug, serde::Deserialize)]
pub struct DeployConfig {
    pub policy_path: String,
    pub xml_path: String,
    #[serde(default = "default_duration")]
    pub simulation_duration: f64,
    pub simulation_dt: f64,
    pub control_decimation: usize,
    pub kps: Vec<f64>,
    pub kds: Vec<f64>,
    pub default_angles: Vec<f64>,
    pub ang_vel_scale: f64,
    pub dof_pos_scale: f64,
    pub dof_vel_scale: f64,
    pub action_scale: f64,
    pub cmd_scale: [f64; 3],
    pub num_actions: usize,
    pub num_obs: usize,
    pub cmd_init: [f64; 3],
    /// Keys this loop does not use; reported, not fatal (other robots' YAMLs carry more).
    #[serde(flatten)]
    pub other: BTreeMap<String, serde_yaml::Value>,
}

fn default_duration() -> f64 {
    60.0
}

/// `xml_path` / `--xml` value naming afrl's own G1 MJCF (the one `afrl model` writes).
pub const BUILTIN_G1: &str = "afrl:g1";

/// Unitree's gait clock period in deploy_mujoco (s).
const GAIT_PERIOD_S: f64 = 0.8;

impl DeployConfig {
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading deploy YAML {}", path.display()))?;
        let c: Self = serde_yaml::from_str(&text).with_context(|| format!("deploy YAML {}", path.display()))?;
        c.validate().with_context(|| format!("deploy YAML {}", path.display()))?;
        Ok(c)
    }

    fn validate(&self) -> Result<()> {
        let n = self.num_actions;
        for (key, v) in [("kps", &self.kps), ("kds", &self.kds), ("default_angles", &self.default_angles)] {
            if v.len() != n {
                bail!("`{key}` has {} entries, num_actions is {n}", v.len());
            }
            if !v.iter().all(|x| x.is_finite()) {
                bail!("`{key}` has a non-finite entry");
            }
        }
        if !(self.simulation_dt > 0.0 && self.simulation_dt.is_finite()) {
            bail!("`simulation_dt` must be > 0, got {}", self.simulation_dt);
        }
        if self.control_decimation == 0 {
            bail!("`control_decimation` must be at least 1");
        }
        if !(self.simulation_duration > 0.0) {
            bail!("`simulation_duration` must be > 0, got {}", self.simulation_duration);
        }
        let expected = 9 + 3 * n + 2;
        if self.num_obs != expected {
            bail!("`num_obs` is {}, but the deploy observation for {n} actions has {expected} entries (ang vel 3, gravity 3, command 3, joint pos, joint vel and last action {n} each, sin/cos phase 2)", self.num_obs);
        }
        Ok(())
    }
}

/// `{LEGGED_GYM_ROOT_DIR}` from the environment, relative paths from the YAML's folder.
fn resolve(raw: &str, key: &str, yaml: &Path) -> Result<PathBuf> {
    if raw == BUILTIN_G1 {
        return Ok(PathBuf::from(BUILTIN_G1));
    }
    let mut s = raw.to_string();
    if s.contains("{LEGGED_GYM_ROOT_DIR}") {
        let root = std::env::var("LEGGED_GYM_ROOT_DIR").map_err(|_| anyhow::anyhow!("`{key}` = `{raw}` uses {{LEGGED_GYM_ROOT_DIR}}; set that variable or pass --{}", if key == "xml_path" { "xml" } else { "policy" }))?;
        s = s.replace("{LEGGED_GYM_ROOT_DIR}", &root);
    }
    let p = PathBuf::from(s);
    Ok(if p.is_relative() { yaml.parent().unwrap_or(Path::new(".")).join(p) } else { p })
}

/// Removes every `<tag .../>` element for which `drop` holds (self-closing elements only, as
/// mesh assets and mesh geoms are in robot descriptions).
fn remove_elements(xml: &str, tag: &str, drop: impl Fn(&str) -> bool) -> String {
    let open = format!("<{tag} ");
    let mut out = String::with_capacity(xml.len());
    let mut rest = xml;
    while let Some(i) = rest.find(&open) {
        let Some(len) = rest[i..].find("/>") else { break };
        let element = &rest[i..i + len + 2];
        out.push_str(&rest[..i]);
        if !drop(element) {
            out.push_str(element);
        }
        rest = &rest[i + len + 2..];
    }
    out.push_str(rest);
    out
}

/// The user's MJCF with the box terrain (and, if the world has no geom at all, a floor).
fn scene(xml_path: &Path, terrain: &BoxTerrain, strip_meshes: bool, dt: f64) -> Result<MjModel> {
    let mut xml = if xml_path == Path::new(BUILTIN_G1) {
        afrl_sim::model::g1_mjcf(&afrl_sim::model::ModelOptions { timestep: dt, ..Default::default() })
    } else {
        std::fs::read_to_string(xml_path).with_context(|| format!("reading MJCF {}", xml_path.display()))?
    };
    if strip_meshes {
        xml = remove_elements(&xml, "mesh", |_| true);
        xml = remove_elements(&xml, "geom", |e| e.contains(" mesh=\""));
    }
    // contype/conaffinity all ones: the boxes collide with whatever bits the robot's geoms use
    // (afrl's own G1 has none: `let_boxes_meet_paired_geoms` gives it one).
    let boxes: String = terrain
        .boxes()
        .iter()
        .enumerate()
        .map(|(i, b)| format!(r#"<geom name="afrl_step{i}" type="box" pos="{} {} {}" size="{} {} {}" contype="65535" conaffinity="65535" rgba="0.55 0.5 0.45 1"/>"#, b.centre[0], b.centre[1], b.centre[2], b.half[0], b.half[1], b.half[2]))
        .collect();
    let with = |extra: &str| -> Result<String> {
        let at = xml.find("<worldbody>").with_context(|| format!("{}: no <worldbody>", xml_path.display()))? + "<worldbody>".len();
        Ok(format!("{}{extra}{}", &xml[..at], &xml[at..]))
    };
    let mut model = compile_beside(xml_path, &with(&boxes)?)?;
    let world_geoms = model.geom_bodyid().iter().filter(|&&b| b == 0).count() - terrain.boxes().len();
    if world_geoms == 0 {
        eprintln!("note: {} has no floor; adding a plane at z = 0", xml_path.display());
        let floor = r#"<geom name="afrl_floor" type="plane" size="0 0 0.05" contype="65535" conaffinity="65535"/>"#;
        model = compile_beside(xml_path, &with(&format!("{floor}{boxes}"))?)?;
    }
    if !terrain.boxes().is_empty() {
        let_boxes_meet_paired_geoms(&mut model);
    }
    // SAFETY: opt.timestep is a plain field of the compiled model, read by the next mj_step.
    unsafe { model.ffi_mut().opt.timestep = dt };
    Ok(model)
}

/// afrl's MJCF meets its floor through explicit contact pairs, and its robot geoms carry no
/// contype or conaffinity (`afrl_sim::model::g1_mjcf_with_ground`), so the broad phase would
/// never pair them with the box stairs. Each geom that is in a pair and has neither gets
/// contype 1, and its body too: the boxes' conaffinity matches it, and no robot geom's
/// conaffinity (0) does, so the robot still does not collide with itself. Returns how many
/// geoms it changed.
fn let_boxes_meet_paired_geoms(model: &mut MjModel) -> usize {
    let paired: std::collections::BTreeSet<usize> = model.pair_geom1().iter().chain(model.pair_geom2()).map(|&g| g as usize).collect();
    let silent: Vec<usize> = paired
        .into_iter()
        .filter(|&g| model.geom_bodyid()[g] != 0 && model.geom_contype()[g] == 0 && model.geom_conaffinity()[g] == 0)
        .collect();
    for &g in &silent {
        let body = model.geom_bodyid()[g] as usize;
        model.geom_contype_mut()[g] = 1;
        model.body_contype_mut()[body] |= 1;
    }
    silent.len()
}

/// Compiles MJCF text as if it were the file at `path`, so includes and mesh paths resolve.
fn compile_beside(path: &Path, xml: &str) -> Result<MjModel> {
    if path == Path::new(BUILTIN_G1) {
        return MjModel::from_xml_string(xml).map_err(|e| anyhow::anyhow!("MuJoCo could not load afrl's G1 model: {e}"));
    }
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let tmp = dir.join(format!(".afrl-sim2sim-{}.xml", std::process::id()));
    let compiled = match std::fs::write(&tmp, xml) {
        Ok(()) => {
            let r = MjModel::from_xml(&tmp);
            let _ = std::fs::remove_file(&tmp);
            r.map_err(|e| e.to_string())
        }
        Err(_) => MjModel::from_xml_string(xml).map_err(|e| e.to_string()),
    };
    compiled.map_err(|e| {
        let hint = if e.contains("mesh") || e.contains(".stl") || e.contains(".STL") || e.contains(".obj") { " (mesh files missing? --strip-meshes keeps only the primitive geoms)" } else { "" };
        anyhow::anyhow!("MuJoCo could not load {}: {e}{hint}", path.display())
    })
}

/// Unitree's deploy loop assumes a floating base, then `num_actions` hinges driven by as many
/// motors, in the same order; anything else would silently mis-wire the policy.
fn check_model(m: &MjModel, n: usize, path: &Path) -> Result<()> {
    let f = m.ffi();
    let free = f.njnt > 0 && m.jnt_type()[0] as i32 == mujoco_rs::mujoco_c::mjtJoint::mjJNT_FREE as i32;
    if !free || f.nq as usize != 7 + n || f.nv as usize != 6 + n || f.nu as usize != n {
        bail!(
            "{}: the deploy YAML's num_actions = {n} needs a free base joint followed by {n} hinge joints and {n} actuators (nq = {}, nv = {}, nu = {}); this model has nq = {}, nv = {}, nu = {}{}",
            path.display(),
            7 + n,
            6 + n,
            n,
            f.nq,
            f.nv,
            f.nu,
            if free { "" } else { ", and its first joint is not free" }
        );
    }
    Ok(())
}

/// Unitree's `get_gravity_orientation`, kept as their script writes it (the loop is theirs).
fn gravity_in_base(q: &[f64]) -> [f64; 3] {
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    [2.0 * (-z * x + w * y), -2.0 * (z * y + w * x), 1.0 - 2.0 * (w * w + z * z)]
}

#[derive(serde::Serialize)]
struct TrialReport {
    start: Start,
    fell: bool,
    seconds_upright: f64,
    dx_m: f64,
    steps_climbed: Option<i64>,
}

#[derive(serde::Serialize)]
struct Sim2SimReport {
    #[serde(flatten)]
    play: PlayReport,
    /// Whether any trial fell; `seconds_upright` is the mean over trials.
    fell: bool,
    seconds_upright: f64,
    trials: usize,
    per_trial: Vec<TrialReport>,
    xml: String,
    policy: String,
    height_scan: bool,
}

pub fn run(a: Sim2SimArgs) -> Result<()> {
    let cfg = DeployConfig::load(&a.deploy_yaml)?;
    if !cfg.other.is_empty() {
        eprintln!("note: {} keys not used by this loop: {}", a.deploy_yaml.display(), cfg.other.keys().cloned().collect::<Vec<_>>().join(", "));
    }
    let xml_path = match &a.xml {
        Some(p) => p.clone(),
        None => resolve(&cfg.xml_path, "xml_path", &a.deploy_yaml)?,
    };
    let policy_path = match &a.policy {
        Some(p) => p.clone(),
        None => resolve(&cfg.policy_path, "policy_path", &a.deploy_yaml)?,
    };
    let seconds = a.seconds.unwrap_or(cfg.simulation_duration);
    if !(seconds > 0.0 && seconds.is_finite()) {
        bail!("--seconds must be > 0, got {seconds}");
    }
    let cmd = match &a.cmd {
        Some(s) => parse_cmd(s)?,
        None => cfg.cmd_init,
    };
    let spec: afrl_terrain::TerrainSpec = a.terrain.parse()?;
    if !(a.first_riser.is_finite() && a.first_riser > 0.0) {
        bail!("--first-riser {} must be a positive distance (m)", a.first_riser);
    }
    let terrain = BoxTerrain::from_spec(&spec, a.tread, a.stair_steps, cmd[0] * seconds)?.with_first_riser(a.first_riser);
    if a.trials == 0 {
        bail!("--trials must be at least 1");
    }
    let mut policy = DeployPolicy::load(&policy_path).with_context(|| format!("loading policy {}", policy_path.display()))?;
    let n = cfg.num_actions;
    if policy.num_actions() != n {
        bail!("{} outputs {} actions, the deploy YAML's num_actions is {n}", policy_path.display(), policy.num_actions());
    }
    let scan_cfg = afrl_sim::config::HeightScanConfig::default();
    let height_scan = match policy.num_obs() {
        x if x == cfg.num_obs => false,
        x if x == cfg.num_obs + scan_cfg.num_points() => true,
        x => bail!("{} expects {x} observations; the deploy YAML gives {} ({} with afrl's {}-point height scan)", policy_path.display(), cfg.num_obs, cfg.num_obs + scan_cfg.num_points(), scan_cfg.num_points()),
    };
    let model = scene(&xml_path, &terrain, a.strip_meshes, cfg.simulation_dt)?;
    check_model(&model, n, &xml_path)?;
    let mut outcomes = Vec::with_capacity(a.trials);
    let mut obs_out = match &a.obs_csv {
        Some(p) => Some(std::io::BufWriter::new(std::fs::File::create(p).with_context(|| format!("creating {}", p.display()))?)),
        None => None,
    };
    for k in 0..a.trials {
        // Each trial's recurrent state starts from zero, as on a robot.
        policy.reset()?;
        let start = Start::of_trial(k, a.seed, a.tread);
        let out = if k == 0 { obs_out.as_mut().map(|w| w as &mut dyn Write) } else { None };
        outcomes.push((start, simulate(&model, &cfg, &mut policy, &terrain, cmd, seconds, height_scan.then_some(&scan_cfg), start, out)?));
    }
    if let (Some(w), Some(p)) = (obs_out.as_mut(), &a.obs_csv) {
        w.flush().with_context(|| format!("writing {}", p.display()))?;
    }
    let per_trial: Vec<TrialReport> = outcomes
        .iter()
        .map(|(start, o)| TrialReport {
            start: *start,
            fell: o.fell,
            seconds_upright: o.seconds_upright,
            dx_m: o.dx,
            steps_climbed: (terrain.rise > 0.0).then_some(o.steps_gained),
        })
        .collect();
    let all: Vec<&Outcome> = outcomes.iter().map(|(_, o)| o).collect();
    let r = Sim2SimReport {
        play: Outcome::report(&all, &cfg, cmd, seconds, &a.terrain, &terrain),
        fell: all.iter().any(|o| o.fell),
        seconds_upright: all.iter().map(|o| o.seconds_upright).sum::<f64>() / all.len() as f64,
        trials: a.trials,
        per_trial,
        xml: xml_path.display().to_string(),
        policy: policy_path.display().to_string(),
        height_scan,
    };
    if a.json {
        println!("{}", serde_json::to_string(&r)?);
    } else {
        println!(
            "{} in {} on {}: {} after {:.2} s, dx {:.2} m, vx {:.2} m/s, tracking error {:.3} m/s{}",
            r.policy,
            r.xml,
            a.terrain,
            if r.fell { "fell" } else { "upright" },
            r.seconds_upright,
            r.play.mean_dx_m,
            r.play.mean_vx_mps,
            r.play.tracking_error_mps,
            r.play.mean_steps_climbed.map_or(String::new(), |s| format!(", {s:+.0} steps"))
        );
    }
    Ok(())
}

struct Outcome {
    fell: bool,
    seconds_upright: f64,
    dx: f64,
    dz: f64,
    steps_gained: i64,
    tracking_error: f64,
    yaw_rate_error: f64,
}

impl Outcome {
    /// The trials as one report: rates over trials, means of the rest.
    fn report(all: &[&Outcome], cfg: &DeployConfig, cmd: [f64; 3], seconds: f64, spec: &str, t: &BoxTerrain) -> PlayReport {
        let n = all.len() as f64;
        let mean = |f: &dyn Fn(&Outcome) -> f64| all.iter().map(|o| f(o)).sum::<f64>() / n;
        let falls = all.iter().filter(|o| o.fell).count();
        PlayReport {
            robots: all.len(),
            seconds,
            command: cmd,
            sim_dt: cfg.simulation_dt,
            decimation: cfg.control_decimation,
            survival_rate: 1.0 - falls as f64 / n,
            falls,
            edge_reached: 0,
            border_m: 0.0,
            mean_dx_m: mean(&|o| o.dx),
            mean_vx_mps: mean(&|o| o.dx / o.seconds_upright.max(1e-9)),
            tracking_error_mps: mean(&|o| o.tracking_error),
            mean_abs_yaw_rate_error: mean(&|o| o.yaw_rate_error),
            terrain: format!("{spec} (boxes)"),
            mean_dz_m: mean(&|o| o.dz),
            mean_steps_climbed: (t.rise > 0.0).then(|| mean(&|o| o.steps_gained as f64)),
            fault_resets: 0,
            per_robot: Vec::new(),
        }
    }
}

/// Terrain height under (x, y): a ray down from above, skipping the robot's own geoms. A ray
/// that starts inside a geom meets its far side first, so each robot geom over the point can
/// take two casts; under the pelvis of a model with visual geoms that is more than a dozen.
fn ground_height(d: &mut mujoco_rs::prelude::MjData<&MjModel>, x: f64, y: f64, top: f64) -> f64 {
    let mut z = top;
    for _ in 0..256 {
        let (geom, dist) = d.ray(&[x, y, z], &[0.0, 0.0, -1.0], None, true, None, None);
        let Some(g) = geom else { return f64::NEG_INFINITY };
        let hit = z - dist;
        if d.model().geom_bodyid()[g] == 0 {
            return hit;
        }
        z = hit - 1e-4;
    }
    f64::NEG_INFINITY
}

#[allow(clippy::too_many_arguments)]
fn simulate(model: &MjModel, cfg: &DeployConfig, policy: &mut DeployPolicy, terrain: &BoxTerrain, cmd: [f64; 3], seconds: f64, scan: Option<&afrl_sim::config::HeightScanConfig>, start: Start, mut obs_out: Option<&mut dyn Write>) -> Result<Outcome> {
    let n = cfg.num_actions;
    let mut d = model.make_data();
    // Unitree starts from the model's reference pose; a descending start stands on the platform.
    d.qpos_mut()[2] += terrain.start_height();
    if start.dx != 0.0 || start.dy != 0.0 || start.yaw != 0.0 {
        let q = d.qpos_mut();
        q[0] += start.dx;
        q[1] += start.dy;
        let (w, x, y, z) = (q[3], q[4], q[5], q[6]);
        let (c, s) = ((0.5 * start.yaw).cos(), (0.5 * start.yaw).sin());
        // A yaw about the world z axis, applied before the pose's own rotation.
        [q[3], q[4], q[5], q[6]] = [c * w - s * z, c * x - s * y, c * y + s * x, c * z + s * w];
    }
    d.forward();
    let x0 = d.qpos()[0];
    let z0 = terrain.height_at(x0);
    let mut target = cfg.default_angles.clone();
    let mut action = vec![0.0f32; n];
    let mut obs = vec![0.0f32; policy.num_obs()];
    let scan_points = scan.map(|s| s.points()).unwrap_or_default();
    let total = (seconds / cfg.simulation_dt).round() as usize;
    let (mut fell, mut upright_steps) = (false, 0usize);
    let (mut err_sum, mut yaw_sum, mut samples) = (0.0, 0.0, 0usize);
    for counter in 1..=total {
        {
            let (q, v) = (d.qpos()[7..7 + n].to_vec(), d.qvel()[6..6 + n].to_vec());
            let ctrl = d.ctrl_mut();
            for j in 0..n {
                ctrl[j] = cfg.kps[j] * (target[j] - q[j]) - cfg.kds[j] * v[j];
            }
        }
        d.step();
        if counter % cfg.control_decimation != 0 {
            continue;
        }
        let (qpos, qvel) = (d.qpos().to_vec(), d.qvel().to_vec());
        let quat = &qpos[3..7];
        let q4: math::Quat = [quat[0], quat[1], quat[2], quat[3]];
        let phase = (counter as f64 * cfg.simulation_dt) % GAIT_PERIOD_S / GAIT_PERIOD_S;
        let g = gravity_in_base(quat);
        for k in 0..3 {
            obs[k] = (qvel[3 + k] * cfg.ang_vel_scale) as f32;
            obs[3 + k] = g[k] as f32;
            obs[6 + k] = (cmd[k] * cfg.cmd_scale[k]) as f32;
        }
        for j in 0..n {
            obs[9 + j] = ((qpos[7 + j] - cfg.default_angles[j]) * cfg.dof_pos_scale) as f32;
            obs[9 + n + j] = (qvel[6 + j] * cfg.dof_vel_scale) as f32;
            obs[9 + 2 * n + j] = action[j];
        }
        obs[9 + 3 * n] = (2.0 * std::f64::consts::PI * phase).sin() as f32;
        obs[10 + 3 * n] = (2.0 * std::f64::consts::PI * phase).cos() as f32;
        if let Some(s) = scan {
            // The scan turns with the heading, as in afrl's env.
            let yaw = math::heading(q4);
            let (c, sn) = (yaw.cos(), yaw.sin());
            for (k, p) in scan_points.iter().enumerate() {
                let (x, y) = (qpos[0] + c * p[0] - sn * p[1], qpos[1] + sn * p[0] + c * p[1]);
                let h = ground_height(&mut d, x, y, qpos[2] + 1.0);
                obs[cfg.num_obs + k] = ((qpos[2] - s.offset - h).clamp(-1.0, 1.0) * s.scale) as f32;
            }
        }
        if let Some(w) = obs_out.as_mut() {
            let row: Vec<String> = obs.iter().map(|v| format!("{v:.5}")).collect();
            writeln!(w, "{:.3},{}", counter as f64 * cfg.simulation_dt, row.join(","))?;
        }
        policy.act(&obs, &mut action)?;
        for j in 0..n {
            target[j] = action[j] as f64 * cfg.action_scale + cfg.default_angles[j];
        }
        // The paper's fall criterion, on the ground under the base.
        let (roll, pitch) = math::roll_pitch(q4);
        if qpos[2] - terrain.height_at(qpos[0]) < 0.3 || roll.abs() > 0.5 || pitch.abs() > 0.5 || !qpos.iter().all(|v| v.is_finite()) {
            fell = true;
            break;
        }
        upright_steps = counter;
        let v = math::rotate_inverse(q4, [qvel[0], qvel[1], qvel[2]]);
        err_sum += ((cmd[0] - v[0]).powi(2) + (cmd[1] - v[1]).powi(2)).sqrt();
        yaw_sum += (cmd[2] - qvel[5]).abs();
        samples += 1;
    }
    let x = d.qpos()[0];
    Ok(Outcome {
        fell,
        seconds_upright: upright_steps as f64 * cfg.simulation_dt,
        dx: x - x0,
        dz: terrain.height_at(x) - z0,
        steps_gained: terrain.steps_gained(x),
        tracking_error: err_sum / samples.max(1) as f64,
        yaw_rate_error: yaw_sum / samples.max(1) as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// afrl's own G1, dropped onto the top of the box stairs, stands on the boxes (its soles
    /// reach only the floor through their pairs) and does not sink to the floor.
    #[test]
    fn afrl_g1_stands_on_box_stairs() {
        let spec: afrl_terrain::TerrainSpec = "stairs:0.15".parse().unwrap();
        let terrain = BoxTerrain::from_spec(&spec, 0.3, 4, 3.0).unwrap();
        let mut model = scene(Path::new(BUILTIN_G1), &terrain, false, 0.002).unwrap();
        assert_eq!(let_boxes_meet_paired_geoms(&mut model), 0, "scene() already let the boxes meet the robot");
        let top = terrain.steps as f64 * terrain.rise;
        let x = terrain.first_riser_x + terrain.steps as f64 * terrain.tread + 0.5;
        assert!((terrain.height_at(x) - top).abs() < 1e-9, "x = {x} is on the top landing");
        let afrl_sim::robot::Layout { qadr, vadr, .. } = afrl_sim::robot::Layout::new(&model, 1.0).unwrap();
        let mut d = afrl_sim::mj::Data::new(model.into());
        {
            let mut w = afrl_sim::mj::view_mut(&mut d);
            w.qpos()[0] = x;
            w.qpos()[2] = top + 0.8;
            for (i, &a) in qadr.iter().enumerate() {
                w.qpos()[a] = afrl_sim::model::DEFAULT_POSE[i];
            }
        }
        for _ in 0..250 {
            let v = afrl_sim::mj::view(&d);
            let tau: Vec<f64> = (0..afrl_sim::model::NUM_DOF)
                .map(|i| afrl_sim::model::pd_torque(i, afrl_sim::model::KP[i], afrl_sim::model::KD[i], afrl_sim::model::DEFAULT_POSE[i], v.qpos()[qadr[i]], v.qvel()[vadr[i]]))
                .collect();
            afrl_sim::mj::view_mut(&mut d).ctrl().copy_from_slice(&tau);
            afrl_sim::mj::step(&mut d);
        }
        let z = afrl_sim::mj::view(&d).qpos()[2];
        assert!(z > top + 0.7, "the pelvis is at {z} m, the landing at {top} m: the robot went through the boxes");
    }
}
