//! Every "DESIGN §n" in the repository's code and documents, and every "§n" of `docs/DESIGN.md`
//! that is not the paper's ("paper §n"), names a section `docs/DESIGN.md` has.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The section numbers of a Markdown page: `## 3. Title` gives "3", `### 3.1 Title` "3.1".
fn sections(design: &str) -> BTreeSet<String> {
    design
        .lines()
        .filter_map(|l| l.strip_prefix('#'))
        .filter_map(|l| l.trim_start_matches('#').strip_prefix(' '))
        .filter_map(|l| {
            let n: String = l.chars().take_while(|c| c.is_ascii_digit() || *c == '.').collect();
            let n = n.trim_end_matches('.');
            (!n.is_empty()).then(|| n.to_string())
        })
        .collect()
}

/// The section number right after `at` (digits with single dots between), if any.
fn number_at(text: &str, at: usize) -> Option<String> {
    let n: String = text[at..].chars().take_while(|c| c.is_ascii_digit() || *c == '.').collect();
    let n = n.trim_end_matches('.');
    (n.starts_with(|c: char| c.is_ascii_digit())).then(|| n.to_string())
}

/// `(line, reference)` of each reference in `text` that `sections` lacks. `own`: the text is
/// the design page itself, where a bare "§n" is one of its sections unless "paper" precedes it.
fn unresolved(text: &str, sections: &BTreeSet<String>, own: bool) -> Vec<(usize, String)> {
    let mut bad = Vec::new();
    for (k, line) in text.lines().enumerate() {
        for (at, _) in line.match_indices('§') {
            let before = &line[..at];
            let cited = before.ends_with("DESIGN ");
            let paper = before.to_ascii_lowercase().ends_with("paper ");
            if !(cited || (own && !paper)) {
                continue;
            }
            if let Some(n) = number_at(line, at + '§'.len_utf8())
                && !sections.contains(&n)
            {
                bad.push((k + 1, format!("§{n}")));
            }
        }
    }
    bad
}

/// The repository's text files (what git would track: `target/` and dot-folders left out).
fn text_files(root: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            let name = e.file_name().to_string_lossy().into_owned();
            if p.is_dir() {
                if !(name.starts_with('.') && name != ".ci") && name != "target" {
                    stack.push(p);
                }
            } else if ["rs", "md", "c", "h", "sh", "py", "m", "toml", "txt"]
                .iter()
                .any(|x| p.extension().is_some_and(|e| e == *x))
                || name == "run"
            {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn every_design_reference_names_a_section_that_exists() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let design_path = root.join("docs/DESIGN.md");
    let design = std::fs::read_to_string(&design_path).expect("docs/DESIGN.md");
    let known = sections(&design);
    for n in ["3", "3.1", "4", "6.1", "9", "10"] {
        assert!(known.contains(n), "docs/DESIGN.md has no §{n}: {known:?}");
    }
    let mut problems = Vec::new();
    let mut cited = 0;
    // This file holds broken references on purpose (the next test).
    for f in text_files(root).into_iter().filter(|f| !f.ends_with("tests/it/design_refs.rs")) {
        let Ok(text) = std::fs::read_to_string(&f) else { continue };
        let own = f == design_path;
        cited += text.matches("DESIGN §").count();
        for (line, r) in unresolved(&text, &known, own) {
            problems.push(format!("{}:{line}: {r} is not a section of docs/DESIGN.md", f.display()));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert!(cited >= 40, "only {cited} references to DESIGN found: is the scan looking in the right places?");
}

#[test]
fn a_reference_to_a_missing_section_is_reported() {
    let known = sections("# Title\n## 1. One\n### 1.2 Sub\n## 3. Three\n");
    assert_eq!(known, BTreeSet::from(["1".to_string(), "1.2".into(), "3".into()]));
    let code = "//! The loop (DESIGN §3; paper §7).\n// see DESIGN §1.2 and DESIGN §2.\n// DESIGN §1.3.";
    assert_eq!(unresolved(code, &known, false), vec![(2, "§2".to_string()), (3, "§1.3".to_string())]);
    // In the page itself a bare § is its own, the paper's are not checked.
    let page = "As §3 says, and §4 too; paper §9 and Paper §8 are the paper's.";
    assert_eq!(unresolved(page, &known, true), vec![(1, "§4".to_string())]);
    assert!(unresolved(page, &known, false).is_empty());
}
