//! `afrl export`: an afrl checkpoint (or exported actor) in the formats deployment stacks load:
//! rsl_rl / unitree_rl_gym safetensors (`memory.*` LSTM with gate order i, f, g, o, `actor.*`),
//! or ONNX with the recurrent state as explicit inputs and outputs. An ONNX export is checked
//! before it is reported written: an independent runtime (tract) runs it next to afrl's own
//! inference over a real rollout in afrl's env, with the state carried, and the largest action
//! difference is printed.

use crate::deploy_policy::OnnxPolicy;
use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use std::path::PathBuf;

#[derive(Clone, Copy, ValueEnum)]
pub enum Format {
    /// safetensors with PyTorch's tensor names, as rsl_rl's ActorCriticRecurrent stores them.
    RslRlSafetensors,
    /// ONNX (opset 17): obs [batch, n], h_in, c_in [1, batch, H] -> actions, h_out, c_out.
    Onnx,
}

#[derive(Args)]
pub struct ExportArgs {
    /// afrl training checkpoint or actor file.
    #[arg(long)]
    policy: PathBuf,
    #[arg(long, value_enum, default_value = "rsl-rl-safetensors")]
    format: Format,
    #[arg(long)]
    out: PathBuf,
    /// ONNX only: policy steps of the rollout that checks the file in tract (0: no check).
    #[arg(long, default_value_t = 1000)]
    check_steps: usize,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

#[derive(serde::Serialize)]
struct ExportReport {
    out: String,
    format: &'static str,
    num_obs: usize,
    num_actions: usize,
    lstm_hidden: usize,
    /// ONNX: policy steps compared in tract, and the largest |action difference| seen.
    check_steps: usize,
    max_abs_action_diff: Option<f64>,
}

pub fn run(a: ExportArgs) -> Result<()> {
    let actor = afrl_policy::Actor::load(&a.policy)?;
    if a.out == a.policy {
        bail!("--out must differ from --policy");
    }
    let (bytes, format) = match a.format {
        Format::RslRlSafetensors => (actor.to_safetensors(), "rsl-rl-safetensors"),
        Format::Onnx => (afrl_policy::onnx::to_onnx(&actor, &metadata(&actor)), "onnx"),
    };
    let mut diff = None;
    if matches!(a.format, Format::Onnx) && a.check_steps > 0 {
        // Check from a temporary file, so a file that fails the check never appears at --out.
        let tmp = a.out.with_extension("check.onnx");
        std::fs::write(&tmp, &bytes).with_context(|| format!("writing {}", tmp.display()))?;
        let result = check_onnx(&actor, &tmp, a.check_steps);
        let _ = std::fs::remove_file(&tmp);
        let d = result?;
        if !(d <= 1e-5) {
            bail!("the ONNX file disagrees with afrl's inference by {d:e} (> 1e-5) in tract; not written");
        }
        diff = Some(d);
    }
    afrl_ppo::checkpoint::write_atomic(&a.out, &bytes).with_context(|| format!("writing {}", a.out.display()))?;
    let r = ExportReport {
        out: a.out.display().to_string(),
        format,
        num_obs: actor.num_obs(),
        num_actions: actor.num_actions(),
        lstm_hidden: actor.hidden_size(),
        check_steps: if diff.is_some() { a.check_steps } else { 0 },
        max_abs_action_diff: diff,
    };
    if a.json {
        println!("{}", serde_json::to_string(&r)?);
    } else {
        println!(
            "wrote {}: {} observations -> {} actions{}{}",
            r.out,
            r.num_obs,
            r.num_actions,
            if r.lstm_hidden > 0 { format!(", LSTM {}", r.lstm_hidden) } else { String::new() },
            diff.map_or(String::new(), |d| format!("; tract agrees with afrl over {} rollout steps (max |action diff| {d:.2e})", a.check_steps))
        );
    }
    Ok(())
}

/// What a deployer needs besides the weights, as ONNX metadata_props.
fn metadata(actor: &afrl_policy::Actor) -> afrl_policy::onnx::Metadata {
    let scan = actor.num_obs().saturating_sub(afrl_sim::NUM_OBS);
    let c = afrl_sim::EnvConfig::default();
    let list = |v: &[f64]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(",");
    vec![
        ("inputs".into(), if actor.memory.is_some() { "obs [batch, num_obs]; h_in, c_in [1, batch, hidden] (zeros at episode start)".into() } else { "obs [batch, num_obs]".into() }),
        ("outputs".into(), if actor.memory.is_some() { "actions [batch, 12]; h_out, c_out [1, batch, hidden] (feed back as h_in, c_in)".into() } else { "actions [batch, 12]".into() }),
        ("num_obs".into(), actor.num_obs().to_string()),
        ("num_actions".into(), actor.num_actions().to_string()),
        ("hidden_size".into(), actor.hidden_size().to_string()),
        ("observation_layout".into(), afrl_sim::obs::describe_actor(scan)),
        ("joint_order".into(), afrl_sim::model::JOINT_NAMES.join(",")),
        ("default_joint_angles".into(), list(&afrl_sim::model::DEFAULT_POSE)),
        ("action".into(), format!("joint target = default_joint_angles + {} x action; PD torque kp (target - q) - kd qdot", c.control.action_scale)),
        ("policy_dt".into(), c.sim.policy_dt().to_string()),
    ]
}

/// Largest |action difference| between tract running `onnx` and afrl-policy running `actor`,
/// over `steps` policy steps of one nominal robot walking at 0.5 m/s in afrl's env (afrl's
/// actions drive; both see the same observations; both states reset with the episode).
fn check_onnx(actor: &afrl_policy::Actor, onnx: &std::path::Path, steps: usize) -> Result<f64> {
    let mut onnx_policy = OnnxPolicy::load(onnx)?;
    let mut cfg = crate::play::evaluation_config(&afrl_sim::EnvConfig::default(), Default::default(), None, [0.5, 0.0, 0.0], steps as f64 * 0.02, None, None, 1)?;
    crate::play::fit_height_scan(&mut cfg, actor);
    crate::play::check_actor(&cfg, actor, "the exported actor")?;
    let mut env = afrl_sim::VecEnv::new(cfg, 1, 0)?;
    env.set_fixed_command(Some([0.5, 0.0, 0.0]));
    let mut native = afrl_policy::BatchPolicy::new(actor.clone(), 1);
    let (mut a, mut b) = (vec![0.0f32; actor.num_actions()], vec![0.0f32; actor.num_actions()]);
    let mut worst = 0.0f64;
    for _ in 0..steps {
        let obs = env.obs().to_vec();
        native.act(&obs, &mut a)?;
        onnx_policy.act(&obs, &mut b)?;
        for (x, y) in a.iter().zip(&b) {
            let d = (x - y).abs() as f64;
            worst = if d.is_nan() || worst.is_nan() { f64::NAN } else { worst.max(d) };
        }
        env.step(&a)?;
        if env.dones()[0] {
            native.reset(env.dones());
            onnx_policy.reset()?;
        }
    }
    Ok(worst)
}
