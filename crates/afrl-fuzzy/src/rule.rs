//! Rule text (`if A is very x and (B is y or C is any) then Z is t with 0.5`) to and from the
//! model's rule structure. `and` binds tighter than `or`, both associate to the left.

use crate::hedge::Hedge;
use crate::model::{Antecedent, Conclusion, Model, Proposition, Rule, VarRef};
use crate::ops;

/// Bounds on parentheses and on the depth of the antecedent tree (a chain `a and b and ...`
/// is as deep as it is long), so that evaluating and dropping a rule cannot exhaust the stack.
const MAX_NESTING: usize = 64;
const MAX_DEPTH: usize = 512;

pub fn parse_rule(text: &str, model: &Model) -> Result<Rule, String> {
    let spaced = text.replace('(', " ( ").replace(')', " ) ");
    let tokens: Vec<&str> = spaced.split_whitespace().collect();
    if tokens.first() != Some(&"if") {
        return Err(format!("rule must start with <if>: {}", text.trim()));
    }
    let then = tokens
        .iter()
        .position(|t| *t == "then")
        .ok_or_else(|| format!("keyword <then> not found in rule: {}", text.trim()))?;
    let (consequent_tokens, weight) = match tokens[then + 1..].iter().position(|t| *t == "with") {
        Some(w) => {
            let rest = &tokens[then + 1 + w + 1..];
            if rest.len() != 1 {
                return Err("expected exactly one number after <with>".into());
            }
            let weight = ops::parse_number(rest[0]).ok_or_else(|| format!("bad rule weight <{}>", rest[0]))?;
            (&tokens[then + 1..then + 1 + w], weight)
        }
        None => (&tokens[then + 1..], 1.0),
    };
    let mut p = AntecedentParser { tokens: &tokens[1..then], pos: 0, model };
    if p.tokens.is_empty() {
        return Err("rule has an empty antecedent".into());
    }
    let (antecedent, _) = p.or(0)?;
    if p.pos != p.tokens.len() {
        return Err(format!("unexpected <{}> in antecedent", p.tokens[p.pos]));
    }
    let consequent = parse_consequent(consequent_tokens, model)?;
    Ok(Rule { antecedent, consequent, weight })
}

struct AntecedentParser<'a> {
    tokens: &'a [&'a str],
    pos: usize,
    model: &'a Model,
}

impl<'a> AntecedentParser<'a> {
    fn next(&mut self) -> Option<&'a str> {
        let t = self.tokens.get(self.pos).copied();
        self.pos += 1;
        t
    }
    fn peek(&self) -> Option<&'a str> {
        self.tokens.get(self.pos).copied()
    }
    fn or(&mut self, nesting: usize) -> Result<(Antecedent, usize), String> {
        let mut lhs = self.and(nesting)?;
        while self.peek() == Some("or") {
            self.pos += 1;
            let rhs = self.and(nesting)?;
            lhs = join(Antecedent::Or, lhs, rhs)?;
        }
        Ok(lhs)
    }
    fn and(&mut self, nesting: usize) -> Result<(Antecedent, usize), String> {
        let mut lhs = self.primary(nesting)?;
        while self.peek() == Some("and") {
            self.pos += 1;
            let rhs = self.primary(nesting)?;
            lhs = join(Antecedent::And, lhs, rhs)?;
        }
        Ok(lhs)
    }
    fn primary(&mut self, nesting: usize) -> Result<(Antecedent, usize), String> {
        if self.peek() == Some("(") {
            if nesting >= MAX_NESTING {
                return Err("antecedent nested too deeply".into());
            }
            self.pos += 1;
            let inner = self.or(nesting + 1)?;
            if self.next() != Some(")") {
                return Err("missing <)> in antecedent".into());
            }
            return Ok(inner);
        }
        let name = self.next().ok_or("antecedent ends where a variable was expected")?;
        let var = if let Some(i) = self.model.input_index(name) {
            VarRef::Input(i)
        } else if let Some(o) = self.model.output_index(name) {
            VarRef::Output(o)
        } else {
            return Err(format!("unknown variable <{name}> in antecedent"));
        };
        if self.next() != Some("is") {
            return Err(format!("expected <is> after <{name}>"));
        }
        let mut hedges = Vec::new();
        loop {
            let tok = self.next().ok_or_else(|| format!("expected a hedge or term for <{name}>"))?;
            if let Some(h) = Hedge::from_name(tok) {
                hedges.push(h);
                if h == Hedge::Any {
                    return Ok((Antecedent::Is(Proposition { var, hedges, term: None }), 1));
                }
                continue;
            }
            let term = self
                .model
                .var_terms(var)
                .iter()
                .position(|t| t.name == tok)
                .ok_or_else(|| format!("variable <{name}> has no term <{tok}>"))?;
            return Ok((Antecedent::Is(Proposition { var, hedges, term: Some(term) }), 1));
        }
    }
}

fn join(
    op: fn(Box<Antecedent>, Box<Antecedent>) -> Antecedent,
    (l, dl): (Antecedent, usize),
    (r, dr): (Antecedent, usize),
) -> Result<(Antecedent, usize), String> {
    let depth = 1 + dl.max(dr);
    if depth > MAX_DEPTH {
        return Err(format!("antecedent has more than {MAX_DEPTH} levels of <and>/<or>"));
    }
    Ok((op(Box::new(l), Box::new(r)), depth))
}

fn parse_consequent(tokens: &[&str], model: &Model) -> Result<Vec<Conclusion>, String> {
    if tokens.is_empty() {
        return Err("rule has an empty consequent".into());
    }
    let mut out = Vec::new();
    for part in tokens.split(|t| *t == "and") {
        let [name, is, rest @ ..] = part else {
            return Err(format!("expected <variable is term> in consequent, found <{}>", part.join(" ")));
        };
        let output = model
            .output_index(name)
            .ok_or_else(|| format!("<{name}> in consequent is not an output variable"))?;
        if *is != "is" {
            return Err(format!("expected <is> after <{name}> in consequent"));
        }
        let Some((term_name, hedge_names)) = rest.split_last() else {
            return Err(format!("expected a term for <{name}> in consequent"));
        };
        let mut hedges = Vec::new();
        for h in hedge_names {
            match Hedge::from_name(h) {
                Some(Hedge::Any) | None => return Err(format!("<{h}> is not a hedge allowed in a consequent")),
                Some(h) => hedges.push(h),
            }
        }
        let term = model.outputs[output]
            .terms
            .iter()
            .position(|t| t.name == *term_name)
            .ok_or_else(|| format!("output variable <{name}> has no term <{term_name}>"))?;
        out.push(Conclusion { output, hedges, term });
    }
    Ok(out)
}

/// Canonical text of a rule; parses back to the same structure.
pub fn rule_text(rule: &Rule, model: &Model) -> String {
    let mut s = String::from("if ");
    write_antecedent(&rule.antecedent, model, &mut s);
    s.push_str(" then ");
    let parts: Vec<String> = rule
        .consequent
        .iter()
        .map(|c| {
            let mut p = format!("{} is ", model.outputs[c.output].name);
            for h in &c.hedges {
                p.push_str(h.name());
                p.push(' ');
            }
            p.push_str(&model.outputs[c.output].terms[c.term].name);
            p
        })
        .collect();
    s.push_str(&parts.join(" and "));
    if rule.weight != 1.0 {
        s.push_str(" with ");
        s.push_str(&ops::fmt_number(rule.weight));
    }
    s
}

fn write_antecedent(a: &Antecedent, model: &Model, s: &mut String) {
    // Parentheses wherever re-parsing with left associativity and `and` over `or` would
    // otherwise build a different tree.
    let prec = |a: &Antecedent| match a {
        Antecedent::Is(_) => 3,
        Antecedent::And(..) => 2,
        Antecedent::Or(..) => 1,
    };
    match a {
        Antecedent::Is(p) => {
            s.push_str(model.var_name(p.var));
            s.push_str(" is");
            for h in &p.hedges {
                s.push(' ');
                s.push_str(h.name());
            }
            if let Some(t) = p.term {
                s.push(' ');
                s.push_str(&model.var_terms(p.var)[t].name);
            }
        }
        Antecedent::And(l, r) | Antecedent::Or(l, r) => {
            let me = prec(a);
            let op = if me == 2 { " and " } else { " or " };
            let wrap_l = prec(l) < me;
            let wrap_r = prec(r) <= me;
            for (child, wrap, sep) in [(l, wrap_l, ""), (r, wrap_r, op)] {
                s.push_str(sep);
                if wrap {
                    s.push('(');
                }
                write_antecedent(child, model, s);
                if wrap {
                    s.push(')');
                }
            }
        }
    }
}
