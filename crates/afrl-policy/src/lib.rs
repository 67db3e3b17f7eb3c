//! Deterministic inference of an actor in the layout rsl_rl / unitree_rl_gym export:
//! an optional one-layer LSTM (`memory.*`, PyTorch gate order i, f, g, o) followed by an MLP
//! (`actor.0`, `actor.2`, ... Linear layers with ELU between them).
//!
//! Plain Rust, no learning framework: this is what `afrl play` and deployment use, and what the
//! learner's own forward pass is tested against.

pub mod onnx;

use safetensors::{Dtype, SafeTensors};
use std::collections::BTreeMap;
use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    #[error("cannot read policy file {path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("{path} is not a valid safetensors file: {reason}")]
    Format { path: String, reason: String },
    #[error("policy tensor `{name}` is missing (tensors present: {present})")]
    Missing { name: String, present: String },
    #[error("policy tensor `{name}` has shape {got:?}, expected {expected}")]
    Shape { name: String, got: Vec<usize>, expected: String },
    #[error("policy tensor `{name}` has dtype {dtype}; only F32, F64, F16 and BF16 are supported")]
    Dtype { name: String, dtype: String },
    #[error("policy tensor `{name}` contains non-finite values")]
    NonFinite { name: String },
    #[error("policy has no actor layers (expected tensors `actor.0.weight`, `actor.0.bias`, ...)")]
    NoActor,
    #[error("policy expects {expected} observations, got {got}")]
    ObsSize { expected: usize, got: usize },
}

/// A dense layer y = W x + b with W stored row-major (out x in), as PyTorch stores it.
#[derive(Clone, Debug, PartialEq)]
pub struct Linear {
    pub weight: Vec<f32>,
    pub bias: Vec<f32>,
    pub inputs: usize,
    pub outputs: usize,
}

impl Linear {
    fn apply(&self, x: &[f32], y: &mut [f32]) {
        for (o, yo) in y.iter_mut().enumerate().take(self.outputs) {
            let row = &self.weight[o * self.inputs..(o + 1) * self.inputs];
            *yo = self.bias[o] + dot(row, x);
        }
    }
}

fn dot(a: &[f32], b: &[f32]) -> f32 {
    // Four accumulators let the compiler vectorize without reassociation flags.
    let mut acc = [0.0f32; 4];
    let chunks = a.len() / 4;
    for c in 0..chunks {
        for k in 0..4 {
            acc[k] += a[4 * c + k] * b[4 * c + k];
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for i in 4 * chunks..a.len() {
        s += a[i] * b[i];
    }
    s
}

/// One-layer LSTM with PyTorch's parameterization.
#[derive(Clone, Debug, PartialEq)]
pub struct Lstm {
    /// (4H x I), gate blocks i, f, g, o.
    pub weight_ih: Vec<f32>,
    /// (4H x H).
    pub weight_hh: Vec<f32>,
    pub bias_ih: Vec<f32>,
    pub bias_hh: Vec<f32>,
    pub inputs: usize,
    pub hidden: usize,
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

impl Lstm {
    /// One step: updates (h, c) in place. `gates` is scratch of length 4H.
    pub fn step(&self, x: &[f32], h: &mut [f32], c: &mut [f32], gates: &mut [f32]) {
        let (i_n, h_n) = (self.inputs, self.hidden);
        for g in 0..4 * h_n {
            let wi = &self.weight_ih[g * i_n..(g + 1) * i_n];
            let wh = &self.weight_hh[g * h_n..(g + 1) * h_n];
            gates[g] = self.bias_ih[g] + self.bias_hh[g] + dot(wi, x) + dot(wh, h);
        }
        for k in 0..h_n {
            let i = sigmoid(gates[k]);
            let f = sigmoid(gates[h_n + k]);
            let g = gates[2 * h_n + k].tanh();
            let o = sigmoid(gates[3 * h_n + k]);
            c[k] = f * c[k] + i * g;
            h[k] = o * c[k].tanh();
        }
    }
}

fn elu(x: f32) -> f32 {
    if x > 0.0 {
        x
    } else {
        x.exp_m1()
    }
}

/// The deployable part of an actor-critic: memory (optional) and the mean-action MLP.
#[derive(Clone, Debug, PartialEq)]
pub struct Actor {
    pub memory: Option<Lstm>,
    pub layers: Vec<Linear>,
}

impl Actor {
    pub fn num_obs(&self) -> usize {
        match &self.memory {
            Some(m) => m.inputs,
            None => self.layers[0].inputs,
        }
    }
    pub fn num_actions(&self) -> usize {
        self.layers.last().unwrap().outputs
    }
    pub fn hidden_size(&self) -> usize {
        self.memory.as_ref().map_or(0, |m| m.hidden)
    }

    pub fn load(path: &Path) -> Result<Self, PolicyError> {
        let p = path.display().to_string();
        let mut bytes = std::fs::read(path).map_err(|source| PolicyError::Io { path: p.clone(), source })?;
        // A gzipped checkpoint, as docs/results commits them, is read as it is.
        if path.extension().is_some_and(|e| e == "gz") {
            let mut out = Vec::new();
            std::io::Read::read_to_end(&mut flate2::read::GzDecoder::new(&bytes[..]), &mut out)
                .map_err(|e| PolicyError::Format { path: p.clone(), reason: format!("decompressing: {e}") })?;
            bytes = out;
        }
        Self::from_bytes(&bytes, &p)
    }

    /// Parses a safetensors buffer; other tensors (critic, optimizer state, ...) are ignored.
    pub fn from_bytes(bytes: &[u8], origin: &str) -> Result<Self, PolicyError> {
        let st = SafeTensors::deserialize(bytes).map_err(|e| PolicyError::Format { path: origin.into(), reason: e.to_string() })?;
        let tensors = Tensors(&st);
        let memory = if st.names().iter().any(|n| n.starts_with("memory.")) {
            let w_ih = tensors.matrix("memory.weight_ih_l0", None, None)?;
            let hidden4 = w_ih.1;
            if hidden4 % 4 != 0 {
                return Err(PolicyError::Shape { name: "memory.weight_ih_l0".into(), got: vec![w_ih.1, w_ih.2], expected: "(4*hidden, inputs)".into() });
            }
            let hidden = hidden4 / 4;
            let w_hh = tensors.matrix("memory.weight_hh_l0", Some(hidden4), Some(hidden))?;
            let b_ih = tensors.vector("memory.bias_ih_l0", hidden4)?;
            let b_hh = tensors.vector("memory.bias_hh_l0", hidden4)?;
            Some(Lstm { weight_ih: w_ih.0, weight_hh: w_hh.0, bias_ih: b_ih, bias_hh: b_hh, inputs: w_ih.2, hidden })
        } else {
            None
        };
        let mut layers = Vec::new();
        let mut expected_in = memory.as_ref().map(|m| m.hidden);
        // PyTorch Sequential numbering: Linear at 0, activation at 1, Linear at 2, ...
        let mut idx = 0;
        loop {
            let wname = format!("actor.{idx}.weight");
            if st.tensor(&wname).is_err() {
                break;
            }
            let (w, outputs, inputs) = tensors.matrix(&wname, None, expected_in)?;
            let b = tensors.vector(&format!("actor.{idx}.bias"), outputs)?;
            layers.push(Linear { weight: w, bias: b, inputs, outputs });
            expected_in = Some(outputs);
            idx += 2;
        }
        if layers.is_empty() {
            return Err(PolicyError::NoActor);
        }
        Ok(Self { memory, layers })
    }

    /// Writes the actor as a safetensors buffer with the PyTorch names.
    pub fn to_safetensors(&self) -> Vec<u8> {
        let mut named: Vec<(String, Vec<usize>, &[f32])> = Vec::new();
        if let Some(m) = &self.memory {
            named.push(("memory.weight_ih_l0".into(), vec![4 * m.hidden, m.inputs], &m.weight_ih));
            named.push(("memory.weight_hh_l0".into(), vec![4 * m.hidden, m.hidden], &m.weight_hh));
            named.push(("memory.bias_ih_l0".into(), vec![4 * m.hidden], &m.bias_ih));
            named.push(("memory.bias_hh_l0".into(), vec![4 * m.hidden], &m.bias_hh));
        }
        for (k, l) in self.layers.iter().enumerate() {
            named.push((format!("actor.{}.weight", 2 * k), vec![l.outputs, l.inputs], &l.weight));
            named.push((format!("actor.{}.bias", 2 * k), vec![l.outputs], &l.bias));
        }
        write_f32_safetensors(&named)
    }
}

/// Serializes f32 tensors as safetensors (little-endian), names sorted as the format requires.
pub fn write_f32_safetensors(named: &[(String, Vec<usize>, &[f32])]) -> Vec<u8> {
    let bufs: BTreeMap<&str, (Vec<usize>, Vec<u8>)> = named
        .iter()
        .map(|(n, s, d)| (n.as_str(), (s.clone(), d.iter().flat_map(|x| x.to_le_bytes()).collect())))
        .collect();
    let views: Vec<(&str, safetensors::tensor::TensorView<'_>)> = bufs
        .iter()
        .map(|(n, (s, b))| (*n, safetensors::tensor::TensorView::new(Dtype::F32, s.clone(), b).expect("shape matches data")))
        .collect();
    safetensors::serialize(views, None).expect("serializable")
}

struct Tensors<'a>(&'a SafeTensors<'a>);

impl Tensors<'_> {
    fn get(&self, name: &str) -> Result<(Vec<f32>, Vec<usize>), PolicyError> {
        let t = self.0.tensor(name).map_err(|_| {
            let mut names = self.0.names();
            names.sort();
            PolicyError::Missing { name: name.into(), present: names.join(", ") }
        })?;
        let data = t.data();
        let vals: Vec<f32> = match t.dtype() {
            Dtype::F32 => data.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect(),
            Dtype::F64 => data.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().unwrap()) as f32).collect(),
            Dtype::F16 => data.chunks_exact(2).map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f32()).collect(),
            Dtype::BF16 => data.chunks_exact(2).map(|b| f32::from_bits((u16::from_le_bytes([b[0], b[1]]) as u32) << 16)).collect(),
            other => return Err(PolicyError::Dtype { name: name.into(), dtype: format!("{other:?}") }),
        };
        if !vals.iter().all(|v| v.is_finite()) {
            return Err(PolicyError::NonFinite { name: name.into() });
        }
        Ok((vals, t.shape().to_vec()))
    }

    fn matrix(&self, name: &str, rows: Option<usize>, cols: Option<usize>) -> Result<(Vec<f32>, usize, usize), PolicyError> {
        let (v, s) = self.get(name)?;
        let ok = s.len() == 2 && rows.is_none_or(|r| s[0] == r) && cols.is_none_or(|c| s[1] == c);
        if !ok {
            let fmt = |o: Option<usize>| o.map_or("_".to_string(), |x| x.to_string());
            return Err(PolicyError::Shape { name: name.into(), got: s, expected: format!("({}, {})", fmt(rows), fmt(cols)) });
        }
        Ok((v, s[0], s[1]))
    }

    fn vector(&self, name: &str, len: usize) -> Result<Vec<f32>, PolicyError> {
        let (v, s) = self.get(name)?;
        if s != [len] {
            return Err(PolicyError::Shape { name: name.into(), got: s, expected: format!("({len},)") });
        }
        Ok(v)
    }
}

/// Runs an actor for many robots, each with its own recurrent state.
pub struct BatchPolicy {
    pub actor: Actor,
    robots: usize,
    h: Vec<f32>,
    c: Vec<f32>,
    scratch: Vec<f32>,
}

impl BatchPolicy {
    pub fn new(actor: Actor, robots: usize) -> Self {
        let hsz = actor.hidden_size();
        let widest = actor.layers.iter().map(|l| l.outputs.max(l.inputs)).max().unwrap().max(4 * hsz);
        Self { robots, h: vec![0.0; robots * hsz], c: vec![0.0; robots * hsz], scratch: vec![0.0; 2 * widest], actor }
    }

    /// Zeroes the recurrent state of robots whose episode ended.
    pub fn reset(&mut self, dones: &[bool]) {
        let hsz = self.actor.hidden_size();
        for (i, _) in dones.iter().enumerate().filter(|(_, &d)| d) {
            self.h[i * hsz..(i + 1) * hsz].fill(0.0);
            self.c[i * hsz..(i + 1) * hsz].fill(0.0);
        }
    }

    /// Mean actions for `obs` (robots x num_obs) into `actions` (robots x num_actions).
    pub fn act(&mut self, obs: &[f32], actions: &mut [f32]) -> Result<(), PolicyError> {
        let (ni, na, hsz) = (self.actor.num_obs(), self.actor.num_actions(), self.actor.hidden_size());
        if obs.len() != self.robots * ni {
            return Err(PolicyError::ObsSize { expected: self.robots * ni, got: obs.len() });
        }
        let widest = self.scratch.len() / 2;
        for r in 0..self.robots {
            let x = &obs[r * ni..(r + 1) * ni];
            let (a, b) = self.scratch.split_at_mut(widest);
            let mut width;
            if let Some(m) = &self.actor.memory {
                let (h, c) = (&mut self.h[r * hsz..(r + 1) * hsz], &mut self.c[r * hsz..(r + 1) * hsz]);
                m.step(x, h, c, b);
                a[..hsz].copy_from_slice(h);
                width = hsz;
            } else {
                a[..ni].copy_from_slice(x);
                width = ni;
            }
            let (mut src, mut dst) = (a, b);
            let last = self.actor.layers.len() - 1;
            for (k, l) in self.actor.layers.iter().enumerate() {
                l.apply(&src[..width], &mut dst[..l.outputs]);
                if k != last {
                    dst[..l.outputs].iter_mut().for_each(|v| *v = elu(*v));
                }
                width = l.outputs;
                std::mem::swap(&mut src, &mut dst);
            }
            actions[r * na..(r + 1) * na].copy_from_slice(&src[..na]);
        }
        Ok(())
    }
}
