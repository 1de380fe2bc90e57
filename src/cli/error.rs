//! The command line's errors by kind, and the exit status of each kind.

use std::path::Path;

use crate::emulator::EmulatorError;
use crate::mission::MissionError;
use crate::report::ReportError;

/// The exit statuses, as `--help` and the README's "Command line" show them.
pub const EXIT_STATUS: &str = "\
Exit status:
  0  success
  2  bad usage: the command line does not parse (an unknown command or flag,
     a missing argument, a value of the wrong form such as --paired without
     a colon)
  3  bad input: the command line parses but what it names is refused (a
     mission file that cannot be read or does not parse or validate, an
     unknown scenario or variant, --paired naming a variant that is not run,
     --runs, --horizons or --jumps out of range, a malformed --cors-origin
     or --addr, a malformed --server URL)
  4  runtime failure: the database cannot be opened or migrated, the address
     cannot be bound, the server fails, an output file cannot be written, the
     emulator cannot reach the service or the service refuses it";

/// What kind of failure an error is; each kind has its exit status.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// The command line does not parse (clap's own usage errors also exit
    /// with this status).
    Usage = 2,
    /// A mission, a name or a value the command was given is refused.
    Input = 3,
    /// The command was right but failed while running.
    Runtime = 4,
}

impl ErrorKind {
    /// The process's exit status for this kind.
    pub fn exit_code(self) -> u8 {
        self as u8
    }
}

/// What went wrong in a command.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// The command line is incomplete where clap does not check it.
    #[error("{0}")]
    Usage(String),
    /// The mission, a scenario, a variant or an experiment is refused.
    #[error("invalid mission: {0}")]
    Mission(#[from] MissionError),
    /// A flag's value or a name is refused.
    #[error("{0}")]
    Input(String),
    /// An input file cannot be read.
    #[error("{path}: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    /// The report or one of its plots failed.
    #[error(transparent)]
    Report(#[from] ReportError),
    /// The emulator's session failed.
    #[error(transparent)]
    Emulator(#[from] EmulatorError),
    /// An output file cannot be written.
    #[error("{path}: {source}")]
    Write {
        path: String,
        source: std::io::Error,
    },
    /// The database, the listener, the server, the async runtime or the
    /// thread pool failed.
    #[error("{0}")]
    Runtime(String),
}

impl CliError {
    /// The kind of failure, which decides the exit status.
    pub fn kind(&self) -> ErrorKind {
        match self {
            CliError::Usage(_) => ErrorKind::Usage,
            CliError::Mission(_) | CliError::Input(_) | CliError::Read { .. } => ErrorKind::Input,
            CliError::Report(e) if e.is_input() => ErrorKind::Input,
            CliError::Emulator(EmulatorError::Url(_)) => ErrorKind::Input,
            CliError::Report(_)
            | CliError::Emulator(_)
            | CliError::Write { .. }
            | CliError::Runtime(_) => ErrorKind::Runtime,
        }
    }
}

pub(super) fn read_err(path: &Path) -> impl FnOnce(std::io::Error) -> CliError + '_ {
    move |source| CliError::Read {
        path: path.display().to_string(),
        source,
    }
}

pub(super) fn write_err(path: &Path) -> impl FnOnce(std::io::Error) -> CliError + '_ {
    move |source| CliError::Write {
        path: path.display().to_string(),
        source,
    }
}
