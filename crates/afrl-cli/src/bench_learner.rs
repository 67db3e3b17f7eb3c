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
    /// Symmetry in the update: none, augment (mirrored twins, twice the batch) or mirror-loss
    /// (one more actor pass), with the G1's mirror maps.
    #[arg(long, default_value = "none", value_parser = ["none", "augment", "mirror-loss"])]
    symmetry: String,
    #[arg(long)]
    json: bool,
}

pub fn run(a: BenchLearnerArgs) -> Result<()> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(a.threads).build()?;
    let sym = match a.symmetry.as_str() {
        "augment" => Some(afrl_ppo::Symmetry::Augment),
        "mirror-loss" => Some(afrl_ppo::Symmetry::MirrorLoss),
        _ => None,
    };
    // The default G1 observation (no height scan), as the benchmark's sizes are.
    let symmetry = sym.map(|s| (s, crate::g1_task::mirror_maps(&afrl_sim::EnvConfig::default())));
    let dims = afrl_ppo::params::Dims { num_obs: afrl_sim::NUM_OBS, num_critic_obs: afrl_sim::NUM_CRITIC_OBS, num_actions: afrl_sim::NUM_ACTIONS };
    let r = pool.install(|| afrl_ppo::bench::bench_learner_with(dims, a.robots, a.steps, symmetry))?;
    if a.json {
        println!("{}", serde_json::to_string(&r)?);
    } else {
        println!(
            "{} robots x {} steps, {} threads, symmetry {:?}: PPO update {:.3} s (first {:.3} s), policy inference {:.3} s per iteration",
            r.robots, r.steps, r.threads, r.symmetry, r.update_seconds, r.first_update_seconds, r.inference_seconds_per_iteration
        );
    }
    Ok(())
}
