//! Formulas for fuzzylite's `Function` term: `sin(inputX)/inputX`, `fabs(outputFx - trueFx)`.
//!
//! The grammar is fuzzylite's: numbers, variables (`x` is the term's argument; any other name
//! is an engine variable's current value), the operators `^` (right-associative) `* / %`
//! `+ -`, unary `-` `~` `!`, the logical `and` / `or` (non-zero is true), parentheses, the
//! constants `pi` and `e`, and the functions of `<cmath>`.

use crate::limits::{MAX_FORMULA_TOKENS, MAX_NESTING};
use std::fmt;

/// A parsed formula and its source text.
#[derive(Debug, Clone)]
pub struct Formula {
    text: String,
    expr: Expr,
}

impl PartialEq for Formula {
    fn eq(&self, other: &Self) -> bool {
        self.text == other.text
    }
}

impl fmt::Display for Formula {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

/// A parsed expression (what [`crate::plant::expr`] compiles).
#[derive(Debug, Clone)]
pub(crate) enum Expr {
    Num(f64),
    Var(String),
    Neg(Box<Expr>),
    Not(Box<Expr>),
    Bin(char, Box<Expr>, Box<Expr>),
    Call(&'static str, Vec<Expr>),
}

/// fuzzylite's functions (those of `<cmath>` and its comparisons) with their arity.
pub(crate) const FUNCTIONS: &[(&str, usize)] = &[
    ("abs", 1),
    ("fabs", 1),
    ("acos", 1),
    ("asin", 1),
    ("atan", 1),
    ("ceil", 1),
    ("cos", 1),
    ("cosh", 1),
    ("exp", 1),
    ("floor", 1),
    ("log", 1),
    ("log10", 1),
    ("log1p", 1),
    ("expm1", 1),
    ("round", 1),
    ("sin", 1),
    ("sinh", 1),
    ("sqrt", 1),
    ("tan", 1),
    ("tanh", 1),
    ("acosh", 1),
    ("asinh", 1),
    ("atanh", 1),
    ("atan2", 2),
    ("pow", 2),
    ("fmod", 2),
    ("min", 2),
    ("max", 2),
    ("gt", 2),
    ("ge", 2),
    ("eq", 2),
    ("neq", 2),
    ("le", 2),
    ("lt", 2),
];

/// Why a formula did not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FormulaError {
    #[error("empty formula")]
    Empty,
    #[error("unexpected character `{character}` in formula `{text}`")]
    Character { character: char, text: String },
    /// A token after a whole expression.
    #[error("unexpected `{token}` in formula `{text}`")]
    Trailing { token: String, text: String },
    #[error("unexpected `{0}` in formula")]
    Unexpected(String),
    #[error("formula ends where a value was expected")]
    Truncated,
    #[error("expected `)` in formula")]
    Unclosed,
    #[error("bad number `{0}` in formula")]
    Number(String),
    #[error("unknown function `{0}` in formula")]
    Function(String),
    #[error("expected `,` or `)` in the arguments of `{0}`")]
    Arguments(&'static str),
    #[error("function `{name}` takes {arity} argument(s), found {found}")]
    Arity { name: &'static str, arity: usize, found: usize },
    /// Past one of [`crate::limits`].
    #[error("formula has {found} {what}, over the limit of {max}")]
    Limit { what: &'static str, found: usize, max: usize },
}

impl Formula {
    /// Parses a formula.
    pub fn parse(text: &str) -> Result<Formula, FormulaError> {
        let expr = parse_expr(text, &[])?;
        Ok(Formula { text: text.trim().to_string(), expr })
    }

    /// The source text.
    pub fn text(&self) -> &str {
        &self.text
    }
}

/// Parses an expression of the grammar, with `extra` functions beside [`FUNCTIONS`].
pub(crate) fn parse_expr(text: &str, extra: &'static [(&'static str, usize)]) -> Result<Expr, FormulaError> {
    let tokens = tokenize(text)?;
    if tokens.is_empty() {
        return Err(FormulaError::Empty);
    }
    // Bounded before parsing: the tree is no deeper than the formula has tokens, and the
    // parser recurses on `(`.
    if tokens.len() > MAX_FORMULA_TOKENS {
        return Err(FormulaError::Limit { what: "tokens", found: tokens.len(), max: MAX_FORMULA_TOKENS });
    }
    let nesting = super::op::paren_depth(&tokens);
    if nesting > MAX_NESTING {
        return Err(FormulaError::Limit { what: "nesting of parentheses", found: nesting, max: MAX_NESTING });
    }
    let mut p = Parser { tokens: &tokens, pos: 0, extra };
    let expr = p.logical()?;
    if p.pos != tokens.len() {
        return Err(FormulaError::Trailing { token: tokens[p.pos].clone(), text: text.to_string() });
    }
    Ok(expr)
}

impl Formula {
    /// The names of the variables it reads (other than `x`, `pi`, `e`).
    pub fn variables(&self) -> Vec<&str> {
        let mut out = Vec::new();
        fn walk<'a>(e: &'a Expr, out: &mut Vec<&'a str>) {
            match e {
                Expr::Var(v) => {
                    if !matches!(v.as_str(), "x" | "pi" | "e") && !out.contains(&v.as_str()) {
                        out.push(v);
                    }
                }
                Expr::Num(_) => {}
                Expr::Neg(a) | Expr::Not(a) => walk(a, out),
                Expr::Bin(_, a, b) => {
                    walk(a, out);
                    walk(b, out);
                }
                Expr::Call(_, args) => args.iter().for_each(|a| walk(a, out)),
            }
        }
        walk(&self.expr, &mut out);
        out
    }

    /// Evaluates with `x` bound to the argument and other names looked up (NaN when unknown).
    pub fn eval(&self, x: f64, lookup: &dyn Fn(&str) -> Option<f64>) -> f64 {
        eval(&self.expr, x, lookup)
    }
}

fn truth(b: bool) -> f64 {
    if b { 1.0 } else { 0.0 }
}

fn eval(e: &Expr, x: f64, lookup: &dyn Fn(&str) -> Option<f64>) -> f64 {
    match e {
        Expr::Num(v) => *v,
        Expr::Var(name) => match name.as_str() {
            "x" => x,
            _ => lookup(name).unwrap_or(match name.as_str() {
                "pi" => std::f64::consts::PI,
                "e" => std::f64::consts::E,
                _ => f64::NAN,
            }),
        },
        Expr::Neg(a) => -eval(a, x, lookup),
        Expr::Not(a) => truth(eval(a, x, lookup) == 0.0),
        Expr::Bin(op, a, b) => {
            let (a, b) = (eval(a, x, lookup), eval(b, x, lookup));
            match op {
                '+' => a + b,
                '-' => a - b,
                '*' => a * b,
                '/' => a / b,
                '%' => a % b,
                '^' => a.powf(b),
                '&' => truth(a != 0.0 && b != 0.0),
                '|' => truth(a != 0.0 || b != 0.0),
                _ => f64::NAN,
            }
        }
        Expr::Call(f, args) => {
            let a = args.first().map_or(f64::NAN, |v| eval(v, x, lookup));
            let b = args.get(1).map_or(f64::NAN, |v| eval(v, x, lookup));
            match *f {
                "abs" | "fabs" => a.abs(),
                "acos" => a.acos(),
                "asin" => a.asin(),
                "atan" => a.atan(),
                "ceil" => a.ceil(),
                "cos" => a.cos(),
                "cosh" => a.cosh(),
                "exp" => a.exp(),
                "floor" => a.floor(),
                "log" => a.ln(),
                "log10" => a.log10(),
                "log1p" => a.ln_1p(),
                "expm1" => a.exp_m1(),
                "round" => a.round(),
                "sin" => a.sin(),
                "sinh" => a.sinh(),
                "sqrt" => a.sqrt(),
                "tan" => a.tan(),
                "tanh" => a.tanh(),
                "acosh" => a.acosh(),
                "asinh" => a.asinh(),
                "atanh" => a.atanh(),
                "atan2" => a.atan2(b),
                "pow" => a.powf(b),
                "fmod" => a % b,
                "min" => a.min(b),
                "max" => a.max(b),
                "gt" => truth(a > b),
                "ge" => truth(a >= b),
                "eq" => truth(a == b),
                "neq" => truth(a != b),
                "le" => truth(a <= b),
                "lt" => truth(a < b),
                _ => f64::NAN,
            }
        }
    }
}

/// A formula's token: a number, a name, an operator or a parenthesis.
type Token = String;

fn tokenize(text: &str) -> Result<Vec<Token>, FormulaError> {
    let mut out = Vec::new();
    let chars: Vec<char> = text.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_whitespace() {
            i += 1;
        } else if "+-*/%^()~!,".contains(c) {
            out.push(c.to_string());
            i += 1;
        } else if c.is_ascii_digit() || c == '.' {
            let start = i;
            while i < chars.len() && (chars[i].is_ascii_digit() || chars[i] == '.') {
                i += 1;
            }
            if i < chars.len() && (chars[i] == 'e' || chars[i] == 'E') {
                let save = i;
                i += 1;
                if i < chars.len() && (chars[i] == '+' || chars[i] == '-') {
                    i += 1;
                }
                if i < chars.len() && chars[i].is_ascii_digit() {
                    while i < chars.len() && chars[i].is_ascii_digit() {
                        i += 1;
                    }
                } else {
                    i = save;
                }
            }
            out.push(chars[start..i].iter().collect());
        } else if c.is_ascii_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len() && (chars[i].is_ascii_alphanumeric() || chars[i] == '_' || chars[i] == '.') {
                i += 1;
            }
            out.push(chars[start..i].iter().collect());
        } else {
            return Err(FormulaError::Character { character: c, text: text.to_string() });
        }
    }
    Ok(out)
}

struct Parser<'t> {
    tokens: &'t [String],
    pos: usize,
    /// Functions beside [`FUNCTIONS`].
    extra: &'static [(&'static str, usize)],
}

impl Parser<'_> {
    fn peek(&self) -> Option<&str> {
        self.tokens.get(self.pos).map(String::as_str)
    }

    fn eat(&mut self, t: &str) -> bool {
        if self.peek() == Some(t) {
            self.pos += 1;
            true
        } else {
            false
        }
    }

    fn logical(&mut self) -> Result<Expr, FormulaError> {
        let mut left = self.additive()?;
        loop {
            let op = match self.peek() {
                Some("and") => '&',
                Some("or") => '|',
                _ => return Ok(left),
            };
            self.pos += 1;
            let right = self.additive()?;
            left = Expr::Bin(op, Box::new(left), Box::new(right));
        }
    }

    fn additive(&mut self) -> Result<Expr, FormulaError> {
        let mut left = self.multiplicative()?;
        loop {
            let op = match self.peek() {
                Some("+") => '+',
                Some("-") => '-',
                _ => return Ok(left),
            };
            self.pos += 1;
            let right = self.multiplicative()?;
            left = Expr::Bin(op, Box::new(left), Box::new(right));
        }
    }

    fn multiplicative(&mut self) -> Result<Expr, FormulaError> {
        let mut left = self.unary()?;
        loop {
            let op = match self.peek() {
                Some("*") => '*',
                Some("/") => '/',
                Some("%") => '%',
                _ => return Ok(left),
            };
            self.pos += 1;
            let right = self.unary()?;
            left = Expr::Bin(op, Box::new(left), Box::new(right));
        }
    }

    fn unary(&mut self) -> Result<Expr, FormulaError> {
        if self.eat("-") || self.eat("~") {
            return Ok(Expr::Neg(Box::new(self.unary()?)));
        }
        if self.eat("+") {
            return self.unary();
        }
        if self.eat("!") {
            return Ok(Expr::Not(Box::new(self.unary()?)));
        }
        self.power()
    }

    fn power(&mut self) -> Result<Expr, FormulaError> {
        let base = self.primary()?;
        if self.eat("^") {
            let exp = self.unary()?;
            return Ok(Expr::Bin('^', Box::new(base), Box::new(exp)));
        }
        Ok(base)
    }

    fn primary(&mut self) -> Result<Expr, FormulaError> {
        let tok = self.peek().ok_or(FormulaError::Truncated)?.to_string();
        self.pos += 1;
        if tok == "(" {
            let e = self.logical()?;
            if !self.eat(")") {
                return Err(FormulaError::Unclosed);
            }
            return Ok(e);
        }
        if tok.starts_with(|c: char| c.is_ascii_digit() || c == '.') {
            return tok.parse::<f64>().map(Expr::Num).map_err(|_| FormulaError::Number(tok));
        }
        if tok.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') {
            if self.peek() == Some("(") {
                let &(name, arity) = FUNCTIONS
                    .iter()
                    .chain(self.extra)
                    .find(|(n, _)| *n == tok)
                    .ok_or_else(|| FormulaError::Function(tok.clone()))?;
                self.pos += 1;
                let mut args = Vec::new();
                if !self.eat(")") {
                    loop {
                        args.push(self.logical()?);
                        if self.eat(")") {
                            break;
                        }
                        if !self.eat(",") {
                            return Err(FormulaError::Arguments(name));
                        }
                    }
                }
                if args.len() != arity {
                    return Err(FormulaError::Arity { name, arity, found: args.len() });
                }
                return Ok(Expr::Call(name, args));
            }
            return Ok(Expr::Var(tok));
        }
        Err(FormulaError::Unexpected(tok))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(s: &str, x: f64) -> f64 {
        Formula::parse(s).unwrap().eval(x, &|n| if n == "y" { Some(2.0) } else { None })
    }

    #[test]
    fn arithmetic_and_functions() {
        assert_eq!(ev("1 + 2 * 3", 0.0), 7.0);
        assert_eq!(ev("2 ^ 3 ^ 2", 0.0), 512.0);
        assert_eq!(ev("-x^2", 3.0), -9.0);
        assert_eq!(ev("fabs(x - y)", 5.0), 3.0);
        assert!((ev("sin(x)/x", 1.0) - 1f64.sin()).abs() < 1e-15);
        assert_eq!(ev("max(x, y) % 3", 7.0), 1.0);
        assert!(ev("unknown + 1", 0.0).is_nan());
        assert!(Formula::parse("sin(").is_err());
        assert!(Formula::parse("foo(1)").is_err());
        assert!(Formula::parse("1 $ 2").is_err());
    }
}
