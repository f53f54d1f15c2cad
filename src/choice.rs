//! Closed sets that files and command lines name (`--send force`, `--model mamdani`, …): one
//! error for a name outside its set, which says what the set holds.

/// A name outside a closed set.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("expected {}, found `{}`", or_list(.expected), .found)]
pub struct UnknownName {
    pub found: String,
    /// The set's names.
    pub expected: Vec<&'static str>,
}

/// The member of `set` (name, value) named `name`.
pub fn pick<T: Copy>(name: &str, set: &[(&'static str, T)]) -> Result<T, UnknownName> {
    set.iter()
        .find(|(n, _)| *n == name)
        .map(|(_, v)| *v)
        .ok_or_else(|| UnknownName { found: name.into(), expected: set.iter().map(|(n, _)| *n).collect() })
}

/// `a`, `a or b`, `a, b or c`.
fn or_list(names: &[&str]) -> String {
    match names {
        [] => String::new(),
        [one] => one.to_string(),
        [rest @ .., last] => format!("{} or {last}", rest.join(", ")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_error_lists_the_set() {
        assert_eq!(pick("b", &[("a", 1), ("b", 2), ("c", 3)]), Ok(2));
        let e = pick("d", &[("a", 1), ("b", 2), ("c", 3)]).unwrap_err();
        assert_eq!(e.to_string(), "expected a, b or c, found `d`");
        assert_eq!(or_list(&["x", "y"]), "x or y");
    }
}
