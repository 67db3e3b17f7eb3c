mod bench_fuzzy;
mod fuzzy_cmd;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "afrl", about = "Adaptive fuzzy reward shaping for humanoid locomotion")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the linked MuJoCo version
    Version,
    /// Fuzzy engines: evaluate FLL files, check them against FLD data, plot them
    #[command(subcommand)]
    Fuzzy(fuzzy_cmd::FuzzyCommand),
    /// Benchmarks
    #[command(subcommand)]
    Bench(BenchCommand),
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Evaluation speed of the stability supervisor, one at a time and batched
    Fuzzy(bench_fuzzy::BenchFuzzyArgs),
}

fn main() -> anyhow::Result<()> {
    match Cli::parse().command {
        Command::Version => println!("mujoco {}", afrl_sim::model::version()),
        Command::Fuzzy(cmd) => fuzzy_cmd::run(cmd)?,
        Command::Bench(BenchCommand::Fuzzy(args)) => bench_fuzzy::run(args)?,
    }
    Ok(())
}
