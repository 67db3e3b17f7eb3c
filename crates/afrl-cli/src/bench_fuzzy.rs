//! `afrl bench fuzzy`: evaluations per second of the stability supervisor.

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
    /// Print JSON
    #[arg(long)]
    pub json: bool,
}

/// Inputs spread over both ranges so that every rule fires somewhere (a fixed LCG, no rand dep).
fn inputs(n: usize) -> Vec<[f64; 2]> {
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n).map(|_| [2.0 * next() - 1.0, next()]).collect()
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
    let mut engine = afrl_fuzzy::engine_from_fll(STABILITY_SUPERVISOR_FLL).context("stability supervisor")?;
    let data = inputs(args.rows);

    let mut out = [0.0];
    let mut k = 0;
    let single = measure(budget, || {
        for _ in 0..256 {
            engine.evaluate(black_box(&data[k % data.len()]), &mut out);
            black_box(out[0]);
            k += 1;
        }
        256
    });

    let mut batch = engine.new_batch(args.rows);
    for (r, x) in data.iter().enumerate() {
        batch.inputs[0][r] = x[0];
        batch.inputs[1][r] = x[1];
    }
    let batched = measure(budget, || {
        engine.process_batch(black_box(&mut batch));
        black_box(batch.outputs[0][0]);
        args.rows
    });

    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "controller": "stability_supervisor",
                "single_evals_per_s": single,
                "batch_evals_per_s": batched,
                "batch_rows": args.rows,
                "threads": 1,
            })
        );
    } else {
        println!("stability_supervisor: {single:.0} evals/s one at a time, {batched:.0} evals/s in batches of {}", args.rows);
    }
    Ok(())
}
