//! Controllers: the one seam ([`Controller::control`]) that the fixed-gain PID, the fuzzy PID,
//! the time-scheduled PID of a teaching signal, the QFI controller, force replay and a remote
//! robot all sit behind.
//!
//! Every PID-based controller shares the fixed measurement chain of [`pid::ErrorSignals`]
//! (error, filtered derivative, integral) and differs only in where its gains come from: a
//! [`GainSchedule`]. A fuzzy controller is the PID with a knowledge base as its schedule.
//!
//! [`ControllerSpec`] reads every controller the command line names, for one loop or a chain of
//! joints ([`Drives`]); a controller refused at construction is a [`ControllerError`].

pub mod error;
pub mod fuzzy_pid;
pub mod lqr;
pub mod manipulator;
pub mod pid;
pub mod qfi;
pub mod replay;
pub mod schedule;
pub mod spec;
pub mod teaching;

pub use error::{ControllerError, DocError, DocProblem, SpecProblem};
pub use fuzzy_pid::FuzzyGains;
pub use pid::{
    AntiWindup, Derivative, ErrorSignals, FixedGains, GainSchedule, Gains, JointLoop, JointPids, PidController, PidCore,
};
pub use qfi::{QfiController, QfiGains};
pub use replay::Replay;
pub use schedule::{ScheduledPid, StateSchedule, TeachSchedule, TimeSchedule};
pub use spec::{ControllerSpec, Drives, GainsFile, read_fcs};
pub use teaching::TeachingSignal;

/// What a controller says about its last sample for the run's diagnostics (DESIGN §3.1).
/// The caller clears it before each sample; controllers only append.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SampleProbe {
    /// Per fuzzy controller, in order: whether at least one of its rules fired.
    pub fired: Vec<bool>,
    /// Qubits the QFI gate encoded at this sample (over all gains), and how many of them had
    /// a probability of exactly 0 or 1 (a qubit in a basis state carries no superposition).
    pub qubits: usize,
    pub qubits_at_bound: usize,
}

impl SampleProbe {
    pub fn clear(&mut self) {
        self.fired.clear();
        self.qubits = 0;
        self.qubits_at_bound = 0;
    }
}

/// A sampled controller.
pub trait Controller {
    /// Called at each control sample with the (possibly delayed and noisy) measurement `y`;
    /// writes the actuator command into `u`.
    fn control(&mut self, t: f64, y: &[f64], u: &mut [f64]);
    /// Back to the initial state (integrators, filters, previous values).
    fn reset(&mut self);
    /// The reference (set-point) of each loop for the next [`Controller::control`], for a
    /// plant whose set-point is not 0 (a plant file's `output.set_point`): the PID's error is
    /// `r − y`, and a derivative on the measurement does not see `r` step. Without a call the
    /// reference stays what it was (0 for one loop, the targets for a chain).
    fn set_reference(&mut self, _r: &[f64]) {}
    /// The plant's states for the next [`Controller::control`], for a controller that feeds
    /// the whole state back (the LQR) on a loop whose measurement is its output alone (a plant
    /// file). Others ignore it.
    fn observe_state(&mut self, _x: &[f64]) {}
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
    /// Appends what the last sample did inside (rules fired per FC, the gate's qubits).
    fn probe(&self, _p: &mut SampleProbe) {}
}

impl<C: Controller + ?Sized> Controller for Box<C> {
    fn control(&mut self, t: f64, y: &[f64], u: &mut [f64]) {
        (**self).control(t, y, u)
    }
    fn reset(&mut self) {
        (**self).reset()
    }
    fn set_reference(&mut self, r: &[f64]) {
        (**self).set_reference(r)
    }
    fn observe_state(&mut self, x: &[f64]) {
        (**self).observe_state(x)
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
    fn probe(&self, p: &mut SampleProbe) {
        (**self).probe(p)
    }
}
