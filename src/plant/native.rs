//! A compiled model as machine code: the per-call programs of a [`Program`] written as C
//! ([`Program::c_source`]), compiled by the host's C compiler (`$CC`, else `cc`) into a shared
//! library in a private temporary directory and loaded. The C evaluates what the interpreter
//! does, operation for operation, with FP contraction off and every function called through
//! the C wrappers of the same Rust code, so a run gives the same bits either way (a test
//! compares them); it only leaves the dispatch of each operation to the processor.
//!
//! Without a C compiler, or with `QFI_NATIVE=0`, there is no native form and the interpreter
//! runs ([`super::file::PlantModel::native`] says which).

use std::ffi::{CStr, CString, c_void};
use std::path::Path;

use super::expr::{ONE, TWO};
use super::tape::Program;

/// A per-call program's C signature: `(t, x, u, out, r, f1, f2, sc)`.
type CProgram = unsafe extern "C" fn(
    f64,
    *const f64,
    *const f64,
    *mut f64,
    *const f64,
    *const extern "C" fn(f64) -> f64,
    *const extern "C" fn(f64, f64) -> f64,
    SinCos,
);

/// The longest per-call program compiled to native code: a C compiler's time grows faster
/// than a function's length; the interpreter takes longer ones.
pub const MAX_NATIVE: usize = 20_000;

/// A program's array lengths: of `x` and `u` it reads and of `out` it writes.
pub type Shape = (usize, usize, usize);

/// The varying inputs as the C reads them: each node and its C expression (`t`, `x[i]`, `u[i]`).
pub type Inputs = Vec<(u32, String)>;

/// The sine-cosine the C calls.
type SinCos = extern "C" fn(f64, *mut f64, *mut f64);

extern "C" fn sin_cos(x: f64, s: *mut f64, c: *mut f64) {
    let (a, b) = super::trig::sin_cos(x);
    // SAFETY: the generated C passes the addresses of two of its locals.
    unsafe {
        *s = a;
        *c = b;
    }
}

/// The functions' C wrappers, in the order of [`ONE`] and [`TWO`] (the indices the C uses).
struct Tables {
    one: Vec<extern "C" fn(f64) -> f64>,
    two: Vec<extern "C" fn(f64, f64) -> f64>,
}

fn tables() -> &'static Tables {
    static T: std::sync::OnceLock<Tables> = std::sync::OnceLock::new();
    T.get_or_init(|| Tables { one: ONE.iter().map(|f| f.c).collect(), two: TWO.iter().map(|f| f.c).collect() })
}

/// A loaded native form: the library's handle and its programs.
pub struct Native {
    handle: *mut c_void,
    programs: Vec<CProgram>,
    /// Per program: the longest `x` and `u` it reads and the number of roots it writes.
    shapes: Vec<Shape>,
    len: usize,
}

// SAFETY: the library is loaded once and unloaded on drop only; its functions are pure over
// the register file each caller passes (no state of their own), so any thread may call them.
unsafe impl Send for Native {}
// SAFETY: as above.
unsafe impl Sync for Native {}

impl std::fmt::Debug for Native {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Native({} programs)", self.programs.len())
    }
}

impl Drop for Native {
    fn drop(&mut self) {
        // SAFETY: the handle came from `dlopen` and no function of it is called after this.
        unsafe { libc::dlclose(self.handle) };
    }
}

impl Native {
    /// Compiles and loads `program`'s per-call programs `which` (see [`Program::c_source`]
    /// for `inputs`: each varying input node as `t`, `x[i]` or `u[i]`); `shapes` gives per
    /// program the lengths of `x` and `u` it reads and of `out` it writes, which
    /// [`Native::run`] checks. Why not, when it cannot.
    pub fn build(
        program: &Program,
        which: &[usize],
        inputs: &[(u32, String)],
        shapes: &[Shape],
    ) -> Result<Native, String> {
        if std::env::var_os("QFI_NATIVE").is_some_and(|v| v == "0") {
            return Err("QFI_NATIVE=0".into());
        }
        let longest = which.iter().map(|&k| program.len(k)).max().unwrap_or(0);
        if longest > MAX_NATIVE {
            return Err(format!("{longest} operations a call, over the {MAX_NATIVE} compiled to native code"));
        }
        let dir = crate::fsio::PrivateDir::new("plant").map_err(|e| format!("no private directory: {e}"))?;
        Native::build_in(dir.path(), &program.c_source(which, inputs), which, program.registers_len()).map(|mut n| {
            n.shapes = shapes.to_vec();
            n
        })
    }

    fn build_in(dir: &Path, c: &str, which: &[usize], len: usize) -> Result<Native, String> {
        use std::io::Write;
        let (source, library) = (dir.join("model.c"), dir.join("model.so"));
        let mut f = std::fs::File::create_new(&source).map_err(|e| e.to_string())?;
        f.write_all(c.as_bytes()).map_err(|e| e.to_string())?;
        drop(f);
        let cc = crate::codegen::c_compiler();
        let out = std::process::Command::new(&cc)
            .args(["-std=c99", "-O2", "-ffp-contract=off", "-fPIC", "-shared", "-o"])
            .arg(&library)
            .arg(&source)
            .stdin(std::process::Stdio::null())
            .output()
            .map_err(|e| format!("{cc}: {e}"))?;
        if !out.status.success() {
            let why = String::from_utf8_lossy(&out.stderr);
            return Err(format!("{cc} failed: {}", why.lines().next().unwrap_or("")));
        }
        let path = CString::new(library.as_os_str().as_encoded_bytes()).map_err(|e| e.to_string())?;
        // SAFETY: a library this function just compiled from C it generated, in a directory
        // only this process can write; its code has no initialisers.
        let handle = unsafe { libc::dlopen(path.as_ptr(), libc::RTLD_NOW | libc::RTLD_LOCAL) };
        if handle.is_null() {
            return Err(format!("cannot load the compiled model: {}", dl_error()));
        }
        let mut native = Native { handle, programs: Vec::new(), shapes: Vec::new(), len };
        for &k in which {
            let name = CString::new(format!("qfi_p{k}")).map_err(|e| e.to_string())?;
            // SAFETY: `handle` is a loaded library.
            let symbol = unsafe { libc::dlsym(handle, name.as_ptr()) };
            if symbol.is_null() {
                return Err(format!("the compiled model has no qfi_p{k}: {}", dl_error()));
            }
            // SAFETY: the symbol is the C function `void qfi_pK(double *, const qfi_f1 *, const
            // qfi_f2 *, qfi_sc)` the generated source defines, whose signature `CProgram` is.
            native.programs.push(unsafe { std::mem::transmute::<*mut c_void, CProgram>(symbol) });
        }
        Ok(native)
    }

    /// Runs the `k`-th program built at time `t`, state `x` and inputs `u`, its roots into
    /// `out`, the prepared register file `r` (of the program's length) read.
    #[inline]
    pub fn run(&self, k: usize, t: f64, x: &[f64], u: &[f64], out: &mut [f64], r: &[f64]) {
        let (nx, nu, nout) = self.shapes[k];
        assert!(
            r.len() == self.len && x.len() >= nx && u.len() >= nu && out.len() >= nout,
            "arrays of another program"
        );
        let f = tables();
        // SAFETY: the C reads registers the program names, all below its length, which `r`
        // has; `x[i]` and `u[i]` below the lengths checked; it writes `out[0..nout]`; it calls
        // the tables' entries by the indices the interpreter uses.
        unsafe {
            (self.programs[k])(
                t,
                x.as_ptr(),
                u.as_ptr(),
                out.as_mut_ptr(),
                r.as_ptr(),
                f.one.as_ptr(),
                f.two.as_ptr(),
                sin_cos,
            )
        }
    }
}

/// `dlerror`'s message.
fn dl_error() -> String {
    // SAFETY: `dlerror` returns null or a C string valid until the next dl call on this thread.
    let e = unsafe { libc::dlerror() };
    if e.is_null() {
        return "unknown error".into();
    }
    // SAFETY: non-null, as above.
    unsafe { CStr::from_ptr(e) }.to_string_lossy().into_owned()
}
