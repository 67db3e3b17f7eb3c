//! The PPO update: epochs × mini-batches of (KL → adaptive lr → loss → backward → global
//! gradient-norm clip → Adam), in rsl_rl's order.

use burn::tensor::Device;
use rand::Rng;

use crate::config::{Arch, PpoConfig, Schedule};
use crate::graph::{ppo_loss, Graph, LstmImpl};
use crate::params::ModelSpec;
use crate::storage::{MiniBatch, Storage};
use crate::Collective;
use crate::PpoError;

/// Adam with PyTorch's defaults and update rule (β = 0.9, 0.999; ε = 1e-8 added to
/// sqrt(v̂)), over the flat parameter buffer.
#[derive(Clone, Debug, PartialEq)]
pub struct Adam {
    pub step: u64,
    pub exp_avg: Vec<f32>,
    pub exp_avg_sq: Vec<f32>,
}

pub const ADAM_BETAS: (f32, f32) = (0.9, 0.999);
pub const ADAM_EPS: f32 = 1e-8;

impl Adam {
    pub fn new(n: usize) -> Self {
        Self { step: 0, exp_avg: vec![0.0; n], exp_avg_sq: vec![0.0; n] }
    }

    pub fn update(&mut self, params: &mut [f32], grads: &[f32], lr: f32) {
        let (b1, b2) = ADAM_BETAS;
        self.step += 1;
        let bc1 = 1.0 - b1.powi(self.step as i32);
        let bc2_sqrt = (1.0 - b2.powi(self.step as i32)).sqrt();
        let step_size = lr / bc1;
        for i in 0..params.len() {
            let g = grads[i];
            self.exp_avg[i] = b1 * self.exp_avg[i] + (1.0 - b1) * g;
            self.exp_avg_sq[i] = b2 * self.exp_avg_sq[i] + (1.0 - b2) * g * g;
            let denom = self.exp_avg_sq[i].sqrt() / bc2_sqrt + ADAM_EPS;
            params[i] -= step_size * self.exp_avg[i] / denom;
        }
    }
}

/// `torch.nn.utils.clip_grad_norm_` over all parameters together; returns the norm before clipping.
pub fn clip_grad_norm(grads: &mut [f32], max_norm: f32) -> f32 {
    let norm = grads.iter().map(|&g| (g as f64) * (g as f64)).sum::<f64>().sqrt() as f32;
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        grads.iter_mut().for_each(|g| *g *= coef);
    }
    norm
}

/// Mean KL(old ‖ new) of diagonal Gaussians over a mini-batch, exactly as rsl_rl estimates it.
pub fn mean_kl(old_mu: &[f32], old_sigma: &[f32], mu: &[f32], sigma: &[f32]) -> f32 {
    let a = sigma.len();
    let n = mu.len() / a;
    let mut total = 0.0f64;
    for r in 0..n {
        for j in 0..a {
            let (om, os, m, s) = (old_mu[r * a + j], old_sigma[j], mu[r * a + j], sigma[j]);
            // the 1e-5 inside the log is rsl_rl's
            total += ((s / os + 1e-5).ln() + (os * os + (om - m) * (om - m)) / (2.0 * s * s) - 0.5) as f64;
        }
    }
    (total / n.max(1) as f64) as f32
}

/// `mean_kl` over the mini-batch's collected transitions (its mirrored twins left out).
fn collected_kl(mb: &MiniBatch, mu: &[f32], sigma: &[f32]) -> f32 {
    if mb.twin.is_empty() {
        return mean_kl(&mb.old_mu, &mb.old_sigma, mu, sigma);
    }
    let a = sigma.len();
    let keep = |v: &[f32]| -> Vec<f32> { v.chunks_exact(a).zip(&mb.twin).filter(|(_, &t)| !t).flat_map(|(r, _)| r.to_vec()).collect() };
    mean_kl(&keep(&mb.old_mu), &mb.old_sigma, &keep(mu), sigma)
}

/// rsl_rl's adaptive rule.
pub fn adapt_lr(lr: f32, kl: f32, cfg: &PpoConfig) -> f32 {
    if kl > 2.0 * cfg.desired_kl {
        (lr / 1.5).max(cfg.min_lr)
    } else if kl < cfg.desired_kl / 2.0 && kl > 0.0 {
        (lr * 1.5).min(cfg.max_lr)
    } else {
        lr
    }
}

/// Averages over all gradient steps of one update.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct UpdateStats {
    pub value_loss: f32,
    pub surrogate_loss: f32,
    pub entropy: f32,
    pub kl: f32,
    pub grad_norm: f32,
    pub learning_rate: f32,
    pub gradient_steps: usize,
    /// Mean mirror loss (before its coefficient) when `symmetry = "mirror-loss"`.
    pub mirror_loss: Option<f32>,
}

/// One gradient step on one mini-batch; returns (surrogate, value, entropy, kl, grad norm,
/// mirror loss or 0).
/// With several processes the KL that adapts the learning rate and the gradient are their
/// means over the processes (each holds an equal share of the mini-batch), before clipping.
#[allow(clippy::too_many_arguments)]
pub fn train_step(spec: &ModelSpec, params: &mut [f32], adam: &mut Adam, lr: &mut f32, mb: &MiniBatch, cfg: &PpoConfig, device: &Device, lstm_impl: LstmImpl, comm: &dyn Collective) -> Result<[f32; 6], PpoError> {
    let g = Graph::with_lstm(spec, params, device, true, lstm_impl);
    let loss = ppo_loss(&g, spec, mb, cfg);
    let mut kl = [collected_kl(mb, &loss.mu, &loss.sigma)];
    comm.mean_f32(&mut kl);
    let kl = kl[0];
    if cfg.schedule == Schedule::Adaptive {
        *lr = adapt_lr(*lr, kl, cfg);
    }
    let mut grads = g.gradients(spec, &loss.total);
    comm.mean_f32(&mut grads);
    let norm = clip_grad_norm(&mut grads, cfg.max_grad_norm);
    if !(norm.is_finite() && loss.surrogate.is_finite() && loss.value.is_finite()) {
        return Err(PpoError::NonFinite(format!(
            "surrogate {} value loss {} grad norm {norm} (is the std still positive?)",
            loss.surrogate, loss.value
        )));
    }
    adam.update(params, &grads, *lr);
    Ok([loss.surrogate, loss.value, loss.entropy, kl, norm, loss.mirror.unwrap_or(0.0)])
}

/// The whole update on a filled storage (returns already computed).
#[allow(clippy::too_many_arguments)]
pub fn update(spec: &ModelSpec, params: &mut [f32], adam: &mut Adam, lr: &mut f32, storage: &Storage, cfg: &PpoConfig, device: &Device, lstm_impl: LstmImpl, rng: &mut impl Rng) -> Result<UpdateStats, PpoError> {
    update_with(spec, params, adam, lr, storage, cfg, device, lstm_impl, rng, &crate::Solo)
}

/// [`update`] as one of `comm`'s processes; the losses reported are means over the processes.
#[allow(clippy::too_many_arguments)]
pub fn update_with(
    spec: &ModelSpec,
    params: &mut [f32],
    adam: &mut Adam,
    lr: &mut f32,
    storage: &Storage,
    cfg: &PpoConfig,
    device: &Device,
    lstm_impl: LstmImpl,
    rng: &mut impl Rng,
    comm: &dyn Collective,
) -> Result<UpdateStats, PpoError> {
    let recurrent = spec.arch == Arch::Lstm;
    // Recurrent batches are the same every epoch (fixed env groups, as rsl_rl): build them once.
    let fixed = recurrent.then(|| storage.epoch_batches(true, cfg.num_mini_batches, rng));
    let mut sums = [0.0f64; 6];
    let mut n = 0usize;
    for _ in 0..cfg.num_learning_epochs {
        let shuffled;
        let batches = match &fixed {
            Some(b) => b,
            None => {
                shuffled = storage.epoch_batches(false, cfg.num_mini_batches, rng);
                &shuffled
            }
        };
        for mb in batches {
            let r = train_step(spec, params, adam, lr, mb, cfg, device, lstm_impl, comm)?;
            for (s, v) in sums.iter_mut().zip(r) {
                *s += v as f64;
            }
            n += 1;
        }
    }
    // Surrogate, value loss, entropy and mirror loss differ between processes; KL and norm
    // already agree.
    let mut local = [sums[0], sums[1], sums[2], sums[5]];
    comm.sum_f64(&mut local);
    let k = comm.size() as f64;
    for (i, v) in [0, 1, 2, 5].into_iter().zip(local) {
        sums[i] = v / k;
    }
    let m = |k: usize| (sums[k] / n as f64) as f32;
    let mirror_loss = (cfg.symmetry == crate::config::Symmetry::MirrorLoss).then(|| m(5));
    Ok(UpdateStats { surrogate_loss: m(0), value_loss: m(1), entropy: m(2), kl: m(3), grad_norm: m(4), learning_rate: *lr, gradient_steps: n, mirror_loss })
}
