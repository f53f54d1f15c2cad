//! Controllers: the one seam ([`Controller::control`]) that the fixed-gain PID, the fuzzy PID,
//! the time-scheduled PID of a teaching signal, the QFI controller, force replay and a remote
//! robot all sit behind.
//!
//! Every PID-based controller shares the fixed measurement chain of [`pid::PidChain`]
//! (error, filtered derivative, integral) and differs only in where its gains come from: a
//! [`GainSchedule`]. A fuzzy controller is the PID with a knowledge base as its schedule.

pub mod arm;
pub mod fuzzy_pid;
pub mod pid;
pub mod qfi;
pub mod replay;
pub mod schedule;
pub mod spec;

pub use fuzzy_pid::FuzzyGains;
pub use pid::{FixedGains, GainSchedule, Gains, JointLoop, JointPids, PidChain, PidController};
pub use qfi::{QfiController, QfiGains};
pub use replay::Replay;
pub use schedule::{ScheduledPid, TimeSchedule};
pub use spec::ControllerSpec;

/// A sampled controller.
pub trait Controller {
    /// Called at each control sample with the (possibly delayed and noisy) measurement `y`;
    /// writes the actuator command into `u`.
    fn control(&mut self, t: f64, y: &[f64], u: &mut [f64]);
    /// Back to the initial state (integrators, filters, previous values).
    fn reset(&mut self);
    /// Names of the internal signals recorded with each sample (e.g. `kp,kd,ki`).
    fn signal_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// The current values of those signals.
    fn signals(&self, out: &mut Vec<f64>) {
        out.clear();
    }
    /// The derivative gain in use (for the controller's entropy production `kd·ė²`) and the
    /// filtered error derivative; `None` for controllers without a PID.
    fn kd_and_de(&self) -> Option<(f64, f64)> {
        None
    }
    /// The PID's gains and its `(e, ė, ∫e)` at the last sample; `None` for controllers without
    /// a PID. The serial link sends the gains (`K` frames) and records the errors.
    fn pid_state(&self) -> Option<(Gains, [f64; 3])> {
        None
    }
}

impl<C: Controller + ?Sized> Controller for Box<C> {
    fn control(&mut self, t: f64, y: &[f64], u: &mut [f64]) {
        (**self).control(t, y, u)
    }
    fn reset(&mut self) {
        (**self).reset()
    }
    fn signal_names(&self) -> Vec<String> {
        (**self).signal_names()
    }
    fn signals(&self, out: &mut Vec<f64>) {
        (**self).signals(out)
    }
    fn kd_and_de(&self) -> Option<(f64, f64)> {
        (**self).kd_and_de()
    }
    fn pid_state(&self) -> Option<(Gains, [f64; 3])> {
        (**self).pid_state()
    }
}
