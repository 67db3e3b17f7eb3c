//! The static description of an engine: variables, terms, rule blocks and rules.

use crate::hedge::Hedge;
use crate::norm::{SNorm, TNorm};
use crate::term::Term;

/// What input and output variables have in common; an input variable is just this.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    pub name: String,
    pub description: String,
    pub enabled: bool,
    pub minimum: f64,
    pub maximum: f64,
    pub lock_range: bool,
    pub terms: Vec<Term>,
}

impl Variable {
    /// fuzzylite's defaults: enabled, unbounded range, no lock, no terms.
    pub fn new(name: impl Into<String>) -> Variable {
        Variable {
            name: name.into(),
            description: String::new(),
            enabled: true,
            minimum: f64::NEG_INFINITY,
            maximum: f64::INFINITY,
            lock_range: false,
            terms: vec![],
        }
    }
}

pub type InputVariable = Variable;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WeightedType {
    Automatic,
    TakagiSugeno,
    Tsukamoto,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Defuzzifier {
    Centroid(usize),
    Bisector(usize),
    SmallestOfMaximum(usize),
    LargestOfMaximum(usize),
    MeanOfMaximum(usize),
    WeightedAverage(WeightedType),
    WeightedSum(WeightedType),
}

impl Defuzzifier {
    /// fuzzylite's default number of samples for integral defuzzifiers.
    pub const DEFAULT_RESOLUTION: usize = 100;
    /// Largest resolution accepted, to keep the tabulated terms within memory.
    pub const MAX_RESOLUTION: usize = 1_000_000;

    pub fn resolution(&self) -> Option<usize> {
        match *self {
            Defuzzifier::Centroid(r)
            | Defuzzifier::Bisector(r)
            | Defuzzifier::SmallestOfMaximum(r)
            | Defuzzifier::LargestOfMaximum(r)
            | Defuzzifier::MeanOfMaximum(r) => Some(r),
            _ => None,
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Defuzzifier::Centroid(_) => "Centroid",
            Defuzzifier::Bisector(_) => "Bisector",
            Defuzzifier::SmallestOfMaximum(_) => "SmallestOfMaximum",
            Defuzzifier::LargestOfMaximum(_) => "LargestOfMaximum",
            Defuzzifier::MeanOfMaximum(_) => "MeanOfMaximum",
            Defuzzifier::WeightedAverage(_) => "WeightedAverage",
            Defuzzifier::WeightedSum(_) => "WeightedSum",
        }
    }
}

/// A variable the rules conclude on. Dereferences to its [`Variable`] part.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputVariable {
    pub variable: Variable,
    pub aggregation: Option<SNorm>,
    pub defuzzifier: Option<Defuzzifier>,
    pub default_value: f64,
    pub lock_previous: bool,
}

impl OutputVariable {
    /// fuzzylite's defaults: no aggregation, no defuzzifier, default NaN, no lock.
    pub fn new(name: impl Into<String>) -> OutputVariable {
        OutputVariable { variable: Variable::new(name), aggregation: None, defuzzifier: None, default_value: f64::NAN, lock_previous: false }
    }
}

impl std::ops::Deref for OutputVariable {
    type Target = Variable;
    fn deref(&self) -> &Variable {
        &self.variable
    }
}

impl std::ops::DerefMut for OutputVariable {
    fn deref_mut(&mut self) -> &mut Variable {
        &mut self.variable
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Comparison {
    Lt,
    Le,
    Eq,
    Ne,
    Ge,
    Gt,
}

impl Comparison {
    pub const ALL: [(Comparison, &'static str); 6] = [
        (Comparison::Lt, "<"),
        (Comparison::Le, "<="),
        (Comparison::Eq, "=="),
        (Comparison::Ne, "!="),
        (Comparison::Ge, ">="),
        (Comparison::Gt, ">"),
    ];
    pub fn symbol(self) -> &'static str {
        Comparison::ALL.iter().find(|(c, _)| *c == self).map(|(_, s)| *s).unwrap_or("?")
    }
}

/// Which rules of a block fire (fuzzylite's activation methods).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Activation {
    General,
    First { rules: i64, threshold: f64 },
    Last { rules: i64, threshold: f64 },
    Highest { rules: i64 },
    Lowest { rules: i64 },
    Proportional,
    Threshold { comparison: Comparison, value: f64 },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarRef {
    Input(usize),
    Output(usize),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Proposition {
    pub var: VarRef,
    pub hedges: Vec<Hedge>,
    /// `None` exactly when the last hedge is `any`.
    pub term: Option<usize>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Antecedent {
    Is(Proposition),
    And(Box<Antecedent>, Box<Antecedent>),
    Or(Box<Antecedent>, Box<Antecedent>),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Conclusion {
    pub output: usize,
    pub hedges: Vec<Hedge>,
    pub term: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Rule {
    pub antecedent: Antecedent,
    pub consequent: Vec<Conclusion>,
    pub weight: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct RuleBlock {
    pub name: String,
    pub description: String,
    pub enabled: bool,
    pub conjunction: Option<TNorm>,
    pub disjunction: Option<SNorm>,
    pub implication: Option<TNorm>,
    pub activation: Activation,
    pub rules: Vec<Rule>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub name: String,
    pub description: String,
    pub inputs: Vec<InputVariable>,
    pub outputs: Vec<OutputVariable>,
    pub blocks: Vec<RuleBlock>,
}

impl Antecedent {
    pub fn uses_and(&self) -> bool {
        match self {
            Antecedent::Is(_) => false,
            Antecedent::And(..) => true,
            Antecedent::Or(a, b) => a.uses_and() || b.uses_and(),
        }
    }
    pub fn uses_or(&self) -> bool {
        match self {
            Antecedent::Is(_) => false,
            Antecedent::Or(..) => true,
            Antecedent::And(a, b) => a.uses_or() || b.uses_or(),
        }
    }
}

impl Model {
    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.inputs.iter().position(|v| v.name == name)
    }
    pub fn output_index(&self, name: &str) -> Option<usize> {
        self.outputs.iter().position(|v| v.name == name)
    }
    pub fn var_name(&self, v: VarRef) -> &str {
        match v {
            VarRef::Input(i) => &self.inputs[i].name,
            VarRef::Output(i) => &self.outputs[i].name,
        }
    }
    pub fn var_terms(&self, v: VarRef) -> &[Term] {
        match v {
            VarRef::Input(i) => &self.inputs[i].terms,
            VarRef::Output(i) => &self.outputs[i].terms,
        }
    }

    /// One warning per term name that a variable defines more than once. Such engines are
    /// accepted, as fuzzylite accepts them (MATLAB conversions produce them): rules refer to the
    /// first term of that name, the later ones are never activated by a rule.
    pub fn duplicate_terms(&self) -> Vec<String> {
        let mut warnings = Vec::new();
        for v in self.inputs.iter().chain(self.outputs.iter().map(|o| &o.variable)) {
            for (i, t) in v.terms.iter().enumerate() {
                if v.terms[..i].iter().any(|u| u.name == t.name) {
                    warnings.push(format!(
                        "term <{}> is defined twice in variable <{}>; rules use the first one",
                        t.name, v.name
                    ));
                }
            }
        }
        warnings
    }

    /// Checks what evaluation relies on, so that `Engine::process` cannot fail later.
    pub fn validate(&self) -> Result<(), String> {
        let mut names: Vec<&str> = Vec::new();
        for n in self.inputs.iter().map(|v| &v.name).chain(self.outputs.iter().map(|v| &v.name)) {
            if names.contains(&n.as_str()) {
                return Err(format!("variable <{n}> is defined twice"));
            }
            names.push(n);
        }
        for o in &self.outputs {
            if let Some(r) = o.defuzzifier.and_then(|d| d.resolution()) {
                if r == 0 || r > Defuzzifier::MAX_RESOLUTION {
                    return Err(format!(
                        "resolution {r} of <{}> is outside 1..={}",
                        o.name,
                        Defuzzifier::MAX_RESOLUTION
                    ));
                }
            }
        }
        for b in &self.blocks {
            for r in &b.rules {
                if b.conjunction.is_none() && r.antecedent.uses_and() {
                    return Err(format!("rule block <{}> has a rule with <and> but no conjunction", b.name));
                }
                if b.disjunction.is_none() && r.antecedent.uses_or() {
                    return Err(format!("rule block <{}> has a rule with <or> but no disjunction", b.name));
                }
                for c in &r.consequent {
                    let o = &self.outputs[c.output];
                    let Some(d) = o.defuzzifier else {
                        return Err(format!("output variable <{}> is used by rules but has no defuzzifier", o.name));
                    };
                    if d.resolution().is_some() {
                        if o.aggregation.is_none() {
                            return Err(format!("output variable <{}> needs an aggregation for {}", o.name, d.name()));
                        }
                        if b.implication.is_none() {
                            return Err(format!(
                                "rule block <{}> needs an implication: it concludes on <{}>, defuzzified by {}",
                                b.name, o.name, d.name()
                            ));
                        }
                    }
                }
            }
        }
        Ok(())
    }
}
