//! The actor-critic and the PPO loss as a burn autodiff graph, built from the flat parameters
//! for one gradient step.

use std::borrow::Cow;
use std::cell::RefCell;

use burn::tensor::{activation, Device, Int, Tensor, TensorData};

use crate::config::PpoConfig;
use crate::fused;
use crate::linalg::join_halves;
use crate::mirror::mirror_rows;
use crate::params::{ModelSpec, NetSpec};
use crate::storage::MiniBatch;

/// How the networks enter the graph.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LstmImpl {
    /// Composed from burn tensor ops; burn differentiates everything. Runs on any backend.
    Burn,
    /// Actor and critic (LSTM + MLP head) as the fused CPU kernels of [`fused`]; their outputs
    /// enter burn as leaves, burn differentiates the PPO loss down to them, and the kernels'
    /// own backward produces the weight gradients.
    Fused,
}

struct FusedRun<'a> {
    net: NetSpec,
    tape: fused::NetTape,
    /// The input, read again by the backward: the mini-batch's own, or a half of it.
    x: Cow<'a, [f32]>,
    out: Tensor<2>,
}

/// (network, its tape, its input, dL/d(output)) of one fused run.
type BackwardItem<'r> = (&'r NetSpec, &'r fused::NetTape, &'r [f32], Option<Vec<f32>>);

/// Parameter leaves of one gradient step (`'a`: inputs the fused kernels read again in backward).
pub struct Graph<'a> {
    pub device: Device,
    pub lstm_impl: LstmImpl,
    params: Vec<f32>,
    leaves: Vec<Tensor<1>>,
    fused: RefCell<Vec<FusedRun<'a>>>,
}

pub fn tensor2(device: &Device, data: &[f32], rows: usize, cols: usize) -> Tensor<2> {
    Tensor::from_data(TensorData::new(data.to_vec(), [rows, cols]), device)
}

pub fn tensor1(device: &Device, data: &[f32]) -> Tensor<1> {
    Tensor::from_data(TensorData::new(data.to_vec(), [data.len()]), device)
}

pub fn to_vec<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.try_into_vec_as::<f32>().expect("f32 tensor")
}

impl<'a> Graph<'a> {
    /// `device` should have autodiff enabled when gradients are wanted.
    pub fn new(spec: &ModelSpec, params: &[f32], device: &Device, require_grad: bool) -> Self {
        Self::with_lstm(spec, params, device, require_grad, LstmImpl::Burn)
    }

    pub fn with_lstm(spec: &ModelSpec, params: &[f32], device: &Device, require_grad: bool, lstm_impl: LstmImpl) -> Self {
        let leaves = spec
            .params
            .iter()
            .map(|p| {
                let t = tensor1(device, &params[p.offset..p.offset + p.len]);
                if require_grad { t.require_grad() } else { t }
            })
            .collect();
        Self { device: device.clone(), lstm_impl, params: params.to_vec(), leaves, fused: RefCell::new(Vec::new()) }
    }

    fn vec(&self, idx: usize) -> Tensor<1> {
        self.leaves[idx].clone()
    }

    fn mat(&self, spec: &ModelSpec, idx: usize) -> Tensor<2> {
        let s = &spec.params[idx].shape;
        self.leaves[idx].clone().reshape([s[0], s[1]])
    }

    /// Gradient of `loss` for every parameter, in the flat layout (zeros where unused).
    pub fn gradients(&self, spec: &ModelSpec, loss: &Tensor<1>) -> Vec<f32> {
        let grads = loss.backward();
        let mut out = vec![0.0f32; spec.total];
        for (p, leaf) in spec.params.iter().zip(&self.leaves) {
            if let Some(g) = leaf.grad(&grads) {
                out[p.offset..p.offset + p.len].copy_from_slice(&to_vec(g));
            }
        }
        let runs = self.fused.borrow();
        let items: Vec<BackwardItem> =
            runs.iter().map(|r| (&r.net, &r.tape, r.x.as_ref(), r.out.grad(&grads).map(to_vec))).collect();
        let params = &self.params;
        let back = |k: usize| {
            let mut g = vec![0.0f32; spec.total];
            if let Some((net, tape, x, Some(d))) = items.get(k) {
                fused::backward(spec, params, net, tape, x, d, &mut g);
            }
            g
        };
        let mut k = 0;
        while k < items.len() {
            let (g1, g2) = if k + 1 < items.len() { join_halves(|| back(k), || back(k + 1)) } else { (back(k), vec![0.0; spec.total]) };
            for ((o, a), b) in out.iter_mut().zip(&g1).zip(&g2) {
                *o += a + b;
            }
            k += 2;
        }
        out
    }

    /// Runs a network, as burn ops, over a time-major batch `x` of `t_len × n_seq` rows,
    /// starting from `(h0, c0)` (`[n_seq × hidden]`, zeros when `None`), with the state zeroed
    /// where `resets` (`[t_len·n_seq]` or empty, as in `lstm::forward`) says an episode begins.
    /// Returns `[t_len·n_seq × output]`. (The fused path goes through `ppo_loss` instead.)
    #[allow(clippy::too_many_arguments)]
    pub fn net(&self, spec: &ModelSpec, net: &NetSpec, x: Tensor<2>, t_len: usize, n_seq: usize, mem0: Option<(Tensor<2>, Tensor<2>)>, resets: &[bool]) -> Tensor<2> {
        let mut y = match &net.lstm {
            None => x,
            Some(l) => {
                let hd = l.hidden;
                let bias = (self.vec(l.b_ih) + self.vec(l.b_hh)).unsqueeze::<2>();
                // The input projection does not depend on the recurrence: one big product
                // instead of t_len small ones.
                let xw = x.matmul(self.mat(spec, l.w_ih).transpose()) + bias;
                let w_hh_t = self.mat(spec, l.w_hh).transpose();
                let (mut h, mut c) = mem0.unwrap_or_else(|| {
                    (Tensor::zeros([n_seq, hd], &self.device), Tensor::zeros([n_seq, hd], &self.device))
                });
                let mut outs = Vec::with_capacity(t_len);
                for t in 0..t_len {
                    if let Some(r) = crate::lstm::resets_at(resets, t, n_seq) {
                        let keep: Vec<f32> = r.iter().map(|&r| if r { 0.0 } else { 1.0 }).collect();
                        let keep = tensor2(&self.device, &keep, n_seq, 1);
                        h = h * keep.clone();
                        c = c * keep;
                    }
                    let gates = xw.clone().narrow(0, t * n_seq, n_seq) + h.matmul(w_hh_t.clone());
                    let i = activation::sigmoid(gates.clone().narrow(1, 0, hd));
                    let f = activation::sigmoid(gates.clone().narrow(1, hd, hd));
                    let g = gates.clone().narrow(1, 2 * hd, hd).tanh();
                    let o = activation::sigmoid(gates.narrow(1, 3 * hd, hd));
                    c = f * c + i * g;
                    h = o * c.clone().tanh();
                    outs.push(h.clone());
                }
                Tensor::cat(outs, 0)
            }
        };
        let last = net.layers.len() - 1;
        for (k, lin) in net.layers.iter().enumerate() {
            y = y.matmul(self.mat(spec, lin.weight).transpose()) + self.vec(lin.bias).unsqueeze::<2>();
            if k < last {
                y = activation::elu(y, 1.0);
            }
        }
        y
    }

    /// Actor and critic forward through the fused kernels at the same time (CPU path).
    #[allow(clippy::too_many_arguments)]
    fn fused_pair(&self, spec: &ModelSpec, mb: &'a MiniBatch) -> (Tensor<2>, Tensor<2>) {
        let (t_len, n_seq, obs, critic_obs, mem_a, mem_c) = (mb.t_len, mb.n_seq, &mb.obs[..], &mb.critic_obs[..], &mb.mem_a, &mb.mem_c);
        let p = &self.params;
        let run = |net: &NetSpec, x: &[f32], m: &Option<(Vec<f32>, Vec<f32>)>| {
            let (h0, c0) = memory(m);
            fused::forward(spec, p, net, x, t_len, n_seq, h0, c0, &mb.resets)
        };
        let (ta, tc) = join_halves(|| run(&spec.actor, obs, mem_a), || run(&spec.critic, critic_obs, mem_c));
        let a = self.fused_leaf(&spec.actor, ta, Cow::Borrowed(obs), t_len * n_seq);
        let c = self.fused_leaf(&spec.critic, tc, Cow::Borrowed(critic_obs), t_len * n_seq);
        (a, c)
    }

    /// One network alone (the mirror loss's extra actor pass) through the fused kernels, its
    /// sequences split in two halves that run side by side, each on its own half of the threads.
    /// A single pass would make both threads meet at every one of its small sequential steps;
    /// the halves are independent (an LSTM sequence depends only on itself), and their backward
    /// passes pair up the same way in `gradients`. Returns the output rows `rows` of the
    /// `t_len × n_seq` time-major batch.
    #[allow(clippy::too_many_arguments)]
    fn fused_one_by_halves(&self, spec: &ModelSpec, net: &NetSpec, t_len: usize, n_seq: usize, x: &[f32], m: &Option<(Vec<f32>, Vec<f32>)>, resets: &[bool], rows: &[i64]) -> Tensor<2> {
        let half = n_seq / 2;
        let width = x.len() / (t_len * n_seq);
        let take_rows = |out: Tensor<2>, order: Vec<i64>| {
            let n = order.len();
            out.select(0, Tensor::<1, Int>::from_data(TensorData::new(order, [n]), &self.device))
        };
        let part = |lo: usize, hi: usize| {
            let mut xs = Vec::with_capacity(t_len * (hi - lo) * width);
            for t in 0..t_len {
                xs.extend_from_slice(&x[(t * n_seq + lo) * width..(t * n_seq + hi) * width]);
            }
            let mem = m.as_ref().map(|(h, c)| {
                let hd = h.len() / n_seq;
                (h[lo * hd..hi * hd].to_vec(), c[lo * hd..hi * hd].to_vec())
            });
            let r: Vec<bool> = if resets.is_empty() { Vec::new() } else { (0..t_len).flat_map(|t| resets[t * n_seq + lo..t * n_seq + hi].iter().copied()).collect() };
            (xs, mem, r)
        };
        let p = &self.params;
        let run = |x: &[f32], m: &Option<(Vec<f32>, Vec<f32>)>, k: usize, r: &[bool]| {
            let (h0, c0) = memory(m);
            fused::forward(spec, p, net, x, t_len, k, h0, c0, r)
        };
        if half == 0 {
            let out = self.fused_leaf(net, run(x, m, n_seq, resets), Cow::Owned(x.to_vec()), t_len * n_seq);
            return take_rows(out, rows.to_vec());
        }
        let ((xa, ma, ra), (xb, mb, rb)) = (part(0, half), part(half, n_seq));
        let (ta, tb) = join_halves(|| run(&xa, &ma, half, &ra), || run(&xb, &mb, n_seq - half, &rb));
        let a = self.fused_leaf(net, ta, Cow::Owned(xa), t_len * half);
        let b = self.fused_leaf(net, tb, Cow::Owned(xb), t_len * (n_seq - half));
        // Row t·n_seq + s of the batch is row t·half + s of the first half (s < half), or row
        // t·(n_seq − half) + s − half of the second, which follows the first's t_len·half rows.
        let at = |r: i64| {
            let (t, s) = (r as usize / n_seq, r as usize % n_seq);
            (if s < half { t * half + s } else { t_len * half + t * (n_seq - half) + s - half }) as i64
        };
        take_rows(Tensor::cat(vec![a, b], 0), rows.iter().map(|&r| at(r)).collect())
    }

    /// A fused run's output as a burn leaf; `gradients` takes its gradient back through the tape.
    fn fused_leaf(&self, net: &NetSpec, tape: fused::NetTape, x: Cow<'a, [f32]>, rows: usize) -> Tensor<2> {
        let mut out = tensor2(&self.device, &tape.out, rows, net.output);
        if self.device.is_autodiff() {
            out = out.require_grad();
        }
        self.fused.borrow_mut().push(FusedRun { net: net.clone(), tape, x, out: out.clone() });
        out
    }

    pub fn std(&self, spec: &ModelSpec) -> Tensor<1> {
        self.vec(spec.std)
    }
}

/// Loss of one mini-batch and what the update reports about it.
pub struct Loss {
    pub total: Tensor<1>,
    pub surrogate: f32,
    pub value: f32,
    pub entropy: f32,
    /// The mirror loss before its coefficient (None: `symmetry` is not "mirror-loss").
    pub mirror: Option<f32>,
    /// New action means `[n × A]` (row order of the mini-batch), for the KL estimate.
    pub mu: Vec<f32>,
    pub sigma: Vec<f32>,
}

/// The collected sequences of a mini-batch with mirrored twins, for a critic that learns on them
/// alone (`PpoConfig::mirror_critic = false`): their critic observations, starting memory and
/// resets, and where the collected transitions' values sit in the critic's output.
struct CriticSubset {
    n_seq: usize,
    critic_obs: Vec<f32>,
    mem_c: Option<(Vec<f32>, Vec<f32>)>,
    resets: Vec<bool>,
    /// Per collected transition: its row in the critic's `t_len × n_seq` output.
    rows: Vec<i64>,
    /// Per collected transition: its index in the mini-batch's transitions.
    transitions: Vec<usize>,
}

impl CriticSubset {
    fn originals(mb: &MiniBatch) -> Self {
        let (t_len, n) = (mb.t_len, mb.n_seq);
        // A sequence is a twin when its transitions are (twins and originals never share one).
        let mut twin_seq = vec![false; n];
        for (&r, &tw) in mb.rows.iter().zip(&mb.twin) {
            twin_seq[r as usize % n] = tw;
        }
        let keep: Vec<usize> = (0..n).filter(|&s| !twin_seq[s]).collect();
        let mut rank = vec![usize::MAX; n];
        keep.iter().enumerate().for_each(|(k, &s)| rank[s] = k);
        let (m, w) = (keep.len(), mb.critic_obs.len() / (t_len * n));
        let mut critic_obs = Vec::with_capacity(t_len * m * w);
        for t in 0..t_len {
            for &s in &keep {
                critic_obs.extend_from_slice(&mb.critic_obs[(t * n + s) * w..(t * n + s + 1) * w]);
            }
        }
        let mem_c = mb.mem_c.as_ref().map(|(h, c)| {
            let hd = h.len() / n;
            let take = |v: &[f32]| keep.iter().flat_map(|&s| v[s * hd..(s + 1) * hd].iter().copied()).collect::<Vec<f32>>();
            (take(h), take(c))
        });
        let resets = if mb.resets.is_empty() { Vec::new() } else { (0..t_len).flat_map(|t| keep.iter().map(move |&s| (t, s))).map(|(t, s)| mb.resets[t * n + s]).collect() };
        let (mut rows, mut transitions) = (Vec::new(), Vec::new());
        for (i, (&r, &tw)) in mb.rows.iter().zip(&mb.twin).enumerate() {
            if !tw {
                let (t, s) = (r as usize / n, r as usize % n);
                rows.push((t * m + rank[s]) as i64);
                transitions.push(i);
            }
        }
        Self { n_seq: m, critic_obs, mem_c, resets, rows, transitions }
    }
}

/// A network's starting memory `(h0, c0)` as the fused kernels take it.
fn memory(m: &Option<(Vec<f32>, Vec<f32>)>) -> (Option<&[f32]>, Option<&[f32]>) {
    match m {
        Some((h, c)) => (Some(h.as_slice()), Some(c.as_slice())),
        None => (None, None),
    }
}

fn mem(device: &Device, m: &Option<(Vec<f32>, Vec<f32>)>, n: usize) -> Option<(Tensor<2>, Tensor<2>)> {
    m.as_ref().map(|(h, c)| {
        let hd = h.len() / n;
        (tensor2(device, h, n, hd), tensor2(device, c, n, hd))
    })
}

/// rsl_rl's PPO loss: clipped surrogate + value_coef · (clipped) value loss − entropy_coef · entropy.
pub fn ppo_loss<'a>(g: &Graph<'a>, spec: &ModelSpec, mb: &'a MiniBatch, cfg: &PpoConfig) -> Loss {
    let dev = &g.device;
    let d = &spec.dims;
    let n = mb.len();
    let rows_total = mb.t_len * mb.n_seq;
    let rows: Tensor<1, Int> = Tensor::from_data(TensorData::new(mb.rows.clone(), [n]), dev);

    // `mirror_critic = false`: the critic sees the collected sequences only, and its loss the
    // collected transitions only.
    let critic_subset = (cfg.symmetry == crate::config::Symmetry::Augment && !cfg.mirror_critic && !mb.twin.is_empty()).then(|| CriticSubset::originals(mb));
    let (mu, value, value_returns, value_targets) = match &critic_subset {
        None => {
            let (mu_all, value_all) = if g.lstm_impl == LstmImpl::Fused {
                g.fused_pair(spec, mb)
            } else {
                let obs = tensor2(dev, &mb.obs, rows_total, d.num_obs);
                let critic_obs = tensor2(dev, &mb.critic_obs, rows_total, d.num_critic_obs);
                (
                    g.net(spec, &spec.actor, obs, mb.t_len, mb.n_seq, mem(dev, &mb.mem_a, mb.n_seq), &mb.resets),
                    g.net(spec, &spec.critic, critic_obs, mb.t_len, mb.n_seq, mem(dev, &mb.mem_c, mb.n_seq), &mb.resets),
                )
            };
            (mu_all.select(0, rows.clone()), value_all.select(0, rows.clone()).reshape([n]), mb.returns.clone(), mb.values.clone())
        }
        Some(sub) => {
            let m = sub.rows.len();
            let pick = |v: &[f32]| sub.transitions.iter().map(|&i| v[i]).collect::<Vec<f32>>();
            let (mu, value) = if g.lstm_impl == LstmImpl::Fused {
                // Each network in two halves of its sequences, side by side: the critic has half
                // the actor's sequences here, so beside the whole actor its thread would idle.
                (
                    g.fused_one_by_halves(spec, &spec.actor, mb.t_len, mb.n_seq, &mb.obs, &mb.mem_a, &mb.resets, &mb.rows),
                    g.fused_one_by_halves(spec, &spec.critic, mb.t_len, sub.n_seq, &sub.critic_obs, &sub.mem_c, &sub.resets, &sub.rows),
                )
            } else {
                let obs = tensor2(dev, &mb.obs, rows_total, d.num_obs);
                let x = tensor2(dev, &sub.critic_obs, mb.t_len * sub.n_seq, d.num_critic_obs);
                let picked = Tensor::<1, Int>::from_data(TensorData::new(sub.rows.clone(), [m]), dev);
                (
                    g.net(spec, &spec.actor, obs, mb.t_len, mb.n_seq, mem(dev, &mb.mem_a, mb.n_seq), &mb.resets).select(0, rows.clone()),
                    g.net(spec, &spec.critic, x, mb.t_len, sub.n_seq, mem(dev, &sub.mem_c, sub.n_seq), &sub.resets).select(0, picked),
                )
            };
            (mu, value.reshape([m]), pick(&mb.returns), pick(&mb.values))
        }
    };

    // The mirror loss (rsl_rl's): the actor's mean on the mirrored history against the mirror
    // of its mean on the original, the latter held fixed, so only the mirrored pass learns.
    let mu_vec = to_vec(mu.clone().detach());
    let mirror = mb.action_map.as_ref().map(|map| {
        let mu_m = if g.lstm_impl == LstmImpl::Fused {
            g.fused_one_by_halves(spec, &spec.actor, mb.t_len, mb.n_seq, &mb.mirror_obs, &mb.mem_a, &mb.resets, &mb.rows)
        } else {
            let x = tensor2(dev, &mb.mirror_obs, rows_total, d.num_obs);
            g.net(spec, &spec.actor, x, mb.t_len, mb.n_seq, mem(dev, &mb.mem_a, mb.n_seq), &mb.resets).select(0, rows)
        };
        let target = mirror_rows(map, &mu_vec);
        (mu_m - tensor2(dev, &target, n, d.num_actions)).square().mean()
    });

    let std = g.std(spec);
    let std2 = std.clone().unsqueeze::<2>();
    let actions = tensor2(dev, &mb.actions, n, d.num_actions);
    let half_log_2pi = 0.5 * (2.0 * std::f32::consts::PI).ln();
    let z = (actions - mu.clone()) / std2.clone();
    let log_prob = (z.square().mul_scalar(-0.5) - std2.log())
        .sum_dim(1)
        .reshape([n])
        .sub_scalar(half_log_2pi * d.num_actions as f32);
    // Entropy of a diagonal Gaussian is state independent: its batch mean is the sum below.
    let entropy = std.clone().log().add_scalar(0.5 + half_log_2pi).sum();

    let old_logp = tensor1(dev, &mb.old_log_prob);
    let adv = tensor1(dev, &mb.advantages);
    let ratio = (log_prob - old_logp).exp();
    let surr = -(adv.clone() * ratio.clone());
    let surr_clipped = -(adv * ratio.clamp(1.0 - cfg.clip_param, 1.0 + cfg.clip_param));
    let surrogate = surr.max_pair(surr_clipped).mean();

    let returns = tensor1(dev, &value_returns);
    let value_loss = if cfg.use_clipped_value_loss {
        let target = tensor1(dev, &value_targets);
        let clipped = target.clone() + (value.clone() - target).clamp(-cfg.clip_param, cfg.clip_param);
        let l1 = (value - returns.clone()).square();
        let l2 = (clipped - returns).square();
        l1.max_pair(l2).mean()
    } else {
        (value - returns).square().mean()
    };

    let mut total = surrogate.clone() + value_loss.clone().mul_scalar(cfg.value_loss_coef) - entropy.clone().mul_scalar(cfg.entropy_coef);
    if let Some(m) = &mirror {
        total = total + m.clone().mul_scalar(cfg.mirror_loss_coef);
    }
    Loss {
        total,
        surrogate: to_vec(surrogate.detach())[0],
        value: to_vec(value_loss.detach())[0],
        entropy: to_vec(entropy.detach())[0],
        mirror: mirror.map(|m| to_vec(m.detach())[0]),
        mu: mu_vec,
        sigma: to_vec(std.detach()),
    }
}
