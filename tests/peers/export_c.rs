//! `qfi kb export-c` on fuzzylite's examples: the generated C evaluates as `qfi kb eval` does,
//! or the export is refused on one line naming what C cannot hold.

use std::path::Path;

use crate::common;

/// Needs Debian's fuzzylite examples and pyfuzzylite's.
pub fn fuzzylites_examples_in_c_are_kb_eval_to_1e_12_or_refused_by_name() {
    let root = Path::new(common::DEBIAN_EXAMPLES);
    let py = common::peers::pyfuzzylite_examples().expect("pyfuzzylite's examples");
    // fuzzylite 8's engines that qfi does not read yet (three shapes fuzzylite 8 added, and a
    // variable whose range is one point), with the reason; the list must stay exact.
    let unread = [
        ("terms/arc", "unknown term shape `Arc`"),
        ("terms/binary", "unknown term shape `Binary`"),
        ("terms/semi_ellipse", "unknown term shape `SemiEllipse`"),
        ("takagi_sugeno/matlab/juggler", "range [0, 0] is not an interval"),
    ];
    let (mut exported, mut refused, mut not_read) = (Vec::new(), Vec::new(), Vec::new());
    for fll in common::fll_with_fld(root).into_iter().chain(common::fll_with_fld(&py)) {
        if let Ok(case) = fll.strip_prefix(&py) {
            let case = case.with_extension("").display().to_string();
            if let Some((_, why)) = unread.iter().find(|(name, _)| *name == case) {
                let o = common::qfi(&["kb", "show", fll.to_str().unwrap()]);
                let err = common::stderr(&o);
                assert!(o.status.code() == Some(2) && err.contains(why), "{case}: now {err}");
                not_read.push(case);
                continue;
            }
        }
        let dir = common::c::tempfile_dir(&fll, "probe");
        let o = common::qfi(&["kb", "export-c", fll.to_str().unwrap(), "--out", dir.to_str().unwrap(), "--name", "kb"]);
        std::fs::remove_dir_all(&dir).ok();
        if o.status.success() {
            let d = common::c::max_difference(&fll, "double", 10_000);
            eprintln!("{}: largest relative difference {d:e}", fll.display());
            assert!(d <= 1e-12, "{}: the C module differs from kb eval by {d:e}", fll.display());
            exported.push(fll);
        } else {
            let err = common::stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{}: {err}", fll.display());
            assert_eq!(err.trim().lines().count(), 1, "{}: {err}", fll.display());
            assert!(err.contains("cannot export to C: "), "{}: {err}", fll.display());
            refused.push((fll, err));
        }
    }
    eprintln!("exported {} of fuzzylite's examples, refused {}", exported.len(), refused.len());
    // Every example is expressible but the ones whose output holds its previous value (state a
    // stateless function has not) and those with a Function term (a formula the C module would
    // have to parse).
    for (f, err) in &refused {
        assert!(err.contains(": lock-previous") || err.contains("is a Function (a formula)"), "{}: {err}", f.display());
    }
    assert_eq!(not_read.len(), unread.len(), "read as expected: {not_read:?}");
    assert!(exported.len() >= 72, "only {} examples exported", exported.len());
}
