//! `afrl play`: run a policy deterministically on the nominal robot and measure it with the
//! paper's evaluation criterion (section 4.2) plus how far the robot actually moved.

use anyhow::{bail, Context, Result};
use clap::Args;
use std::io::Write;
use std::path::PathBuf;

#[derive(Args)]
pub struct PlayArgs {
    /// Actor as safetensors: rsl_rl/unitree_rl_gym tensor names, or an afrl checkpoint.
    #[arg(long)]
    policy: PathBuf,
    /// Command vx,vy,wz (m/s, m/s, rad/s).
    #[arg(long, default_value = "0.5,0,0", allow_hyphen_values = true)]
    cmd: String,
    /// Seconds to run.
    #[arg(long, default_value_t = 20.0)]
    seconds: f64,
    #[arg(long, default_value_t = 100)]
    robots: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Physics time step (s); Unitree's MuJoCo deploy uses 0.002 with --decimation 10.
    #[arg(long)]
    sim_dt: Option<f64>,
    #[arg(long)]
    decimation: Option<usize>,
    /// Env config (TOML) to start from; `play` still uses the nominal robot unless asked.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Keep the config's domain randomization (friction, added mass, pushes).
    #[arg(long)]
    randomize: bool,
    /// Keep the config's observation noise.
    #[arg(long)]
    noise: bool,
    /// Keep the config's reset noise (joint scaling, base velocity).
    #[arg(long)]
    reset_noise: bool,
    /// Terrain spec (flat, stairs:0.15, stairs-down:0.10, slope:0.3, ...); default: the config's (a plane).
    #[arg(long)]
    terrain: Option<String>,
    /// Stairs as `heightfield` ramps or as solid `boxes` with vertical risers; default: the
    /// config's (`terrain.stairs`, heightfield).
    #[arg(long, value_parser = parse_stairs)]
    stairs: Option<afrl_sim::ground::StairsGeometry>,
    /// Worker threads (0 = all logical CPUs).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Write every robot's base, feet and contacts at every policy step as CSV (until its fall),
    /// to see where and how a policy fails.
    #[arg(long)]
    trace: Option<PathBuf>,
}

#[derive(Debug, serde::Serialize)]
pub struct PlayReport {
    pub robots: usize,
    pub seconds: f64,
    pub command: [f64; 3],
    pub sim_dt: f64,
    pub decimation: usize,
    /// Robots that never met the fall criterion (base < 0.3 m, |pitch| or |roll| > 0.5 rad).
    pub survival_rate: f64,
    pub falls: usize,
    /// Robots that walked to within 1 m of the terrain's edge, where the env ends their episode
    /// as a time-out; they count as survivors, measured up to that point.
    pub edge_reached: usize,
    /// Flat border (m) around a single evaluation tile, widened so the commanded walk fits.
    pub border_m: f64,
    /// Mean displacement along world x until the end or the first fall (m).
    pub mean_dx_m: f64,
    /// Mean of each robot's displacement along x divided by its time upright (m/s).
    pub mean_vx_mps: f64,
    /// Mean over robots and upright steps of |cmd_xy - v_xy| in the base frame (m/s).
    pub tracking_error_mps: f64,
    pub mean_abs_yaw_rate_error: f64,
    pub terrain: String,
    /// Mean height gained above the spawn point until the end or the first fall (m).
    pub mean_dz_m: f64,
    /// Stairs only: mean_dz_m over the step height (negative going down).
    pub mean_steps_climbed: Option<f64>,
    pub fault_resets: u64,
    /// Each robot's own outcome (for `afrl eval`), not printed by `play`.
    #[serde(skip)]
    pub per_robot: Vec<RobotOutcome>,
}

/// One robot's evaluation: whether it fell or reached the edge, how far it went.
#[derive(Clone, Debug)]
pub struct RobotOutcome {
    pub fell: bool,
    pub edge_reached: bool,
    /// Distance covered in the plane (m).
    pub distance_m: f64,
    pub dz_m: f64,
}

pub fn parse_cmd(s: &str) -> Result<[f64; 3]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().with_context(|| format!("--cmd: `{p}` is not a number")))
        .collect::<Result<_>>()?;
    if v.len() != 3 || !v.iter().all(|x| x.is_finite()) {
        bail!("--cmd takes three finite numbers VX,VY,WZ, got `{s}`");
    }
    Ok([v[0], v[1], v[2]])
}

/// What an evaluation keeps of the training config.
#[derive(Clone, Copy, Debug, Default)]
pub struct Conditions {
    pub randomize: bool,
    pub noise: bool,
    pub reset_noise: bool,
}

/// The env config and actor of an evaluation run (`play`, `eval`): the nominal robot unless
/// `conditions` keep parts of the training config, one episode per robot, the terrain sized to
/// the walk, and a policy whose input size matches the env.
#[allow(clippy::too_many_arguments)]
pub fn prepare(
    config: Option<&std::path::Path>,
    policy: &std::path::Path,
    conditions: Conditions,
    terrain: Option<&str>,
    cmd: [f64; 3],
    seconds: f64,
    robots: usize,
    sim_dt: Option<f64>,
    decimation: Option<usize>,
    threads: usize,
) -> Result<(afrl_sim::EnvConfig, afrl_policy::Actor)> {
    if !(seconds.is_finite() && seconds > 0.0) {
        bail!("--seconds must be > 0, got {seconds}");
    }
    if robots == 0 {
        bail!("--robots must be at least 1");
    }
    let base = crate::config_file::env_config(config)?;
    let mut cfg = evaluation_config(&base, conditions, terrain, cmd, seconds, sim_dt, decimation, threads)?;
    let actor = afrl_policy::Actor::load(policy)?;
    fit_height_scan(&mut cfg, &actor);
    check_actor(&cfg, &actor, &policy.display().to_string())?;
    Ok((cfg, actor))
}

/// The env config of an evaluation derived from a training env config.
#[allow(clippy::too_many_arguments)]
pub fn evaluation_config(
    base: &afrl_sim::EnvConfig,
    conditions: Conditions,
    terrain: Option<&str>,
    cmd: [f64; 3],
    seconds: f64,
    sim_dt: Option<f64>,
    decimation: Option<usize>,
    threads: usize,
) -> Result<afrl_sim::EnvConfig> {
    let mut cfg = base.clone().for_evaluation();
    if conditions.randomize {
        cfg.domain_rand = base.domain_rand.clone();
        // Every evaluated robot draws its own friction and mass, whatever buckets it trained
        // with: the stricter test, and the one the paper's randomized trials describe.
        cfg.domain_rand.buckets = 0;
    }
    if conditions.noise {
        cfg.noise = base.noise.clone();
    }
    if !conditions.reset_noise {
        cfg.init.joint_scale = [1.0, 1.0];
        cfg.init.base_velocity = 0.0;
    }
    if let Some(dt) = sim_dt {
        cfg.sim.dt = dt;
    }
    if let Some(d) = decimation {
        cfg.sim.decimation = d;
    }
    cfg.threads = threads;
    if let Some(t) = terrain {
        cfg.terrain.spec = t.to_string();
    }
    fit_walk_on_terrain(&mut cfg, cmd, seconds);
    // No time-out inside the run: one episode per robot.
    cfg.episode_length_s = cfg.episode_length_s.max(seconds + 1.0);
    cfg.validate()?;
    Ok(cfg)
}

/// An actor with the 47 inputs plus exactly the scan's points is a height-scan policy: give it
/// its scan rather than refusing it for want of a config that says so.
pub fn fit_height_scan(cfg: &mut afrl_sim::EnvConfig, actor: &afrl_policy::Actor) {
    if !cfg.height_scan.actor && actor.num_obs() == afrl_sim::NUM_OBS + cfg.height_scan.num_points() {
        cfg.height_scan.actor = true;
    }
}

/// The actor must map this env's observations to its actions.
pub fn check_actor(cfg: &afrl_sim::EnvConfig, actor: &afrl_policy::Actor, origin: &str) -> Result<()> {
    let scan = if cfg.height_scan.actor { cfg.height_scan.num_points() } else { 0 };
    let want_obs = afrl_sim::NUM_OBS + scan;
    if actor.num_obs() != want_obs || actor.num_actions() != afrl_sim::NUM_ACTIONS {
        bail!(
            "policy {} maps {} observations to {} actions; this env gives {} observations ({} proprioceptive + {} height-scan points, see [env.height_scan] actor) and takes {} actions",
            origin,
            actor.num_obs(),
            actor.num_actions(),
            want_obs,
            afrl_sim::NUM_OBS,
            scan,
            afrl_sim::NUM_ACTIONS
        );
    }
    Ok(())
}

/// `--stairs`: `heightfield` or `boxes`.
pub fn parse_stairs(s: &str) -> Result<afrl_sim::ground::StairsGeometry, String> {
    match s {
        "heightfield" => Ok(afrl_sim::ground::StairsGeometry::Heightfield),
        "boxes" => Ok(afrl_sim::ground::StairsGeometry::Boxes),
        other => Err(format!("`{other}`: stairs are `heightfield` (ramps one sample wide) or `boxes` (solid slabs, vertical risers)")),
    }
}

pub fn run(a: PlayArgs) -> Result<()> {
    let cmd = parse_cmd(&a.cmd)?;
    let conditions = Conditions { randomize: a.randomize, noise: a.noise, reset_noise: a.reset_noise };
    let (mut cfg, actor) = prepare(a.config.as_deref(), &a.policy, conditions, a.terrain.as_deref(), cmd, a.seconds, a.robots, a.sim_dt, a.decimation, a.threads)?;
    if let Some(s) = a.stairs {
        cfg.terrain.stairs = s;
    }
    let report = match &a.trace {
        None => evaluate(cfg, actor, a.robots, a.seconds, cmd, a.seed)?,
        Some(path) => {
            let file = std::fs::File::create(path).with_context(|| format!("creating the trace file {}", path.display()))?;
            let mut out = std::io::BufWriter::new(file);
            let r = evaluate_traced(cfg, actor, a.robots, a.seconds, cmd, a.seed, Some(&mut out as &mut dyn Write))?;
            out.flush().with_context(|| format!("writing {}", path.display()))?;
            r
        }
    };
    if a.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!(
            "{} robots on {}, {:.1} s at cmd ({}, {}, {}), dt {} x {}:\n  survival {:.1}% ({} falls, {} reached the terrain's edge)\n  mean dx {:.2} m, mean vx {:.3} m/s, tracking error {:.3} m/s, mean dz {:.2} m",
            report.robots,
            report.terrain,
            report.seconds,
            cmd[0],
            cmd[1],
            cmd[2],
            report.sim_dt,
            report.decimation,
            100.0 * report.survival_rate,
            report.falls,
            report.edge_reached,
            report.mean_dx_m,
            report.mean_vx_mps,
            report.tracking_error_mps,
            report.mean_dz_m
        );
    }
    Ok(())
}

/// Widens the flat border around a single evaluation tile so that a robot walking at the
/// commanded speed for the whole run stays on the terrain (the border is flat at height 0, the
/// edge height of stairs, slope and flat tiles). A grid keeps its layout; a robot that reaches its edge is reported in `edge_reached`.
pub fn fit_walk_on_terrain(cfg: &mut afrl_sim::EnvConfig, cmd: [f64; 3], seconds: f64) {
    if let Ok(afrl_terrain::TerrainSpec::Single(_)) = cfg.terrain.spec.parse::<afrl_terrain::TerrainSpec>() {
        // The walk, plus the env's 1 m edge margin, plus 1 m of slack; measured from the tile's
        // edge, which is the least any spawn point has in front of it.
        let walk = cmd[0].hypot(cmd[1]) * seconds + 2.0;
        let g = &mut cfg.terrain.generator;
        g.border = g.border.max(walk);
    }
}

/// The step height of a single stairs tile (up, down or straight) with steps, else None.
pub fn stairs_step_height(spec: &str) -> Option<f64> {
    match spec.parse::<afrl_terrain::TerrainSpec>() {
        Ok(afrl_terrain::TerrainSpec::Single(k)) => k.step_height().filter(|&h| h > 0.0),
        _ => None,
    }
}

/// Runs every robot for `seconds` with a fixed command; a robot is out from its first fall.
pub fn evaluate(cfg: afrl_sim::EnvConfig, actor: afrl_policy::Actor, robots: usize, seconds: f64, cmd: [f64; 3], seed: u64) -> Result<PlayReport> {
    evaluate_traced(cfg, actor, robots, seconds, cmd, seed, None)
}

/// Header of `--trace`'s CSV. Feet are the ankle-roll origins (the soles are 4.7 cm lower);
/// `clear` is a foot's height above the ground under it, `fz`/`fx` its contact force (N).
pub const TRACE_HEADER: &str = "robot,t,x,y,z,ground_z,roll,pitch,vx,l_x,l_z,l_clear,l_fz,l_fx,r_x,r_z,r_clear,r_fz,r_fx,ended";

fn trace_row(out: &mut dyn std::io::Write, env: &afrl_sim::VecEnv, i: usize, t: f64, ended: bool) -> std::io::Result<()> {
    let b = env.base_state(i);
    let (roll, pitch) = afrl_sim::math::roll_pitch(b.quat);
    let g = env.ground();
    write!(out, "{i},{t:.3},{:.4},{:.4},{:.4},{:.4},{roll:.4},{pitch:.4},{:.4}", b.pos[0], b.pos[1], b.pos[2], g.height(b.pos[0], b.pos[1]), b.lin_vel[0])?;
    let (feet, forces) = (env.foot_positions(i), env.foot_forces(i));
    for k in 0..2 {
        let [x, y, z] = feet[k];
        write!(out, ",{x:.4},{z:.4},{:.4},{:.1},{:.1}", z - g.height(x, y), forces[k][2], forces[k][0])?;
    }
    writeln!(out, ",{}", ended as u8)
}

/// [`evaluate`], writing [`TRACE_HEADER`]'s rows for each robot until it is out.
#[allow(clippy::too_many_arguments)]
pub fn evaluate_traced(
    cfg: afrl_sim::EnvConfig,
    actor: afrl_policy::Actor,
    robots: usize,
    seconds: f64,
    cmd: [f64; 3],
    seed: u64,
    mut trace: Option<&mut dyn std::io::Write>,
) -> Result<PlayReport> {
    let (sim_dt, decimation) = (cfg.sim.dt, cfg.sim.decimation);
    let policy_dt = cfg.sim.policy_dt();
    if let Some(out) = trace.as_deref_mut() {
        writeln!(out, "{TRACE_HEADER}")?;
    }
    let mut env = afrl_sim::VecEnv::new(cfg, robots, seed)?;
    env.set_fixed_command(Some(cmd));
    let mut policy = afrl_policy::BatchPolicy::new(actor, robots);
    let steps = (seconds / policy_dt).round() as usize;
    let start: Vec<[f64; 3]> = (0..robots).map(|i| env.base_state(i).pos).collect();
    let mut last_pos = start.clone();
    let mut alive = vec![true; robots];
    let mut edge = vec![false; robots];
    let mut alive_steps = vec![0usize; robots];
    let (mut err_sum, mut yaw_err_sum, mut err_n) = (0.0, 0.0, 0usize);
    let mut actions = vec![0.0f32; robots * afrl_sim::NUM_ACTIONS];
    for step in 0..steps {
        policy.act(env.obs(), &mut actions)?;
        env.step(&actions)?;
        policy.reset(env.dones());
        for i in 0..robots {
            if !alive[i] {
                continue;
            }
            // A robot that falls keeps the position it had before the falling step; one that
            // reaches the terrain's edge (a time-out: episodes outlast the run) stops there.
            if env.fell()[i] || env.dones()[i] {
                alive[i] = false;
                edge[i] = !env.fell()[i] && env.time_outs()[i];
                if let Some(out) = trace.as_deref_mut() {
                    trace_row(out, &env, i, (step + 1) as f64 * policy_dt, true)?;
                }
                continue;
            }
            if let Some(out) = trace.as_deref_mut() {
                trace_row(out, &env, i, (step + 1) as f64 * policy_dt, false)?;
            }
            alive_steps[i] += 1;
            let b = env.base_state(i);
            last_pos[i] = b.pos;
            err_sum += ((cmd[0] - b.lin_vel[0]).powi(2) + (cmd[1] - b.lin_vel[1]).powi(2)).sqrt();
            yaw_err_sum += (cmd[2] - b.ang_vel[2]).abs();
            err_n += 1;
        }
    }
    let edge_reached = edge.iter().filter(|e| **e).count();
    let falls = alive.iter().filter(|a| !**a).count() - edge_reached;
    let border_m = env.config().terrain.generator.border;
    let ground_z: Vec<f64> = (0..robots).map(|i| env.robot_origin(i)[2]).collect();
    let dz: Vec<f64> = (0..robots).map(|i| env.ground().height(last_pos[i][0], last_pos[i][1]) - ground_z[i]).collect();
    let terrain = env.config().terrain.spec.clone();
    let step = stairs_step_height(&terrain);
    let dx: Vec<f64> = (0..robots).map(|i| last_pos[i][0] - start[i][0]).collect();
    let per_robot = (0..robots)
        .map(|i| RobotOutcome {
            fell: !alive[i] && !edge[i],
            edge_reached: edge[i],
            distance_m: (last_pos[i][0] - start[i][0]).hypot(last_pos[i][1] - start[i][1]),
            dz_m: dz[i],
        })
        .collect();
    let vx: Vec<f64> = (0..robots).map(|i| if alive_steps[i] > 0 { dx[i] / (alive_steps[i] as f64 * policy_dt) } else { 0.0 }).collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    Ok(PlayReport {
        robots,
        seconds: steps as f64 * policy_dt,
        command: cmd,
        sim_dt,
        decimation,
        survival_rate: (robots - falls) as f64 / robots as f64,
        falls,
        edge_reached,
        border_m,
        mean_dx_m: mean(&dx),
        mean_vx_mps: mean(&vx),
        tracking_error_mps: if err_n > 0 { err_sum / err_n as f64 } else { f64::NAN },
        mean_abs_yaw_rate_error: if err_n > 0 { yaw_err_sum / err_n as f64 } else { f64::NAN },
        fault_resets: env.fault_resets(),
        mean_steps_climbed: step.map(|h| mean(&dz) / h),
        mean_dz_m: mean(&dz),
        terrain,
        per_robot,
    })
}
