//! Names a file gives that are not identifiers.
//!
//! The rule language, `.fll` and the C export need identifiers (letters, digits, `_`, `.`, not
//! starting with a digit: [`is_identifier`]). A `.fis` names its
//! variables and terms with any text in quotes (`'far left'`, `'Posição'`, `'dV*'`) and refers
//! to them by index, so two names may differ only in what an identifier cannot hold. qfi keeps
//! such a name as the variable's or term's `original` and gives it an identifier by one rule:
//!
//! 1. a name that is already an identifier keeps it;
//! 2. otherwise: accented Latin letters lose their accents (`ç` → `c`, `ß` → `ss`), every run
//!    of other characters becomes one `_`, `_` at either end is dropped; a name left with
//!    nothing takes its place in the file (`input2`, `output1`, `mf3`), and one starting with a
//!    digit gets a leading `_`;
//! 3. a name rule 2 makes equal to one already taken (rule 1's names first, then in file order)
//!    takes the first free of `NAME_2`, `NAME_3`, …
//!
//! The formats keep the original (`.fis` writes it back, `.json` has an `original` field,
//! `.fll` a `# qfi: original=` comment), `--input` headers and rule text may use it, and `kb
//! show` lists every name changed.

use std::collections::{HashMap, HashSet};

use super::engine::{Engine, is_identifier};
use super::term::Term;

/// The identifier rule 2 gives `raw` (before collisions are resolved).
pub fn identifier(raw: &str) -> String {
    let mut out = String::new();
    let mut gap = false;
    for c in raw.chars() {
        let mut buf = [0u8; 4];
        let piece = if c.is_ascii_alphanumeric() || c == '.' || c == '_' {
            Some(&*c.encode_utf8(&mut buf))
        } else {
            unaccented(c)
        };
        match piece {
            Some(p) => {
                if gap && !out.is_empty() && !out.ends_with('_') && !p.starts_with('_') {
                    out.push('_');
                }
                gap = false;
                out.push_str(p);
            }
            None => gap = true,
        }
    }
    let mut id = out.trim_matches('_').to_string();
    if id.is_empty() || id.starts_with(|c: char| c.is_ascii_digit()) {
        id.insert(0, '_');
    }
    id
}

/// Identifiers for a list of names that share one namespace (an engine's variables, or one
/// variable's terms), by the module's rule: each with its original when it changed. A name
/// with nothing rule 2 keeps (`'温度'`, `'***'`, `''`) takes `fallback(position)` instead
/// (`input2`, `mf3`), position counted from 1.
pub fn assign<'a>(
    raws: impl IntoIterator<Item = &'a str>,
    fallback: impl Fn(usize) -> String,
) -> Vec<(String, Option<String>)> {
    let raws: Vec<&str> = raws.into_iter().collect();
    let mut taken: HashSet<String> = raws.iter().filter(|r| is_identifier(r)).map(|r| r.to_string()).collect();
    let mut next: HashMap<String, usize> = HashMap::new();
    raws.iter()
        .enumerate()
        .map(|(k, &raw)| {
            if is_identifier(raw) {
                // (A second use of one identifier stays a duplicate, which validation refuses.)
                return (raw.to_string(), None);
            }
            let base = match identifier(raw) {
                id if id == "_" => fallback(k + 1),
                id => id,
            };
            // The suffix to try next for each base, so that n names on one base cost O(n).
            let n = next.entry(base.clone()).or_insert(2);
            let mut id = base.clone();
            while taken.contains(&id) {
                id = format!("{base}_{n}");
                *n += 1;
            }
            taken.insert(id.clone());
            (id, keepable(raw))
        })
        .collect()
}

/// What of a name the formats can keep as its original: its text with each control character
/// (a tab, which no line format holds) as a space; nothing for a blank name.
fn keepable(raw: &str) -> Option<String> {
    (!raw.trim().is_empty()).then(|| raw.chars().map(|c| if c.is_control() { ' ' } else { c }).collect())
}

/// Gives an engine's variables (one namespace) and each variable's terms identifiers by the
/// module's rule, keeping the names they replace as originals (an original already set stays).
pub fn assign_engine(engine: &mut Engine) {
    let n_in = engine.inputs.len();
    let raws: Vec<String> =
        engine.inputs.iter().map(|v| v.name.clone()).chain(engine.outputs.iter().map(|v| v.name.clone())).collect();
    let fallback = |k: usize| if k <= n_in { format!("input{k}") } else { format!("output{}", k - n_in) };
    let ids = assign(raws.iter().map(String::as_str), fallback);
    let (ins, outs) = ids.split_at(n_in);
    for (v, (id, original)) in engine.inputs.iter_mut().zip(ins) {
        v.name.clone_from(id);
        v.original = original.clone().or(v.original.take());
        assign_terms(&mut v.terms);
    }
    for (v, (id, original)) in engine.outputs.iter_mut().zip(outs) {
        v.name.clone_from(id);
        v.original = original.clone().or(v.original.take());
        assign_terms(&mut v.terms);
    }
}

fn assign_terms(terms: &mut [Term]) {
    let raws: Vec<String> = terms.iter().map(|t| t.name.clone()).collect();
    let ids = assign(raws.iter().map(String::as_str), |k| format!("mf{k}"));
    for (t, (id, original)) in terms.iter_mut().zip(ids) {
        t.name = id;
        t.original = original.or(t.original.take());
    }
}

/// Every name of `engine` that differs from its original, as `'ORIGINAL' → NAME` (variables,
/// then `VARIABLE.'ORIGINAL' → TERM`), in file order.
pub fn renamed(engine: &Engine) -> Vec<String> {
    let mut out = Vec::new();
    let vars = engine
        .inputs
        .iter()
        .map(|v| (&v.name, &v.original, &v.terms))
        .chain(engine.outputs.iter().map(|v| (&v.name, &v.original, &v.terms)));
    for (name, original, terms) in vars {
        if let Some(o) = original {
            out.push(format!("'{o}' → {name}"));
        }
        for t in terms {
            if let Some(o) = &t.original {
                out.push(format!("{name}.'{o}' → {}", t.name));
            }
        }
    }
    out
}

/// The ASCII spelling of an accented Latin letter (Latin-1 Supplement and Latin Extended-A:
/// what Windows-1252 and Western European names use), if `c` is one.
fn unaccented(c: char) -> Option<&'static str> {
    Some(match c {
        'À' | 'Á' | 'Â' | 'Ã' | 'Ä' | 'Å' | 'Ā' | 'Ă' | 'Ą' => "A",
        'à' | 'á' | 'â' | 'ã' | 'ä' | 'å' | 'ā' | 'ă' | 'ą' | 'ª' => "a",
        'Æ' => "AE",
        'æ' => "ae",
        'Ç' | 'Ć' | 'Ĉ' | 'Ċ' | 'Č' => "C",
        'ç' | 'ć' | 'ĉ' | 'ċ' | 'č' => "c",
        'Ð' | 'Ď' | 'Đ' => "D",
        'ð' | 'ď' | 'đ' => "d",
        'È' | 'É' | 'Ê' | 'Ë' | 'Ē' | 'Ĕ' | 'Ė' | 'Ę' | 'Ě' => "E",
        'è' | 'é' | 'ê' | 'ë' | 'ē' | 'ĕ' | 'ė' | 'ę' | 'ě' => "e",
        'Ĝ' | 'Ğ' | 'Ġ' | 'Ģ' => "G",
        'ĝ' | 'ğ' | 'ġ' | 'ģ' => "g",
        'Ĥ' | 'Ħ' => "H",
        'ĥ' | 'ħ' => "h",
        'Ì' | 'Í' | 'Î' | 'Ï' | 'Ĩ' | 'Ī' | 'Ĭ' | 'Į' | 'İ' => "I",
        'ì' | 'í' | 'î' | 'ï' | 'ĩ' | 'ī' | 'ĭ' | 'į' | 'ı' => "i",
        'Ĵ' => "J",
        'ĵ' => "j",
        'Ķ' => "K",
        'ķ' | 'ĸ' => "k",
        'Ĺ' | 'Ļ' | 'Ľ' | 'Ŀ' | 'Ł' => "L",
        'ĺ' | 'ļ' | 'ľ' | 'ŀ' | 'ł' => "l",
        'Ñ' | 'Ń' | 'Ņ' | 'Ň' | 'Ŋ' => "N",
        'ñ' | 'ń' | 'ņ' | 'ň' | 'ŉ' | 'ŋ' => "n",
        'Ò' | 'Ó' | 'Ô' | 'Õ' | 'Ö' | 'Ø' | 'Ō' | 'Ŏ' | 'Ő' => "O",
        'ò' | 'ó' | 'ô' | 'õ' | 'ö' | 'ø' | 'ō' | 'ŏ' | 'ő' | 'º' => "o",
        'Œ' => "OE",
        'œ' => "oe",
        'Ŕ' | 'Ŗ' | 'Ř' => "R",
        'ŕ' | 'ŗ' | 'ř' => "r",
        'Ś' | 'Ŝ' | 'Ş' | 'Š' => "S",
        'ś' | 'ŝ' | 'ş' | 'š' | 'ſ' => "s",
        'ß' => "ss",
        'Ţ' | 'Ť' | 'Ŧ' => "T",
        'ţ' | 'ť' | 'ŧ' => "t",
        'Þ' => "TH",
        'þ' => "th",
        'Ù' | 'Ú' | 'Û' | 'Ü' | 'Ũ' | 'Ū' | 'Ŭ' | 'Ů' | 'Ű' | 'Ų' => "U",
        'ù' | 'ú' | 'û' | 'ü' | 'ũ' | 'ū' | 'ŭ' | 'ů' | 'ű' | 'ų' => "u",
        'Ŵ' => "W",
        'ŵ' => "w",
        'Ý' | 'Ÿ' | 'Ŷ' => "Y",
        'ý' | 'ÿ' | 'ŷ' => "y",
        'Ź' | 'Ż' | 'Ž' => "Z",
        'ź' | 'ż' | 'ž' => "z",
        'Ĳ' => "IJ",
        'ĳ' => "ij",
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identifiers_follow_the_rule() {
        for (raw, id) in [
            ("far left", "far_left"),
            ("Posição", "Posicao"),
            ("dV*", "dV"),
            ("-ve_{soft}", "ve_soft"),
            ("2nd", "_2nd"),
            ("***", "_"),
            ("_ a", "a"),
            ("a  -  b", "a_b"),
            ("Größe", "Grosse"),
            ("x.y", "x.y"),
            ("温度", "_"),
        ] {
            assert_eq!(identifier(raw), id, "{raw}");
            assert!(is_identifier(&identifier(raw)), "{raw}");
        }
    }

    #[test]
    fn collisions_take_the_first_free_suffix_and_identifiers_keep_theirs() {
        let got = assign(["dV*", "dV", "-ve_{soft}", "+ve_{soft}", "ve_soft_2", "温度", "気温", "mf8"], |k| {
            format!("mf{k}")
        });
        let names: Vec<&str> = got.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["dV_2", "dV", "ve_soft", "ve_soft_3", "ve_soft_2", "mf6", "mf7", "mf8"]);
        assert_eq!(got[0].1.as_deref(), Some("dV*"));
        assert_eq!(got[1].1, None);
        assert_eq!(got[4].1, None);
        // Many names on one base are numbered in one pass (a hostile file of 10⁵ terms).
        let many: Vec<String> = (0..100_000).map(|k| format!("t{}", "*".repeat(1 + k % 3))).collect();
        let got = assign(many.iter().map(String::as_str), |k| format!("mf{k}"));
        assert_eq!(got[99_999].0, "t_100000");
        // A repeated identifier stays repeated (validation refuses it by name).
        assert_eq!(assign(["a", "a"], |_| unreachable!()), [("a".to_string(), None), ("a".to_string(), None)]);
    }
}
