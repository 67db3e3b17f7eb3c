//! Arithmetic expressions of `Function` terms: parsed once, evaluated without allocation.
//!
//! Precedence follows fuzzylite's function factory: unary `-`, `~`, `!` bind tightest, then `^`
//! (right-associative), `* / %`, `+ -`, `and`, `or`. Identifiers are `x` (the point being
//! evaluated) or names of the engine's variables, resolved after the whole FLL file is read.

use crate::ops;

/// Deep nesting is rejected so that evaluation can recurse without risking the stack.
const MAX_DEPTH: u32 = 200;

#[derive(Clone, Debug, PartialEq)]
pub enum Slot {
    Unresolved(String),
    X,
    Input(usize),
    Output(usize),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnOp {
    Neg,
    Not,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Mod,
    Pow,
    And,
    Or,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fn1 {
    Acos, Asin, Atan, Ceil, Cos, Cosh, Exp, Abs, Fabs, Floor, Log, Log10, Round, Sin, Sinh,
    Sqrt, Tan, Tanh, Log1p, Acosh, Asinh, Atanh,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fn2 {
    Gt, Ge, Eq, Neq, Le, Lt, Min, Max, Pow, Atan2, Fmod,
}

const FN1: [(&str, Fn1); 22] = [
    ("acos", Fn1::Acos), ("asin", Fn1::Asin), ("atan", Fn1::Atan), ("ceil", Fn1::Ceil),
    ("cos", Fn1::Cos), ("cosh", Fn1::Cosh), ("exp", Fn1::Exp), ("abs", Fn1::Abs),
    ("fabs", Fn1::Fabs), ("floor", Fn1::Floor), ("log", Fn1::Log), ("log10", Fn1::Log10),
    ("round", Fn1::Round), ("sin", Fn1::Sin), ("sinh", Fn1::Sinh), ("sqrt", Fn1::Sqrt),
    ("tan", Fn1::Tan), ("tanh", Fn1::Tanh), ("log1p", Fn1::Log1p), ("acosh", Fn1::Acosh),
    ("asinh", Fn1::Asinh), ("atanh", Fn1::Atanh),
];
const FN2: [(&str, Fn2); 11] = [
    ("gt", Fn2::Gt), ("ge", Fn2::Ge), ("eq", Fn2::Eq), ("neq", Fn2::Neq), ("le", Fn2::Le),
    ("lt", Fn2::Lt), ("min", Fn2::Min), ("max", Fn2::Max), ("pow", Fn2::Pow),
    ("atan2", Fn2::Atan2), ("fmod", Fn2::Fmod),
];

#[derive(Clone, Debug, PartialEq)]
pub enum Node {
    Num(f64),
    Var(Slot),
    Unary(UnOp, Box<Node>),
    Binary(BinOp, Box<Node>, Box<Node>),
    Call1(Fn1, Box<Node>),
    Call2(Fn2, Box<Node>, Box<Node>),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub text: String,
    pub root: Node,
}

impl Expr {
    pub fn parse(text: &str) -> Result<Expr, String> {
        let tokens = tokenize(text)?;
        if tokens.is_empty() {
            return Err("empty function expression".into());
        }
        let mut p = Parser { tokens, pos: 0 };
        let (root, _) = p.or(0)?;
        if p.pos != p.tokens.len() {
            return Err(format!("unexpected token <{}> in function", p.tokens[p.pos].text()));
        }
        Ok(Expr { text: text.trim().to_string(), root })
    }

    /// Binds identifiers to `x` or to variable indices; fails on unknown names.
    pub fn resolve(&mut self, lookup: &dyn Fn(&str) -> Option<Slot>) -> Result<(), String> {
        resolve_node(&mut self.root, lookup)
    }

    #[inline]
    pub fn eval(&self, x: f64, inputs: &[f64], outputs: &[f64]) -> f64 {
        eval_node(&self.root, x, inputs, outputs)
    }

    /// True when the value depends on engine variables (so it cannot be tabulated over x).
    pub fn uses_variables(&self) -> bool {
        fn walk(n: &Node) -> bool {
            match n {
                Node::Num(_) => false,
                Node::Var(Slot::X) => false,
                Node::Var(_) => true,
                Node::Unary(_, a) | Node::Call1(_, a) => walk(a),
                Node::Binary(_, a, b) | Node::Call2(_, a, b) => walk(a) || walk(b),
            }
        }
        walk(&self.root)
    }
}

fn resolve_node(n: &mut Node, lookup: &dyn Fn(&str) -> Option<Slot>) -> Result<(), String> {
    match n {
        Node::Num(_) => Ok(()),
        Node::Var(slot) => {
            if let Slot::Unresolved(name) = slot {
                *slot = if name == "x" {
                    Slot::X
                } else {
                    lookup(name).ok_or_else(|| format!("unknown variable <{name}> in function"))?
                };
            }
            Ok(())
        }
        Node::Unary(_, a) | Node::Call1(_, a) => resolve_node(a, lookup),
        Node::Binary(_, a, b) | Node::Call2(_, a, b) => {
            resolve_node(a, lookup)?;
            resolve_node(b, lookup)
        }
    }
}

fn b2f(b: bool) -> f64 {
    if b { 1.0 } else { 0.0 }
}

fn eval_node(n: &Node, x: f64, inputs: &[f64], outputs: &[f64]) -> f64 {
    match n {
        Node::Num(v) => *v,
        Node::Var(slot) => match slot {
            Slot::X => x,
            Slot::Input(i) => inputs.get(*i).copied().unwrap_or(f64::NAN),
            Slot::Output(i) => outputs.get(*i).copied().unwrap_or(f64::NAN),
            Slot::Unresolved(_) => f64::NAN,
        },
        Node::Unary(op, a) => {
            let a = eval_node(a, x, inputs, outputs);
            match op {
                UnOp::Neg => -a,
                UnOp::Not => b2f(!ops::is_eq(a, 1.0)),
            }
        }
        Node::Binary(op, a, b) => {
            let a = eval_node(a, x, inputs, outputs);
            let b = eval_node(b, x, inputs, outputs);
            match op {
                BinOp::Add => a + b,
                BinOp::Sub => a - b,
                BinOp::Mul => a * b,
                BinOp::Div => a / b,
                BinOp::Mod => a % b,
                BinOp::Pow => a.powf(b),
                BinOp::And => b2f(ops::is_eq(a, 1.0) && ops::is_eq(b, 1.0)),
                BinOp::Or => b2f(ops::is_eq(a, 1.0) || ops::is_eq(b, 1.0)),
            }
        }
        Node::Call1(f, a) => {
            let a = eval_node(a, x, inputs, outputs);
            match f {
                Fn1::Acos => a.acos(),
                Fn1::Asin => a.asin(),
                Fn1::Atan => a.atan(),
                Fn1::Ceil => a.ceil(),
                Fn1::Cos => a.cos(),
                Fn1::Cosh => a.cosh(),
                Fn1::Exp => a.exp(),
                Fn1::Abs | Fn1::Fabs => a.abs(),
                Fn1::Floor => a.floor(),
                Fn1::Log => a.ln(),
                Fn1::Log10 => a.log10(),
                Fn1::Round => {
                    if a > 0.0 {
                        (a + 0.5).floor()
                    } else {
                        (a - 0.5).ceil()
                    }
                }
                Fn1::Sin => a.sin(),
                Fn1::Sinh => a.sinh(),
                Fn1::Sqrt => a.sqrt(),
                Fn1::Tan => a.tan(),
                Fn1::Tanh => a.tanh(),
                Fn1::Log1p => a.ln_1p(),
                Fn1::Acosh => a.acosh(),
                Fn1::Asinh => a.asinh(),
                Fn1::Atanh => a.atanh(),
            }
        }
        Node::Call2(f, a, b) => {
            let a = eval_node(a, x, inputs, outputs);
            let b = eval_node(b, x, inputs, outputs);
            match f {
                Fn2::Gt => b2f(ops::is_gt(a, b)),
                Fn2::Ge => b2f(ops::is_ge(a, b)),
                Fn2::Eq => b2f(ops::is_eq(a, b)),
                Fn2::Neq => b2f(!ops::is_eq(a, b)),
                Fn2::Le => b2f(ops::is_le(a, b)),
                Fn2::Lt => b2f(ops::is_lt(a, b)),
                Fn2::Min => ops::min(a, b),
                Fn2::Max => ops::max(a, b),
                Fn2::Pow => a.powf(b),
                Fn2::Atan2 => a.atan2(b),
                Fn2::Fmod => a % b,
            }
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Num(f64),
    Ident(String),
    Sym(char),
}

impl Tok {
    fn text(&self) -> String {
        match self {
            Tok::Num(v) => v.to_string(),
            Tok::Ident(s) => s.clone(),
            Tok::Sym(c) => c.to_string(),
        }
    }
}

fn tokenize(text: &str) -> Result<Vec<Tok>, String> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_whitespace() {
            i += 1;
        } else if c.is_ascii_digit() || (c == '.' && chars.get(i + 1).is_some_and(|d| d.is_ascii_digit())) {
            let start = i;
            while i < chars.len() && (chars[i].is_ascii_digit() || chars[i] == '.') {
                i += 1;
            }
            if i < chars.len() && (chars[i] == 'e' || chars[i] == 'E') {
                let mut j = i + 1;
                if j < chars.len() && (chars[j] == '+' || chars[j] == '-') {
                    j += 1;
                }
                if j < chars.len() && chars[j].is_ascii_digit() {
                    i = j;
                    while i < chars.len() && chars[i].is_ascii_digit() {
                        i += 1;
                    }
                }
            }
            let s: String = chars[start..i].iter().collect();
            let v = s.parse::<f64>().map_err(|_| format!("bad number <{s}> in function"))?;
            out.push(Tok::Num(v));
        } else if c.is_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_' || chars[i] == '.') {
                i += 1;
            }
            out.push(Tok::Ident(chars[start..i].iter().collect()));
        } else if "+-*/%^!~(),".contains(c) {
            out.push(Tok::Sym(c));
            i += 1;
        } else {
            return Err(format!("unexpected character <{c}> in function"));
        }
    }
    Ok(out)
}

struct Parser {
    tokens: Vec<Tok>,
    pos: usize,
}

type Parsed = Result<(Node, u32), String>;

fn bin(op: BinOp, (a, da): (Node, u32), (b, db): (Node, u32)) -> Parsed {
    let d = 1 + da.max(db);
    if d > MAX_DEPTH {
        return Err("function expression nested too deeply".into());
    }
    Ok((Node::Binary(op, Box::new(a), Box::new(b)), d))
}

impl Parser {
    fn peek(&self) -> Option<&Tok> {
        self.tokens.get(self.pos)
    }
    fn eat_sym(&mut self, c: char) -> bool {
        if self.peek() == Some(&Tok::Sym(c)) {
            self.pos += 1;
            true
        } else {
            false
        }
    }
    fn eat_word(&mut self, w: &str) -> bool {
        if matches!(self.peek(), Some(Tok::Ident(s)) if s == w) {
            self.pos += 1;
            true
        } else {
            false
        }
    }

    // `d` counts recursion (parentheses, unary chains, `^` chains) so that hostile input
    // cannot exhaust the stack; `bin` bounds the depth of the tree itself.
    fn or(&mut self, d: u32) -> Parsed {
        let mut lhs = self.and(d)?;
        while self.eat_word("or") {
            let rhs = self.and(d)?;
            lhs = bin(BinOp::Or, lhs, rhs)?;
        }
        Ok(lhs)
    }
    fn and(&mut self, d: u32) -> Parsed {
        let mut lhs = self.add(d)?;
        while self.eat_word("and") {
            let rhs = self.add(d)?;
            lhs = bin(BinOp::And, lhs, rhs)?;
        }
        Ok(lhs)
    }
    fn add(&mut self, d: u32) -> Parsed {
        let mut lhs = self.mul(d)?;
        loop {
            let op = if self.eat_sym('+') {
                BinOp::Add
            } else if self.eat_sym('-') {
                BinOp::Sub
            } else {
                return Ok(lhs);
            };
            let rhs = self.mul(d)?;
            lhs = bin(op, lhs, rhs)?;
        }
    }
    fn mul(&mut self, d: u32) -> Parsed {
        let mut lhs = self.pow(d)?;
        loop {
            let op = if self.eat_sym('*') {
                BinOp::Mul
            } else if self.eat_sym('/') {
                BinOp::Div
            } else if self.eat_sym('%') {
                BinOp::Mod
            } else {
                return Ok(lhs);
            };
            let rhs = self.pow(d)?;
            lhs = bin(op, lhs, rhs)?;
        }
    }
    fn pow(&mut self, d: u32) -> Parsed {
        let base = self.unary(d)?;
        if self.eat_sym('^') {
            let exp = self.pow(d + 1)?;
            return bin(BinOp::Pow, base, exp);
        }
        Ok(base)
    }
    fn unary(&mut self, d: u32) -> Parsed {
        if d > MAX_DEPTH {
            return Err("function expression nested too deeply".into());
        }
        let op = if self.eat_sym('-') || self.eat_sym('~') {
            UnOp::Neg
        } else if self.eat_sym('!') {
            UnOp::Not
        } else if self.eat_sym('+') {
            return self.unary(d + 1);
        } else {
            return self.primary(d);
        };
        let (a, depth) = self.unary(d + 1)?;
        Ok((Node::Unary(op, Box::new(a)), depth + 1))
    }
    fn primary(&mut self, d: u32) -> Parsed {
        let tok = self.peek().cloned().ok_or("function expression ends unexpectedly")?;
        self.pos += 1;
        match tok {
            Tok::Num(v) => Ok((Node::Num(v), 1)),
            Tok::Sym('(') => {
                let inner = self.or(d + 1)?;
                if !self.eat_sym(')') {
                    return Err("missing <)> in function".into());
                }
                Ok(inner)
            }
            Tok::Ident(name) => {
                if self.peek() != Some(&Tok::Sym('(')) {
                    if FN1.iter().any(|(n, _)| *n == name) || FN2.iter().any(|(n, _)| *n == name) {
                        return Err(format!("function <{name}> needs arguments in parentheses"));
                    }
                    if name == "and" || name == "or" {
                        return Err(format!("operator <{name}> needs two operands"));
                    }
                    return Ok((Node::Var(Slot::Unresolved(name)), 1));
                }
                self.pos += 1;
                let mut args = Vec::new();
                if !self.eat_sym(')') {
                    loop {
                        args.push(self.or(d + 1)?);
                        if self.eat_sym(')') {
                            break;
                        }
                        if !self.eat_sym(',') {
                            return Err(format!("expected <,> or <)> in arguments of <{name}>"));
                        }
                    }
                }
                call(&name, args)
            }
            Tok::Sym(c) => Err(format!("unexpected <{c}> in function")),
        }
    }
}

fn call(name: &str, mut args: Vec<(Node, u32)>) -> Parsed {
    if let Some((_, f)) = FN1.iter().find(|(n, _)| *n == name) {
        if args.len() != 1 {
            return Err(format!("function <{name}> takes 1 argument, found {}", args.len()));
        }
        let (a, d) = args.remove(0);
        return Ok((Node::Call1(*f, Box::new(a)), d + 1));
    }
    if let Some((_, f)) = FN2.iter().find(|(n, _)| *n == name) {
        if args.len() != 2 {
            return Err(format!("function <{name}> takes 2 arguments, found {}", args.len()));
        }
        let (b, db) = args.remove(1);
        let (a, da) = args.remove(0);
        return Ok((Node::Call2(*f, Box::new(a), Box::new(b)), 1 + da.max(db)));
    }
    Err(format!("unknown function <{name}>"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(s: &str, x: f64) -> f64 {
        let mut e = Expr::parse(s).unwrap();
        e.resolve(&|n| if n == "a" { Some(Slot::Input(0)) } else { None }).unwrap();
        e.eval(x, &[2.0], &[])
    }

    #[test]
    fn arithmetic_and_precedence() {
        assert_eq!(ev("1 + 2 * 3", 0.0), 7.0);
        assert_eq!(ev("(1 + 2) * 3", 0.0), 9.0);
        assert_eq!(ev("2 ^ 3 ^ 2", 0.0), 512.0);
        assert_eq!(ev("10 - 4 - 3", 0.0), 3.0);
        assert_eq!(ev("~2 ^ 2", 0.0), 4.0);
        assert_eq!(ev("x * a + 1", 3.0), 7.0);
        assert_eq!(ev("7 % 4", 0.0), 3.0);
        assert_eq!(ev("1.5e1", 0.0), 15.0);
    }

    #[test]
    fn functions_and_logic() {
        assert_eq!(ev("max(x, 0.5)", 0.2), 0.5);
        assert_eq!(ev("min(x, 0.5)", 0.2), 0.2);
        assert!((ev("sin(x)", 1.0) - 1f64.sin()).abs() < 1e-15);
        assert_eq!(ev("gt(x, 1) or lt(x, 0)", 2.0), 1.0);
        assert_eq!(ev("gt(x, 1) and lt(x, 0)", 2.0), 0.0);
        assert_eq!(ev("round(-2.5)", 0.0), -3.0);
        assert_eq!(ev("!1", 0.0), 0.0);
    }

    #[test]
    fn errors_are_reported() {
        assert!(Expr::parse("").is_err());
        assert!(Expr::parse("1 +").is_err());
        assert!(Expr::parse("(1").is_err());
        assert!(Expr::parse("foo(1)").is_err());
        assert!(Expr::parse("min(1)").is_err());
        assert!(Expr::parse("1 $ 2").is_err());
        let deep = "(".repeat(10_000) + "1" + &")".repeat(10_000);
        assert!(Expr::parse(&deep).is_err());
        let long = vec!["1"; 10_000].join("+");
        assert!(Expr::parse(&long).is_err());
        let mut e = Expr::parse("y + 1").unwrap();
        assert!(e.resolve(&|_| None).is_err());
    }
}
