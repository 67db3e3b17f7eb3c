use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct BenchEnvArgs {
    /// Number of robots.
    #[arg(long, default_value_t = 1024)]
    robots: usize,
    /// Worker threads (0 = all logical CPUs).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Policy steps to time (each loop).
    #[arg(long, default_value_t = 100)]
    steps: usize,
    /// Physics time step (s).
    #[arg(long)]
    sim_dt: Option<f64>,
    /// Physics steps per policy step.
    #[arg(long)]
    decimation: Option<usize>,
    /// Env config file (TOML); defaults to the built-in G1 training config.
    #[arg(long)]
    config: Option<PathBuf>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Also time the env on this terrain spec, next to flat ground.
    #[arg(long)]
    terrain: Option<String>,
    /// Also time the bare loop on MuJoCo's batch API (mjb_apply), and on rayon over data of one shared model.
    #[arg(long)]
    batch_api: bool,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

pub fn run(a: BenchEnvArgs) -> Result<()> {
    let mut cfg = crate::config_file::env_config(a.config.as_deref())?;
    cfg.threads = a.threads;
    if let Some(dt) = a.sim_dt {
        cfg.sim.dt = dt;
    }
    if let Some(d) = a.decimation {
        cfg.sim.decimation = d;
    }
    cfg.validate()?;
    let terrain = match &a.terrain {
        Some(spec) => {
            let mut tc = cfg.clone();
            tc.terrain.spec = spec.clone();
            tc.validate()?;
            Some(afrl_sim::bench::bench_env_only(tc, a.robots, a.steps, a.seed)?)
        }
        None => None,
    };
    let r = afrl_sim::bench::bench_env(cfg, a.robots, a.steps, a.seed, a.batch_api)?;
    if a.json {
        let mut v = serde_json::to_value(&r)?;
        if let (Some(spec), Some(t)) = (&a.terrain, terrain) {
            v["terrain"] = spec.clone().into();
            v["terrain_env_transitions_per_s"] = t.into();
            v["terrain_over_flat"] = (t / r.env_transitions_per_s).into();
        }
        println!("{v}");
    } else {
        if let (Some(spec), Some(t)) = (&a.terrain, terrain) {
            println!("on {spec}: env {t:.0} transitions/s ({:.2} x flat)", t / r.env_transitions_per_s);
        }
        println!(
            "{} robots, {} threads, dt {} x {}: env {:.0} transitions/s, bare MuJoCo {:.0} transitions/s ({:.0} physics steps/s), ratio {:.3}",
            r.robots, r.threads, r.sim_dt, r.decimation, r.env_transitions_per_s, r.raw_physics_transitions_per_s, r.raw_physics_steps_per_s, r.ratio
        );
        if let Some(b) = r.mjb_apply_transitions_per_s {
            println!("bare loop on MuJoCo's batch API (mjb_apply): {b:.0} transitions/s");
        }
        if let Some(b) = r.shared_model_transitions_per_s {
            println!("bare loop on rayon over data of one shared model: {b:.0} transitions/s");
        }
    }
    Ok(())
}
