//! FMUs in: an FMI 2.0 FMU opened ([`Fmu::open`]: its archive read within bounds, its model
//! description checked, the linux64 library of the chosen interface unpacked into a private
//! directory and loaded, every function the interface needs looked up) and instantiated
//! ([`Instance`]: the standard's calls, each status checked, an error carrying what the FMU
//! logged).
//!
//! The loader is qfi's own over `dlopen` and the standard's C types (declared here from the
//! specification). An FMU runs in qfi's process, as in every importer: an error status ends
//! the run that met it with the FMU's message, but a library that crashes takes the process
//! with it ([`super::guard`] makes that one line and exit code 2).
//!
//! The FMU's logger is called with a format string and arguments; qfi's takes the format
//! alone (Rust cannot read C's variable arguments), so a message with `%` conversions is
//! reported with them unexpanded — as FMPy, which does the same, reports it.

use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::io::Read;
use std::path::Path;
use std::sync::{Arc, Mutex};

use super::PLATFORM;
use super::description::{Interface, ModelDescription};

/// The largest FMU file read (bytes).
pub const MAX_FMU_BYTES: u64 = 1 << 30;
/// The largest `modelDescription.xml` read (bytes, uncompressed).
pub const MAX_DESCRIPTION_BYTES: u64 = 64 << 20;
/// The most entries of an archive, and bytes unpacked from it (the library and `resources/`).
pub const MAX_ENTRIES: usize = 100_000;
pub const MAX_UNPACKED_BYTES: u64 = 2 << 30;

/// Which of an FMU's interfaces to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    ModelExchange,
    CoSimulation,
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::ModelExchange => "Model Exchange",
            Kind::CoSimulation => "Co-Simulation",
        }
    }
}

/// Why an FMU cannot be opened or run: one line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct FmuError(pub String);

type Component = *mut c_void;
type Status = c_int;
const OK: Status = 0;
const WARNING: Status = 1;
const DISCARD: Status = 2;
const ERROR: Status = 3;
const FATAL: Status = 4;
const PENDING: Status = 5;

/// The logger qfi passes, taken as a function of the five fixed arguments (see the module).
type Logger = unsafe extern "C" fn(*mut c_void, *const c_char, Status, *const c_char, *const c_char);

#[repr(C)]
struct CallbackFunctions {
    logger: Logger,
    allocate_memory: unsafe extern "C" fn(usize, usize) -> *mut c_void,
    free_memory: unsafe extern "C" fn(*mut c_void),
    step_finished: Option<unsafe extern "C" fn(*mut c_void, Status)>,
    component_environment: *mut c_void,
}

#[repr(C)]
#[derive(Default)]
struct EventInfo {
    new_discrete_states_needed: c_int,
    terminate_simulation: c_int,
    nominals_of_continuous_states_changed: c_int,
    values_of_continuous_states_changed: c_int,
    next_event_time_defined: c_int,
    next_event_time: f64,
}

/// The functions of the interface run.
struct Api {
    instantiate: unsafe extern "C" fn(
        *const c_char,
        c_int,
        *const c_char,
        *const c_char,
        *const CallbackFunctions,
        c_int,
        c_int,
    ) -> Component,
    free_instance: unsafe extern "C" fn(Component),
    setup_experiment: unsafe extern "C" fn(Component, c_int, f64, f64, c_int, f64) -> Status,
    enter_initialization_mode: unsafe extern "C" fn(Component) -> Status,
    exit_initialization_mode: unsafe extern "C" fn(Component) -> Status,
    terminate: unsafe extern "C" fn(Component) -> Status,
    get_real: unsafe extern "C" fn(Component, *const u32, usize, *mut f64) -> Status,
    set_real: unsafe extern "C" fn(Component, *const u32, usize, *const f64) -> Status,
    me: Option<MeApi>,
    cs: Option<CsApi>,
}

struct MeApi {
    enter_event_mode: unsafe extern "C" fn(Component) -> Status,
    new_discrete_states: unsafe extern "C" fn(Component, *mut EventInfo) -> Status,
    enter_continuous_time_mode: unsafe extern "C" fn(Component) -> Status,
    completed_integrator_step: unsafe extern "C" fn(Component, c_int, *mut c_int, *mut c_int) -> Status,
    set_time: unsafe extern "C" fn(Component, f64) -> Status,
    set_continuous_states: unsafe extern "C" fn(Component, *const f64, usize) -> Status,
    get_derivatives: unsafe extern "C" fn(Component, *mut f64, usize) -> Status,
    get_continuous_states: unsafe extern "C" fn(Component, *mut f64, usize) -> Status,
}

struct CsApi {
    do_step: unsafe extern "C" fn(Component, f64, f64, c_int) -> Status,
}

/// A loaded library: the handle, closed when the last user is gone.
struct Library {
    handle: *mut c_void,
    /// The private directory it was unpacked into (with `resources/`), removed after it.
    _dir: crate::fsio::PrivateDir,
}

// SAFETY: the handle is only passed to dlsym (at load) and dlclose (on drop, once).
unsafe impl Send for Library {}
// SAFETY: as above.
unsafe impl Sync for Library {}

impl Drop for Library {
    fn drop(&mut self) {
        // SAFETY: a handle from dlopen; every instance (which holds an Arc of the FMU) is gone.
        unsafe { libc::dlclose(self.handle) };
    }
}

/// An FMU, open: its model description and the library of one interface, loaded.
pub struct Fmu {
    pub description: ModelDescription,
    pub kind: Kind,
    /// The file it was read from, as given.
    pub file: String,
    /// The `resources/` directory's URI (`file:///…/resources`), for `fmi2Instantiate`.
    resources: CString,
    /// What a file `resources/qfi-plant.json` holds, if the FMU has one.
    pub qfi_plant: Option<String>,
    api: Api,
    /// The library (dropped after `api`, whose functions point into it).
    _library: Library,
    /// Whether an instance is alive, for an FMU that can be instantiated once per process
    /// only: a second waits for the first to go.
    once: (Mutex<bool>, std::sync::Condvar),
    /// A digest of the FMU's bytes.
    pub digest: String,
}

impl std::fmt::Debug for Fmu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Fmu")
            .field("file", &self.file)
            .field("model", &self.description.model_name)
            .field("guid", &self.description.guid)
            .field("kind", &self.kind)
            .field("digest", &self.digest)
            .finish()
    }
}

// SAFETY: the library's functions are called on an instance by one thread at a time (an
// `Instance` is not `Sync`); FMI 2.0 lets instances run in threads of their own unless
// `canBeInstantiatedOnlyOncePerProcess`, which `once` serialises.
unsafe impl Send for Fmu {}
// SAFETY: as above.
unsafe impl Sync for Fmu {}

/// An FMU's archive, in memory.
type Archive = zip::ZipArchive<std::io::Cursor<Vec<u8>>>;

/// The archive of the FMU at `path`, read, and the digest of its bytes.
fn archive(path: &Path) -> Result<(Archive, String), FmuError> {
    let file = path.display().to_string();
    let bytes = crate::fsio::read_binary(path, MAX_FMU_BYTES).map_err(|e| FmuError(format!("{file}: {e}")))?;
    let digest = crate::fsio::digest(&bytes);
    let zip = zip::ZipArchive::new(std::io::Cursor::new(bytes))
        .map_err(|e| FmuError(format!("{file}: not an FMU (an FMU is a zip archive): {e}")))?;
    if zip.len() > MAX_ENTRIES {
        return Err(FmuError(format!("{file}: {} entries, over the {MAX_ENTRIES} qfi reads", zip.len())));
    }
    Ok((zip, digest))
}

/// An entry's bytes, at most `cap`.
fn entry(zip: &mut Archive, name: &str, cap: u64) -> Result<Option<Vec<u8>>, String> {
    let e = match zip.by_name(name) {
        Ok(e) => e,
        Err(zip::result::ZipError::FileNotFound) => return Ok(None),
        Err(e) => return Err(format!("{name}: {e}")),
    };
    let mut bytes = Vec::new();
    e.take(cap + 1).read_to_end(&mut bytes).map_err(|e| format!("{name}: {e}"))?;
    if bytes.len() as u64 > cap {
        return Err(format!("{name}: larger than the {cap} bytes qfi reads"));
    }
    Ok(Some(bytes))
}

/// Reads the model description of the FMU at `path` (nothing loaded).
pub fn read_description(path: &Path) -> Result<ModelDescription, FmuError> {
    let file = path.display().to_string();
    let (mut zip, _) = archive(path)?;
    description_of(&mut zip, &file)
}

fn description_of(
    zip: &mut zip::ZipArchive<std::io::Cursor<Vec<u8>>>,
    file: &str,
) -> Result<ModelDescription, FmuError> {
    let bytes = entry(zip, "modelDescription.xml", MAX_DESCRIPTION_BYTES)
        .map_err(|e| FmuError(format!("{file}: {e}")))?
        .ok_or_else(|| FmuError(format!("{file}: no modelDescription.xml (not an FMU)")))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        FmuError(format!("{file}: modelDescription.xml is not UTF-8 text (byte {})", e.utf8_error().valid_up_to() + 1))
    })?;
    ModelDescription::parse(&text).map_err(|e| FmuError(format!("{file}: {e}")))
}

impl Fmu {
    /// Opens the FMU at `path` for `kind` (`None`: Model Exchange when it offers it, else
    /// Co-Simulation).
    pub fn open(path: &Path, kind: Option<Kind>) -> Result<Arc<Fmu>, FmuError> {
        let file = path.display().to_string();
        let fail = |m: String| FmuError(format!("{file}: {m}"));
        let (mut zip, digest) = archive(path)?;
        let md = description_of(&mut zip, &file)?;
        let kind = match kind {
            Some(k) => k,
            None if md.model_exchange.is_some() => Kind::ModelExchange,
            None => Kind::CoSimulation,
        };
        let interface: &Interface = match kind {
            Kind::ModelExchange => md.model_exchange.as_ref(),
            Kind::CoSimulation => md.co_simulation.as_ref(),
        }
        .ok_or_else(|| fail(format!("the FMU offers no {} interface", kind.name())))?;
        if interface.needs_execution_tool {
            return Err(fail("the FMU needs its execution tool (needsExecutionTool=true), which qfi is not".into()));
        }
        if !super::host_is_linux64() {
            return Err(fail(format!("qfi runs {PLATFORM} binaries, and this host is not x86-64 Linux")));
        }
        let binary = format!("binaries/{PLATFORM}/{}.so", interface.model_identifier);
        let dir = crate::fsio::PrivateDir::new("fmu").map_err(|e| fail(format!("no private directory: {e}")))?;
        let library = dir.path().join(format!("{}.so", interface.model_identifier));
        let bytes = entry(&mut zip, &binary, MAX_UNPACKED_BYTES)
            .map_err(fail)?
            .ok_or_else(|| fail(format!("no {binary}: the FMU has no binary for {PLATFORM}")))?;
        let mut unpacked = bytes.len() as u64;
        write_new(&library, &bytes).map_err(|e| fail(format!("cannot unpack {binary}: {e}")))?;
        // resources/, every file inside the archive's own tree.
        let resources = dir.path().join("resources");
        std::fs::create_dir(&resources).map_err(|e| fail(format!("cannot unpack resources/: {e}")))?;
        let mut qfi_plant = None;
        for i in 0..zip.len() {
            let mut e = zip.by_index(i).map_err(|e| fail(format!("entry {}: {e}", i + 1)))?;
            let Some(name) = e.enclosed_name() else { continue };
            let Ok(inner) = name.strip_prefix("resources") else { continue };
            if inner.as_os_str().is_empty() {
                continue;
            }
            let target = resources.join(inner);
            if e.is_dir() {
                std::fs::create_dir_all(&target).map_err(|e| fail(format!("cannot unpack resources/: {e}")))?;
                continue;
            }
            let left = MAX_UNPACKED_BYTES.saturating_sub(unpacked);
            let mut bytes = Vec::new();
            (&mut e).take(left + 1).read_to_end(&mut bytes).map_err(|e| fail(format!("resources/: {e}")))?;
            unpacked += bytes.len() as u64;
            if unpacked > MAX_UNPACKED_BYTES {
                return Err(fail(format!("more than {MAX_UNPACKED_BYTES} bytes to unpack")));
            }
            if let Some(parent) = target.parent() {
                std::fs::create_dir_all(parent).map_err(|e| fail(format!("cannot unpack resources/: {e}")))?;
            }
            if inner == Path::new("qfi-plant.json") {
                qfi_plant = Some(String::from_utf8_lossy(&bytes).into_owned());
            }
            write_new(&target, &bytes).map_err(|e| fail(format!("cannot unpack {}: {e}", name.display())))?;
        }
        let uri = format!("file://{}", resources.display());
        let resources = CString::new(uri).map_err(|_| fail("a temporary path with a NUL byte".into()))?;
        let path_c =
            CString::new(library.as_os_str().as_encoded_bytes()).map_err(|_| fail("a NUL in a path".into()))?;
        super::guard::install();
        let call = super::guard::Call::enter();
        // SAFETY: loading the FMU's library runs its initialisers: running the FMU's code is
        // what opening an FMU means. The file is in a directory only this process can write.
        let handle = unsafe { libc::dlopen(path_c.as_ptr(), libc::RTLD_NOW | libc::RTLD_LOCAL) };
        drop(call);
        if handle.is_null() {
            return Err(fail(format!("cannot load {binary}: {}", dl_error())));
        }
        let library = Library { handle, _dir: dir };
        let api = Api::load(handle, kind).map_err(|m| fail(format!("{binary}: {m}")))?;
        Ok(Arc::new(Fmu {
            description: md,
            kind,
            file,
            resources,
            qfi_plant,
            api,
            _library: library,
            once: (Mutex::new(false), std::sync::Condvar::new()),
            digest,
        }))
    }

    /// The interface run.
    pub fn interface(&self) -> &Interface {
        match self.kind {
            Kind::ModelExchange => self.description.model_exchange.as_ref(),
            Kind::CoSimulation => self.description.co_simulation.as_ref(),
        }
        .expect("an FMU is opened only for an interface it offers")
    }

    /// The value reference of the real variable `name`.
    pub fn real(&self, name: &str) -> Option<u32> {
        let i = self.description.variable(name)?;
        let v = &self.description.variables[i];
        v.is_real().then_some(v.value_reference)
    }
}

fn write_new(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    use std::os::unix::fs::OpenOptionsExt;
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o700)
        .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC)
        .open(path)?;
    f.write_all(bytes)
}

fn dl_error() -> String {
    // SAFETY: dlerror returns null or a C string valid until the next dl call on this thread.
    let e = unsafe { libc::dlerror() };
    if e.is_null() {
        return "unknown error".into();
    }
    // SAFETY: non-null, as above.
    unsafe { CStr::from_ptr(e) }.to_string_lossy().into_owned()
}

/// Looks `name` up in `handle`, as a function of type `F`.
///
/// # Safety
/// `F` must be the C function type the standard gives `name`.
unsafe fn symbol<F: Copy>(handle: *mut c_void, name: &str) -> Result<F, String> {
    let c = CString::new(name).map_err(|e| e.to_string())?;
    // SAFETY: a loaded library's handle and a C string.
    let p = unsafe { libc::dlsym(handle, c.as_ptr()) };
    if p.is_null() {
        return Err(format!("the library has no {name} (not an FMI 2.0 library for this interface)"));
    }
    assert_eq!(std::mem::size_of::<F>(), std::mem::size_of::<*mut c_void>());
    // SAFETY: a function pointer of the type the caller vouches for.
    Ok(unsafe { std::mem::transmute_copy::<*mut c_void, F>(&p) })
}

impl Api {
    fn load(handle: *mut c_void, kind: Kind) -> Result<Api, String> {
        // SAFETY: each type is the standard's signature of the function named.
        unsafe {
            let me = match kind {
                Kind::ModelExchange => Some(MeApi {
                    enter_event_mode: symbol(handle, "fmi2EnterEventMode")?,
                    new_discrete_states: symbol(handle, "fmi2NewDiscreteStates")?,
                    enter_continuous_time_mode: symbol(handle, "fmi2EnterContinuousTimeMode")?,
                    completed_integrator_step: symbol(handle, "fmi2CompletedIntegratorStep")?,
                    set_time: symbol(handle, "fmi2SetTime")?,
                    set_continuous_states: symbol(handle, "fmi2SetContinuousStates")?,
                    get_derivatives: symbol(handle, "fmi2GetDerivatives")?,
                    get_continuous_states: symbol(handle, "fmi2GetContinuousStates")?,
                }),
                Kind::CoSimulation => None,
            };
            let cs = match kind {
                Kind::CoSimulation => Some(CsApi { do_step: symbol(handle, "fmi2DoStep")? }),
                Kind::ModelExchange => None,
            };
            Ok(Api {
                instantiate: symbol(handle, "fmi2Instantiate")?,
                free_instance: symbol(handle, "fmi2FreeInstance")?,
                setup_experiment: symbol(handle, "fmi2SetupExperiment")?,
                enter_initialization_mode: symbol(handle, "fmi2EnterInitializationMode")?,
                exit_initialization_mode: symbol(handle, "fmi2ExitInitializationMode")?,
                terminate: symbol(handle, "fmi2Terminate")?,
                get_real: symbol(handle, "fmi2GetReal")?,
                set_real: symbol(handle, "fmi2SetReal")?,
                me,
                cs,
            })
        }
    }
}

/// What an instance's logger collected: the last messages (bounded).
#[derive(Default)]
struct Log {
    lines: Mutex<Vec<String>>,
}

const MAX_LOG_LINES: usize = 8;
const MAX_LOG_CHARS: usize = 400;

unsafe extern "C" fn logger(
    env: *mut c_void,
    _instance: *const c_char,
    status: Status,
    category: *const c_char,
    message: *const c_char,
) {
    if env.is_null() || message.is_null() {
        return;
    }
    // SAFETY: `env` is the `Log` the instance was created with, alive while it is.
    let log = unsafe { &*(env as *const Log) };
    // SAFETY: the FMU passes C strings.
    let text = unsafe { CStr::from_ptr(message) }.to_string_lossy();
    let category = if category.is_null() {
        String::new()
    } else {
        // SAFETY: as above.
        unsafe { CStr::from_ptr(category) }.to_string_lossy().into_owned()
    };
    let mut line: String = text.chars().filter(|c| !c.is_control()).take(MAX_LOG_CHARS).collect();
    if !category.is_empty() && status >= ERROR {
        line = format!("{line} [{}]", category.chars().filter(|c| !c.is_control()).take(60).collect::<String>());
    }
    let mut lines = log.lines.lock().unwrap_or_else(|e| e.into_inner());
    if lines.len() == MAX_LOG_LINES {
        lines.remove(0);
    }
    lines.push(line);
}

unsafe extern "C" fn allocate(n: usize, size: usize) -> *mut c_void {
    // SAFETY: calloc, as the standard asks of allocateMemory.
    unsafe { libc::calloc(n, size) }
}

unsafe extern "C" fn free(p: *mut c_void) {
    // SAFETY: a pointer from `allocate` (or null).
    unsafe { libc::free(p) }
}

/// A live instance of an FMU.
pub struct Instance {
    fmu: Arc<Fmu>,
    c: Component,
    /// The callbacks and the log, at addresses the FMU may keep.
    _callbacks: Box<CallbackFunctions>,
    log: Box<Log>,
    /// It holds the FMU's only instance (see [`Fmu`]'s `once`).
    once: bool,
    initialized: bool,
}

impl std::fmt::Debug for Instance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Instance({})", self.fmu.description.model_name)
    }
}

// SAFETY: an instance is used by one thread at a time (it is not Sync); FMI 2.0 instances
// may move between threads.
unsafe impl Send for Instance {}

impl Instance {
    /// Instantiates `fmu` named `name` (no logging asked for; errors are logged anyway).
    pub fn new(fmu: &Arc<Fmu>, name: &str) -> Result<Instance, FmuError> {
        let _call = super::guard::Call::enter();
        let once = fmu.interface().only_once_per_process;
        if once {
            let (busy, freed) = &fmu.once;
            let mut b = busy.lock().unwrap_or_else(|e| e.into_inner());
            while *b {
                b = freed.wait(b).unwrap_or_else(|e| e.into_inner());
            }
            *b = true;
        }
        let log = Box::<Log>::default();
        let callbacks = Box::new(CallbackFunctions {
            logger,
            allocate_memory: allocate,
            free_memory: free,
            step_finished: None,
            component_environment: &*log as *const Log as *mut c_void,
        });
        let name_c = CString::new(name).map_err(|_| FmuError("an instance name with a NUL".into()))?;
        let guid = CString::new(fmu.description.guid.as_str()).map_err(|_| FmuError("a GUID with a NUL".into()))?;
        let kind = match fmu.kind {
            Kind::ModelExchange => 0,
            Kind::CoSimulation => 1,
        };
        // SAFETY: the standard's call with valid C strings and callbacks that live as long as
        // the instance.
        let c = unsafe {
            (fmu.api.instantiate)(name_c.as_ptr(), kind, guid.as_ptr(), fmu.resources.as_ptr(), &*callbacks, 0, 0)
        };
        let mut i = Instance { fmu: fmu.clone(), c, _callbacks: callbacks, log, once, initialized: false };
        if c.is_null() {
            i.c = std::ptr::null_mut();
            return Err(FmuError(format!("fmi2Instantiate failed{}", i.logged())));
        }
        Ok(i)
    }

    /// ": what the FMU logged" (its last messages), or nothing.
    fn logged(&self) -> String {
        let lines = self.log.lines.lock().unwrap_or_else(|e| e.into_inner());
        if lines.is_empty() { String::new() } else { format!(": {}", lines.join("; ")) }
    }

    fn check(&self, function: &str, status: Status) -> Result<(), FmuError> {
        match status {
            OK | WARNING => Ok(()),
            DISCARD | ERROR | FATAL | PENDING => {
                let what = ["", "", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending"][status as usize];
                Err(FmuError(format!("{function} returned {what}{}", self.logged())))
            }
            other => Err(FmuError(format!("{function} returned status {other}, none of FMI 2.0's"))),
        }
    }

    /// Sets real variables (by value reference).
    pub fn set_real(&mut self, vr: &[u32], values: &[f64]) -> Result<(), FmuError> {
        let _call = super::guard::Call::enter();
        assert_eq!(vr.len(), values.len());
        // SAFETY: arrays of the length passed.
        let s = unsafe { (self.fmu.api.set_real)(self.c, vr.as_ptr(), vr.len(), values.as_ptr()) };
        self.check("fmi2SetReal", s)
    }

    /// Gets real variables (by value reference) into `values`.
    pub fn get_real(&mut self, vr: &[u32], values: &mut [f64]) -> Result<(), FmuError> {
        let _call = super::guard::Call::enter();
        assert_eq!(vr.len(), values.len());
        // SAFETY: arrays of the length passed.
        let s = unsafe { (self.fmu.api.get_real)(self.c, vr.as_ptr(), vr.len(), values.as_mut_ptr()) };
        self.check("fmi2GetReal", s)
    }

    /// Sets up the experiment from `start`, sets `values` (parameters, inputs' starts) and
    /// initialises; for Model Exchange, then settles the first events and enters continuous
    /// time.
    pub fn initialize(&mut self, start: f64, vr: &[u32], values: &[f64]) -> Result<(), FmuError> {
        let _call = super::guard::Call::enter();
        let fmu = self.fmu.clone();
        let api = &fmu.api;
        // SAFETY: the standard's calls on a live instance.
        let s = unsafe { (api.setup_experiment)(self.c, 0, 0.0, start, 0, 0.0) };
        self.check("fmi2SetupExperiment", s)?;
        if !vr.is_empty() {
            self.set_real(vr, values)?;
        }
        // SAFETY: as above.
        let s = unsafe { (api.enter_initialization_mode)(self.c) };
        self.check("fmi2EnterInitializationMode", s)?;
        // SAFETY: as above.
        let s = unsafe { (api.exit_initialization_mode)(self.c) };
        self.check("fmi2ExitInitializationMode", s)?;
        self.initialized = true;
        if self.fmu.kind == Kind::ModelExchange {
            self.settle_events()?;
        }
        Ok(())
    }

    /// Model Exchange: the event iteration, then continuous time.
    fn settle_events(&mut self) -> Result<(), FmuError> {
        let _call = super::guard::Call::enter();
        let me = self.fmu.api.me.as_ref().expect("a Model Exchange instance");
        for _ in 0..1000 {
            let mut info = EventInfo { new_discrete_states_needed: 1, ..EventInfo::default() };
            // SAFETY: a live instance in event mode and a valid struct.
            let s = unsafe { (me.new_discrete_states)(self.c, &mut info) };
            self.check("fmi2NewDiscreteStates", s)?;
            if info.terminate_simulation != 0 {
                return Err(FmuError(format!("the FMU asked to terminate the simulation{}", self.logged())));
            }
            if info.new_discrete_states_needed == 0 {
                // SAFETY: as above.
                let s = unsafe { (me.enter_continuous_time_mode)(self.c) };
                return self.check("fmi2EnterContinuousTimeMode", s);
            }
        }
        Err(FmuError("the FMU's event iteration did not end in 1000 rounds".into()))
    }

    /// Model Exchange: the continuous states.
    pub fn continuous_states(&mut self, x: &mut [f64]) -> Result<(), FmuError> {
        let _call = super::guard::Call::enter();
        let me = self.fmu.api.me.as_ref().expect("a Model Exchange instance");
        // SAFETY: an array of the length passed.
        let s = unsafe { (me.get_continuous_states)(self.c, x.as_mut_ptr(), x.len()) };
        self.check("fmi2GetContinuousStates", s)
    }

    /// Model Exchange: the time and the continuous states the FMU's next call sees.
    #[inline]
    fn set_state(&self, me: &MeApi, t: f64, x: &[f64]) -> Result<(), FmuError> {
        // SAFETY: the standard's calls on a live instance with an array of the length passed.
        let s = unsafe { (me.set_time)(self.c, t) };
        if s > WARNING {
            return self.check("fmi2SetTime", s);
        }
        // SAFETY: as above.
        let s = unsafe { (me.set_continuous_states)(self.c, x.as_ptr(), x.len()) };
        if s > WARNING {
            return self.check("fmi2SetContinuousStates", s);
        }
        Ok(())
    }

    /// Model Exchange: the derivatives at time `t`, state `x` and the inputs `vr` = `u`.
    #[inline]
    pub fn derivatives(&mut self, t: f64, x: &[f64], vr: &[u32], u: &[f64], dx: &mut [f64]) -> Result<(), FmuError> {
        let _call = super::guard::Call::enter();
        let me = self.fmu.api.me.as_ref().expect("a Model Exchange instance");
        // SAFETY: the standard's calls on a live instance with arrays of the lengths passed.
        self.set_state(me, t, x)?;
        unsafe {
            let s = (self.fmu.api.set_real)(self.c, vr.as_ptr(), vr.len(), u.as_ptr());
            if s > WARNING {
                return self.check("fmi2SetReal", s);
            }
            let s = (me.get_derivatives)(self.c, dx.as_mut_ptr(), dx.len());
            if s > WARNING {
                return self.check("fmi2GetDerivatives", s);
            }
        }
        Ok(())
    }

    /// Model Exchange: tells the FMU a step ended at (`t`, `x`); handles an event it asks for
    /// there (its new states into `x`).
    pub fn completed_step(&mut self, t: f64, x: &mut [f64]) -> Result<(), FmuError> {
        let _call = super::guard::Call::enter();
        let me = self.fmu.api.me.as_ref().expect("a Model Exchange instance");
        let (mut enter, mut terminate) = (0, 0);
        self.set_state(me, t, x)?;
        // SAFETY: the standard's call on a live instance.
        let s = unsafe { (me.completed_integrator_step)(self.c, 1, &mut enter, &mut terminate) };
        self.check("fmi2CompletedIntegratorStep", s)?;
        if terminate != 0 {
            return Err(FmuError(format!("the FMU asked to terminate the simulation{}", self.logged())));
        }
        if enter != 0 {
            // SAFETY: as above.
            let s = unsafe { (me.enter_event_mode)(self.c) };
            self.check("fmi2EnterEventMode", s)?;
            self.settle_events()?;
            self.continuous_states(x)?;
        }
        Ok(())
    }

    /// Co-Simulation: one step from `t` of `h`.
    #[inline]
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), FmuError> {
        let _call = super::guard::Call::enter();
        let cs = self.fmu.api.cs.as_ref().expect("a Co-Simulation instance");
        // SAFETY: the standard's call on a live instance.
        let s = unsafe { (cs.do_step)(self.c, t, h, 1) };
        self.check("fmi2DoStep", s)
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        let _call = super::guard::Call::enter();
        if !self.c.is_null() {
            // SAFETY: a live instance, freed once; terminated first when it was initialised.
            unsafe {
                if self.initialized {
                    (self.fmu.api.terminate)(self.c);
                }
                (self.fmu.api.free_instance)(self.c);
            }
        }
        if self.once {
            let (busy, freed) = &self.fmu.once;
            *busy.lock().unwrap_or_else(|e| e.into_inner()) = false;
            freed.notify_one();
        }
    }
}
