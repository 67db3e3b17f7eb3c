//! `afrl bench fuzzy`: evaluations per second of the stability supervisor (or any FLL engine).

use std::hint::black_box;
use std::time::{Duration, Instant};

use afrl_fuzzy::controllers::STABILITY_SUPERVISOR_FLL;
use anyhow::Context;
use clap::Args;

#[derive(Args)]
pub struct BenchFuzzyArgs {
    /// Rows per batched evaluation
    #[arg(long, default_value_t = 4096)]
    pub rows: usize,
    /// Seconds to measure each mode
    #[arg(long, default_value_t = 1.0)]
    pub seconds: f64,
    /// Benchmark this engine instead of the stability supervisor (inputs drawn over each
    /// input variable's range)
    #[arg(long)]
    pub fll: Option<std::path::PathBuf>,
    /// Print JSON
    #[arg(long)]
    pub json: bool,
}

/// Rows of inputs spread uniformly over each input's range, so that every rule fires somewhere
/// (a fixed seed: the same inputs on every run).
fn inputs(engine: &afrl_fuzzy::Engine, n: usize) -> Vec<Vec<f64>> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
    let mut next = || rng.random::<f64>();
    let ranges: Vec<(f64, f64)> = engine
        .model()
        .inputs
        .iter()
        .map(|v| if v.minimum.is_finite() && v.maximum.is_finite() { (v.minimum, v.maximum) } else { (-1.0, 1.0) })
        .collect();
    (0..n).map(|_| ranges.iter().map(|(lo, hi)| lo + (hi - lo) * next()).collect()).collect()
}

fn measure(budget: Duration, mut step: impl FnMut() -> usize) -> f64 {
    let start = Instant::now();
    let mut evals = 0usize;
    while start.elapsed() < budget {
        evals += step();
    }
    evals as f64 / start.elapsed().as_secs_f64()
}

pub fn run(args: BenchFuzzyArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.rows > 0, "--rows must be at least 1");
    anyhow::ensure!(args.seconds > 0.0, "--seconds must be positive");
    let budget = Duration::from_secs_f64(args.seconds);
    let (name, text) = match &args.fll {
        Some(p) => (p.display().to_string(), std::fs::read_to_string(p).with_context(|| format!("cannot read FLL file {}", p.display()))?),
        None => ("stability_supervisor".to_string(), STABILITY_SUPERVISOR_FLL.to_string()),
    };
    let mut engine = afrl_fuzzy::engine_from_fll(&text).with_context(|| format!("in {name}"))?;
    let data = inputs(&engine, args.rows);

    let mut out = vec![0.0; engine.model().outputs.len()];
    let mut k = 0;
    let single = measure(budget, || {
        for _ in 0..256 {
            engine.evaluate(black_box(&data[k % data.len()]), &mut out);
            black_box(&out);
            k += 1;
        }
        256
    });

    let mut batch = engine.new_batch(args.rows);
    for (r, row) in data.iter().enumerate() {
        for (i, &x) in row.iter().enumerate() {
            batch.input_mut(i)[r] = x;
        }
    }
    let batched = measure(budget, || {
        engine.process_batch(black_box(&mut batch));
        black_box(batch.rows());
        args.rows
    });

    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "controller": name,
                "single_evals_per_s": single,
                "batch_evals_per_s": batched,
                "batch_rows": args.rows,
                "threads": 1,
            })
        );
    } else {
        println!("{name}: {single:.0} evals/s one at a time, {batched:.0} evals/s in batches of {}", args.rows);
    }
    Ok(())
}
