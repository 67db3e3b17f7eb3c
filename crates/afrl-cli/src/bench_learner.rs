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
    /// Mean episode length of the random rollout, in steps: about 500 for a G1 that walks, a few
    /// dozen in the first hundred iterations of training.
    #[arg(long, default_value_t = 500.0)]
    episode_steps: f64,
    /// Run the update on rsl_rl's padded segments (the rollouts split at episode ends) instead
    /// of whole rollouts with resets, as afrl did before session 15.
    #[arg(long)]
    padded: bool,
    /// Arithmetic of the update's backward products (`ppo.backward_precision`): f32, bf16 inputs
    /// with f32 sums (on AMX tiles where the CPU has them).
    #[arg(long, default_value = "f32", value_parser = ["f32", "bf16"])]
    backward_precision: String,
    /// With `--symmetry augment`: the critic learns on the collected transitions only
    /// (`ppo.mirror_critic = false`).
    #[arg(long)]
    no_mirror_critic: bool,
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
    let backward_precision = match a.backward_precision.as_str() {
        "bf16" => afrl_ppo::MatmulPrecision::Bf16,
        _ => afrl_ppo::MatmulPrecision::F32,
    };
    let opts = afrl_ppo::BenchOptions { symmetry, episode_steps: a.episode_steps, padded: a.padded, backward_precision, mirror_critic: !a.no_mirror_critic };
    let r = pool.install(|| afrl_ppo::bench::bench_learner_with(dims, a.robots, a.steps, opts))?;
    if a.json {
        println!("{}", serde_json::to_string(&r)?);
    } else {
        println!(
            "{} robots x {} steps, {} threads, symmetry {:?}, {:?} backward products{}, episodes of ~{} steps, {} ({} sequences per epoch): PPO update {:.3} s (first {:.3} s), policy inference {:.3} s per iteration",
            r.robots, r.steps, r.threads, r.symmetry, r.backward_precision, if r.amx { " on AMX" } else { "" }, r.episode_steps, if r.padded { "padded segments" } else { "whole rollouts" }, r.sequences_per_epoch,
            r.update_seconds, r.first_update_seconds, r.inference_seconds_per_iteration
        );
        println!(
            "the update's matrix products: {:.1} GFLOP, {:.0} GFLOP/s; this machine's f32 GEMM (1024^3, same threads): {:.0} GFLOP/s, at which the products alone would take {:.3} s",
            r.update_gflop, r.update_gflops, r.gemm_peak_gflops, r.update_seconds_at_gemm_peak
        );
    }
    Ok(())
}
