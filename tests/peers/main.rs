//! The tests that compare qfi with a program or data outside the repository (its peers:
//! fuzzylite and its examples, pyfuzzylite's examples, GNU Octave, Slurm, FMPy, python-control), one binary with its
//! own harness (libtest-mimic): a test whose peer is not installed is reported as ignored, with
//! the peer and how to install it, and counted in the summary line; with `CI` set it fails
//! instead. `scripts/test-deps.sh` installs every peer.
//!
//! `cargo test --release --test peers` runs them; `… -- octave` runs the Octave ones.

#[path = "../it/common/mod.rs"]
mod common;

mod conformance;
mod control;
mod differential;
mod export_c;
mod fmi;
mod formats;
mod octave;
mod slurm;

use std::sync::Mutex;

use common::peers::Peer;
use libtest_mimic::{Arguments, Completion, Failed, Trial};

/// The tests that were skipped, with the reason, for the closing summary.
static SKIPPED: Mutex<Vec<(String, String)>> = Mutex::new(Vec::new());

/// A test that runs `body` when every peer in `needs` is installed.
fn needs(name: &str, peers: &[Peer], body: fn()) -> Trial {
    let peers = peers.to_vec();
    let owned = name.to_string();
    Trial::ignorable_test(name, move || {
        let missing: Vec<&str> = peers.iter().filter(|p| !p.available()).map(|p| p.describe()).collect();
        if !missing.is_empty() {
            let reason = format!("needs {}", missing.join(" and "));
            if std::env::var_os("CI").is_some() {
                return Err(Failed::from(format!("{reason}, and CI is set: a missing peer is a failure")));
            }
            SKIPPED.lock().unwrap_or_else(|e| e.into_inner()).push((owned, reason.clone()));
            return Ok(Completion::ignored_with(reason));
        }
        body();
        Ok(Completion::Completed)
    })
}

fn main() {
    use Peer::*;
    let args = Arguments::from_args();
    let trials = vec![
        needs(
            "conformance::debian_fuzzylite_examples_reproduce_their_fld",
            &[FuzzyliteExamples],
            conformance::debian_fuzzylite_examples_reproduce_their_fld,
        ),
        needs(
            "conformance::fis_copies_match_when_given_the_resolution",
            &[FuzzyliteExamples],
            conformance::fis_copies_match_when_given_the_resolution,
        ),
        needs(
            "conformance::tsukamoto_reproduces_fuzzylite_7",
            &[PyfuzzyliteExamples],
            conformance::tsukamoto_reproduces_fuzzylite_7,
        ),
        needs(
            "conformance::the_benchmark_grid_kb_evaluates_as_fuzzylite_does",
            &[FuzzyliteCli],
            conformance::the_benchmark_grid_kb_evaluates_as_fuzzylite_does,
        ),
        needs(
            "differential::random_engines_agree_with_fuzzylite",
            &[FuzzyliteCli],
            differential::random_engines_agree_with_fuzzylite,
        ),
        needs(
            "export_c::fuzzylites_examples_in_c_are_kb_eval_to_1e_12_or_refused_by_name",
            &[FuzzyliteExamples, PyfuzzyliteExamples],
            export_c::fuzzylites_examples_in_c_are_kb_eval_to_1e_12_or_refused_by_name,
        ),
        needs(
            "formats::fuzzylites_examples_survive_every_conversion",
            &[FuzzyliteExamples],
            formats::fuzzylites_examples_survive_every_conversion,
        ),
        needs(
            "formats::kb_check_against_a_debian_example",
            &[FuzzyliteExamples],
            formats::kb_check_against_a_debian_example,
        ),
        needs(
            "formats::converting_a_fuzzylite_example_to_fis_changes_its_semantics_and_says_so",
            &[FuzzyliteExamples],
            formats::converting_a_fuzzylite_example_to_fis_changes_its_semantics_and_says_so,
        ),
        needs(
            "octave::octave_reads_every_engine_qfi_writes_as_fis_and_gives_its_numbers",
            &[Octave],
            octave::octave_reads_every_engine_qfi_writes_as_fis_and_gives_its_numbers,
        ),
        needs(
            "octave::octave_reads_fuzzylites_examples_as_qfi_converts_them",
            &[Octave, FuzzyliteExamples],
            octave::octave_reads_fuzzylites_examples_as_qfi_converts_them,
        ),
        needs("fmi::fmpy_validates_every_fmu_qfi_writes", &[Fmpy], fmi::fmpy_validates_every_fmu_qfi_writes),
        needs(
            "fmi::fmpy_runs_the_exported_controllers_as_qfi_does",
            &[Fmpy],
            fmi::fmpy_runs_the_exported_controllers_as_qfi_does,
        ),
        needs(
            "fmi::fmpy_closes_the_loop_of_qfis_controller_and_cartpole_fmus_as_qfi_simulate_does",
            &[Fmpy],
            fmi::fmpy_closes_the_loop_of_qfis_controller_and_cartpole_fmus_as_qfi_simulate_does,
        ),
        needs(
            "fmi::the_fmus_c_compiles_against_the_standards_own_headers",
            &[Fmpy],
            fmi::the_fmus_c_compiles_against_the_standards_own_headers,
        ),
        needs(
            "control::qfis_discrete_pid_is_the_documented_loop_over_python_controls_c2d",
            &[PythonControl],
            control::qfis_discrete_pid_is_the_documented_loop_over_python_controls_c2d,
        ),
        needs(
            "control::qfis_lqr_gains_are_python_controls_dlqr",
            &[PythonControl],
            control::qfis_lqr_gains_are_python_controls_dlqr,
        ),
        needs(
            "slurm::a_report_and_a_map_sharded_on_a_real_slurm_equal_the_unsharded_ones",
            &[Slurm],
            slurm::a_report_and_a_map_sharded_on_a_real_slurm_equal_the_unsharded_ones,
        ),
    ];
    let conclusion = libtest_mimic::run(&args, trials);
    let skipped = SKIPPED.lock().unwrap_or_else(|e| e.into_inner());
    if !skipped.is_empty() {
        println!(
            "skipped {} test(s) whose peers are not installed (scripts/test-deps.sh installs them):",
            skipped.len()
        );
        for (name, reason) in skipped.iter() {
            println!("  {name}: {reason}");
        }
        println!();
    }
    conclusion.exit()
}
