//! A JSON document as a model file is read: objects keep their members in the file's order,
//! with a key given twice kept twice (a name declared twice is a problem to report, not a
//! value to drop), and every value knows its line. serde_json parses the text (so the
//! grammar, escapes and numbers are its); a scan of the same text gives each value's line.
//! [`Reader`] walks the tree collecting every problem with its place, so a file's problems are
//! reported at once.

use std::fmt;

use serde::de::{Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};

/// A JSON value with its members in file order.
#[derive(Debug, Clone, PartialEq)]
pub enum Json {
    Null,
    Bool(bool),
    Num(f64),
    Str(String),
    Arr(Vec<Json>),
    Obj(Vec<(String, Json)>),
}

impl<'de> Deserialize<'de> for Json {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Json, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Json;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a JSON value")
            }
            fn visit_unit<E>(self) -> Result<Json, E> {
                Ok(Json::Null)
            }
            fn visit_bool<E>(self, b: bool) -> Result<Json, E> {
                Ok(Json::Bool(b))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Json, E> {
                Ok(Json::Num(v as f64))
            }
            fn visit_u64<E>(self, v: u64) -> Result<Json, E> {
                Ok(Json::Num(v as f64))
            }
            fn visit_f64<E>(self, v: f64) -> Result<Json, E> {
                Ok(Json::Num(v))
            }
            fn visit_str<E>(self, v: &str) -> Result<Json, E> {
                Ok(Json::Str(v.to_string()))
            }
            fn visit_string<E>(self, v: String) -> Result<Json, E> {
                Ok(Json::Str(v))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut a: A) -> Result<Json, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = a.next_element()? {
                    v.push(x);
                }
                Ok(Json::Arr(v))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut a: A) -> Result<Json, A::Error> {
                let mut v = Vec::new();
                while let Some((k, x)) = a.next_entry::<String, Json>()? {
                    v.push((k, x));
                }
                Ok(Json::Obj(v))
            }
        }
        d.deserialize_any(V)
    }
}

impl Json {
    /// The value as serde_json's (member order is then serde_json's).
    pub fn to_value(&self) -> serde_json::Value {
        match self {
            Json::Null => serde_json::Value::Null,
            Json::Bool(b) => (*b).into(),
            Json::Num(v) => (*v).into(),
            Json::Str(s) => s.clone().into(),
            Json::Arr(a) => a.iter().map(Json::to_value).collect(),
            Json::Obj(o) => o.iter().map(|(k, v)| (k.clone(), v.to_value())).collect(),
        }
    }

    /// serde_json's value as a tree (members in serde_json's order).
    pub fn from_value(v: &serde_json::Value) -> Json {
        match v {
            serde_json::Value::Null => Json::Null,
            serde_json::Value::Bool(b) => Json::Bool(*b),
            serde_json::Value::Number(n) => Json::Num(n.as_f64().unwrap_or(f64::NAN)),
            serde_json::Value::String(s) => Json::Str(s.clone()),
            serde_json::Value::Array(a) => Json::Arr(a.iter().map(Json::from_value).collect()),
            serde_json::Value::Object(o) => {
                Json::Obj(o.iter().map(|(k, v)| (k.clone(), Json::from_value(v))).collect())
            }
        }
    }

    /// What kind of value it is, as a message names it.
    pub fn kind(&self) -> &'static str {
        match self {
            Json::Null => "null",
            Json::Bool(_) => "a boolean",
            Json::Num(_) => "a number",
            Json::Str(_) => "a string",
            Json::Arr(_) => "a list",
            Json::Obj(_) => "an object",
        }
    }
}

/// A document: its tree and the line of each value by path (`states.theta`,
/// `situations[2].plant.m`; a path given twice has a line per occurrence).
#[derive(Debug, Clone)]
pub struct Document {
    pub root: Json,
    lines: std::collections::HashMap<String, Vec<usize>>,
}

/// A text that is not JSON: the line and serde_json's message.
#[derive(Debug, Clone, PartialEq)]
pub struct NotJson {
    pub line: usize,
    pub message: String,
}

impl Document {
    pub fn parse(text: &str) -> Result<Document, NotJson> {
        let root: Json = serde_json::from_str(text).map_err(|e| NotJson { line: e.line(), message: e.to_string() })?;
        Ok(Document { root, lines: scan_lines(text) })
    }

    /// A document of a tree made in memory (its values have no lines).
    pub fn from_tree(root: Json) -> Document {
        Document { root, lines: std::collections::HashMap::new() }
    }

    /// The line of occurrence `k` (from 0) of `path`.
    pub fn line(&self, path: &str, k: usize) -> Option<usize> {
        self.lines.get(path).and_then(|v| v.get(k).copied())
    }
}

/// Each value's line by path. The text is JSON (serde_json read it), so the scan only follows
/// the structure: strings, brackets, colons and commas.
fn scan_lines(text: &str) -> std::collections::HashMap<String, Vec<usize>> {
    enum Frame {
        Obj { path: String, key: Option<String> },
        Arr { path: String, index: usize },
    }
    let mut lines: std::collections::HashMap<String, Vec<usize>> = std::collections::HashMap::new();
    let bytes = text.as_bytes();
    let (mut i, mut line) = (0usize, 1usize);
    let mut stack: Vec<Frame> = Vec::new();
    // The path of a value starting here, given the innermost frame.
    let here = |stack: &[Frame]| -> Option<String> {
        match stack.last() {
            None => Some(String::new()),
            Some(Frame::Obj { path, key: Some(k) }) => {
                Some(if path.is_empty() { k.clone() } else { format!("{path}.{k}") })
            }
            Some(Frame::Obj { key: None, .. }) => None,
            Some(Frame::Arr { path, index }) => Some(format!("{path}[{}]", index + 1)),
        }
    };
    let mut expect_key = false;
    while i < bytes.len() {
        let b = bytes[i];
        match b {
            b'\n' => line += 1,
            b'"' => {
                let start = i;
                i += 1;
                while i < bytes.len() && bytes[i] != b'"' {
                    if bytes[i] == b'\\' {
                        i += 1;
                    }
                    i += 1;
                }
                let raw = &text[start..(i + 1).min(text.len())];
                if expect_key {
                    let key: String = serde_json::from_str(raw).unwrap_or_default();
                    if let Some(Frame::Obj { key: k, .. }) = stack.last_mut() {
                        *k = Some(key);
                    }
                    if let Some(p) = here(&stack) {
                        lines.entry(p).or_default().push(line);
                    }
                    expect_key = false;
                } else if let Some(p) = here(&stack)
                    && !matches!(stack.last(), Some(Frame::Obj { .. }))
                {
                    lines.entry(p).or_default().push(line);
                }
            }
            b'{' | b'[' => {
                let path = here(&stack).unwrap_or_default();
                if !matches!(stack.last(), Some(Frame::Obj { .. })) {
                    lines.entry(path.clone()).or_default().push(line);
                }
                if b == b'{' {
                    stack.push(Frame::Obj { path, key: None });
                    expect_key = true;
                } else {
                    stack.push(Frame::Arr { path, index: 0 });
                }
            }
            b'}' | b']' => {
                stack.pop();
                expect_key = false;
            }
            b',' => match stack.last_mut() {
                Some(Frame::Obj { key, .. }) => {
                    *key = None;
                    expect_key = true;
                }
                Some(Frame::Arr { index, .. }) => *index += 1,
                None => {}
            },
            b' ' | b'\t' | b'\r' | b':' => {}
            _ => {
                // A number or a literal: its line, then skip it.
                if let Some(p) = here(&stack)
                    && !matches!(stack.last(), Some(Frame::Obj { .. }))
                {
                    lines.entry(p).or_default().push(line);
                }
                while i + 1 < bytes.len() && !b",]}\n \t\r".contains(&bytes[i + 1]) {
                    i += 1;
                }
            }
        }
        i += 1;
    }
    lines
}

/// One problem of a file: where (the path of the value, and its line when known) and what.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    pub line: Option<usize>,
    pub path: String,
    pub message: String,
}

/// Every problem of a file, in the order found; displayed one per line as
/// `FILE:LINE: PATH: MESSAGE`.
#[derive(Debug, Clone, PartialEq)]
pub struct Problems {
    pub file: String,
    pub list: Vec<Problem>,
}

impl fmt::Display for Problems {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, p) in self.list.iter().enumerate() {
            if k > 0 {
                writeln!(f)?;
            }
            match (p.line, p.path.is_empty()) {
                (Some(l), false) => write!(f, "{}:{l}: {}: {}", self.file, p.path, p.message)?,
                (Some(l), true) => write!(f, "{}:{l}: {}", self.file, p.message)?,
                (None, false) => write!(f, "{}: {}: {}", self.file, p.path, p.message)?,
                (None, true) => write!(f, "{}: {}", self.file, p.message)?,
            }
        }
        Ok(())
    }
}

impl std::error::Error for Problems {}

/// Walks a [`Document`], collecting problems.
pub struct Reader<'d> {
    pub doc: &'d Document,
    pub problems: Vec<Problem>,
    /// Occurrences of each path seen so far (the k-th of a duplicated key has the k-th line).
    seen: std::collections::HashMap<String, usize>,
}

/// Joins a path and a member.
pub fn join(path: &str, key: &str) -> String {
    if path.is_empty() { key.to_string() } else { format!("{path}.{key}") }
}

impl<'d> Reader<'d> {
    pub fn new(doc: &'d Document) -> Self {
        Reader { doc, problems: Vec::new(), seen: std::collections::HashMap::new() }
    }

    /// The line of the value at `path` (its first occurrence).
    pub fn line(&self, path: &str) -> Option<usize> {
        self.doc.line(path, 0)
    }

    /// Records a problem at `path`.
    pub fn problem(&mut self, path: &str, message: impl Into<String>) {
        self.problem_at(path, 0, message)
    }

    /// Records a problem at occurrence `k` of `path`.
    pub fn problem_at(&mut self, path: &str, k: usize, message: impl Into<String>) {
        let line = self.doc.line(path, k).or_else(|| self.doc.line(path, 0));
        self.problems.push(Problem { line, path: path.to_string(), message: message.into() });
    }

    /// The members of the object at `path` with each member's path and occurrence; a problem
    /// (and nothing) when it is not an object.
    pub fn members<'j>(&mut self, j: &'j Json, path: &str) -> Vec<(&'j str, &'j Json, String, usize)> {
        match j {
            Json::Obj(m) => m
                .iter()
                .map(|(k, v)| {
                    let p = join(path, k);
                    let seen = self.seen.entry(p.clone()).or_insert(0);
                    let occurrence = *seen;
                    *seen += 1;
                    (k.as_str(), v, p, occurrence)
                })
                .collect(),
            other => {
                self.problem(path, format!("expected an object, found {}", other.kind()));
                Vec::new()
            }
        }
    }

    /// The fields of an object of known fields: each is returned by name (the first given);
    /// an unknown field, or a field given twice, is a problem.
    pub fn fields<'j>(&mut self, j: &'j Json, path: &str, known: &[&str]) -> Fields<'j> {
        let mut out = Fields { values: Vec::new(), path: path.to_string(), object: matches!(j, Json::Obj(_)) };
        for (k, v, p, occurrence) in self.members(j, path) {
            if !known.contains(&k) {
                self.problem_at(&p, occurrence, format!("unknown field `{k}` (expected {})", known.join(", ")));
            } else if out.values.iter().any(|(n, _)| *n == k) {
                self.problem_at(&p, occurrence, format!("`{k}` is given twice"));
            } else {
                out.values.push((k, v));
            }
        }
        out
    }

    /// A number (finite), or a problem.
    pub fn number(&mut self, j: &Json, path: &str) -> Option<f64> {
        match j {
            Json::Num(v) if v.is_finite() => Some(*v),
            other => {
                self.problem(path, format!("expected a number, found {}", other.kind()));
                None
            }
        }
    }

    /// A string, or a problem.
    pub fn string(&mut self, j: &Json, path: &str) -> Option<String> {
        match j {
            Json::Str(s) => Some(s.clone()),
            other => {
                self.problem(path, format!("expected a string, found {}", other.kind()));
                None
            }
        }
    }
}

/// An object's known fields, by name.
pub struct Fields<'j> {
    values: Vec<(&'j str, &'j Json)>,
    path: String,
    object: bool,
}

impl<'j> Fields<'j> {
    /// The field `name`, if given.
    pub fn get(&self, name: &str) -> Option<&'j Json> {
        self.values.iter().find(|(n, _)| *n == name).map(|(_, v)| *v)
    }

    /// The path of field `name`.
    pub fn path(&self, name: &str) -> String {
        join(&self.path, name)
    }

    /// Whether the value was an object (when not, its problem is recorded).
    pub fn is_object(&self) -> bool {
        self.object
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn members_keep_their_order_and_duplicates_and_every_value_its_line() {
        let text = "{\n  \"b\": 1,\n  \"a\": {\"x\": [1,\n 2, {\"y\": \"s\"}]},\n  \"b\": 2\n}\n";
        let d = Document::parse(text).unwrap();
        let Json::Obj(m) = &d.root else { panic!() };
        let keys: Vec<&str> = m.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(keys, ["b", "a", "b"]);
        assert_eq!((d.line("b", 0), d.line("b", 1)), (Some(2), Some(5)));
        assert_eq!(d.line("a.x", 0), Some(3));
        assert_eq!(d.line("a.x[1]", 0), Some(3));
        assert_eq!(d.line("a.x[2]", 0), Some(4));
        assert_eq!(d.line("a.x[3].y", 0), Some(4));
        let e = Document::parse("{\n\"a\": 1,\n}").unwrap_err();
        assert_eq!(e.line, 3);
    }
}
