//! `afrl`: train, evaluate and inspect G1 locomotion policies with adaptive fuzzy reward shaping.
use clap::{Parser, Subcommand};

mod ablate;
mod bench_env;
mod bench_learner;
mod bench_fuzzy;
mod config_file;
mod curves;
mod deploy_policy;
mod export;
mod fuzzy_cmd;
mod g1_task;
mod play;
mod render;
mod report;
mod eval;
mod pipeline;
mod processes;
mod sim2sim;
mod terrain_cmd;
mod train;

#[derive(Parser)]
#[command(name = "afrl", version, about = "Adaptive fuzzy reward shaping for G1 humanoid locomotion on MuJoCo")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Train a policy with PPO (writes runs/NAME/).
    Train(train::TrainArgs),
    /// Train the phases of a pipeline file one after another (writes runs/NAME/PHASE/); run it
    /// again to resume after a kill.
    Pipeline(pipeline::PipelineArgs),
    /// Run a policy on the nominal robot and report survival, distance and tracking.
    Play(play::PlayArgs),
    /// The paper's success rate over seeded trials, with a traversal rate and tracking error.
    Eval(eval::EvalArgs),
    /// Redraw a run's curve_*.png from its scalars.jsonl.
    Curves {
        /// The run directory (runs/NAME).
        run: std::path::PathBuf,
    },
    /// One scalar of several runs in one chart (e.g. the ablation's returns), 25-iteration means.
    Compare(curves::CompareArgs),
    /// Write a checkpoint's actor in another stack's format (rsl_rl safetensors, ONNX).
    Export(export::ExportArgs),
    /// The ablation study: every variant x seed trained (resumable), evaluated, tabled, plotted.
    Ablate(ablate::AblateArgs),
    /// REPORT.md with success tables, curves, the ablation, fuzzy plots and robot pictures.
    Report(report::ReportArgs),
    /// Pictures of a rollout with MuJoCo's renderer, offscreen (EGL + Mesa): GIF or PNG.
    Render(render::RenderArgs),
    /// Run a policy in any G1 MJCF with Unitree's deploy loop, from their deploy YAML.
    Sim2sim(sim2sim::Sim2SimArgs),
    /// Build a terrain from a spec; report each tile's requested and measured parameter.
    Terrain(terrain_cmd::TerrainArgs),
    /// Fuzzy engines: evaluate FLL files, check them against FLD data, plot them.
    #[command(subcommand)]
    Fuzzy(fuzzy_cmd::FuzzyCommand),
    /// Measure throughput.
    #[command(subcommand)]
    Bench(BenchCommand),
    /// Write afrl's G1 12-DoF MJCF (on a floor plane), e.g. for `sim2sim --xml` or a viewer. Its
    /// geoms meet the floor through explicit contact pairs and have no contype bits: friction
    /// lives in `pair_friction`, and a geom added to the world needs pairs or contype bits on the
    /// robot's geoms to touch them (`sim2sim` sets them for its box stairs).
    Model {
        #[arg(long)]
        out: std::path::PathBuf,
        /// Physics time step written into the model (s).
        #[arg(long, default_value_t = 0.005)]
        timestep: f64,
    },
    /// Print the linked MuJoCo version.
    Version,
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Environment transitions/s against bare MuJoCo stepping of the same robots.
    Env(bench_env::BenchEnvArgs),
    /// Evaluation speed of the stability supervisor, one at a time and batched.
    Fuzzy(bench_fuzzy::BenchFuzzyArgs),
    /// One PPO update and one rollout's policy inference (LSTM actor and critic, G1 sizes).
    Learner(bench_learner::BenchLearnerArgs),
}

fn write_model(out: &std::path::Path, timestep: f64) -> anyhow::Result<()> {
    if !(timestep > 0.0 && timestep.is_finite()) {
        anyhow::bail!("--timestep must be > 0, got {timestep}");
    }
    let opts = afrl_sim::model::ModelOptions { timestep, ..Default::default() };
    std::fs::write(out, afrl_sim::model::g1_mjcf(&opts)).map_err(|e| anyhow::anyhow!("writing {}: {e}", out.display()))?;
    println!("wrote {}", out.display());
    Ok(())
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Train(a) => train::run(a),
        Command::Pipeline(a) => pipeline::run(a),
        Command::Play(a) => play::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Terrain(a) => terrain_cmd::run(a),
        Command::Export(a) => export::run(a),
        Command::Sim2sim(a) => sim2sim::run(a),
        Command::Render(a) => render::run(a),
        Command::Ablate(a) => ablate::run(a),
        Command::Report(a) => report::run(a),
        Command::Model { out, timestep } => write_model(&out, timestep),
        Command::Curves { run } => curves::write_curves(&run).map(|()| println!("wrote {}/curve_*.png", run.display())),
        Command::Compare(a) => curves::compare(a),
        Command::Fuzzy(c) => fuzzy_cmd::run(c),
        Command::Bench(BenchCommand::Env(a)) => bench_env::run(a),
        Command::Bench(BenchCommand::Fuzzy(a)) => bench_fuzzy::run(a),
        Command::Bench(BenchCommand::Learner(a)) => bench_learner::run(a),
        Command::Version => {
            println!("mujoco {}", afrl_sim::mj::version());
            Ok(())
        }
    };
    if let Err(e) = result {
        processes::fail(&format!("{e:#}"));
    }
}
