//! `afrl export`: an afrl checkpoint (or exported actor) as the actor file of the
//! rsl_rl / unitree_rl_gym stack: `memory.*` (LSTM, gate order i, f, g, o) and `actor.*`.

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use std::path::PathBuf;

#[derive(Clone, Copy, ValueEnum)]
pub enum Format {
    /// safetensors with PyTorch's tensor names, as rsl_rl's ActorCriticRecurrent stores them.
    RslRlSafetensors,
}

#[derive(Args)]
pub struct ExportArgs {
    /// afrl training checkpoint or actor file.
    #[arg(long)]
    policy: PathBuf,
    #[arg(long, value_enum, default_value = "rsl-rl-safetensors")]
    format: Format,
    #[arg(long)]
    out: PathBuf,
}

pub fn run(a: ExportArgs) -> Result<()> {
    let actor = afrl_policy::Actor::load(&a.policy)?;
    let bytes = match a.format {
        Format::RslRlSafetensors => actor.to_safetensors(),
    };
    if a.out == a.policy {
        bail!("--out must differ from --policy");
    }
    afrl_ppo::checkpoint::write_atomic(&a.out, &bytes).with_context(|| format!("writing {}", a.out.display()))?;
    println!(
        "wrote {}: {} observations -> {} actions{}",
        a.out.display(),
        actor.num_obs(),
        actor.num_actions(),
        if actor.hidden_size() > 0 { format!(", LSTM {}", actor.hidden_size()) } else { String::new() }
    );
    Ok(())
}
