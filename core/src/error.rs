//! The one error type of the crate: every fallible function returns [`Result`].

/// Everything that can go wrong when the core is given user data.
///
/// Nothing in the crate panics on user data: bad input comes back as one of
/// these, with enough detail to show the user what to fix.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Error {
    /// A stroke or data set has fewer samples than the operation needs.
    #[error("needs at least {needed} samples, got {got}")]
    TooFewSamples { needed: usize, got: usize },

    /// Points must have at least one coordinate.
    #[error("the dimension must be at least 1")]
    ZeroDimension,

    /// A flat buffer's length does not fit the declared dimension or count.
    #[error("{what}: {len} values do not fit {count} samples of dimension {dim}")]
    ShapeMismatch {
        what: &'static str,
        len: usize,
        count: usize,
        dim: usize,
    },

    /// NaN or ±infinity in the input.
    #[error("non-finite value (NaN or infinity) in {what} at sample {index}")]
    NonFinite { what: &'static str, index: usize },

    /// Time stamps went backwards (or stood still where that is not allowed).
    #[error("time stamps must {rule} (at sample {index})")]
    BadTimes { rule: &'static str, index: usize },

    /// Two inputs that must share a dimension do not.
    #[error("dimension mismatch: expected {expected}, got {got}")]
    DimensionMismatch { expected: usize, got: usize },

    /// An operation over a set of demonstrations got none.
    #[error("no demonstrations given")]
    NoDemonstrations,

    /// A parameter is outside its valid range.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter { name: &'static str, reason: String },

    /// More mixture components than data points.
    #[error("K = {k} components need at least {k} samples, got {n}")]
    TooManyComponents { k: usize, n: usize },

    /// A computation could not produce a finite answer (e.g. a covariance that
    /// stays singular even after regularisation).
    #[error("numerical failure: {0}")]
    Numerical(String),

    /// A CSV file could not be read or written.
    #[error("CSV: {0}")]
    Csv(String),

    /// A data-set file is missing or malformed.
    #[error("data set: {0}")]
    Dataset(String),
}

/// Shorthand used throughout the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub(crate) fn invalid(name: &'static str, reason: impl Into<String>) -> Self {
        Self::InvalidParameter {
            name,
            reason: reason.into(),
        }
    }
}

/// Checks that every value is finite; `dim` groups values into samples so the
/// error names the sample index.
pub(crate) fn ensure_finite(what: &'static str, values: &[f64], dim: usize) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(Error::NonFinite {
            what,
            index: i / dim.max(1),
        }),
        None => Ok(()),
    }
}

/// Checks a basis-function count (movement primitives need at least two).
pub(crate) fn check_basis_count(n_basis: usize) -> Result<()> {
    if !(2..=MAX_BASIS).contains(&n_basis) {
        return Err(Error::invalid(
            "n_basis",
            format!("needs 2…{MAX_BASIS} basis functions, got {n_basis}"),
        ));
    }
    Ok(())
}

/// The most basis functions a movement primitive may have (the least
/// squares are `n × n`).
pub const MAX_BASIS: usize = 1000;
