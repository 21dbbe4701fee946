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

    /// A parameter is outside its valid range: which, its value where it
    /// is one number, and what it must be.
    #[error("invalid parameter `{name}`: {expected}{}", got(*value))]
    InvalidParameter {
        name: &'static str,
        value: Option<f64>,
        expected: Expected,
    },

    /// More mixture components than data points.
    #[error("K = {k} components need at least {k} samples, got {n}")]
    TooManyComponents { k: usize, n: usize },

    /// A computation could not produce a finite answer (e.g. a covariance that
    /// stays singular even after regularisation): what failed, and how.
    #[error("numerical failure: {what}{}", detail.as_ref().map(|d| format!(": {d}")).unwrap_or_default())]
    Numerical {
        what: NumericalFailure,
        detail: Option<String>,
    },

    /// A CSV file could not be read or written.
    #[error("CSV: {0}")]
    Csv(String),

    /// A data-set file is missing or malformed.
    #[error("data set: {0}")]
    Dataset(String),

    /// The fit was stopped by whoever watched it ([`crate::progress`]).
    #[error("cancelled")]
    Cancelled,
}

/// What a parameter must be: the rule an [`Error::InvalidParameter`]
/// broke, as numbers where the rule is a range.
#[derive(Clone, Debug, PartialEq)]
pub enum Expected {
    /// Finite and > 0.
    Positive,
    /// Finite and ≥ `min`.
    AtLeast(f64),
    /// In `min…max` (both included).
    Range { min: f64, max: f64 },
    /// Any other rule, in words.
    Rule(String),
}

impl std::fmt::Display for Expected {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Positive => f.write_str("must be > 0"),
            Self::AtLeast(min) => write!(f, "must be ≥ {min}"),
            Self::Range { min, max } => write!(f, "must be {min}…{max}"),
            Self::Rule(rule) => f.write_str(rule),
        }
    }
}

/// A parameter's value as the error holds it (counts and sizes too: a
/// count above 2⁵³ is shown rounded, which is still the number the user
/// gave to three digits).
pub trait ParamValue {
    fn to_f64(self) -> f64;
}

macro_rules! param_value {
    ($($t:ty),*) => {$(
        impl ParamValue for $t {
            #[allow(clippy::cast_precision_loss, clippy::cast_lossless)]
            fn to_f64(self) -> f64 {
                self as f64
            }
        }
    )*};
}
param_value!(f32, usize, u32, u64, i32, i64);

impl ParamValue for f64 {
    fn to_f64(self) -> f64 {
        self
    }
}

/// ", got 3" after the rule, where the value is one number.
fn got(value: Option<f64>) -> String {
    value.map(|v| format!(", got {v}")).unwrap_or_default()
}

/// How a computation failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NumericalFailure {
    /// A matrix to invert or factor is singular (or not positive definite).
    Singular(&'static str),
    /// An integration or iteration left every bound.
    Diverged(&'static str),
    /// A fit produced NaN or infinity (where, in the detail).
    NonFinite,
    /// Observations the model gives probability zero.
    Impossible,
    /// Numbers too large for the arithmetic (what overflowed).
    Overflow(&'static str),
    /// Inputs that give the computation nothing to solve.
    Degenerate(&'static str),
}

impl std::fmt::Display for NumericalFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Singular(what) => write!(f, "{what} is singular"),
            Self::Diverged(what) => write!(f, "{what} diverged"),
            Self::NonFinite => f.write_str("a non-finite number"),
            Self::Impossible => f.write_str("the sequence is impossible under this model"),
            Self::Overflow(what) => write!(f, "{what} overflowed: the coordinates are too large"),
            Self::Degenerate(what) => write!(f, "{what}"),
        }
    }
}

/// Shorthand used throughout the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// A parameter that breaks a rule said in words.
    pub fn invalid(name: &'static str, reason: impl Into<String>) -> Self {
        Self::InvalidParameter {
            name,
            value: None,
            expected: Expected::Rule(reason.into()),
        }
    }

    /// `name` is `value`, not > 0.
    pub fn not_positive(name: &'static str, value: impl ParamValue) -> Self {
        Self::InvalidParameter {
            name,
            value: Some(value.to_f64()),
            expected: Expected::Positive,
        }
    }

    /// `name` is `value`, below `min`.
    pub fn below(name: &'static str, value: impl ParamValue, min: impl ParamValue) -> Self {
        Self::InvalidParameter {
            name,
            value: Some(value.to_f64()),
            expected: Expected::AtLeast(min.to_f64()),
        }
    }

    /// `name` is `value`, outside `min…max`.
    pub fn out_of_range(
        name: &'static str,
        value: impl ParamValue,
        min: impl ParamValue,
        max: impl ParamValue,
    ) -> Self {
        Self::InvalidParameter {
            name,
            value: Some(value.to_f64()),
            expected: Expected::Range {
                min: min.to_f64(),
                max: max.to_f64(),
            },
        }
    }

    /// A failed computation, with what failed.
    pub fn numerical(what: NumericalFailure) -> Self {
        Self::Numerical { what, detail: None }
    }

    /// A failed computation, with what failed and where or how much.
    pub fn numerical_at(what: NumericalFailure, detail: impl Into<String>) -> Self {
        Self::Numerical {
            what,
            detail: Some(detail.into()),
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
