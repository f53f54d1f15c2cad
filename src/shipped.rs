//! The shipped knowledge bases and controller configs (the source tree's `kb/`), built into the
//! binary, so that the default controllers of `qfi report` and every `kb/…` path in the README
//! work wherever `qfi` runs.
//!
//! The lookup rule: a relative path that starts with `kb/` (or `./kb/`) and does not exist as
//! a file from the working directory is read from the built-in copy of that file. A file on
//! disk always wins, so a user's own `kb/` (or an edited copy) is what gets read when it is
//! there.

use std::path::{Component, Path};

/// `(path, contents)` of every shipped file.
pub const FILES: &[(&str, &str)] = &[
    ("kb/cartpole/kb1.json", include_str!("../kb/cartpole/kb1.json")),
    ("kb/cartpole/kb2.json", include_str!("../kb/cartpole/kb2.json")),
    ("kb/cartpole/pid-hand.json", include_str!("../kb/cartpole/pid-hand.json")),
    ("kb/cartpole/pid-s1.json", include_str!("../kb/cartpole/pid-s1.json")),
    ("kb/cartpole/pid-s1s2.json", include_str!("../kb/cartpole/pid-s1s2.json")),
    ("kb/cartpole/pid-s1s2-cvar.json", include_str!("../kb/cartpole/pid-s1s2-cvar.json")),
    ("kb/cartpole/pid-s2.json", include_str!("../kb/cartpole/pid-s2.json")),
    ("kb/cartpole/qfi.json", include_str!("../kb/cartpole/qfi.json")),
    ("kb/cartpole/qfi.provenance.json", include_str!("../kb/cartpole/qfi.provenance.json")),
    ("kb/cartpole/robust/kb1.json", include_str!("../kb/cartpole/robust/kb1.json")),
    ("kb/cartpole/robust/kb2.json", include_str!("../kb/cartpole/robust/kb2.json")),
    ("kb/cartpole/robust/pid-conditional.json", include_str!("../kb/cartpole/robust/pid-conditional.json")),
    ("kb/cartpole/robust/pid-default.json", include_str!("../kb/cartpole/robust/pid-default.json")),
    ("kb/cartpole/robust/pid.json", include_str!("../kb/cartpole/robust/pid.json")),
    ("kb/cartpole/robust/qfi.json", include_str!("../kb/cartpole/robust/qfi.json")),
    ("kb/cartpole/robust/qfi.provenance.json", include_str!("../kb/cartpole/robust/qfi.provenance.json")),
    ("kb/families/cartpole-moderate.json", include_str!("../kb/families/cartpole-moderate.json")),
    ("kb/families/cartpole-moderate-confirm.json", include_str!("../kb/families/cartpole-moderate-confirm.json")),
    ("kb/families/cartpole-moderate-design.json", include_str!("../kb/families/cartpole-moderate-design.json")),
    ("kb/families/manipulator-moderate.json", include_str!("../kb/families/manipulator-moderate.json")),
    ("kb/families/manipulator-moderate-design.json", include_str!("../kb/families/manipulator-moderate-design.json")),
    ("kb/families/cartpole-wide.json", include_str!("../kb/families/cartpole-wide.json")),
    ("kb/families/cartpole-wide-confirm.json", include_str!("../kb/families/cartpole-wide-confirm.json")),
    ("kb/families/manipulator-wide.json", include_str!("../kb/families/manipulator-wide.json")),
    ("kb/families/pendulum-wide.json", include_str!("../kb/families/pendulum-wide.json")),
    ("kb/families/wip-wide.json", include_str!("../kb/families/wip-wide.json")),
    ("kb/demo/gain-schedule.json", include_str!("../kb/demo/gain-schedule.json")),
    ("kb/demo/samples.csv", include_str!("../kb/demo/samples.csv")),
    ("kb/manipulator/arm-fc.json", include_str!("../kb/manipulator/arm-fc.json")),
    ("kb/manipulator/arm-pid.json", include_str!("../kb/manipulator/arm-pid.json")),
    ("kb/manipulator/arm-qfc-mean-gains.json", include_str!("../kb/manipulator/arm-qfc-mean-gains.json")),
    ("kb/manipulator/arm-qfi.json", include_str!("../kb/manipulator/arm-qfi.json")),
    ("kb/manipulator/robust/arm-fc.json", include_str!("../kb/manipulator/robust/arm-fc.json")),
    ("kb/manipulator/robust/arm-pid.json", include_str!("../kb/manipulator/robust/arm-pid.json")),
    ("kb/manipulator/robust/arm-qfi.json", include_str!("../kb/manipulator/robust/arm-qfi.json")),
];

/// The built-in copy of `path` under the rule above, or `None` (not a `kb/` path, not shipped,
/// or a file of that name exists on disk).
pub fn get(path: &Path) -> Option<&'static str> {
    // Anything at the path (a file, or a link, even one that leads nowhere) is what the user
    // gave: it is read, or its error reported, never silently replaced by the built-in copy.
    if std::fs::symlink_metadata(path).is_ok() {
        return None;
    }
    let parts: Vec<&str> = path
        .components()
        .filter(|c| !matches!(c, Component::CurDir))
        .map(|c| match c {
            Component::Normal(s) => s.to_str().unwrap_or("\u{0}"),
            _ => "\u{0}",
        })
        .collect();
    if parts.first() != Some(&"kb") {
        return None;
    }
    let key = parts.join("/");
    FILES.iter().find(|(p, _)| *p == key).map(|(_, text)| *text)
}
