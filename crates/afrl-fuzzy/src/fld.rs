//! FuzzyLite Dataset (FLD): a header of variable names, then rows of numbers. Used to check an
//! engine against outputs that fuzzylite computed.

use crate::engine::Engine;
use crate::model::VarRef;
use crate::ops::parse_number;

#[derive(Clone, Debug, PartialEq)]
pub struct Fld {
    pub names: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

pub fn parse(text: &str) -> Result<Fld, String> {
    let mut names: Option<Vec<String>> = None;
    let mut rows = Vec::new();
    for (idx, raw) in text.lines().enumerate() {
        let line = idx + 1;
        let content = raw.trim().trim_start_matches('#').trim_start_matches('@').trim();
        if content.is_empty() {
            continue;
        }
        let fields: Vec<&str> = content.split_whitespace().collect();
        match &names {
            None => names = Some(fields.iter().map(|s| s.to_string()).collect()),
            Some(n) => {
                if fields.len() != n.len() {
                    return Err(format!("line {line}: expected {} values, found {}", n.len(), fields.len()));
                }
                let row = fields
                    .iter()
                    .map(|f| parse_number(f).ok_or_else(|| format!("line {line}: bad number <{f}>")))
                    .collect::<Result<Vec<_>, _>>()?;
                rows.push(row);
            }
        }
    }
    let names = names.ok_or("FLD has no header line")?;
    Ok(Fld { names, rows })
}

#[derive(Clone, Debug, PartialEq)]
pub struct Mismatch {
    pub row: usize,
    pub variable: String,
    pub expected: f64,
    pub actual: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    pub rows: usize,
    pub max_abs_error: f64,
    pub mismatched_rows: usize,
    pub first_mismatch: Option<Mismatch>,
}

/// Relative tolerance of the conformance check, times each output's range.
pub const TOLERANCE: f64 = 1e-5;

/// Evaluates every row in order on one engine, as fuzzylite's exporter does, and compares the
/// outputs present in the header. A row mismatches when an output is off by more than
/// `TOLERANCE` × (max − min) of that variable, or when exactly one of the two is NaN.
pub fn check(engine: &mut Engine, data: &Fld) -> Result<Report, String> {
    let mut columns = Vec::new();
    for name in &data.names {
        let var = if let Some(i) = engine.input_index(name) {
            VarRef::Input(i)
        } else if let Some(o) = engine.output_index(name) {
            VarRef::Output(o)
        } else {
            return Err(format!("FLD column <{name}> is not a variable of the engine"));
        };
        columns.push(var);
    }
    for (i, v) in engine.model().inputs.iter().enumerate() {
        if !columns.contains(&VarRef::Input(i)) {
            return Err(format!("FLD has no column for input variable <{}>", v.name));
        }
    }
    let tolerances: Vec<f64> = engine
        .model()
        .outputs
        .iter()
        .map(|o| {
            let range = o.maximum - o.minimum;
            if range.is_finite() { TOLERANCE * range } else { TOLERANCE }
        })
        .collect();
    let mut report = Report { rows: data.rows.len(), max_abs_error: 0.0, mismatched_rows: 0, first_mismatch: None };
    for (r, row) in data.rows.iter().enumerate() {
        for (c, var) in columns.iter().enumerate() {
            if let VarRef::Input(i) = var {
                engine.set_input(*i, row[c]);
            }
        }
        engine.process();
        let mut bad = false;
        for (c, var) in columns.iter().enumerate() {
            let VarRef::Output(o) = *var else { continue };
            let (expected, actual) = (row[c], engine.output(o));
            let wrong = if expected.is_nan() || actual.is_nan() {
                expected.is_nan() != actual.is_nan()
            } else if expected == actual {
                false // also equal infinities, whose difference would be NaN
            } else {
                let e = (expected - actual).abs();
                report.max_abs_error = report.max_abs_error.max(e);
                e > tolerances[o]
            };
            if wrong && !bad {
                bad = true;
                if report.first_mismatch.is_none() {
                    report.first_mismatch = Some(Mismatch { row: r + 1, variable: data.names[c].clone(), expected, actual });
                }
            }
        }
        if bad {
            report.mismatched_rows += 1;
        }
    }
    Ok(report)
}
