//! `afrl render`: pictures of a policy's rollout with MuJoCo's renderer, offscreen on a CPU
//! machine (EGL + Mesa): an animated GIF of the whole rollout, or one PNG frame.

use crate::play::{parse_cmd, prepare, Conditions};
use afrl_sim::render::{Renderer, View};
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct RenderArgs {
    /// Actor as safetensors (rsl_rl names) or an afrl checkpoint.
    #[arg(long)]
    policy: PathBuf,
    /// Terrain spec (plane, flat, stairs:0.15, stairs-down:0.1, slope:0.3, ...).
    #[arg(long, default_value = "plane")]
    terrain: String,
    /// Command vx,vy,wz (m/s, m/s, rad/s).
    #[arg(long, default_value = "0.5,0,0", allow_hyphen_values = true)]
    cmd: String,
    /// Seconds of rollout (GIF: all of it; PNG: the frame at the end, or at --at).
    #[arg(long, default_value_t = 6.0)]
    seconds: f64,
    /// PNG only: time of the frame (s).
    #[arg(long)]
    at: Option<f64>,
    /// Output file: .gif (animation) or .png (one frame).
    #[arg(long)]
    out: PathBuf,
    #[arg(long, default_value_t = 480)]
    width: usize,
    #[arg(long, default_value_t = 360)]
    height: usize,
    /// GIF frames per second (at most the policy rate, 50).
    #[arg(long, default_value_t = 25)]
    fps: usize,
    /// Camera distance (m), azimuth and elevation (degrees), following the robot's base.
    #[arg(long, default_value = "3.2,135,-20", allow_hyphen_values = true)]
    view: String,
    /// Env config (TOML) whose robot and terrain settings to use.
    #[arg(long)]
    config: Option<PathBuf>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

enum Output {
    Gif,
    Png,
}

pub fn run(a: RenderArgs) -> Result<()> {
    let kind = match a.out.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref() {
        Some("gif") => Output::Gif,
        Some("png") => Output::Png,
        _ => bail!("--out must end in .gif or .png, got {}", a.out.display()),
    };
    let cmd = parse_cmd(&a.cmd)?;
    let v: Vec<f64> = a.view.split(',').map(|s| s.trim().parse::<f64>()).collect::<Result<_, _>>().map_err(|_| anyhow::anyhow!("--view takes DISTANCE,AZIMUTH,ELEVATION, got `{}`", a.view))?;
    if v.len() != 3 || !(v[0] > 0.0) {
        bail!("--view takes DISTANCE,AZIMUTH,ELEVATION with a positive distance, got `{}`", a.view);
    }
    let view = View { distance: v[0], azimuth: v[1], elevation: v[2] };
    if a.fps == 0 || a.fps > 50 {
        bail!("--fps must be in 1..=50, got {}", a.fps);
    }
    let (cfg, actor) = prepare(a.config.as_deref(), &a.policy, Conditions::default(), Some(&a.terrain), cmd, a.seconds, 1, None, None, 1)?;
    let policy_dt = cfg.sim.policy_dt();
    let mut env = afrl_sim::VecEnv::new(cfg, 1, a.seed)?;
    env.set_fixed_command(Some(cmd));
    let mut policy = afrl_policy::BatchPolicy::new(actor, 1);
    let mut renderer = Renderer::new(env.robot_data(0).model(), a.width, a.height)?;
    let steps = (a.seconds / policy_dt).round() as usize;
    let every = ((1.0 / a.fps as f64) / policy_dt).round().max(1.0) as usize;
    let png_step = a.at.map_or(steps, |t| ((t / policy_dt).round() as usize).min(steps));
    let mut actions = vec![0.0f32; afrl_sim::NUM_ACTIONS];
    let file = std::fs::File::create(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let (w, h) = (a.width as u16, a.height as u16);
    let mut gif = match kind {
        Output::Gif => {
            let mut e = gif::Encoder::new(std::io::BufWriter::new(&file), w, h, &[])?;
            e.set_repeat(gif::Repeat::Infinite)?;
            Some(e)
        }
        Output::Png => None,
    };
    let mut frames = 0usize;
    let mut fell_at = None;
    for step in 0..=steps {
        let pos = env.base_state(0).pos;
        let lookat = [pos[0], pos[1], pos[2] - 0.3];
        if let Some(e) = gif.as_mut() {
            if step % every == 0 {
                let rgb = renderer.render(env.robot_data(0), lookat, view);
                let mut frame = gif::Frame::from_rgb_speed(w, h, rgb, 10);
                frame.delay = (100.0 * every as f64 * policy_dt).round() as u16;
                e.write_frame(&frame)?;
                frames += 1;
            }
        } else if step == png_step {
            let rgb = renderer.render(env.robot_data(0), lookat, view).to_vec();
            let mut enc = png::Encoder::new(std::io::BufWriter::new(&file), a.width as u32, a.height as u32);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            enc.write_header()?.write_image_data(&rgb)?;
            frames = 1;
            break;
        }
        if step == steps {
            break;
        }
        policy.act(env.obs(), &mut actions)?;
        env.step(&actions)?;
        if fell_at.is_none() && (env.fell()[0] || env.dones()[0]) {
            fell_at = Some((step + 1) as f64 * policy_dt);
        }
        policy.reset(env.dones());
    }
    drop(gif);
    println!(
        "wrote {}: {frames} frame(s) of {}x{} on {}{}",
        a.out.display(),
        a.width,
        a.height,
        a.terrain,
        fell_at.map_or(String::new(), |t| format!(" (episode ended at {t:.2} s; the robot was reset)"))
    );
    Ok(())
}
