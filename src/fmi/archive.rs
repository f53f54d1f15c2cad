//! An FMU's zip archive: written with fixed times and modes, so that the same controller gives
//! the same bytes.

use std::io::Write;

/// One file of an archive: its path inside (with `/`), its bytes, whether it is executable.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    pub path: String,
    pub bytes: Vec<u8>,
    pub executable: bool,
}

/// The archive of `entries`, in their order, deflated, every time the zip format's first
/// (1980-01-01 00:00), modes 0644 (0755 executable).
pub fn write(entries: &[Entry]) -> std::io::Result<Vec<u8>> {
    use zip::write::SimpleFileOptions;
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    for e in entries {
        let options = SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .last_modified_time(zip::DateTime::default())
            .unix_permissions(if e.executable { 0o755 } else { 0o644 });
        zip.start_file(e.path.as_str(), options).map_err(std::io::Error::other)?;
        zip.write_all(&e.bytes)?;
    }
    Ok(zip.finish().map_err(std::io::Error::other)?.into_inner())
}
