//! Rules and rule blocks, and the rule language shared by every text format:
//! `if A is very x and (B is y or C is not z) then K is k1 and L is l2 with 0.5`.
//!
//! `and` binds tighter than `or`, and both associate to the left, as in fuzzylite
//! (`a or b and c` is `a or (b and c)`); parentheses group.

use crate::limits::{MAX_NESTING, MAX_PROPOSITIONS};
use std::fmt::Write as _;

use super::SyntaxError;
use super::activation::Activation;
use super::hedge::Hedge;
use super::norm::{SNorm, TNorm};
use super::op::{fmt_scalar, parse_scalar};
use super::variable::{InputVariable, OutputVariable};

/// Which variable a proposition reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarRef {
    Input(usize),
    Output(usize),
}

/// `VAR is [hedges] TERM`. `term` is `None` when the last hedge is `any`.
#[derive(Debug, Clone, PartialEq)]
pub struct Proposition {
    pub var: VarRef,
    pub hedges: Vec<Hedge>,
    pub term: Option<usize>,
}

/// The antecedent expression tree.
#[derive(Debug, Clone, PartialEq)]
pub enum Antecedent {
    Is(Proposition),
    And(Box<Antecedent>, Box<Antecedent>),
    Or(Box<Antecedent>, Box<Antecedent>),
}

/// `OUTPUT is [hedges] TERM` in a consequent.
#[derive(Debug, Clone, PartialEq)]
pub struct Conclusion {
    pub output: usize,
    pub hedges: Vec<Hedge>,
    pub term: usize,
}

/// One rule.
#[derive(Debug, Clone, PartialEq)]
pub struct Rule {
    pub antecedent: Antecedent,
    pub consequent: Vec<Conclusion>,
    pub weight: f64,
}

/// An ordered set of rules with the operators they use.
#[derive(Debug, Clone, PartialEq)]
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

impl Default for RuleBlock {
    fn default() -> Self {
        RuleBlock {
            name: String::new(),
            description: String::new(),
            enabled: true,
            conjunction: None,
            disjunction: None,
            implication: None,
            activation: Activation::General,
            rules: Vec::new(),
        }
    }
}

impl Antecedent {
    /// Visits every proposition, left to right.
    pub fn propositions(&self) -> Vec<&Proposition> {
        let mut out = Vec::new();
        fn walk<'a>(a: &'a Antecedent, out: &mut Vec<&'a Proposition>) {
            match a {
                Antecedent::Is(p) => out.push(p),
                Antecedent::And(l, r) | Antecedent::Or(l, r) => {
                    walk(l, out);
                    walk(r, out);
                }
            }
        }
        walk(self, &mut out);
        out
    }

    /// Whether the tree contains an `and` / an `or`.
    pub fn uses(&self) -> (bool, bool) {
        match self {
            Antecedent::Is(_) => (false, false),
            Antecedent::And(l, r) | Antecedent::Or(l, r) => {
                let (la, lo) = l.uses();
                let (ra, ro) = r.uses();
                let here_and = matches!(self, Antecedent::And(..));
                (la || ra || here_and, lo || ro || !here_and)
            }
        }
    }
}

/// Names the rule language needs to resolve a rule.
pub struct Names<'a> {
    pub inputs: &'a [InputVariable],
    pub outputs: &'a [OutputVariable],
}

impl Rule {
    /// Parses rule text against the engine's variables.
    pub fn parse(text: &str, names: &Names<'_>) -> Result<Rule, SyntaxError> {
        let text = text.split('#').next().unwrap_or("");
        let spaced = text.replace('(', " ( ").replace(')', " ) ");
        let tokens: Vec<&str> = spaced.split_whitespace().collect();
        if tokens.is_empty() {
            return Err(SyntaxError::Malformed("empty rule"));
        }
        if tokens[0] != "if" {
            return Err(SyntaxError::Found { what: "rule must start with `if`".into(), found: tokens[0].into() });
        }
        let then = tokens.iter().position(|t| *t == "then").ok_or(SyntaxError::Malformed("rule has no `then`"))?;
        let with = tokens.iter().position(|t| *t == "with");
        let (cons_end, weight) = match with {
            Some(w) if w > then => {
                let rest = &tokens[w + 1..];
                match rest {
                    [v] => match parse_scalar(v) {
                        Some(x) if x.is_finite() => (w, x),
                        _ => {
                            return Err(SyntaxError::Found {
                                what: "rule weight must be a number".into(),
                                found: v.to_string(),
                            });
                        }
                    },
                    [] => return Err(SyntaxError::Malformed("rule has `with` but no weight")),
                    _ => {
                        return Err(SyntaxError::UnexpectedHere {
                            found: rest[1].into(),
                            place: "after the rule weight",
                        });
                    }
                }
            }
            Some(_) => return Err(SyntaxError::Malformed("`with` before `then`")),
            None => (tokens.len(), 1.0),
        };
        let ante_tokens = &tokens[1..then];
        if ante_tokens.is_empty() {
            return Err(SyntaxError::Malformed("rule has an empty antecedent"));
        }
        // Bounded before parsing: the parser recurses on `(` and the tree's depth grows with
        // every `and`/`or`.
        let propositions = 1 + ante_tokens.iter().filter(|t| matches!(**t, "and" | "or")).count();
        if propositions > MAX_PROPOSITIONS {
            return Err(SyntaxError::Limit {
                what: "propositions in a rule",
                found: propositions,
                max: MAX_PROPOSITIONS,
            });
        }
        let nesting = super::op::paren_depth(ante_tokens);
        if nesting > MAX_NESTING {
            return Err(SyntaxError::Limit { what: "nesting of parentheses", found: nesting, max: MAX_NESTING });
        }
        let mut parser = AntecedentParser { tokens: ante_tokens, pos: 0, names };
        let antecedent = parser.expression()?;
        if parser.pos != ante_tokens.len() {
            return Err(SyntaxError::UnexpectedHere { found: ante_tokens[parser.pos].into(), place: "in antecedent" });
        }
        let consequent = parse_consequent(&tokens[then + 1..cons_end], names)?;
        Ok(Rule { antecedent, consequent, weight })
    }

    /// The rule in the rule language (what `.fll` and the native JSON store).
    pub fn to_text(&self, names: &Names<'_>) -> String {
        let mut s = String::from("if ");
        write_antecedent(&self.antecedent, names, &mut s);
        s.push_str(" then ");
        for (i, c) in self.consequent.iter().enumerate() {
            if i > 0 {
                s.push_str(" and ");
            }
            let out = &names.outputs[c.output];
            let _ = write!(s, "{} is ", out.name);
            for h in &c.hedges {
                let _ = write!(s, "{h} ");
            }
            s.push_str(&out.terms[c.term].name);
        }
        if self.weight != 1.0 {
            let _ = write!(s, " with {}", fmt_scalar(self.weight));
        }
        s
    }
}

fn write_antecedent(a: &Antecedent, names: &Names<'_>, s: &mut String) {
    match a {
        Antecedent::Is(p) => {
            let (vname, terms) = match p.var {
                VarRef::Input(i) => (&names.inputs[i].name, &names.inputs[i].terms),
                VarRef::Output(i) => (&names.outputs[i].name, &names.outputs[i].terms),
            };
            let _ = write!(s, "{vname} is");
            for h in &p.hedges {
                let _ = write!(s, " {h}");
            }
            if let Some(t) = p.term {
                let _ = write!(s, " {}", terms[t].name);
            }
        }
        Antecedent::And(l, r) | Antecedent::Or(l, r) => {
            let and = matches!(a, Antecedent::And(..));
            // Parenthesise exactly where the parser would otherwise build another tree.
            let left_parens = and && matches!(**l, Antecedent::Or(..));
            let right_parens = match **r {
                Antecedent::Is(_) => false,
                Antecedent::And(..) => and,
                Antecedent::Or(..) => true,
            };
            write_group(l, left_parens, names, s);
            s.push_str(if and { " and " } else { " or " });
            write_group(r, right_parens, names, s);
        }
    }
}

fn write_group(a: &Antecedent, parens: bool, names: &Names<'_>, s: &mut String) {
    if parens {
        s.push('(');
        write_antecedent(a, names, s);
        s.push(')');
    } else {
        write_antecedent(a, names, s);
    }
}

/// The index of the item called `token`: by its identifier, else by the name the source file
/// gave it (a `.fis` name without spaces such as `Posição`).
fn find<T>(items: &[T], token: &str, names: impl Fn(&T) -> (&String, &Option<String>)) -> Option<usize> {
    items
        .iter()
        .position(|x| names(x).0 == token)
        .or_else(|| items.iter().position(|x| names(x).1.as_deref() == Some(token)))
}

struct AntecedentParser<'t, 'n> {
    tokens: &'t [&'t str],
    pos: usize,
    names: &'n Names<'n>,
}

impl<'t> AntecedentParser<'t, '_> {
    fn peek(&self) -> Option<&'t str> {
        self.tokens.get(self.pos).copied()
    }

    /// `conjunction (or conjunction)*`
    fn expression(&mut self) -> Result<Antecedent, SyntaxError> {
        let mut left = self.conjunction()?;
        while self.peek() == Some("or") {
            self.pos += 1;
            let right = self.conjunction()?;
            left = Antecedent::Or(Box::new(left), Box::new(right));
        }
        Ok(left)
    }

    /// `primary (and primary)*`
    fn conjunction(&mut self) -> Result<Antecedent, SyntaxError> {
        let mut left = self.primary()?;
        while self.peek() == Some("and") {
            self.pos += 1;
            let right = self.primary()?;
            left = Antecedent::And(Box::new(left), Box::new(right));
        }
        Ok(left)
    }

    fn primary(&mut self) -> Result<Antecedent, SyntaxError> {
        match self.peek() {
            None => Err(SyntaxError::Malformed("antecedent ends where a proposition was expected")),
            Some("(") => {
                self.pos += 1;
                let inner = self.expression()?;
                match self.peek() {
                    Some(")") => {
                        self.pos += 1;
                        Ok(inner)
                    }
                    Some(t) => Err(SyntaxError::Found { what: "expected `)` in antecedent".into(), found: t.into() }),
                    None => Err(SyntaxError::Malformed("unbalanced `(` in antecedent")),
                }
            }
            Some(name) => {
                self.pos += 1;
                let (var, terms) = if let Some(i) = find(self.names.inputs, name, |v| (&v.name, &v.original)) {
                    (VarRef::Input(i), &self.names.inputs[i].terms)
                } else if let Some(i) = find(self.names.outputs, name, |v| (&v.name, &v.original)) {
                    (VarRef::Output(i), &self.names.outputs[i].terms)
                } else {
                    return Err(SyntaxError::UnknownHere {
                        what: "variable",
                        found: name.into(),
                        place: "in antecedent".into(),
                    });
                };
                match self.peek() {
                    Some("is") => self.pos += 1,
                    Some(t) => {
                        return Err(SyntaxError::Found {
                            what: format!("expected `is` after `{name}`"),
                            found: t.to_string(),
                        });
                    }
                    None => return Err(SyntaxError::Missing(format!("`is` after `{name}`"))),
                }
                let mut hedges = Vec::new();
                loop {
                    let tok =
                        self.peek().ok_or_else(|| SyntaxError::Missing(format!("a term of `{name}` after `is`")))?;
                    if let Ok(h) = tok.parse::<Hedge>() {
                        self.pos += 1;
                        hedges.push(h);
                        if h == Hedge::Any {
                            return Ok(Antecedent::Is(Proposition { var, hedges, term: None }));
                        }
                        continue;
                    }
                    let t = find(terms, tok, |t| (&t.name, &t.original)).ok_or_else(|| SyntaxError::UnknownHere {
                        what: "term",
                        found: tok.into(),
                        place: format!("of variable `{name}`"),
                    })?;
                    self.pos += 1;
                    return Ok(Antecedent::Is(Proposition { var, hedges, term: Some(t) }));
                }
            }
        }
    }
}

fn parse_consequent(tokens: &[&str], names: &Names<'_>) -> Result<Vec<Conclusion>, SyntaxError> {
    if tokens.is_empty() {
        return Err(SyntaxError::Malformed("rule has an empty consequent"));
    }
    let mut out = Vec::new();
    let mut pos = 0;
    loop {
        let name =
            tokens.get(pos).ok_or(SyntaxError::Malformed("consequent ends where an output variable was expected"))?;
        let output = find(names.outputs, name, |v| (&v.name, &v.original)).ok_or_else(|| SyntaxError::UnknownHere {
            what: "output variable",
            found: name.to_string(),
            place: "in consequent".into(),
        })?;
        pos += 1;
        match tokens.get(pos) {
            Some(&"is") => pos += 1,
            Some(t) => {
                return Err(SyntaxError::Found { what: format!("expected `is` after `{name}`"), found: t.to_string() });
            }
            None => return Err(SyntaxError::Missing(format!("`is` after `{name}`"))),
        }
        let mut hedges = Vec::new();
        let term = loop {
            let tok = tokens.get(pos).ok_or_else(|| SyntaxError::Missing(format!("a term of `{name}` after `is`")))?;
            pos += 1;
            match tok.parse::<Hedge>() {
                Ok(Hedge::Any) => return Err(SyntaxError::Malformed("hedge `any` cannot be used in a consequent")),
                Ok(h) => hedges.push(h),
                Err(_) => {
                    break find(&names.outputs[output].terms, tok, |t| (&t.name, &t.original)).ok_or_else(|| {
                        SyntaxError::UnknownHere {
                            what: "term",
                            found: tok.to_string(),
                            place: format!("of output variable `{name}`"),
                        }
                    })?;
                }
            }
        };
        out.push(Conclusion { output, hedges, term });
        match tokens.get(pos) {
            None => return Ok(out),
            Some(&"and") => pos += 1,
            Some(t) => {
                return Err(SyntaxError::Found {
                    what: "expected `and` or `with` in consequent".into(),
                    found: t.to_string(),
                });
            }
        }
    }
}
