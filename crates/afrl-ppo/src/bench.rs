//! `afrl bench learner`: one full PPO update (LSTM actor and critic, default config) on random
//! data of the caller's sizes, and the policy inference of one rollout.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rand_pcg::Pcg64;
use serde::Serialize;

use crate::config::{MatmulPrecision, PpoConfig, Symmetry};
use crate::mirror::MirrorMaps;
use crate::inference::{net_step, Memory};
use crate::linalg::join_halves;
use crate::params::{Dims, ModelSpec, NetSpec};
use crate::ppo::update;
use crate::runner::Learner;
use crate::PpoError;

#[derive(Clone, Debug, Serialize)]
pub struct BenchResult {
    pub robots: usize,
    pub steps: usize,
    pub threads: usize,
    /// How the update used the mirror maps (`ppo.symmetry`).
    pub symmetry: Symmetry,
    /// Mean episode length of the random rollout, in steps (a robot's episode ends with
    /// probability 1 / this at every step).
    pub episode_steps: f64,
    /// The update ran on rsl_rl's padded segments (`Storage::padded_batch`) instead of whole
    /// rollouts with resets.
    pub padded: bool,
    /// `ppo.mirror_critic` of the update.
    pub mirror_critic: bool,
    /// `ppo.backward_precision` of the update, and whether its bf16 products ran on AMX tiles.
    pub backward_precision: MatmulPrecision,
    pub amx: bool,
    /// Recurrent sequences in one epoch's mini-batches (robots, or robots plus their episode
    /// starts inside the rollout when padded; twice that with the twins).
    pub sequences_per_epoch: usize,
    /// Wall time of one `update` (5 epochs × 4 mini-batches by default), in steady state.
    pub update_seconds: f64,
    /// The same for the process's first update (buffers not yet allocated).
    pub first_update_seconds: f64,
    /// CPU time (all threads, user + system) of the steady-state update, where the OS reports
    /// it (Linux). On a machine shared with other work this stays near the uncontended figure
    /// (times the thread count) while wall time does not.
    pub update_cpu_seconds: Option<f64>,
    /// Wall time of the actor and critic forward passes (plus action sampling) for `steps`
    /// steps of `robots` robots, i.e. the policy's share of one rollout.
    pub inference_seconds_per_iteration: f64,
    /// Arithmetic of the update's matrix products (`update_multiply_adds`), in GFLOP (2 per
    /// multiply-add): a floor of its work, since the gates, the loss and Adam are left out.
    pub update_gflop: f64,
    /// `update_gflop / update_seconds`.
    pub update_gflops: f64,
    /// f32 GEMM rate of this machine with the update's own kernel on 1024 × 1024 × 1024
    /// products, in the same pool and run (`gemm_peak_gflops`).
    pub gemm_peak_gflops: f64,
    /// `update_gflop / gemm_peak_gflops`: the update's time if every one of its products ran
    /// at the large-GEMM rate, the least f32 time this machine gives it.
    pub update_seconds_at_gemm_peak: f64,
}

/// Multiply-adds of one sample's forward and backward through one net's matrix products: the
/// LSTM's input and recurrent products and the linear layers, each counted as the update needs
/// it. The observations get no gradient, so the first product's backward is its weight gradient
/// alone; every later one also passes the gradient down (the recurrent product passes it back a
/// step).
pub fn net_multiply_adds(net: &NetSpec) -> (u64, u64) {
    let (mut forward, mut backward) = (0u64, 0u64);
    let mut input_gets_gradient = false;
    if let Some(l) = &net.lstm {
        let (i, h) = (l.input as u64, l.hidden as u64);
        forward += 4 * h * (i + h);
        backward += 4 * h * i + 2 * (4 * h * h);
        input_gets_gradient = true;
    }
    for layer in &net.layers {
        let weights = (layer.input * layer.output) as u64;
        forward += weights;
        backward += if input_gets_gradient { 2 * weights } else { weights };
        input_gets_gradient = true;
    }
    (forward, backward)
}

/// Multiply-adds of one whole update's matrix products: every epoch runs the actor and the
/// critic forward and backward over every sample of the batch (`samples`, the twins included;
/// the critic over the collected half with `mirror_critic = false`), and the mirror loss runs
/// the actor once more on the mirrored observations.
pub fn update_multiply_adds(spec: &ModelSpec, cfg: &PpoConfig, samples: usize) -> u64 {
    let (af, ab) = net_multiply_adds(&spec.actor);
    let (cf, cb) = net_multiply_adds(&spec.critic);
    let actor_passes = if cfg.symmetry == Symmetry::MirrorLoss { 2 } else { 1 };
    let epochs = cfg.num_learning_epochs as u64;
    let critic_samples = if cfg.symmetry == Symmetry::Augment && !cfg.mirror_critic { samples / 2 } else { samples } as u64;
    epochs * (samples as u64 * actor_passes * (af + ab) + critic_samples * (cf + cb))
}

/// Best f32 rate, in GFLOP/s, of the update's GEMM kernel (`linalg::matmul`) on 1024 × 1024 ×
/// 1024 products in the current rayon pool, over three timings of at least 0.3 s each.
pub fn gemm_peak_gflops() -> f64 {
    let n = 1024;
    let mut rng = Pcg64::seed_from_u64(11);
    let a: Vec<f32> = (0..n * n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let b: Vec<f32> = (0..n * n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut c = vec![0.0f32; n * n];
    crate::linalg::matmul(&mut c, &a, &b, n, n, n, false, false, false);
    let mut best = 0.0f64;
    for _ in 0..3 {
        let t = Instant::now();
        let mut reps = 0u32;
        while reps == 0 || t.elapsed().as_secs_f64() < 0.3 {
            crate::linalg::matmul(&mut c, &a, &b, n, n, n, false, false, false);
            reps += 1;
        }
        best = best.max(2.0 * (n * n * n) as f64 * reps as f64 / t.elapsed().as_secs_f64() / 1e9);
    }
    assert!(c.iter().all(|x| x.is_finite()));
    best
}

/// What the benchmark's rollout looks like and how the update takes it, beyond its sizes.
#[derive(Clone, Debug)]
pub struct BenchOptions {
    /// `ppo.symmetry` on (`Some`): its maps and what the update does with them.
    pub symmetry: Option<(Symmetry, MirrorMaps)>,
    /// Mean episode length in steps: about 500 for a G1 that walks, a few dozen early in training.
    pub episode_steps: f64,
    /// Mini-batches as rsl_rl's padded segments instead of whole rollouts.
    pub padded: bool,
    /// `ppo.backward_precision` of the update.
    pub backward_precision: MatmulPrecision,
    /// `ppo.mirror_critic`: the critic also learns on the twins (with `Symmetry::Augment`).
    pub mirror_critic: bool,
}

impl Default for BenchOptions {
    fn default() -> Self {
        Self { symmetry: None, episode_steps: 500.0, padded: false, backward_precision: MatmulPrecision::F32, mirror_critic: true }
    }
}

/// Runs the benchmark with the default config in the current rayon pool.
pub fn bench_learner(dims: Dims, num_envs: usize, steps: usize) -> Result<BenchResult, PpoError> {
    bench_learner_with(dims, num_envs, steps, BenchOptions::default())
}

/// The same with the given options.
pub fn bench_learner_with(dims: Dims, num_envs: usize, steps: usize, opts: BenchOptions) -> Result<BenchResult, PpoError> {
    if !(opts.episode_steps >= 1.0) {
        return Err(PpoError::Env(format!("episode length (--episode-steps) must be at least 1 step, got {}", opts.episode_steps)));
    }
    let symmetry = opts.symmetry;
    let sym = symmetry.as_ref().map_or(Symmetry::None, |(s, _)| *s);
    let cfg = PpoConfig { num_steps_per_env: steps, symmetry: sym, backward_precision: opts.backward_precision, mirror_critic: opts.mirror_critic, ..PpoConfig::default() };
    let mut l = Learner::new(cfg, dims, num_envs)?;
    let mut rng = Pcg64::seed_from_u64(7);
    let (spec, p) = (&l.spec, &l.params);
    let d = spec.dims;

    // Inference: the same calls the rollout makes.
    let mut mem_a = Memory::zeros(num_envs, spec.actor.hidden());
    let mut mem_c = Memory::zeros(num_envs, spec.critic.hidden());
    let obs: Vec<f32> = (0..num_envs * d.num_obs).map(|_| rng.sample(StandardNormal)).collect();
    let cobs: Vec<f32> = (0..num_envs * d.num_critic_obs).map(|_| rng.sample(StandardNormal)).collect();
    let t0 = Instant::now();
    let mut sink = 0.0f32;
    for _ in 0..steps {
        let (mu, v) = join_halves(|| net_step(spec, p, &spec.actor, &obs, num_envs, Some(&mut mem_a)), || net_step(spec, p, &spec.critic, &cobs, num_envs, Some(&mut mem_c)));
        for m in &mu {
            let z: f32 = rng.sample(StandardNormal);
            sink += m + 0.8 * z;
        }
        sink += v[0];
    }
    let inference_seconds_per_iteration = t0.elapsed().as_secs_f64();
    assert!(sink.is_finite());

    // Random rollout with episode ends at the given mean length.
    let s = &mut l.storage;
    for x in s.obs.iter_mut().chain(s.critic_obs.iter_mut()).chain(s.actions.iter_mut()).chain(s.mu.iter_mut()) {
        *x = rng.sample(StandardNormal);
    }
    for i in 0..steps * num_envs {
        s.rewards[i] = rng.random_range(0.0..0.1);
        s.values[i] = rng.random_range(0.0..1.0);
        s.log_prob[i] = rng.random_range(-12.0..-8.0);
        s.dones[i] = rng.random_bool(1.0 / opts.episode_steps);
    }
    s.sigma.fill(0.8);
    s.padded_segments = opts.padded;
    s.mem_a0 = Some(Memory { hidden: mem_a.hidden, h: mem_a.h.clone(), c: mem_a.c.clone() });
    s.mem_c0 = Some(Memory { hidden: mem_c.hidden, h: mem_c.h.clone(), c: mem_c.c.clone() });
    let last: Vec<f32> = (0..num_envs).map(|_| rng.random_range(0.0..1.0)).collect();
    s.compute_returns(&last, l.cfg.gamma, l.cfg.lam);
    // What the runner does before its update (the twins' construction is part of the cost).
    let augmented;
    let batch = match &symmetry {
        Some((Symmetry::Augment, maps)) => {
            augmented = Some(l.storage.with_mirror(maps));
            augmented.as_ref().unwrap()
        }
        Some((Symmetry::MirrorLoss, maps)) => {
            l.storage.mirror_loss = Some(maps.clone());
            &l.storage
        }
        _ => &l.storage,
    };

    let sequences_per_epoch = batch.epoch_batches(true, l.cfg.num_mini_batches, &mut rng).iter().map(|b| b.n_seq).sum();
    // The first update of a process also pays for faulting in its activation buffers, which
    // later iterations reuse; training runs thousands, so the second one is the figure.
    let mut times = [0.0f64; 2];
    let mut cpu = None;
    for t in &mut times {
        let c0 = process_cpu_seconds();
        let t1 = Instant::now();
        update(&l.spec, &mut l.params, &mut l.adam, &mut l.learning_rate, batch, &l.cfg, &l.device, l.lstm_impl, &mut rng)?;
        *t = t1.elapsed().as_secs_f64();
        cpu = c0.zip(process_cpu_seconds()).map(|(a, b)| b - a);
    }
    let samples = batch.obs.len() / d.num_obs;
    let update_gflop = 2.0 * update_multiply_adds(&l.spec, &l.cfg, samples) as f64 / 1e9;
    let gemm_peak_gflops = gemm_peak_gflops();
    Ok(BenchResult {
        robots: num_envs,
        steps,
        threads: rayon::current_num_threads(),
        symmetry: sym,
        episode_steps: opts.episode_steps,
        padded: opts.padded,
        mirror_critic: opts.mirror_critic,
        backward_precision: opts.backward_precision,
        amx: opts.backward_precision == MatmulPrecision::Bf16 && crate::bf16::amx_available(),
        sequences_per_epoch,
        update_seconds: times[1],
        first_update_seconds: times[0],
        update_cpu_seconds: cpu,
        inference_seconds_per_iteration,
        update_gflop,
        update_gflops: update_gflop / times[1],
        gemm_peak_gflops,
        update_seconds_at_gemm_peak: update_gflop / gemm_peak_gflops,
    })
}

/// utime + stime of this process from /proc/self/stat (clock ticks of 1/100 s on Linux).
fn process_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // fields after the parenthesised command name; utime and stime are fields 14 and 15
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = f.get(11)?.parse().ok()?;
    let stime: f64 = f.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Dims;
    use crate::PolicyConfig;

    #[test]
    fn the_g1_update_counts_each_product_once() {
        let dims = Dims { num_obs: 47, num_critic_obs: 50, num_actions: 12 };
        let spec = ModelSpec::new(dims, &PolicyConfig::default()).unwrap();
        // LSTM(47 -> 64), Linear(64, 32), Linear(32, 12): forward 4*64*111 + 2048 + 384;
        // backward 4*64*47 + 2*4*64*64 + 2*2048 + 2*384.
        assert_eq!(net_multiply_adds(&spec.actor), (30_848, 49_664));
        assert_eq!(net_multiply_adds(&spec.critic), (31_264, 49_728));
        let cfg = PpoConfig::default();
        assert_eq!(update_multiply_adds(&spec, &cfg, 10), 5 * 10 * (30_848 + 49_664 + 31_264 + 49_728));
        let mirror = PpoConfig { symmetry: Symmetry::MirrorLoss, ..PpoConfig::default() };
        assert_eq!(update_multiply_adds(&spec, &mirror, 10), 5 * 10 * (2 * (30_848 + 49_664) + 31_264 + 49_728));
        let actor_twins = PpoConfig { symmetry: Symmetry::Augment, mirror_critic: false, ..PpoConfig::default() };
        assert_eq!(update_multiply_adds(&spec, &actor_twins, 20), 5 * (20 * (30_848 + 49_664) + 10 * (31_264 + 49_728)));
    }
}
