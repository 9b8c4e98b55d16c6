//! The error type of the tuning machinery: bad input names the argument and its allowed range;
//! FMU problems name the file and the variable.

/// Why a tuning, simulation or export step refused or failed.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An argument or field outside its allowed range (NaN and infinities included).
    #[error("{name} = {value} is out of range: {allowed}")]
    Invalid {
        /// The argument as the caller spells it (`dt`, `h_end`, `kp_bounds`, ...).
        name: String,
        /// The value given, formatted.
        value: String,
        /// The allowed range in words, with units.
        allowed: String,
    },
    /// An input file the user gave that cannot be read as what it should be (a line of a
    /// parameter file, a file for another firmware).
    #[error("{what}: {problem}")]
    Input {
        /// The file, and the line where there is one.
        what: String,
        /// What is wrong, and what is expected.
        problem: String,
    },
    /// The `landing` crate refused a vehicle, descent or profile.
    #[error(transparent)]
    Landing(#[from] landing::Error),
    /// A closed-loop run failed part-way.
    #[error("simulation failed at t = {t} s: {reason}")]
    Simulation {
        /// Simulation time of the failure \[s\].
        t: f64,
        /// What went wrong.
        reason: String,
    },
    /// An FMU could not be loaded, instantiated or stepped.
    #[error("FMU {fmu}: {message}")]
    Fmu {
        /// The archive (path) or model name.
        fmu: String,
        /// What went wrong.
        message: String,
    },
    /// A variable the loop needs is missing from an FMU or has the wrong type, causality or unit.
    #[error("FMU {fmu}: variable '{name}': {problem}")]
    Variable {
        /// The archive (path) or model name.
        fmu: String,
        /// The variable name.
        name: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A file could not be written or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The optimiser itself failed (not the objective: failed runs are a finite cost).
    #[error("optimiser: {0}")]
    Solver(String),
    /// A plot could not be drawn or encoded.
    #[error("plot: {0}")]
    Plot(String),
    /// The run was refused because a stop was requested ([`crate::stop::Stop`], Ctrl-C).
    #[error("stopped (a stop was requested)")]
    Stopped,
}

/// Result with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An [`Error::Invalid`] for `name` with a value and the allowed range.
    pub fn invalid(name: impl Into<String>, value: impl std::fmt::Display, allowed: impl Into<String>) -> Self {
        Error::Invalid {
            name: name.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}

/// `Ok(v)` if `v` is finite and within `[lo, hi]`.
pub(crate) fn check_range(name: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<f64> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(v)
    } else {
        Err(Error::invalid(
            name,
            v,
            format!("must be finite and in [{lo}, {hi}] {unit}")
                .trim_end()
                .to_string(),
        ))
    }
}
