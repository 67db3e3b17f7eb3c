//! A policy as deployment code sees it: one robot, observation in, action out, recurrent state
//! carried inside. From an afrl checkpoint or rsl_rl-named safetensors (afrl-policy's plain-Rust
//! inference) or from an ONNX file (tract, an ONNX runtime afrl did not write).

use anyhow::{bail, Context, Result};
use std::path::Path;
use tract_onnx::prelude::*;

pub enum DeployPolicy {
    Native(afrl_policy::BatchPolicy),
    Onnx(OnnxPolicy),
}

impl DeployPolicy {
    /// `.onnx` files go to tract; anything else is read as safetensors.
    pub fn load(path: &Path) -> Result<Self> {
        if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("onnx")) {
            Ok(Self::Onnx(OnnxPolicy::load(path)?))
        } else {
            let actor = afrl_policy::Actor::load(path)?;
            Ok(Self::Native(afrl_policy::BatchPolicy::new(actor, 1)))
        }
    }

    pub fn num_obs(&self) -> usize {
        match self {
            Self::Native(p) => p.actor.num_obs(),
            Self::Onnx(p) => p.num_obs,
        }
    }

    pub fn num_actions(&self) -> usize {
        match self {
            Self::Native(p) => p.actor.num_actions(),
            Self::Onnx(p) => p.num_actions,
        }
    }

    /// Recurrent state back to zero, as at load: a new episode on the robot.
    pub fn reset(&mut self) -> Result<()> {
        match self {
            Self::Native(p) => {
                p.reset(&[true]);
                Ok(())
            }
            Self::Onnx(p) => p.reset(),
        }
    }

    /// The mean action for one observation; advances the recurrent state.
    pub fn act(&mut self, obs: &[f32], action: &mut [f32]) -> Result<()> {
        match self {
            Self::Native(p) => Ok(p.act(obs, action)?),
            Self::Onnx(p) => p.act(obs, action),
        }
    }
}

type Plan = TypedRunnableModel<TypedModel>;

/// An ONNX actor: `obs` [1, n] (and, if recurrent, `h_in`, `c_in` [1, 1, H]) → `actions`
/// (and `h_out`, `c_out`), the interface of afrl's and rsl_rl's exporters.
pub struct OnnxPolicy {
    plan: Plan,
    pub num_obs: usize,
    pub num_actions: usize,
    /// Shape of h and c, empty for a feed-forward actor.
    state_shape: Vec<usize>,
    h: Tensor,
    c: Tensor,
}

/// Known dimensions of an input, a symbolic one (the batch) read as 1.
fn dims(model: &InferenceModel, input: usize) -> Result<Vec<usize>> {
    use tract_onnx::tract_hir::infer::GenericFactoid;
    let fact = model.input_fact(input)?;
    if fact.shape.is_open() {
        bail!("ONNX input {input} has no fixed rank");
    }
    Ok(fact
        .shape
        .dims()
        .map(|d| match d {
            GenericFactoid::Only(t) => t.to_i64().map(|v| v as usize).unwrap_or(1),
            GenericFactoid::Any => 1,
        })
        .collect())
}

impl OnnxPolicy {
    pub fn load(path: &Path) -> Result<Self> {
        let mut model = tract_onnx::onnx().model_for_path(path).with_context(|| format!("reading ONNX model {}", path.display()))?;
        let inputs = model.inputs.len();
        if inputs != 1 && inputs != 3 {
            bail!("{}: an actor has 1 input (obs) or 3 (obs, h_in, c_in), this model has {inputs}", path.display());
        }
        let obs_dims = dims(&model, 0)?;
        let num_obs = *obs_dims.last().context("obs input without dimensions")?;
        model.set_input_fact(0, f32::fact([1, num_obs]).into())?;
        let state_shape = if inputs == 3 {
            let s = dims(&model, 1)?;
            model.set_input_fact(1, f32::fact(&s).into())?;
            model.set_input_fact(2, f32::fact(&s).into())?;
            s
        } else {
            Vec::new()
        };
        let plan = model.into_optimized()?.into_runnable()?;
        let zeros = |s: &[usize]| Tensor::zero::<f32>(s);
        let mut me = Self { plan, num_obs, num_actions: 0, h: zeros(&state_shape)?, c: zeros(&state_shape)?, state_shape };
        // One probe step tells the action size; then the state starts from zero again.
        let mut probe = vec![0.0; 4096];
        me.num_actions = me.run(&vec![0.0; num_obs], &mut probe)?;
        me.reset()?;
        Ok(me)
    }

    pub fn reset(&mut self) -> Result<()> {
        self.h = Tensor::zero::<f32>(&self.state_shape)?;
        self.c = Tensor::zero::<f32>(&self.state_shape)?;
        Ok(())
    }

    fn run(&mut self, obs: &[f32], action: &mut [f32]) -> Result<usize> {
        let x = Tensor::from_shape(&[1, self.num_obs], obs)?;
        let mut feed: TVec<TValue> = tvec!(x.into());
        if !self.state_shape.is_empty() {
            feed.push(self.h.clone().into());
            feed.push(self.c.clone().into());
        }
        let out = self.plan.run(feed)?;
        let a = out[0].as_slice::<f32>()?;
        if a.len() > action.len() {
            bail!("ONNX actor returned {} actions, expected {}", a.len(), action.len());
        }
        action[..a.len()].copy_from_slice(a);
        if !self.state_shape.is_empty() {
            self.h = out[1].clone().into_tensor();
            self.c = out[2].clone().into_tensor();
        }
        Ok(a.len())
    }

    pub fn act(&mut self, obs: &[f32], action: &mut [f32]) -> Result<()> {
        if obs.len() != self.num_obs {
            bail!("ONNX actor expects {} observations, got {}", self.num_obs, obs.len());
        }
        let n = self.run(obs, action)?;
        if n != action.len() {
            bail!("ONNX actor returned {n} actions, expected {}", action.len());
        }
        Ok(())
    }
}
