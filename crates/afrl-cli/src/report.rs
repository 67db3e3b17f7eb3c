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
    /// Report file (TOML): [[policy]], [[table]], [[sim2sim]], [[frames]], [fuzzy], [ablation]; paths relative to it; see configs/reports/project.toml.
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
    sim2sim: Vec<Sim2SimTable>,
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

/// Policies run outside afrl's env: `afrl sim2sim` in another MJCF under Unitree's deploy loop,
/// on the plane or box stairs (vertical risers) built of geoms, from seeded starts.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Sim2SimTable {
    title: String,
    /// Deploy YAML in Unitree's deploy_mujoco format (its dt, decimation, gains, scales).
    deploy_yaml: PathBuf,
    /// The MJCF. Unitree's description is not part of the repository: where this file is
    /// missing, the report says so in place of the table instead of failing.
    xml: PathBuf,
    /// Drop mesh assets and geoms (descriptions shipped without their meshes).
    #[serde(default)]
    strip_meshes: bool,
    /// `afrl sim2sim --terrain` specs: plane, stairs:H, stairs-down:H, ...
    terrains: Vec<String>,
    /// Policy names (default: all).
    #[serde(default)]
    policies: Vec<String>,
    #[serde(default = "sim2sim_trials")]
    trials: usize,
    #[serde(default = "sim2sim_seconds")]
    seconds: f64,
}

fn sim2sim_trials() -> usize {
    10
}

fn sim2sim_seconds() -> f64 {
    20.0
}

/// Steps of each box staircase in the sim2sim tables (`afrl sim2sim --stair-steps`).
const SIM2SIM_STAIR_STEPS: i64 = 10;

/// A sim2sim cell: upright trials, then the mean speed on flat ground, or on stairs the mean
/// steps climbed (descended, on the way down) and the trials that took the whole flight.
fn sim2sim_cell(r: &serde_json::Value) -> String {
    let per = r["per_trial"].as_array().map(Vec::as_slice).unwrap_or_default();
    let n = per.len();
    let upright = per.iter().filter(|t| t["fell"] == false).count();
    match r["mean_steps_climbed"].as_f64() {
        Some(steps) => {
            let all = per.iter().filter(|t| t["steps_climbed"].as_i64().is_some_and(|s| s.abs() >= SIM2SIM_STAIR_STEPS)).count();
            format!("{upright}/{n} · {:.1} · {all}/{n}", steps.abs())
        }
        None => format!("{upright}/{n} · {:.2} m/s", r["mean_vx_mps"].as_f64().unwrap_or(f64::NAN)),
    }
}

/// A table's policies: those it names, or every listed one when it names none.
fn listed_or_all<'a>(names: &'a [String], all: &'a [PolicyEntry]) -> Vec<&'a str> {
    if names.is_empty() {
        all.iter().map(|p| p.name.as_str()).collect()
    } else {
        names.iter().map(String::as_str).collect()
    }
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
    /// Env config of the rollout (`afrl render --config`), e.g. a slab-trained policy's own, so
    /// that its stairs are drawn as the slabs it climbs. Default: render's own env.
    #[serde(default)]
    config: Option<PathBuf>,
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
    f.frames.iter_mut().filter_map(|fr| fr.config.as_mut()).for_each(rel);
    for t in f.sim2sim.iter_mut() {
        rel(&mut t.deploy_yaml);
        rel(&mut t.xml);
    }
    if let Some(ab) = f.ablation.as_mut() {
        rel(&mut ab.dir);
    }
    let policies: BTreeMap<&str, &PolicyEntry> = f.policy.iter().map(|p| (p.name.as_str(), p)).collect();
    for p in &f.policy {
        if !p.path.is_file() {
            bail!("policy `{}`: {} does not exist", p.name, p.path.display());
        }
    }
    // Every name a table, sim2sim table or picture gives must be a listed policy.
    let known = |n: &str, place: &str| if policies.contains_key(n) { Ok(()) } else { Err(anyhow::anyhow!("{place}: no policy named `{n}`")) };
    for t in &f.table {
        for n in &t.policies {
            known(n, &format!("table `{}`", t.title))?;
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
    for t in &f.sim2sim {
        for n in &t.policies {
            known(n, &format!("sim2sim table `{}`", t.title))?;
        }
        if !t.deploy_yaml.is_file() {
            bail!("sim2sim table `{}`: deploy YAML {} does not exist", t.title, t.deploy_yaml.display());
        }
        if t.trials == 0 || !(t.seconds > 0.0 && t.seconds.is_finite()) {
            bail!("sim2sim table `{}`: trials must be at least 1 and seconds positive (got {} and {})", t.title, t.trials, t.seconds);
        }
        for terrain in &t.terrains {
            terrain.parse::<afrl_terrain::TerrainSpec>().map_err(|e| anyhow::anyhow!("sim2sim table `{}`: terrain `{terrain}`: {e}", t.title))?;
        }
        if !t.xml.is_file() {
            eprintln!("note: sim2sim table `{}`: {} does not exist here; the report will say so in its place", t.title, t.xml.display());
        }
    }
    for fr in &f.frames {
        known(&fr.policy, "frames")?;
        if let Some(c) = fr.config.as_ref().filter(|c| !c.is_file()) {
            bail!("frames of `{}` on {}: config {} does not exist", fr.policy, fr.terrain, c.display());
        }
    }
    if a.check {
        println!("{}: {} policies, {} tables, {} sim2sim tables, valid", a.config.display(), f.policy.len(), f.table.len(), f.sim2sim.len());
        return Ok(());
    }
    let out = a.out.clone().expect("clap requires --out without --check");
    let out_dir = out;
    std::fs::create_dir_all(&out_dir)?;
    let machine = crate::train::machine_description();
    let mut md = String::new();
    writeln!(md, "# {}\n", f.title)?;
    writeln!(md, "Written by `afrl report --config {} --out {}` on {machine}. Every number below was measured by that command from the policies listed; what the paper reports is quoted after each table and labelled as the paper's. Measurements are cached in `eval-cache.json` under the command and the contents of the files they read, so a cell may come from an earlier run of this command, possibly on another machine.\n", a.config.display(), out_dir.display())?;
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
        let names = listed_or_all(&t.policies, &f.policy);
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

    // Outside afrl's env: other MJCFs under Unitree's deploy loop.
    for t in &f.sim2sim {
        writeln!(md, "\n## {}\n", t.title)?;
        let stairs = t.terrains.iter().any(|x| x.contains("stairs"));
        let what = if stairs {
            format!("Box stairs of {SIM2SIM_STAIR_STEPS} steps (vertical risers, treads 0.31 m). Each cell: trials upright for the whole {} s · mean steps climbed (descended on the way down; on the plane, the mean forward speed) · trials that took all {SIM2SIM_STAIR_STEPS}", t.seconds)
        } else {
            format!("Each cell: trials upright for the whole {} s · mean forward speed", t.seconds)
        };
        writeln!(md, "`afrl sim2sim --deploy-yaml {} --xml {}{} --policy P --terrain T --stair-steps {SIM2SIM_STAIR_STEPS} --cmd 0.5,0,0 --seconds {} --trials {} --json`. Trial 0 starts from the model's reference pose, each later one from a seeded offset of the start (x within half a tread, y ±0.3 m, yaw ±0.2 rad). {what}.\n", t.deploy_yaml.display(), t.xml.display(), if t.strip_meshes { " --strip-meshes" } else { "" }, t.seconds, t.trials)?;
        if !t.xml.is_file() {
            writeln!(md, "(Not measured: {} does not exist on this machine.)", t.xml.display())?;
            continue;
        }
        let names = listed_or_all(&t.policies, &f.policy);
        let (seconds, trials, steps) = (t.seconds.to_string(), t.trials.to_string(), SIM2SIM_STAIR_STEPS.to_string());
        let (yaml, xml) = (t.deploy_yaml.to_str().context("deploy YAML path")?, t.xml.to_str().context("xml path")?);
        writeln!(md, "| policy |{}\n|---|{}", t.terrains.iter().map(|x| format!(" {x} |")).collect::<String>(), "---|".repeat(t.terrains.len()))?;
        for n in names {
            let p = policies[n];
            let mut row = format!("| {n} |");
            let policy = p.path.display().to_string();
            for terrain in &t.terrains {
                let mut args = vec!["sim2sim", "--deploy-yaml", yaml, "--xml", xml, "--policy", &policy, "--terrain", terrain, "--stair-steps", &steps, "--cmd", "0.5,0,0", "--seconds", &seconds, "--trials", &trials, "--json"];
                if t.strip_meshes {
                    args.push("--strip-meshes");
                }
                let key = format!("sim2sim|{}", args[1..].join(" "));
                let files = [p.path.as_path(), t.deploy_yaml.as_path(), t.xml.as_path()];
                let r = cache.get_or_compute(&key, &files, &format!("{n} in {} on {terrain}", t.xml.display()), || {
                    let out = afrl(&args)?;
                    serde_json::from_str(out.trim()).with_context(|| format!("afrl {}: not one JSON object", args.join(" ")))
                })?;
                row.push_str(&format!(" {} |", sim2sim_cell(r)));
            }
            writeln!(md, "{row}")?;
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
            let p = policies[fr.policy.as_str()];
            let ext = if fr.gif { "gif" } else { "png" };
            let file = format!("robot-{}-{}.{ext}", slug(&fr.policy), slug(&fr.terrain));
            let mut args: Vec<String> = ["render", "--policy", &p.path.display().to_string(), "--terrain", &fr.terrain, "--seconds", &fr.seconds.to_string(), "--width", &fr.width.to_string(), "--height", &fr.height.to_string(), "--out", &out_dir.join(&file).display().to_string()].map(String::from).into();
            if let Some(c) = &fr.config {
                args.extend(["--config".to_string(), c.display().to_string()]);
            }
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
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
