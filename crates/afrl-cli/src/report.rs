//! `afrl report`: the paper's kinds of evidence, from real runs, in one Markdown file with its
//! PNGs beside it: success-rate tables (measured with `afrl eval`'s protocol, the paper's numbers
//! in their own labelled column), training curves, the ablation's tables and figures,
//! membership functions of the fuzzy controllers, and pictures of the robot. Each item says
//! the command, config, seed and machine that produced it. Evaluations are cached in the output
//! folder, so a second run only redoes what changed.

use crate::eval::{ConditionSet, EvalCache, EvalSpec};
use anyhow::{bail, Context, Result};
use clap::Args;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;

#[derive(Args)]
pub struct ReportArgs {
    /// Report file (TOML): [[policy]], [[table]], [[frames]], [fuzzy], [ablation]; paths relative to it; see configs/reports/project.toml.
    #[arg(long)]
    config: PathBuf,
    /// Folder for REPORT.md and its PNGs.
    #[arg(long, required_unless_present = "check")]
    out: Option<PathBuf>,
    /// Only check the report file (its policies, configs and FLL files exist), then exit.
    #[arg(long)]
    check: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ReportFile {
    title: String,
    #[serde(default)]
    eval: EvalDefaults,
    policy: Vec<PolicyEntry>,
    #[serde(default)]
    table: Vec<Table>,
    #[serde(default)]
    frames: Vec<Frames>,
    #[serde(default)]
    fuzzy: Option<Fuzzy>,
    #[serde(default)]
    ablation: Option<Ablation>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EvalDefaults {
    robots: usize,
    trials: usize,
    seconds: f64,
}

impl Default for EvalDefaults {
    fn default() -> Self {
        Self { robots: 100, trials: 10, seconds: 20.0 }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PolicyEntry {
    name: String,
    path: PathBuf,
    /// How it was trained: command, config, seed, machine, wall time (from runs.md).
    trained: String,
    /// Its training log (scalars.jsonl, or .jsonl.gz), for curves.
    #[serde(default)]
    scalars: Option<PathBuf>,
    /// Env config to evaluate with (its randomization is what `randomized` keeps; its height-scan
    /// setting must match the policy).
    #[serde(default)]
    config: Option<PathBuf>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Table {
    title: String,
    terrains: Vec<String>,
    #[serde(default = "nominal_only")]
    conditions: Vec<String>,
    /// Policy names (default: all).
    #[serde(default)]
    policies: Vec<String>,
    /// What the paper reports for this table, quoted with its source.
    #[serde(default)]
    paper: Option<String>,
    /// Stairs as `heightfield` ramps (the default, whatever a policy's config trained on) or
    /// solid `boxes` with vertical risers, so that one table compares its policies on one kind.
    #[serde(default)]
    stairs: afrl_sim::ground::StairsGeometry,
}

/// The `--stairs` argument of a table's evaluations. Heightfield tables keep the cache keys
/// they had before tables could say which stairs (every evaluation then ran on heightfields).
fn stairs_arg(stairs: afrl_sim::ground::StairsGeometry) -> &'static str {
    match stairs {
        afrl_sim::ground::StairsGeometry::Heightfield => " --stairs heightfield",
        afrl_sim::ground::StairsGeometry::Boxes => " --stairs boxes",
    }
}

fn stairs_key(stairs: afrl_sim::ground::StairsGeometry) -> &'static str {
    match stairs {
        afrl_sim::ground::StairsGeometry::Heightfield => "",
        boxes => stairs_arg(boxes),
    }
}

fn nominal_only() -> Vec<String> {
    vec!["nominal".into()]
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Frames {
    policy: String,
    terrain: String,
    #[serde(default = "frame_seconds")]
    seconds: f64,
    #[serde(default)]
    gif: bool,
    #[serde(default = "frame_width")]
    width: usize,
    #[serde(default = "frame_height")]
    height: usize,
}

fn frame_width() -> usize {
    480
}
fn frame_height() -> usize {
    360
}

fn frame_seconds() -> f64 {
    4.0
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Fuzzy {
    files: Vec<PathBuf>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Ablation {
    /// An `afrl ablate` output folder (ablation.md and its figures).
    dir: PathBuf,
}

/// `a/b/../../c` as `c`: a path as the user would write it (lexically; no symlinks followed).
fn tidy(p: &std::path::Path) -> PathBuf {
    use std::path::Component;
    let mut out: Vec<Component> = Vec::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir if matches!(out.last(), Some(Component::Normal(_))) => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    if out.is_empty() {
        PathBuf::from(".")
    } else {
        out.iter().collect()
    }
}

fn slug(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_lowercase() } else { '-' }).collect::<String>().split('-').filter(|p| !p.is_empty()).collect::<Vec<_>>().join("-")
}

fn conditions(s: &str) -> Result<ConditionSet> {
    match s {
        "nominal" => Ok(ConditionSet::Nominal),
        "randomized" => Ok(ConditionSet::Randomized),
        o => bail!("conditions `{o}`: expected nominal or randomized"),
    }
}

/// Runs this binary's subcommand, returning its stdout (stderr on failure in the error).
fn afrl(args: &[&str]) -> Result<String> {
    let out = std::process::Command::new(std::env::current_exe()?).args(args).output()?;
    if !out.status.success() {
        bail!("afrl {}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim());
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

pub fn run(a: ReportArgs) -> Result<()> {
    let text = std::fs::read_to_string(&a.config).with_context(|| format!("reading {}", a.config.display()))?;
    let mut f: ReportFile = toml::from_str(&text).map_err(|e| anyhow::anyhow!("report file {}: {}", a.config.display(), e.to_string().trim_end()))?;
    // Paths are relative to the report file, as in pipeline files.
    let base = a.config.parent().unwrap_or(std::path::Path::new(".")).to_path_buf();
    let rel = |p: &mut PathBuf| {
        if p.is_relative() {
            *p = tidy(&base.join(&*p));
        }
    };
    for p in f.policy.iter_mut() {
        rel(&mut p.path);
        p.scalars.as_mut().map(rel);
        p.config.as_mut().map(rel);
    }
    f.fuzzy.iter_mut().flat_map(|z| z.files.iter_mut()).for_each(rel);
    if let Some(ab) = f.ablation.as_mut() {
        rel(&mut ab.dir);
    }
    let policies: BTreeMap<&str, &PolicyEntry> = f.policy.iter().map(|p| (p.name.as_str(), p)).collect();
    for p in &f.policy {
        if !p.path.is_file() {
            bail!("policy `{}`: {} does not exist", p.name, p.path.display());
        }
    }
    for t in &f.table {
        for n in &t.policies {
            if !policies.contains_key(n.as_str()) {
                bail!("table `{}`: no policy named `{n}`", t.title);
            }
        }
        for c in &t.conditions {
            conditions(c)?;
        }
    }
    for p in f.policy.iter().filter_map(|p| p.config.as_ref()).chain(f.fuzzy.iter().flat_map(|z| z.files.iter())) {
        if !p.is_file() {
            bail!("{} does not exist", p.display());
        }
    }
    if a.check {
        println!("{}: {} policies, {} tables, valid", a.config.display(), f.policy.len(), f.table.len());
        return Ok(());
    }
    let out = a.out.clone().expect("clap requires --out without --check");
    let out_dir = out;
    std::fs::create_dir_all(&out_dir)?;
    let machine = crate::train::machine_description();
    let mut md = String::new();
    writeln!(md, "# {}\n", f.title)?;
    writeln!(md, "Written by `afrl report --config {} --out {}` on {machine}. Every number below was measured by that command from the policies listed; what the paper reports is quoted after each table and labelled as the paper's.\n", a.config.display(), out_dir.display())?;
    writeln!(md, "## Policies\n\n| name | file | how it was trained |\n|---|---|---|")?;
    for p in &f.policy {
        writeln!(md, "| {} | `{}` | {} |", p.name, p.path.display(), p.trained)?;
    }

    // Success-rate tables.
    let mut cache = EvalCache::open(out_dir.join("eval-cache.json"));
    let e = &f.eval;
    for t in &f.table {
        writeln!(md, "\n## {}\n", t.title)?;
        writeln!(md, "Success rate (the paper's criterion: no base height < 0.3 m, no |pitch| or |roll| > 0.5 rad in {} s) / traversal rate (a success that also covered half the commanded distance or climbed half the reachable steps), mean ± std over {} trials of {} robots, command 0.5 m/s; `afrl eval --policy P --terrain T --robots {} --trials {} --seconds {} --conditions C{}`.\n", e.seconds, e.trials, e.robots, e.robots, e.trials, e.seconds, stairs_arg(t.stairs))?;
        let names: Vec<&str> = if t.policies.is_empty() { f.policy.iter().map(|p| p.name.as_str()).collect() } else { t.policies.iter().map(|s| s.as_str()).collect() };
        let mut header = "| policy |".to_string();
        let mut rule = "|---|".to_string();
        for terrain in &t.terrains {
            for c in &t.conditions {
                header.push_str(&format!(" {terrain} ({c}) |"));
                rule.push_str("---|");
            }
        }
        writeln!(md, "{header}\n{rule}")?;
        for n in names {
            let p = policies[n];
            let mut row = format!("| {n} |");
            for terrain in &t.terrains {
                for c in &t.conditions {
                    // Heightfield tables' keys stay as they were, so cached results still match.
                    let key = format!("{}|{}|{terrain}|{c}|{}x{}x{}{}", p.path.display(), p.config.as_ref().map_or(String::new(), |c| c.display().to_string()), e.robots, e.trials, e.seconds, stairs_key(t.stairs));
                    let spec = EvalSpec { policy: p.path.clone(), terrain: terrain.clone(), robots: e.robots, trials: e.trials, seed: 0, cmd: [0.5, 0.0, 0.0], seconds: e.seconds, conditions: conditions(c)?, config: p.config.clone(), stairs: Some(t.stairs), threads: 0 };
                    let r = cache.get_or_evaluate(&key, &spec, &format!("{n} on {terrain} ({c})"))?;
                    let g = |k: &str| 100.0 * r[k].as_f64().unwrap_or(f64::NAN);
                    row.push_str(&format!(" {:.0} ± {:.0} % / {:.0} % |", g("success_rate_mean"), g("success_rate_std"), g("traversal_rate_mean")));
                }
            }
            writeln!(md, "{row}")?;
        }
        if let Some(paper) = &t.paper {
            writeln!(md, "\nThe paper reports (not measured here): {paper}")?;
        }
    }

    // Training curves.
    let with_logs: Vec<&PolicyEntry> = f.policy.iter().filter(|p| p.scalars.is_some()).collect();
    if !with_logs.is_empty() {
        writeln!(md, "\n## Training curves\n")?;
        for p in with_logs {
            let path = p.scalars.as_ref().unwrap();
            let rows = afrl_runlog::read_jsonl(path).map_err(|e| anyhow::anyhow!("reading {}: {e}", path.display()))?;
            for (scalar, what) in [("Train/mean_reward", "mean episode return"), ("Episode/terrain_level", "mean terrain row")] {
                let pts: Vec<(f64, f64)> = rows.iter().filter_map(|r| Some((r.get("iteration")?.as_f64()?, r.get(scalar)?.as_f64()?))).collect();
                if pts.is_empty() {
                    continue;
                }
                let file = format!("curve-{}-{}.png", slug(&p.name), slug(scalar));
                let smooth = crate::curves::moving_average(&pts, 25);
                let title = format!("{}: {what}", p.name);
                afrl_plot::line_chart(&out_dir.join(&file), &afrl_plot::Chart::new(&title, "iteration", scalar), &[afrl_plot::Series { label: format!("{scalar} (25-it. mean)"), points: smooth }])?;
                writeln!(md, "![{title}]({file})\n\n{title}; from `{}` ({}).\n", path.display(), p.trained)?;
            }
        }
    }

    // The ablation.
    if let Some(ab) = &f.ablation {
        writeln!(md, "\n## Ablation\n")?;
        match std::fs::read_to_string(ab.dir.join("ablation.md")) {
            Ok(text) => {
                for e in std::fs::read_dir(&ab.dir)?.flatten() {
                    let png = e.file_name().to_string_lossy().to_string();
                    if png.ends_with(".png") && ["figure9", "convergence", "curve-"].iter().any(|p| png.starts_with(p)) {
                        std::fs::copy(e.path(), out_dir.join(format!("ablation-{png}")))?;
                    }
                }
                let text = text.replace("](figure9", "](ablation-figure9").replace("](convergence", "](ablation-convergence").replace("](curve-", "](ablation-curve-");
                // Its headings go two levels down, under this section's.
                for line in text.lines() {
                    if line.starts_with('#') {
                        md.push_str("##");
                    }
                    md.push_str(line);
                    md.push('\n');
                }
            }
            Err(_) => writeln!(md, "No ablation results in `{}` yet (`afrl ablate` writes them).", ab.dir.display())?,
        }
    }

    // Membership functions.
    if let Some(fz) = &f.fuzzy {
        writeln!(md, "\n## Fuzzy controllers: membership functions\n")?;
        for fll in &fz.files {
            let stem = fll.file_stem().map_or("engine".into(), |s| s.to_string_lossy().into_owned());
            let dir = out_dir.join(format!("fuzzy-{}", slug(&stem)));
            afrl(&["fuzzy", "plot", "--fll", &fll.display().to_string(), "--out", &dir.display().to_string()])?;
            writeln!(md, "`afrl fuzzy plot --fll {}`:\n", fll.display())?;
            let mut pngs: Vec<PathBuf> = std::fs::read_dir(&dir)?.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|x| x == "png")).collect();
            pngs.sort();
            for png in pngs {
                let rel = png.strip_prefix(&out_dir).unwrap_or(&png).display().to_string();
                writeln!(md, "![{rel}]({rel})")?;
            }
            md.push('\n');
        }
    }

    // Pictures of the robot.
    if !f.frames.is_empty() {
        writeln!(md, "\n## The robot\n")?;
        for fr in &f.frames {
            let p = policies.get(fr.policy.as_str()).with_context(|| format!("frames: no policy named `{}`", fr.policy))?;
            let ext = if fr.gif { "gif" } else { "png" };
            let file = format!("robot-{}-{}.{ext}", slug(&fr.policy), slug(&fr.terrain));
            let args = ["render", "--policy", &p.path.display().to_string(), "--terrain", &fr.terrain, "--seconds", &fr.seconds.to_string(), "--width", &fr.width.to_string(), "--height", &fr.height.to_string(), "--out", &out_dir.join(&file).display().to_string()];
            match afrl(&args) {
                Ok(_) => writeln!(md, "![{} on {}]({file})\n\n{} on `{}`, {} s at 0.5 m/s: `afrl {}`.\n", fr.policy, fr.terrain, fr.policy, fr.terrain, fr.seconds, args.join(" "))?,
                Err(e) => writeln!(md, "(No picture of {} on {}: {e})\n", fr.policy, fr.terrain)?,
            }
        }
    }
    std::fs::write(out_dir.join("REPORT.md"), md)?;
    println!("wrote {}", out_dir.join("REPORT.md").display());
    Ok(())
}
