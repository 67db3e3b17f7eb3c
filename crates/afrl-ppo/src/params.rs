//! The actor-critic's parameters as one flat `f32` buffer with PyTorch (rsl_rl) tensor names.
//!
//! A single flat buffer keeps the optimizer, global gradient-norm clipping, checkpoints and the
//! plain-Rust rollout path trivial; the burn graph is built from it for every gradient step.

use rand::Rng;

use crate::config::{Arch, MatmulPrecision, PolicyConfig};
use crate::PpoError;

/// Sizes the environment fixes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dims {
    pub num_obs: usize,
    pub num_critic_obs: usize,
    pub num_actions: usize,
}

/// One named tensor inside the flat buffer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParamSpec {
    pub name: String,
    pub shape: Vec<usize>,
    pub offset: usize,
    pub len: usize,
}

/// LSTM weights of one network (indices into `ModelSpec::params`).
#[derive(Clone, Debug)]
pub struct LstmSpec {
    pub input: usize,
    pub hidden: usize,
    pub w_ih: usize,
    pub w_hh: usize,
    pub b_ih: usize,
    pub b_hh: usize,
}

/// One `Linear` of an MLP head.
#[derive(Clone, Debug)]
pub struct LinearSpec {
    pub input: usize,
    pub output: usize,
    pub weight: usize,
    pub bias: usize,
}

/// Actor or critic: optional LSTM memory, then Linear/ELU/.../Linear.
#[derive(Clone, Debug)]
pub struct NetSpec {
    pub input: usize,
    pub output: usize,
    pub lstm: Option<LstmSpec>,
    pub layers: Vec<LinearSpec>,
}

impl NetSpec {
    /// Width of the recurrent state (0 without memory).
    pub fn hidden(&self) -> usize {
        self.lstm.as_ref().map_or(0, |l| l.hidden)
    }
}

/// Architecture and naming of the whole actor-critic.
#[derive(Clone, Debug)]
pub struct ModelSpec {
    pub dims: Dims,
    pub arch: Arch,
    pub params: Vec<ParamSpec>,
    pub actor: NetSpec,
    pub critic: NetSpec,
    pub std: usize,
    pub init_noise_std: f32,
    pub total: usize,
    /// Arithmetic of the fused networks' backward products in the update
    /// (`PpoConfig::backward_precision`); their forward is always f32.
    pub backward_matmul: MatmulPrecision,
}

struct Builder {
    params: Vec<ParamSpec>,
    total: usize,
}

impl Builder {
    fn add(&mut self, name: String, shape: Vec<usize>) -> usize {
        let len = shape.iter().product();
        self.params.push(ParamSpec { name, shape, offset: self.total, len });
        self.total += len;
        self.params.len() - 1
    }

    fn net(&mut self, memory: &str, head: &str, input: usize, output: usize, rnn: Option<usize>, hidden: &[usize]) -> NetSpec {
        let lstm = rnn.map(|h| LstmSpec {
            input,
            hidden: h,
            w_ih: self.add(format!("{memory}.weight_ih_l0"), vec![4 * h, input]),
            w_hh: self.add(format!("{memory}.weight_hh_l0"), vec![4 * h, h]),
            b_ih: self.add(format!("{memory}.bias_ih_l0"), vec![4 * h]),
            b_hh: self.add(format!("{memory}.bias_hh_l0"), vec![4 * h]),
        });
        let mut widths = vec![rnn.unwrap_or(input)];
        widths.extend_from_slice(hidden);
        widths.push(output);
        // Sequential indices as in rsl_rl: Linear at 0, ELU at 1, Linear at 2, ...
        let layers = widths
            .windows(2)
            .enumerate()
            .map(|(k, w)| LinearSpec {
                input: w[0],
                output: w[1],
                weight: self.add(format!("{head}.{}.weight", 2 * k), vec![w[1], w[0]]),
                bias: self.add(format!("{head}.{}.bias", 2 * k), vec![w[1]]),
            })
            .collect();
        NetSpec { input, output, lstm, layers }
    }
}

impl ModelSpec {
    pub fn new(dims: Dims, policy: &PolicyConfig) -> Result<Self, PpoError> {
        if dims.num_obs == 0 || dims.num_critic_obs == 0 || dims.num_actions == 0 {
            return Err(afrl_validate::ConfigError::new("env dims", format!("{dims:?}"), "observation, critic observation and action sizes must be >= 1").into());
        }
        let rnn = (policy.arch == Arch::Lstm).then_some(policy.rnn_hidden_size);
        let mut b = Builder { params: Vec::new(), total: 0 };
        let actor = b.net("memory", "actor", dims.num_obs, dims.num_actions, rnn, &policy.actor_hidden_dims);
        let critic = b.net("memory_c", "critic", dims.num_critic_obs, 1, rnn, &policy.critic_hidden_dims);
        let std = b.add("std".into(), vec![dims.num_actions]);
        Ok(Self { dims, arch: policy.arch, params: b.params, actor, critic, std, init_noise_std: policy.init_noise_std, total: b.total, backward_matmul: MatmulPrecision::F32 })
    }

    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.params.iter().position(|p| p.name == name)
    }

    /// PyTorch's default initialisation: `nn.LSTM` and `nn.Linear` both draw weights and biases
    /// uniformly in ±1/sqrt(fan) (hidden size for the LSTM, fan-in for Linear; kaiming_uniform
    /// with a = sqrt(5) reduces to that bound). The std starts at `init_noise_std`.
    pub fn init(&self, rng: &mut impl Rng) -> Vec<f32> {
        let mut data = vec![0.0f32; self.total];
        let mut fill = |idx: usize, bound: f32, data: &mut [f32]| {
            let p = &self.params[idx];
            for v in &mut data[p.offset..p.offset + p.len] {
                *v = rng.random_range(-bound..=bound);
            }
        };
        for net in [&self.actor, &self.critic] {
            if let Some(l) = &net.lstm {
                let bound = 1.0 / (l.hidden as f32).sqrt();
                for idx in [l.w_ih, l.w_hh, l.b_ih, l.b_hh] {
                    fill(idx, bound, &mut data);
                }
            }
            for lin in &net.layers {
                let bound = 1.0 / (lin.input as f32).sqrt();
                fill(lin.weight, bound, &mut data);
                fill(lin.bias, bound, &mut data);
            }
        }
        let s = &self.params[self.std];
        data[s.offset..s.offset + s.len].fill(self.init_noise_std);
        data
    }

    pub fn slice<'a>(&self, data: &'a [f32], idx: usize) -> &'a [f32] {
        let p = &self.params[idx];
        &data[p.offset..p.offset + p.len]
    }

    /// Names of the tensors that make up the deployable actor (rsl_rl export layout).
    pub fn actor_param_indices(&self) -> Vec<usize> {
        let mut v = Vec::new();
        if let Some(l) = &self.actor.lstm {
            v.extend([l.w_ih, l.w_hh, l.b_ih, l.b_hh]);
        }
        for lin in &self.actor.layers {
            v.extend([lin.weight, lin.bias]);
        }
        v
    }
}
