//! An FMU built from a source directory: `modelDescription.xml`, `sources/*.c` (and their
//! headers), and optionally `resources/` and `documentation/` — the layout of an FMU without
//! its binaries. The C is compiled by the host's compiler with qfi's `qfi_fmi2.h` beside it
//! (shipped in `sources/` too) into `binaries/linux64/ID.so` for every model identifier the
//! description names, and everything is zipped in a fixed order with fixed times.

use std::path::{Path, PathBuf};

use super::archive::Entry;
use super::description::ModelDescription;
use super::export::{BuildError, compile};

/// The most files and bytes a source directory may hold.
const MAX_FILES: usize = 10_000;
const MAX_BYTES: u64 = 256 << 20;

/// The files under `dir` (relative paths with `/`, sorted), symbolic links refused.
fn files(root: &Path, dir: &Path, out: &mut Vec<(String, PathBuf)>, bytes: &mut u64) -> Result<(), String> {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{}: {e}", dir.display()))?;
    entries.sort_by_key(|e| e.file_name());
    for e in entries {
        let path = e.path();
        let meta = std::fs::symlink_metadata(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        if meta.file_type().is_symlink() {
            return Err(format!("{}: a symbolic link (an FMU's files are the directory's own)", path.display()));
        }
        if meta.is_dir() {
            files(root, &path, out, bytes)?;
        } else if meta.is_file() {
            *bytes += meta.len();
            if out.len() >= MAX_FILES || *bytes > MAX_BYTES {
                return Err(format!("{}: more than {MAX_FILES} files or {MAX_BYTES} bytes", root.display()));
            }
            let rel = path.strip_prefix(root).map_err(|e| e.to_string())?;
            let name = rel.to_str().ok_or_else(|| format!("{}: a name that is not UTF-8", path.display()))?;
            out.push((name.replace(std::path::MAIN_SEPARATOR, "/"), path));
        }
    }
    Ok(())
}

/// Why a source directory does not build.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SourceError {
    /// A problem of the directory's (bad input).
    #[error("{0}")]
    Input(String),
    #[error(transparent)]
    Build(#[from] BuildError),
}

/// The FMU of the source directory `dir`, and its model description.
pub fn build_dir(dir: &Path) -> Result<(Vec<u8>, ModelDescription), SourceError> {
    let input = |m: String| SourceError::Input(m);
    let md_path = dir.join("modelDescription.xml");
    let md_text = crate::fuzzy::format::read_text(&md_path).map_err(|e| input(e.to_string()))?;
    let md = ModelDescription::parse(&md_text).map_err(|e| input(format!("{}: {e}", dir.display())))?;
    let mut ids: Vec<String> =
        md.model_exchange.iter().chain(&md.co_simulation).map(|i| i.model_identifier.clone()).collect();
    ids.dedup();
    let sources_dir = dir.join("sources");
    let (mut listed, mut bytes) = (Vec::new(), 0);
    files(&sources_dir, &sources_dir, &mut listed, &mut bytes).map_err(input)?;
    let c_files: Vec<String> = listed.iter().map(|(n, _)| n.clone()).filter(|n| n.ends_with(".c")).collect();
    if c_files.is_empty() {
        return Err(input(format!("{}: no C file to build", sources_dir.display())));
    }
    if !super::host_is_linux64() {
        return Err(BuildError::Platform.into());
    }
    let build =
        crate::fsio::PrivateDir::new("fmu").map_err(|e| BuildError::Io(format!("no private directory: {e}")))?;
    let mut sources = Vec::new();
    for (name, path) in &listed {
        let text = std::fs::read(path).map_err(|e| input(format!("{}: {e}", path.display())))?;
        sources.push((name.clone(), text));
    }
    if !listed.iter().any(|(n, _)| n == "qfi_fmi2.h") {
        sources.push(("qfi_fmi2.h".into(), super::FMI2_HEADER.as_bytes().to_vec()));
    }
    for (name, text) in &sources {
        let target = build.path().join(name);
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent).map_err(|e| BuildError::Io(e.to_string()))?;
        }
        std::fs::write(&target, text).map_err(|e| BuildError::Io(e.to_string()))?;
    }
    let mut entries =
        vec![Entry { path: "modelDescription.xml".into(), bytes: md_text.into_bytes(), executable: false }];
    for id in &ids {
        let binary = compile(build.path(), id, &c_files)?;
        entries.push(Entry { path: format!("binaries/{}/{id}.so", super::PLATFORM), bytes: binary, executable: true });
    }
    sources.sort_by(|a, b| a.0.cmp(&b.0));
    for (name, text) in sources {
        entries.push(Entry { path: format!("sources/{name}"), bytes: text, executable: false });
    }
    for extra in ["resources", "documentation"] {
        let d = dir.join(extra);
        if d.is_dir() {
            let mut listed = Vec::new();
            files(&d, &d, &mut listed, &mut bytes).map_err(input)?;
            for (name, path) in listed {
                let b = std::fs::read(&path).map_err(|e| input(format!("{}: {e}", path.display())))?;
                entries.push(Entry { path: format!("{extra}/{name}"), bytes: b, executable: false });
            }
        }
    }
    let fmu = super::archive::write(&entries).map_err(|e| BuildError::Io(e.to_string()))?;
    Ok((fmu, md))
}
