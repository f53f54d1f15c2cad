//! The files qfi reads and writes, safely in a directory others can write to.
//!
//! **Writing.** Every result file is written whole or not at all ([`AtomicFile`],
//! [`write_atomic`]): to a temporary file created exclusively beside its target (`O_CREAT |
//! O_EXCL`, so a planted file or symbolic link of that name is never opened; an unpredictable
//! name; mode 0600 until it is complete), then renamed onto the target. The rule for the target
//! ([`output_target`]), one for every command:
//!
//! - a symbolic link is followed to its final target (through a chain of links, up to 40), and
//!   that file is the one replaced; the links stay links;
//! - a target that exists and is not a regular file (a directory, a character or block device,
//!   a FIFO, a socket) is refused: qfi never replaces `/dev/null` with a file;
//! - a target that is one of the files the run read ([`read_bytes`]; by device and inode, so
//!   through links and hard links) is refused: the input would be lost;
//! - a file name longer than 255 bytes is refused before the run.
//!
//! The finished file takes the mode of the file it replaces, else `0666` less the umask.
//!
//! **Reading.** [`read_bytes`] reads at most a stated number of bytes (a device or a sparse
//! file is refused at that size, not read to exhaustion), and notes what it read — its
//! identity, for the rule above, and a digest of its bytes, for the part files of sharded runs
//! ([`read_files`]). [`only_files`] restricts later reads to files listed with their digests:
//! a merge opens only the files its parts' shards read, and checks their bytes before it
//! parses them.

use std::io::{Read, Write};
use std::os::unix::fs::{MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The longest file name most Linux file systems hold (`NAME_MAX`).
pub const MAX_NAME_BYTES: usize = 255;

/// The most symbolic links followed to an output's target (as the kernel's `ELOOP` limit).
const MAX_LINKS: usize = 40;

/// A file read during this run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReadFile {
    /// The path as it was given.
    pub path: PathBuf,
    pub dev: u64,
    pub ino: u64,
    pub bytes: u64,
    /// FNV-1a 64 of its bytes, as 16 hex digits.
    pub digest: String,
}

static READ: Mutex<Vec<ReadFile>> = Mutex::new(Vec::new());

/// Whether reads are noted and outputs checked against them ([`track_files`]).
static TRACK: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Notes every file read from now on, and refuses an output that is one of them: what a
/// command-line run wants (the binary calls it first). A library's long-lived process that
/// rewrites files it read leaves it off.
pub fn track_files() {
    TRACK.store(true, std::sync::atomic::Ordering::Relaxed);
}

fn tracking() -> bool {
    TRACK.load(std::sync::atomic::Ordering::Relaxed)
}

/// When set, the only files [`read_bytes`] may open, each with the digest its bytes must have.
static ONLY: Mutex<Option<Vec<(PathBuf, String)>>> = Mutex::new(None);

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// The files read so far in this process, in the order first read (each once).
pub fn read_files() -> Vec<ReadFile> {
    lock(&READ).clone()
}

/// From now on, [`read_bytes`] opens only the listed paths (as given), and refuses one whose
/// bytes do not have the listed digest before returning any of them. `None` lifts the rule.
pub fn only_files(files: Option<Vec<(PathBuf, String)>>) {
    *lock(&ONLY) = files;
}

/// The digest [`ReadFile::digest`] holds.
pub fn digest(bytes: &[u8]) -> String {
    let mut h = crate::hash::Fnv1a64::default();
    h.write(bytes);
    h.hex()
}

fn refused(message: String) -> std::io::Error {
    std::io::Error::new(std::io::ErrorKind::InvalidInput, message)
}

fn size_text(bytes: u64) -> String {
    if bytes >= 1 << 30 && bytes.is_multiple_of(1 << 30) {
        format!("{} GiB", bytes >> 30)
    } else if bytes >= 1 << 20 && bytes.is_multiple_of(1 << 20) {
        format!("{} MiB", bytes >> 20)
    } else {
        format!("{bytes} bytes")
    }
}

/// Reads the whole of the text file `path`, at most `cap` bytes: a larger file (or a device
/// that never ends) is refused at that size, and a NUL byte (binary data, `/dev/zero`) where
/// it is met. The file is noted ([`read_files`]) unless it is qfi's own (`note`
/// false: a checkpoint or log the same run rewrites).
pub fn read_capped(path: &Path, cap: u64, note: bool) -> std::io::Result<Vec<u8>> {
    read_checked(path, cap, note, true)
}

/// Reads the whole of the binary file `path` (an FMU), at most `cap` bytes, noted as
/// [`read_bytes`] notes a text file.
pub fn read_binary(path: &Path, cap: u64) -> std::io::Result<Vec<u8>> {
    read_checked(path, cap, true, false)
}

/// [`read_capped`]; a NUL byte refused when `text`.
fn read_checked(path: &Path, cap: u64, note: bool, text: bool) -> std::io::Result<Vec<u8>> {
    let expected = match lock(&ONLY).as_ref().map(|list| list.iter().find(|(p, _)| p == path)) {
        None => None,
        Some(Some((_, d))) => Some(d.clone()),
        Some(None) => {
            return Err(refused(
                "not a file the shards read (a part can name only the files its shards fingerprinted)".into(),
            ));
        }
    };
    let file = std::fs::File::open(path)?;
    let meta = file.metadata()?;
    let too_big = || refused(format!("larger than the {} qfi reads from such a file", size_text(cap)));
    if meta.is_file() && meta.len() > cap {
        return Err(too_big());
    }
    // In chunks, so that a device of zeros is refused at its first byte and one that never
    // ends at the cap: qfi's files are text, and text holds no NUL.
    let mut bytes = Vec::new();
    let mut chunk = vec![0u8; 1 << 16];
    let mut file = file;
    loop {
        let n = match file.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        if let Some(i) = chunk[..n].iter().position(|&b| b == 0).filter(|_| text) {
            return Err(refused(format!("a NUL byte at byte {}: not a text file", bytes.len() + i + 1)));
        }
        if (bytes.len() + n) as u64 > cap {
            return Err(too_big());
        }
        bytes.extend_from_slice(&chunk[..n]);
    }
    let d = digest(&bytes);
    if let Some(e) = expected
        && e != d
    {
        return Err(refused("changed since the shards ran (its digest differs); rerun them".into()));
    }
    if note && tracking() {
        let mut read = lock(&READ);
        if !read.iter().any(|r| r.dev == meta.dev() && r.ino == meta.ino() && r.path == path) {
            read.push(ReadFile {
                path: path.to_path_buf(),
                dev: meta.dev(),
                ino: meta.ino(),
                bytes: bytes.len() as u64,
                digest: d,
            });
        }
    }
    Ok(bytes)
}

/// [`read_capped`], noted: what every reader of a user's file calls.
pub fn read_bytes(path: &Path, cap: u64) -> std::io::Result<Vec<u8>> {
    read_capped(path, cap, true)
}

/// The file a write to `path` replaces: `path`, or the final target of the chain of symbolic
/// links it starts (relative links read from their own directory).
pub fn final_target(path: &Path) -> std::io::Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let link = std::fs::read_link(&p)?;
                p = if link.is_absolute() { link } else { p.parent().unwrap_or(Path::new("")).join(link) };
            }
            _ => return Ok(p),
        }
    }
    Err(refused(format!("more than {MAX_LINKS} symbolic links to follow")))
}

fn kind_of(t: std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if t.is_dir() {
        "a directory"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

/// Where a write to `path` goes ([`final_target`]), after the rule of the module: refused (an
/// `InvalidInput` error saying why) when that target is not a regular file, is a file this run
/// read, or has a name longer than [`MAX_NAME_BYTES`].
pub fn output_target(path: &Path) -> std::io::Result<PathBuf> {
    let target = final_target(path)?;
    let name = target.file_name().ok_or_else(|| refused("names no file".into()))?;
    if name.len() > MAX_NAME_BYTES {
        return Err(refused(format!(
            "a file name of {} bytes (the file system holds at most {MAX_NAME_BYTES})",
            name.len()
        )));
    }
    if let Ok(m) = std::fs::metadata(&target) {
        if !m.is_file() {
            let via =
                if target != path { format!(" ({} via symbolic links)", target.display()) } else { String::new() };
            return Err(refused(format!(
                "is {}{via}, not a regular file; qfi writes only regular files",
                kind_of(m.file_type())
            )));
        }
        if let Some(r) = lock(&READ).iter().filter(|_| tracking()).find(|r| r.dev == m.dev() && r.ino == m.ino()) {
            return Err(refused(format!("is an input of this run ({}); write to another file", r.path.display())));
        }
    }
    Ok(target)
}

/// The directory a file of `path` lives in.
fn dir_of(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// 64 unpredictable bits (the OS's random source, through rand's thread generator).
fn unpredictable() -> u64 {
    use rand::RngExt;
    rand::rng().random()
}

/// The start of every temporary name for `name`: at most ~100 bytes of it, so that the
/// temporary's name is never longer than the target's file system allows.
fn temp_prefix(name: &str) -> String {
    let mut end = name.len().min(100);
    while !name.is_char_boundary(end) {
        end -= 1;
    }
    format!(".{}.qfi-", &name[..end])
}

/// Creates, exclusively, a new empty file in `dir` named `PREFIXPID-RANDOM.tmp` with mode
/// 0600, trying other random names if one exists.
fn create_temporary(dir: &Path, prefix: &str) -> std::io::Result<(std::fs::File, PathBuf)> {
    let mut last = None;
    for _ in 0..16 {
        let tmp = dir.join(format!("{prefix}{}-{:016x}.tmp", std::process::id(), unpredictable()));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o600)
            .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC)
            .open(&tmp)
        {
            Ok(f) => return Ok((f, tmp)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last.unwrap_or_else(|| std::io::Error::other("no temporary name")))
}

/// Checks that a file can be made in `dir` without touching anything there: creates an
/// exclusive temporary of a random name and removes it.
pub fn probe_dir(dir: &Path) -> std::io::Result<()> {
    let (f, tmp) = create_temporary(dir, ".qfi-probe-")?;
    drop(f);
    std::fs::remove_file(tmp)
}

/// The process's file-creation mask (Linux: `/proc/self/status`; else read and put back).
fn umask() -> u32 {
    if let Ok(s) = std::fs::read_to_string("/proc/self/status")
        && let Some(m) = s.lines().find_map(|l| l.strip_prefix("Umask:"))
        && let Ok(m) = u32::from_str_radix(m.trim(), 8)
    {
        return m;
    }
    // SAFETY: umask has no memory effects; it is set back at once.
    unsafe {
        let m = libc::umask(0o022);
        libc::umask(m);
        m as u32
    }
}

/// Writes `contents` to `path` whole or not at all ([`AtomicFile`]).
pub fn write_atomic(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(contents)?;
    f.commit()
}

/// A file written in a stream and seen whole or not at all (the module's rule): the bytes go
/// to an exclusive temporary beside the target, which [`commit`](Self::commit) syncs and
/// renames onto it. Dropped without a commit (an error, an unwinding panic), the temporary is
/// removed; one a killed writer left is removed by the next commit beside it.
pub struct AtomicFile {
    out: Option<std::io::BufWriter<std::fs::File>>,
    tmp: PathBuf,
    path: PathBuf,
    prefix: String,
}

impl AtomicFile {
    pub fn create(path: &Path) -> std::io::Result<AtomicFile> {
        let path = output_target(path)?;
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let prefix = temp_prefix(&name);
        let (file, tmp) = create_temporary(dir_of(&path), &prefix)?;
        Ok(AtomicFile { out: Some(std::io::BufWriter::new(file)), tmp, path, prefix })
    }

    /// Flushes, syncs and renames the temporary onto the target (checked again against the
    /// rule: the target may have changed while the run wrote).
    pub fn commit(mut self) -> std::io::Result<()> {
        let Some(out) = self.out.take() else { return Ok(()) };
        let result = out.into_inner().map_err(|e| e.into_error()).and_then(|f| {
            output_target(&self.path)?;
            let mode = match std::fs::metadata(&self.path) {
                Ok(m) => m.permissions().mode() & 0o7777,
                Err(_) => 0o666 & !umask(),
            };
            f.set_permissions(std::fs::Permissions::from_mode(mode))?;
            f.sync_all()?;
            std::fs::rename(&self.tmp, &self.path)
        });
        if result.is_err() {
            let _ = std::fs::remove_file(&self.tmp);
        } else {
            remove_stale_temporaries(dir_of(&self.path), &self.prefix);
        }
        result
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.out.as_mut().map_or(Ok(0), |o| o.write(buf))
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.out.as_mut().map_or(Ok(()), |o| o.flush())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.out.take().is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Removes regular files `PREFIXPID-RANDOM.tmp` in `dir` whose process is gone (Linux: no
/// `/proc/PID`).
fn remove_stale_temporaries(dir: &Path, prefix: &str) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let file = e.file_name();
        let Some(rest) = file.to_str().and_then(|f| f.strip_prefix(prefix)).and_then(|r| r.strip_suffix(".tmp")) else {
            continue;
        };
        let Some((pid, random)) = rest.split_once('-') else { continue };
        let ours = !pid.is_empty()
            && pid.bytes().all(|b| b.is_ascii_digit())
            && random.len() == 16
            && random.bytes().all(|b| b.is_ascii_hexdigit());
        let regular = std::fs::symlink_metadata(e.path()).is_ok_and(|m| m.is_file());
        if ours && regular && !Path::new("/proc").join(pid).exists() {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("qfi-fsio-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_write_goes_through_a_chain_of_links_to_the_final_file() {
        let d = scratch("chain");
        std::fs::write(d.join("file"), "old").unwrap();
        std::os::unix::fs::symlink("l2", d.join("l1")).unwrap();
        std::os::unix::fs::symlink("file", d.join("l2")).unwrap();
        write_atomic(&d.join("l1"), b"new").unwrap();
        assert_eq!(std::fs::read_to_string(d.join("file")).unwrap(), "new");
        assert!(std::fs::symlink_metadata(d.join("l1")).unwrap().file_type().is_symlink());
        assert!(std::fs::symlink_metadata(d.join("l2")).unwrap().file_type().is_symlink());
        // Only the three names remain: no temporary is left.
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 3);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn special_files_and_loops_are_refused() {
        let d = scratch("special");
        // Checked, not written: a broken rule must not replace the machine's /dev/null.
        let e = output_target(Path::new("/dev/null")).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput);
        assert!(e.to_string().contains("character device"), "{e}");
        std::os::unix::fs::symlink("b", d.join("a")).unwrap();
        std::os::unix::fs::symlink("a", d.join("b")).unwrap();
        assert!(write_atomic(&d.join("a"), b"x").unwrap_err().to_string().contains("symbolic links"));
        let long = "x".repeat(256);
        assert!(output_target(&d.join(long)).unwrap_err().to_string().contains("256 bytes"));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_reader_stops_at_its_cap() {
        let d = scratch("read");
        let zeros = read_capped(Path::new("/dev/zero"), 1 << 20, false).unwrap_err().to_string();
        assert!(zeros.contains("NUL byte at byte 1"), "{zeros}");
        let urandom = read_capped(Path::new("/dev/urandom"), 1 << 20, false);
        assert!(urandom.is_err());
        let f = d.join("in.txt");
        std::fs::write(&f, "input").unwrap();
        assert_eq!(read_bytes(&f, 5).unwrap(), b"input");
        assert!(read_bytes(&f, 4).unwrap_err().to_string().contains("4 bytes"));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn the_finished_file_keeps_the_mode_of_the_one_it_replaces() {
        let d = scratch("mode");
        let f = d.join("out");
        std::fs::write(&f, "old").unwrap();
        std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o640)).unwrap();
        write_atomic(&f, b"new").unwrap();
        assert_eq!(std::fs::metadata(&f).unwrap().permissions().mode() & 0o777, 0o640);
        write_atomic(&d.join("fresh"), b"new").unwrap();
        let mode = std::fs::metadata(d.join("fresh")).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o666 & !umask());
        let _ = std::fs::remove_dir_all(&d);
    }
}

/// A directory only this process can use, under the system's temporary directory: created
/// exclusively (never one that exists, a link included) with mode 0700, named
/// `qfi-WHAT-PID-N`, and removed with everything in it when dropped. Where qfi builds code and
/// unpacks archives: nothing another user planted is read, nothing written is seen.
#[derive(Debug)]
pub struct PrivateDir {
    path: PathBuf,
}

impl PrivateDir {
    pub fn new(what: &str) -> std::io::Result<PrivateDir> {
        use std::os::unix::fs::DirBuilderExt;
        use std::sync::atomic::{AtomicUsize, Ordering};
        static COUNT: AtomicUsize = AtomicUsize::new(0);
        let base = std::env::temp_dir();
        let mut last = None;
        for _ in 0..100 {
            let n = COUNT.fetch_add(1, Ordering::Relaxed);
            let dir = base.join(format!("qfi-{what}-{}-{n}", std::process::id()));
            match std::fs::DirBuilder::new().mode(0o700).create(&dir) {
                Ok(()) => return Ok(PrivateDir { path: dir }),
                Err(e) => last = Some(e),
            }
        }
        Err(last.unwrap_or_else(|| std::io::Error::other("no directory name")))
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for PrivateDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.path);
    }
}
