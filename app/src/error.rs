//! The studio's one error type: what can go wrong in the app, shown in the
//! notice area. Core failures keep the core's own wording.

/// Everything the studio reports to the user.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AppError {
    /// An algorithm refused its input (the core's typed error).
    #[error(transparent)]
    Core(#[from] lfd_core::Error),
    /// A session file that cannot be opened, and why.
    #[error("{0}")]
    Session(String),
    /// Data in a form the studio cannot use (e.g. a 3-D CSV).
    #[error("{0}")]
    Format(String),
    /// The autosave could not be stored (full, disabled or private storage).
    #[error("the browser's storage refused the autosave ({0}): your work stays in this tab's memory — save the session to a file")]
    Storage(String),
    /// A command or an action that did nothing, and why.
    #[error("{0}")]
    Refused(String),
    /// The browser refused something (speech, a download).
    #[error("{0}")]
    Browser(String),
    /// A job (a fit away from the UI thread) failed, or failed inside.
    #[error("{0}")]
    Job(String),
    /// Something needs a result that does not exist yet.
    #[error("{0}")]
    Unavailable(&'static str),
    /// Reading or writing a file, downloading, encoding an image.
    #[error("{action} {name}: {message}")]
    Io {
        action: &'static str,
        name: String,
        message: String,
    },
}

impl AppError {
    pub fn io(action: &'static str, name: &str, error: impl std::fmt::Display) -> Self {
        Self::Io {
            action,
            name: name.to_owned(),
            message: error.to_string(),
        }
    }
}
