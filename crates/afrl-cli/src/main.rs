//! `afrl`: train, evaluate and inspect G1 locomotion policies with adaptive fuzzy reward shaping.
use clap::{Parser, Subcommand};

mod bench_env;
mod config_file;
mod play;
mod raster;
mod terrain_cmd;

#[derive(Parser)]
#[command(name = "afrl", version, about = "Adaptive fuzzy reward shaping for G1 humanoid locomotion on MuJoCo")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a policy on the nominal robot and report survival, distance and tracking.
    Play(play::PlayArgs),
    /// Build a terrain from a spec; report each tile's requested and measured parameter.
    Terrain(terrain_cmd::TerrainArgs),
    /// Measure throughput.
    #[command(subcommand)]
    Bench(BenchCommand),
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Environment transitions/s against bare MuJoCo stepping of the same robots.
    Env(bench_env::BenchEnvArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Play(a) => play::run(a),
        Command::Terrain(a) => terrain_cmd::run(a),
        Command::Bench(BenchCommand::Env(a)) => bench_env::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
