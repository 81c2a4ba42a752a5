//! `bearing`: the command-line client. `--local` runs the engine in-process through the same
//! service layer the server uses ([`crate::service`]); `--server URL` sends the same wire
//! requests to `bearing-server` over REST or gRPC, so every table, JSON and CSV output is the
//! same whichever way. The binary (`src/bin/bearing.rs`) only calls [`main`].
//!
//! # Layout
//! - `args`: the clap structs (the `--help` text), one per subcommand, and the shared
//!   `--local`/`--server` and `--model`/`--defect` groups.
//! - `target`: where the work runs: in-process, or a REST or gRPC client of the server (its
//!   errors as one line, the gRPC health check).
//! - `table`: the printed tables (solution, sweep summary, characteristic frequencies).
//! - `csv`: reading measurement columns; writing sweep, spectrum and time-series CSV.
//! - `progress`: the sweep's progress bar and Ctrl-C.
//! - `cmd`: one file per subcommand group (solve, sweep, spectrum, simulate, fit, misc).
//!   Here: parsing and the dispatch.

mod args;
mod cmd;
mod csv;
mod progress;
mod table;
mod target;

use args::{Cli, Command};
use clap::Parser;

/// The `bearing` binary: parse the command line, run the subcommand; an error is printed as
/// `error: …` on stderr with exit code 1 (`solve` exits 2 when not converged, an interrupted
/// `sweep` 130).
pub fn main() -> std::process::ExitCode {
    // Behave like a Unix filter: `bearing … | head` ends quietly instead of panicking on EPIPE.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Solve(a) => cmd::solve::run(a),
        Command::Sweep(a) => cmd::sweep::run(a),
        Command::Spectrum(a) => cmd::spectrum::spectrum(a),
        Command::Compare(a) => cmd::spectrum::compare(a),
        Command::Resonance(a) => cmd::misc::resonance(a),
        Command::Simulate(a) => cmd::simulate::run(a),
        Command::FitStiffness(a) => cmd::fit::stiffness(a),
        Command::FitDamping(a) => cmd::fit::damping(a),
        Command::Completions(a) => cmd::misc::completions(a),
        Command::Health(a) => cmd::misc::health(a),
        Command::Frequencies(a) => cmd::misc::frequencies(a),
        Command::Attractor(a) => cmd::attractor::attractor(a),
        Command::Bifurcation(a) => cmd::attractor::bifurcation(a),
    }
}
