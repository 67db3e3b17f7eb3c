use anyhow::Result;
use clap::Args;

#[derive(Args)]
pub struct BenchLearnerArgs {
    #[arg(long, default_value_t = 4096)]
    robots: usize,
    #[arg(long, default_value_t = 24)]
    steps: usize,
    /// Worker threads (0 = all logical CPUs).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    #[arg(long)]
    json: bool,
}

pub fn run(a: BenchLearnerArgs) -> Result<()> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(a.threads).build()?;
    let r = pool.install(|| afrl_ppo::bench_learner(afrl_ppo::params::Dims { num_obs: afrl_sim::NUM_OBS, num_critic_obs: afrl_sim::NUM_CRITIC_OBS, num_actions: afrl_sim::NUM_ACTIONS }, a.robots, a.steps))?;
    if a.json {
        println!("{}", serde_json::to_string(&r)?);
    } else {
        println!(
            "{} robots x {} steps, {} threads: PPO update {:.3} s (first {:.3} s), policy inference {:.3} s per iteration",
            r.robots, r.steps, r.threads, r.update_seconds, r.first_update_seconds, r.inference_seconds_per_iteration
        );
    }
    Ok(())
}
