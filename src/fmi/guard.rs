//! An FMU that crashes: its code runs in qfi's process, so a bad memory access in it cannot be
//! survived, but it need not end qfi with a bare signal. While a thread is inside an FMU's
//! function ([`Call`]), a fatal signal on it (`SIGSEGV`, `SIGBUS`, `SIGFPE`, `SIGILL`) prints
//! one line saying so and exits with code 2; any other such signal goes to the handler that was
//! there before (Rust's stack-overflow report, or the default).

use std::cell::Cell;
use std::sync::Once;

thread_local! {
    /// How deep this thread is in FMU calls (const-initialised: readable in a signal handler).
    static DEPTH: Cell<u32> = const { Cell::new(0) };
}

const SIGNALS: [libc::c_int; 4] = [libc::SIGSEGV, libc::SIGBUS, libc::SIGFPE, libc::SIGILL];

/// The handlers before ours, by the index of the signal in [`SIGNALS`].
static mut PREVIOUS: [std::mem::MaybeUninit<libc::sigaction>; 4] = [std::mem::MaybeUninit::uninit(); 4];

/// A thread inside an FMU's function, while this lives.
pub struct Call(());

impl Call {
    #[inline]
    pub fn enter() -> Call {
        DEPTH.with(|d| d.set(d.get() + 1));
        Call(())
    }
}

impl Drop for Call {
    #[inline]
    fn drop(&mut self) {
        DEPTH.with(|d| d.set(d.get().saturating_sub(1)));
    }
}

extern "C" fn on_signal(signal: libc::c_int, _info: *mut libc::siginfo_t, _context: *mut libc::c_void) {
    let inside = DEPTH.try_with(|d| d.get() > 0).unwrap_or(false);
    let index = SIGNALS.iter().position(|&s| s == signal).unwrap_or(0);
    if inside {
        let message: &[u8] = match signal {
            libc::SIGSEGV => b"qfi: the FMU's code crashed (SIGSEGV, a bad memory access) while qfi ran it; qfi stops (an FMU runs in qfi's process)\n",
            libc::SIGBUS => b"qfi: the FMU's code crashed (SIGBUS, a bad memory access) while qfi ran it; qfi stops (an FMU runs in qfi's process)\n",
            libc::SIGFPE => b"qfi: the FMU's code crashed (SIGFPE, an arithmetic trap) while qfi ran it; qfi stops (an FMU runs in qfi's process)\n",
            _ => b"qfi: the FMU's code crashed (SIGILL, an illegal instruction) while qfi ran it; qfi stops (an FMU runs in qfi's process)\n",
        };
        // SAFETY: write and _exit are async-signal-safe.
        unsafe {
            libc::write(2, message.as_ptr().cast(), message.len());
            libc::_exit(2);
        }
    }
    // Not an FMU's: the handler before ours takes the signal when the instruction runs again.
    // SAFETY: PREVIOUS[index] was written by `install` before this handler could run;
    // sigaction is async-signal-safe.
    unsafe {
        let previous = (*std::ptr::addr_of!(PREVIOUS))[index].as_ptr();
        libc::sigaction(signal, previous, std::ptr::null_mut());
    }
}

/// Installs the handler (once per process), before the first FMU's code runs.
pub fn install() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for (k, &signal) in SIGNALS.iter().enumerate() {
            // SAFETY: a zeroed sigaction is valid; the handler is an extern "C" function of
            // the SA_SIGINFO form; PREVIOUS is written here, once, before the handler runs.
            unsafe {
                let mut action: libc::sigaction = std::mem::zeroed();
                action.sa_sigaction = on_signal as *const () as usize;
                action.sa_flags = libc::SA_SIGINFO | libc::SA_ONSTACK;
                libc::sigemptyset(&mut action.sa_mask);
                let previous = (*std::ptr::addr_of_mut!(PREVIOUS))[k].as_mut_ptr();
                libc::sigaction(signal, &action, previous);
            }
        }
    });
}
