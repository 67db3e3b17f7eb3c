//! `afrl fuzzy ...`: evaluation, FLD conformance and pictures of FLL engines.

use std::path::{Path, PathBuf};

use afrl_fuzzy::fld;
use afrl_fuzzy::model::VarRef;
use afrl_fuzzy::term::{Ctx, Shape, Term};
use afrl_fuzzy::Engine;
use afrl_plot::{Chart, Series};
use anyhow::{bail, Context};
use clap::{Args, Subcommand};

#[derive(Subcommand)]
pub enum FuzzyCommand {
    /// Evaluate an engine once (--input) or on every row of an FLD file (--fld)
    Eval(EvalArgs),
    /// Write PNGs of every variable's terms and, for two inputs, the control surfaces
    Plot(PlotArgs),
}

#[derive(Args)]
pub struct EvalArgs {
    /// Engine in FuzzyLite Language
    #[arg(long)]
    pub fll: PathBuf,
    /// Data set whose outputs the engine must reproduce (header of names, then rows)
    #[arg(long, conflicts_with = "input")]
    pub fld: Option<PathBuf>,
    /// Input values for one evaluation: name=value,name=value
    #[arg(long)]
    pub input: Option<String>,
    /// Print JSON
    #[arg(long)]
    pub json: bool,
    /// Which fuzzylite's semantics to follow where the two differ (docs/fuzzy.md)
    #[arg(long, value_enum, default_value_t = CompatArg::Fuzzylite7)]
    pub compat: CompatArg,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum CompatArg {
    /// C++ fuzzylite 7 (the reference outputs in ../shared/conformance/fuzzylite)
    Fuzzylite7,
    /// pyfuzzylite 8 (the fuzzylite on PyPI today)
    Pyfuzzylite8,
}

impl From<CompatArg> for afrl_fuzzy::Compat {
    fn from(c: CompatArg) -> Self {
        match c {
            CompatArg::Fuzzylite7 => afrl_fuzzy::Compat::Fuzzylite7,
            CompatArg::Pyfuzzylite8 => afrl_fuzzy::Compat::Pyfuzzylite8,
        }
    }
}

#[derive(Args)]
pub struct PlotArgs {
    #[arg(long)]
    pub fll: PathBuf,
    /// Folder for the PNG files (created if missing)
    #[arg(long)]
    pub out: PathBuf,
    /// Grid points per axis of a control surface
    #[arg(long, default_value_t = 81)]
    pub grid: usize,
    #[arg(long, value_enum, default_value_t = CompatArg::Fuzzylite7)]
    pub compat: CompatArg,
}

pub fn run(cmd: FuzzyCommand) -> anyhow::Result<()> {
    match cmd {
        FuzzyCommand::Eval(a) => eval(a),
        FuzzyCommand::Plot(a) => plot(a),
    }
}

/// Reads an engine; what fuzzylite would only warn about (a term name defined twice) is printed.
pub fn load_engine(path: &Path, compat: CompatArg) -> anyhow::Result<Engine> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read FLL file {}", path.display()))?;
    let (engine, warnings) = afrl_fuzzy::engine_from_fll_with(&text, compat.into()).with_context(|| format!("in FLL file {}", path.display()))?;
    for w in warnings {
        eprintln!("warning: {}: {w}", path.display());
    }
    Ok(engine)
}

fn parse_inputs(engine: &Engine, spec: &str) -> anyhow::Result<Vec<f64>> {
    let mut values = vec![f64::NAN; engine.model().inputs.len()];
    let mut given = vec![false; values.len()];
    for pair in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let Some((name, value)) = pair.split_once('=') else {
            bail!("expected name=value, found <{pair}>");
        };
        let name = name.trim();
        let i = engine.input_index(name).with_context(|| format!("<{name}> is not an input variable of the engine"))?;
        values[i] = afrl_fuzzy::ops::parse_number(value).with_context(|| format!("bad number <{}> for <{name}>", value.trim()))?;
        given[i] = true;
    }
    if let Some(i) = given.iter().position(|g| !g) {
        bail!("no value given for input variable <{}>", engine.model().inputs[i].name);
    }
    Ok(values)
}

fn eval(a: EvalArgs) -> anyhow::Result<()> {
    let mut engine = load_engine(&a.fll, a.compat)?;
    if let Some(fld_path) = &a.fld {
        let text = std::fs::read_to_string(fld_path).with_context(|| format!("cannot read FLD file {}", fld_path.display()))?;
        let data = fld::parse(&text).map_err(anyhow::Error::msg).with_context(|| format!("in FLD file {}", fld_path.display()))?;
        let report = fld::check(&mut engine, &data).map_err(anyhow::Error::msg).with_context(|| format!("in FLD file {}", fld_path.display()))?;
        if a.json {
            let first = report.first_mismatch.as_ref().map(|m| {
                serde_json::json!({"row": m.row, "variable": m.variable, "expected": m.expected, "actual": m.actual})
            });
            let v = serde_json::json!({
                "engine": engine.model().name,
                "rows": report.rows,
                "max_abs_error": report.max_abs_error,
                "mismatched_rows": report.mismatched_rows,
                "first_mismatch": first,
            });
            println!("{v}");
        } else {
            println!(
                "{}: {} rows, max_abs_error {:e}, mismatched_rows {}",
                engine.model().name, report.rows, report.max_abs_error, report.mismatched_rows
            );
            if let Some(m) = &report.first_mismatch {
                println!("first mismatch: row {} {} expected {} got {}", m.row, m.variable, m.expected, m.actual);
            }
        }
        return Ok(());
    }
    let Some(spec) = &a.input else {
        bail!("give --input name=value,... or --fld FILE");
    };
    let inputs = parse_inputs(&engine, spec)?;
    let mut outputs = vec![0.0; engine.model().outputs.len()];
    engine.evaluate(&inputs, &mut outputs);
    let names = engine.model().outputs.iter().map(|o| o.name.clone());
    if a.json {
        let map: serde_json::Map<String, serde_json::Value> = names.zip(outputs).map(|(n, v)| (n, serde_json::json!(v))).collect();
        println!("{}", serde_json::json!({ "outputs": map }));
    } else {
        for (n, v) in names.zip(outputs) {
            println!("{n} = {v}");
        }
    }
    Ok(())
}

fn term_series(term: &Term, lo: f64, hi: f64, samples: usize) -> Option<Series> {
    let points = match &term.shape {
        // A singleton: a spike at its value.
        Shape::Constant { value } => vec![(*value, 0.0), (*value, 1.0)],
        s if s.depends_on_variables() => return None,
        _ => (0..=samples)
            .map(|k| {
                let x = lo + (hi - lo) * k as f64 / samples as f64;
                (x, term.membership(x, Ctx::EMPTY))
            })
            .collect(),
    };
    Some(Series { label: term.name.clone(), points })
}

fn plot(a: PlotArgs) -> anyhow::Result<()> {
    let mut engine = load_engine(&a.fll, a.compat)?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("cannot create {}", a.out.display()))?;
    let model = engine.model().clone();
    let mut written = Vec::new();
    let vars = model
        .inputs
        .iter()
        .enumerate()
        .map(|(i, v)| (VarRef::Input(i), "input", &v.name, v.minimum, v.maximum))
        .chain(model.outputs.iter().enumerate().map(|(o, v)| (VarRef::Output(o), "output", &v.name, v.minimum, v.maximum)));
    for (var, kind, name, lo, hi) in vars {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            eprintln!("skipping {kind} <{name}>: its range is not finite");
            continue;
        }
        let mut series = Vec::new();
        for t in model.var_terms(var) {
            match term_series(t, lo, hi, 400) {
                Some(s) => series.push(s),
                None => eprintln!("not plotting term <{}> of <{name}>: it depends on other variables", t.name),
            }
        }
        if series.is_empty() {
            eprintln!("skipping {kind} <{name}>: it has no term that can be drawn");
            continue;
        }
        let path = a.out.join(format!("{kind}_{name}.png"));
        let mut chart = Chart::new(name, name, "membership");
        chart.x_range = Some((lo, hi));
        chart.y_range = Some((0.0, series.iter().flat_map(|s| s.points.iter().map(|p| p.1)).fold(1.0, f64::max) * 1.05));
        afrl_plot::line_chart(&path, &chart, &series)?;
        written.push(path);
    }
    if model.inputs.len() == 2 && a.grid >= 2 {
        let axis = |i: usize| -> Option<Vec<f64>> {
            let v = &model.inputs[i];
            (v.minimum.is_finite() && v.maximum.is_finite() && v.minimum < v.maximum)
                .then(|| (0..a.grid).map(|k| v.minimum + (v.maximum - v.minimum) * k as f64 / (a.grid - 1) as f64).collect())
        };
        if let (Some(xs), Some(ys)) = (axis(0), axis(1)) {
            let n_out = model.outputs.len();
            let mut z = vec![vec![vec![f64::NAN; xs.len()]; ys.len()]; n_out];
            let mut out = vec![0.0; n_out];
            for (j, &y) in ys.iter().enumerate() {
                for (i, &x) in xs.iter().enumerate() {
                    engine.evaluate(&[x, y], &mut out);
                    for o in 0..n_out {
                        z[o][j][i] = out[o];
                    }
                }
            }
            for (o, v) in model.outputs.iter().enumerate() {
                let path = a.out.join(format!("surface_{}.png", v.name));
                let title = format!("{} ({}, {})", v.name, model.inputs[0].name, model.inputs[1].name);
                let chart = Chart::new(&title, &model.inputs[0].name, &model.inputs[1].name);
                match afrl_plot::heatmap(&path, &chart, &v.name, &xs, &ys, &z[o]) {
                    Ok(()) => written.push(path),
                    Err(e) => eprintln!("skipping surface of <{}>: {e}", v.name),
                }
            }
        }
    }
    for p in &written {
        println!("{}", p.display());
    }
    if written.is_empty() {
        bail!("nothing could be plotted");
    }
    Ok(())
}
