//! FuzzyLite Language: reading with line-numbered errors, and writing.

use std::fmt::Write as _;

use crate::expr::{Expr, Slot};
use crate::model::*;
use crate::norm::{SNorm, TNorm};
use crate::ops::{fmt_number, parse_number};
use crate::rule::{parse_rule, rule_text};
use crate::term::{Shape, Term};
use crate::Compat;

/// A problem in FLL text; `line` is 1-based, or 0 for problems of the engine as a whole.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FllError {
    pub line: usize,
    pub message: String,
}

impl std::fmt::Display for FllError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.line == 0 {
            write!(f, "invalid engine: {}", self.message)
        } else {
            write!(f, "line {}: {}", self.line, self.message)
        }
    }
}

impl std::error::Error for FllError {}

fn err<T>(line: usize, message: impl Into<String>) -> Result<T, FllError> {
    Err(FllError { line, message: message.into() })
}

enum Section {
    None,
    Input,
    Output,
    Block,
}

/// Keeps only the characters fuzzylite allows in names.
fn valid_name(s: &str) -> String {
    let n: String = s.chars().filter(|c| c.is_ascii_alphanumeric() || *c == '_' || *c == '.').collect();
    if n.is_empty() { "unnamed".into() } else { n }
}

fn parse_bool(v: &str, line: usize) -> Result<bool, FllError> {
    match v {
        "true" => Ok(true),
        "false" => Ok(false),
        _ => err(line, format!("expected <true> or <false>, found <{v}>")),
    }
}

fn parse_num(v: &str, line: usize, what: &str) -> Result<f64, FllError> {
    parse_number(v).ok_or_else(|| FllError { line, message: format!("bad number <{v}> for {what}") })
}

fn parse_tnorm(v: &str, line: usize) -> Result<Option<TNorm>, FllError> {
    if v == "none" || v.is_empty() {
        return Ok(None);
    }
    TNorm::from_name(v).map(Some).ok_or_else(|| FllError { line, message: format!("unknown T-norm <{v}>") })
}

fn parse_snorm(v: &str, line: usize) -> Result<Option<SNorm>, FllError> {
    if v == "none" || v.is_empty() {
        return Ok(None);
    }
    SNorm::from_name(v).map(Some).ok_or_else(|| FllError { line, message: format!("unknown S-norm <{v}>") })
}

fn parse_range(v: &str, line: usize) -> Result<(f64, f64), FllError> {
    let parts: Vec<&str> = v.split_whitespace().collect();
    if parts.len() != 2 {
        return err(line, format!("range needs two numbers, found <{v}>"));
    }
    Ok((parse_num(parts[0], line, "range")?, parse_num(parts[1], line, "range")?))
}

fn parse_defuzzifier(v: &str, line: usize, default_resolution: usize) -> Result<Option<Defuzzifier>, FllError> {
    let parts: Vec<&str> = v.split_whitespace().collect();
    let Some(&name) = parts.first() else {
        return err(line, "defuzzifier needs a name");
    };
    if name == "none" {
        return Ok(None);
    }
    if parts.len() > 2 {
        return err(line, format!("defuzzifier takes at most one parameter, found <{v}>"));
    }
    let integral = |make: fn(usize) -> Defuzzifier| -> Result<Option<Defuzzifier>, FllError> {
        let res = match parts.get(1) {
            None => default_resolution,
            Some(p) => {
                let r = parse_num(p, line, "resolution")?;
                if !(1.0..=Defuzzifier::MAX_RESOLUTION as f64).contains(&r) || r.fract() != 0.0 {
                    return err(line, format!("resolution must be a whole number from 1 to {}, found <{p}>", Defuzzifier::MAX_RESOLUTION));
                }
                r as usize
            }
        };
        Ok(Some(make(res)))
    };
    let weighted = |make: fn(WeightedType) -> Defuzzifier| -> Result<Option<Defuzzifier>, FllError> {
        let t = match parts.get(1).copied() {
            None | Some("Automatic") => WeightedType::Automatic,
            Some("TakagiSugeno") => WeightedType::TakagiSugeno,
            Some("Tsukamoto") => WeightedType::Tsukamoto,
            Some(o) => return err(line, format!("unknown weighted defuzzifier type <{o}>")),
        };
        Ok(Some(make(t)))
    };
    match name {
        "Centroid" => integral(Defuzzifier::Centroid),
        "Bisector" => integral(Defuzzifier::Bisector),
        "SmallestOfMaximum" => integral(Defuzzifier::SmallestOfMaximum),
        "LargestOfMaximum" => integral(Defuzzifier::LargestOfMaximum),
        "MeanOfMaximum" => integral(Defuzzifier::MeanOfMaximum),
        "WeightedAverage" => weighted(Defuzzifier::WeightedAverage),
        "WeightedSum" => weighted(Defuzzifier::WeightedSum),
        o => err(line, format!("unknown defuzzifier <{o}>")),
    }
}

fn parse_activation(v: &str, line: usize) -> Result<Activation, FllError> {
    let parts: Vec<&str> = v.split_whitespace().collect();
    let args = parts.get(1..).unwrap_or(&[]);
    let count = |s: &str| -> Result<i64, FllError> {
        let n = parse_num(s, line, "number of rules")?;
        if n.fract() != 0.0 || n.abs() > 1e15 {
            return err(line, format!("number of rules must be whole, found <{s}>"));
        }
        Ok(n as i64)
    };
    let arity = |n: usize| -> Result<(), FllError> {
        if args.len() > n {
            return err(line, format!("activation <{}> takes at most {n} parameters", parts[0]));
        }
        Ok(())
    };
    match parts.first().copied() {
        None | Some("none") => Ok(Activation::General),
        Some("General") => arity(0).map(|_| Activation::General),
        Some("Proportional") => arity(0).map(|_| Activation::Proportional),
        Some(k @ ("First" | "Last")) => {
            arity(2)?;
            let rules = args.first().map(|s| count(s)).transpose()?.unwrap_or(1);
            let threshold = args.get(1).map(|s| parse_num(s, line, "threshold")).transpose()?.unwrap_or(0.0);
            Ok(if k == "First" { Activation::First { rules, threshold } } else { Activation::Last { rules, threshold } })
        }
        Some(k @ ("Highest" | "Lowest")) => {
            arity(1)?;
            let rules = args.first().map(|s| count(s)).transpose()?.unwrap_or(1);
            Ok(if k == "Highest" { Activation::Highest { rules } } else { Activation::Lowest { rules } })
        }
        Some("Threshold") => {
            arity(2)?;
            let comparison = match args.first() {
                None => Comparison::Ge,
                Some(s) => Comparison::ALL
                    .iter()
                    .find(|(_, sym)| sym == s)
                    .map(|(c, _)| *c)
                    .ok_or_else(|| FllError { line, message: format!("unknown comparison <{s}>") })?,
            };
            let value = args.get(1).map(|s| parse_num(s, line, "threshold")).transpose()?.unwrap_or(0.0);
            Ok(Activation::Threshold { comparison, value })
        }
        Some(o) => err(line, format!("unknown activation <{o}>")),
    }
}

fn parse_term(v: &str, line: usize) -> Result<Term, FllError> {
    let mut parts = v.split_whitespace();
    let (Some(name), Some(class)) = (parts.next(), parts.next()) else {
        return err(line, format!("expected <name Type parameters> for a term, found <{v}>"));
    };
    let name = valid_name(name);
    if class == "Function" {
        let text: Vec<&str> = parts.collect();
        let expr = Expr::parse(&text.join(" ")).map_err(|m| FllError { line, message: m })?;
        return Ok(Term { name, shape: Shape::Function { expr }, height: 1.0 });
    }
    let params = parts.map(|p| parse_num(p, line, "a term parameter")).collect::<Result<Vec<_>, _>>()?;
    let (shape, height) = Shape::from_params(class, &params).map_err(|m| FllError { line, message: m })?;
    Ok(Term { name, shape, height })
}

/// Keys that input and output variables share; `Ok(false)` when `key` is none of them.
/// Function terms are noted with their line, to be resolved once every variable is known.
fn variable_key(
    v: &mut Variable,
    var: VarRef,
    key: &str,
    value: &str,
    line: usize,
    functions: &mut Vec<(usize, VarRef, usize)>,
) -> Result<bool, FllError> {
    match key {
        "description" => v.description = value.to_string(),
        "enabled" => v.enabled = parse_bool(value, line)?,
        "range" => (v.minimum, v.maximum) = parse_range(value, line)?,
        "lock-range" => v.lock_range = parse_bool(value, line)?,
        "term" => {
            let t = parse_term(value, line)?;
            if matches!(t.shape, Shape::Function { .. }) {
                functions.push((line, var, v.terms.len()));
            }
            v.terms.push(t);
        }
        _ => return Ok(false),
    }
    Ok(true)
}

/// Reads an engine from FLL text. Rules and function terms are resolved after every variable is
/// known, so the order of sections does not matter. Warnings (see [`parse_with`]) are dropped.
pub fn parse(text: &str) -> Result<Model, FllError> {
    parse_with(text, Compat::Fuzzylite7).map(|p| p.model)
}

/// An engine read from FLL, with what fuzzylite would accept but a user should hear about.
#[derive(Clone, Debug, PartialEq)]
pub struct Parsed {
    pub model: Model,
    /// One line per oddity, e.g. a term name defined twice in a variable (as fuzzylite, rules
    /// then use the first term of that name).
    pub warnings: Vec<String>,
}

/// Reads FLL text as the fuzzylite that `compat` names would: the only reading difference is the
/// resolution of an integral defuzzifier written without one (100 in fuzzylite 7, 1000 in
/// pyfuzzylite 8). Also returns warnings.
pub fn parse_with(text: &str, compat: Compat) -> Result<Parsed, FllError> {
    let mut model = Model { name: String::new(), description: String::new(), inputs: vec![], outputs: vec![], blocks: vec![] };
    let mut section = Section::None;
    let mut rules: Vec<(usize, usize, String)> = Vec::new();
    let mut functions: Vec<(usize, VarRef, usize)> = Vec::new();
    let mut seen_engine = false;
    for (idx, raw) in text.lines().enumerate() {
        let line = idx + 1;
        let content = raw.split('#').next().unwrap_or("").trim();
        if content.is_empty() {
            continue;
        }
        let Some((key, value)) = content.split_once(':') else {
            return err(line, format!("expected <key: value>, found <{content}>"));
        };
        let (key, value) = (key.trim(), value.trim());
        match key {
            "Engine" => {
                if seen_engine || !matches!(section, Section::None) {
                    return err(line, "<Engine:> must come once, before any variable or rule block");
                }
                seen_engine = true;
                model.name = value.to_string();
                continue;
            }
            "InputVariable" => {
                section = Section::Input;
                model.inputs.push(Variable::new(valid_name(value)));
                continue;
            }
            "OutputVariable" => {
                section = Section::Output;
                model.outputs.push(OutputVariable::new(valid_name(value)));
                continue;
            }
            "RuleBlock" => {
                section = Section::Block;
                model.blocks.push(RuleBlock {
                    name: value.to_string(),
                    description: String::new(),
                    enabled: true,
                    conjunction: None,
                    disjunction: None,
                    implication: None,
                    activation: Activation::General,
                    rules: vec![],
                });
                continue;
            }
            _ => {}
        }
        match section {
            Section::None => match key {
                "description" => model.description = value.to_string(),
                _ => return err(line, format!("unknown key <{key}> outside any variable or rule block")),
            },
            Section::Input => {
                let i = model.inputs.len() - 1;
                if !variable_key(&mut model.inputs[i], VarRef::Input(i), key, value, line, &mut functions)? {
                    return err(line, format!("unknown key <{key}> in InputVariable"));
                }
            }
            Section::Output => {
                let o = model.outputs.len() - 1;
                let v = &mut model.outputs[o];
                match key {
                    "aggregation" | "accumulation" => v.aggregation = parse_snorm(value, line)?,
                    "defuzzifier" => v.defuzzifier = parse_defuzzifier(value, line, compat.default_resolution())?,
                    "default" => v.default_value = parse_num(value, line, "default")?,
                    "lock-previous" | "lock-valid" => v.lock_previous = parse_bool(value, line)?,
                    _ => {
                        if !variable_key(v, VarRef::Output(o), key, value, line, &mut functions)? {
                            return err(line, format!("unknown key <{key}> in OutputVariable"));
                        }
                    }
                }
            }
            Section::Block => {
                let nb = model.blocks.len() - 1;
                let Some(b) = model.blocks.last_mut() else { return err(line, "no rule block open") };
                match key {
                    "description" => b.description = value.to_string(),
                    "enabled" => b.enabled = parse_bool(value, line)?,
                    "conjunction" => b.conjunction = parse_tnorm(value, line)?,
                    "disjunction" => b.disjunction = parse_snorm(value, line)?,
                    "implication" => b.implication = parse_tnorm(value, line)?,
                    "activation" => b.activation = parse_activation(value, line)?,
                    "rule" => rules.push((line, nb, value.to_string())),
                    _ => return err(line, format!("unknown key <{key}> in RuleBlock")),
                }
            }
        }
    }
    resolve_functions(&mut model, &functions)?;
    for (line, b, text) in rules {
        let rule = parse_rule(&text, &model).map_err(|m| FllError { line, message: m })?;
        model.blocks[b].rules.push(rule);
    }
    model.validate().map_err(|m| FllError { line: 0, message: m })?;
    let warnings = model.duplicate_terms();
    Ok(Parsed { model, warnings })
}

fn resolve_functions(model: &mut Model, functions: &[(usize, VarRef, usize)]) -> Result<(), FllError> {
    let inputs: Vec<String> = model.inputs.iter().map(|v| v.name.clone()).collect();
    let outputs: Vec<String> = model.outputs.iter().map(|v| v.name.clone()).collect();
    let lookup = |n: &str| -> Option<Slot> {
        inputs
            .iter()
            .position(|v| v == n)
            .map(Slot::Input)
            .or_else(|| outputs.iter().position(|v| v == n).map(Slot::Output))
    };
    for &(line, var, t) in functions {
        let term = match var {
            VarRef::Input(i) => &mut model.inputs[i].terms[t],
            VarRef::Output(o) => &mut model.outputs[o].terms[t],
        };
        if let Shape::Function { expr } = &mut term.shape {
            expr.resolve(&lookup).map_err(|m| FllError { line, message: m })?;
        }
    }
    Ok(())
}

fn term_line(t: &Term) -> String {
    let mut s = format!("{} {}", t.name, t.shape.class_name());
    if let Shape::Function { expr } = &t.shape {
        s.push(' ');
        s.push_str(&expr.text);
        return s;
    }
    for p in t.shape.params() {
        s.push(' ');
        s.push_str(&fmt_number(p));
    }
    let has_height = !matches!(t.shape, Shape::Constant { .. } | Shape::Linear { .. });
    if has_height && t.height != 1.0 {
        s.push(' ');
        s.push_str(&fmt_number(t.height));
    }
    s
}

fn defuzzifier_text(d: Option<Defuzzifier>) -> String {
    let Some(d) = d else { return "none".into() };
    match d {
        Defuzzifier::WeightedAverage(t) | Defuzzifier::WeightedSum(t) => {
            let t = match t {
                WeightedType::Automatic => "Automatic",
                WeightedType::TakagiSugeno => "TakagiSugeno",
                WeightedType::Tsukamoto => "Tsukamoto",
            };
            format!("{} {t}", d.name())
        }
        _ => format!("{} {}", d.name(), d.resolution().unwrap_or(Defuzzifier::DEFAULT_RESOLUTION)),
    }
}

fn activation_text(a: Activation) -> String {
    match a {
        Activation::General => "General".into(),
        Activation::Proportional => "Proportional".into(),
        Activation::First { rules, threshold } => format!("First {rules} {}", fmt_number(threshold)),
        Activation::Last { rules, threshold } => format!("Last {rules} {}", fmt_number(threshold)),
        Activation::Highest { rules } => format!("Highest {rules}"),
        Activation::Lowest { rules } => format!("Lowest {rules}"),
        Activation::Threshold { comparison, value } => format!("Threshold {} {}", comparison.symbol(), fmt_number(value)),
    }
}

fn one_line(s: &str) -> String {
    s.replace(['\n', '\r', '#'], " ")
}

/// Writes FLL in fuzzylite's layout; numbers are written so that they read back exactly.
pub fn write(model: &Model) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "Engine: {}", one_line(&model.name));
    if !model.description.is_empty() {
        let _ = writeln!(s, "description: {}", one_line(&model.description));
    }
    let head = |s: &mut String, kind: &str, v: &Variable| {
        let _ = writeln!(s, "{kind}: {}", v.name);
        if !v.description.is_empty() {
            let _ = writeln!(s, "  description: {}", one_line(&v.description));
        }
        let _ = writeln!(s, "  enabled: {}", v.enabled);
        let _ = writeln!(s, "  range: {} {}", fmt_number(v.minimum), fmt_number(v.maximum));
        let _ = writeln!(s, "  lock-range: {}", v.lock_range);
    };
    let terms = |s: &mut String, v: &Variable| {
        for t in &v.terms {
            let _ = writeln!(s, "  term: {}", term_line(t));
        }
    };
    for v in &model.inputs {
        head(&mut s, "InputVariable", v);
        terms(&mut s, v);
    }
    for v in &model.outputs {
        head(&mut s, "OutputVariable", v);
        let _ = writeln!(s, "  aggregation: {}", v.aggregation.map_or("none", |a| a.name()));
        let _ = writeln!(s, "  defuzzifier: {}", defuzzifier_text(v.defuzzifier));
        let _ = writeln!(s, "  default: {}", fmt_number(v.default_value));
        let _ = writeln!(s, "  lock-previous: {}", v.lock_previous);
        terms(&mut s, v);
    }
    for b in &model.blocks {
        let _ = writeln!(s, "RuleBlock: {}", one_line(&b.name));
        if !b.description.is_empty() {
            let _ = writeln!(s, "  description: {}", one_line(&b.description));
        }
        let _ = writeln!(s, "  enabled: {}", b.enabled);
        let _ = writeln!(s, "  conjunction: {}", b.conjunction.map_or("none", |t| t.name()));
        let _ = writeln!(s, "  disjunction: {}", b.disjunction.map_or("none", |t| t.name()));
        let _ = writeln!(s, "  implication: {}", b.implication.map_or("none", |t| t.name()));
        let _ = writeln!(s, "  activation: {}", activation_text(b.activation));
        for r in &b.rules {
            let _ = writeln!(s, "  rule: {}", rule_text(r, model));
        }
    }
    s
}
