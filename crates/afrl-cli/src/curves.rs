//! Training curves of a run as PNGs, drawn from its scalars.jsonl.

use anyhow::Result;
use std::path::Path;

/// Charts written for every run: (file, title, y label, scalar names).
const CHARTS: [(&str, &str, &str, &[&str]); 4] = [
    ("curve_reward.png", "Mean episode return", "return", &["Train/mean_reward"]),
    ("curve_episode_length.png", "Mean episode length", "policy steps", &["Train/mean_episode_length"]),
    ("curve_losses.png", "Losses", "loss", &["Loss/value_function", "Loss/surrogate"]),
    ("curve_std_lr.png", "Action std and learning rate x 100", "value", &["Policy/mean_noise_std", "Loss/learning_rate"]),
];

pub fn write_curves(run: &Path) -> Result<()> {
    let path = run.join("scalars.jsonl");
    let rows = afrl_runlog::read_jsonl(&path).map_err(|e| anyhow::anyhow!("reading {}: {e}", path.display()))?;
    for (file, title, ylabel, names) in CHARTS {
        let series: Vec<afrl_plot::Series> = names
            .iter()
            .map(|n| {
                let scale = if *n == "Loss/learning_rate" { 100.0 } else { 1.0 };
                afrl_plot::Series {
                    label: n.to_string(),
                    points: rows
                        .iter()
                        .filter_map(|r| Some((r.get("iteration")?.as_f64()?, r.get(*n)?.as_f64()? * scale)))
                        .collect(),
                }
            })
            .filter(|s| !s.points.is_empty())
            .flat_map(|s| {
                // Per-iteration episode statistics are noisy (few episodes end in an iteration
                // once robots survive); a 25-iteration moving average shows the trend.
                let smooth = afrl_plot::Series { label: format!("{} (25-it. mean)", s.label), points: moving_average(&s.points, 25) };
                [s, smooth]
            })
            .collect();
        if series.is_empty() {
            continue;
        }
        afrl_plot::line_chart(&run.join(file), &afrl_plot::Chart::new(title, "iteration", ylabel), &series)?;
    }
    Ok(())
}

fn moving_average(points: &[(f64, f64)], window: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(points.len());
    let mut sum = 0.0;
    for (i, p) in points.iter().enumerate() {
        sum += p.1;
        if i >= window {
            sum -= points[i - window].1;
        }
        out.push((p.0, sum / (i + 1).min(window) as f64));
    }
    out
}
