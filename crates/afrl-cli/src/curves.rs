//! Training curves of a run as PNGs, drawn from its scalars.jsonl.

use anyhow::{bail, Result};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct CompareArgs {
    /// Run directories (each with a scalars.jsonl); labelled by their directory names.
    #[arg(required = true)]
    runs: Vec<PathBuf>,
    /// The scalar to compare, e.g. Train/mean_reward, Episode/terrain_level.
    #[arg(long, default_value = "Train/mean_reward")]
    scalar: String,
    /// PNG to write.
    #[arg(long)]
    out: PathBuf,
    /// Moving-average window in iterations (1: raw values).
    #[arg(long, default_value_t = 25)]
    window: usize,
}

/// `afrl compare`: one scalar of several runs against the iteration.
pub fn compare(a: CompareArgs) -> Result<()> {
    if a.window == 0 {
        bail!("--window must be at least 1");
    }
    let mut series = Vec::new();
    for run in &a.runs {
        let path = run.join("scalars.jsonl");
        let rows = afrl_runlog::read_jsonl(&path).map_err(|e| anyhow::anyhow!("reading {}: {e}", path.display()))?;
        let points: Vec<(f64, f64)> = rows.iter().filter_map(|r| Some((r.get("iteration")?.as_f64()?, r.get(&a.scalar)?.as_f64()?))).collect();
        if points.is_empty() {
            bail!("{} has no scalar `{}`", path.display(), a.scalar);
        }
        let label = run.file_name().map_or_else(|| run.display().to_string(), |n| n.to_string_lossy().into_owned());
        series.push(afrl_plot::Series { label, points: moving_average(&points, a.window) });
    }
    let title = if a.window > 1 { format!("{} ({}-it. mean)", a.scalar, a.window) } else { a.scalar.clone() };
    afrl_plot::line_chart(&a.out, &afrl_plot::Chart::new(&title, "iteration", &a.scalar), &series)?;
    println!("wrote {}", a.out.display());
    Ok(())
}

/// Charts written for every run: (file, title, y label, scalar names); a chart whose scalars a
/// run does not log (terrain, method) is skipped.
const CHARTS: [(&str, &str, &str, &[&str]); 7] = [
    ("curve_reward.png", "Mean episode return", "return", &["Train/mean_reward"]),
    ("curve_episode_length.png", "Mean episode length", "policy steps", &["Train/mean_episode_length"]),
    ("curve_losses.png", "Losses", "loss", &["Loss/value_function", "Loss/surrogate"]),
    ("curve_std_lr.png", "Action std and learning rate x 100", "value", &["Policy/mean_noise_std", "Loss/learning_rate"]),
    ("curve_terrain.png", "Terrain level (mean row) and fall rate", "value", &["Episode/terrain_level", "Episode/fall_rate"]),
    ("curve_supervisor.png", "Penalty multiplier (p10, mean, p90) and stability index", "value", &["Method/penalty_multiplier_p10", "Method/penalty_multiplier", "Method/penalty_multiplier_p90", "Method/stability_index"]),
    (
        "curve_terrain_controller.png",
        "Terrain controller coefficients (mean over robots)",
        "scale",
        &["Method/terrain_lin_vel_z_mean", "Method/terrain_orientation_mean", "Method/terrain_hip_pos_mean", "Method/terrain_feet_air_time_mean", "Method/terrain_feet_swing_height_mean"],
    ),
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
    // One line per column kind of the grid (`Episode/terrain_level/<kind>`); the kinds are the
    // run's own, so they are read from the log rather than listed above.
    let mut kinds: Vec<String> = Vec::new();
    for r in &rows {
        for k in r.keys().filter(|k| k.starts_with(KIND_LEVEL)) {
            if !kinds.contains(k) {
                kinds.push(k.clone());
            }
        }
    }
    if !kinds.is_empty() {
        let series: Vec<afrl_plot::Series> = kinds
            .iter()
            .map(|k| afrl_plot::Series {
                label: k[KIND_LEVEL.len()..].to_string(),
                points: rows.iter().filter_map(|r| Some((r.get("iteration")?.as_f64()?, r.get(k)?.as_f64()?))).collect(),
            })
            .collect();
        let chart = afrl_plot::Chart::new("Terrain level (mean row) per column kind", "iteration", "row");
        afrl_plot::line_chart(&run.join("curve_terrain_kinds.png"), &chart, &series)?;
    }
    Ok(())
}

const KIND_LEVEL: &str = "Episode/terrain_level/";

pub fn moving_average(points: &[(f64, f64)], window: usize) -> Vec<(f64, f64)> {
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
