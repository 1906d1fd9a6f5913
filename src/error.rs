//! The library's error type: every failure names the file, the frame and the problem.

use std::path::PathBuf;

/// Everything that can go wrong in drape's library calls.
#[derive(Debug, thiserror::Error)]
pub enum DrapeError {
    /// A file or folder could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder involved.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A file was read but its content is not what drape expects.
    #[error("{path}{}: {message}", frame_suffix(*frame))]
    Format {
        /// The offending file.
        path: PathBuf,
        /// The frame index in the sequence, when the file belongs to one frame.
        frame: Option<usize>,
        /// What is wrong, in words a user can act on.
        message: String,
    },
    /// A sequence folder that holds no usable layout.
    #[error("{path}: {message}")]
    Sequence {
        /// The sequence folder.
        path: PathBuf,
        /// What is missing or inconsistent.
        message: String,
    },
    /// An output folder that already holds another run's files (a capture or a generated
    /// sequence), refused so that two runs never mix.
    #[error("{path}: {message}")]
    FolderInUse {
        /// The folder.
        path: PathBuf,
        /// What it holds and how to go on.
        message: String,
    },
    /// An option or parameter outside its valid range.
    #[error("invalid option {field}: {message}")]
    InvalidOption {
        /// The option's name, as on the command line.
        field: &'static str,
        /// The broken constraint.
        message: String,
    },
    /// An option given by name (see [`crate::Settings::set`]) that is unknown or of the wrong
    /// type.
    #[error("invalid option {name}: {message}")]
    OptionValue {
        /// The option's name, as on the command line.
        name: String,
        /// What is wrong.
        message: String,
    },
    /// A frame handed over in memory (see [`crate::Tracker`]) that does not match the camera or
    /// is malformed (wrong size, wrong shape).
    #[error("frame {frame}: {message}")]
    Input {
        /// The frame index, counted from the tracker's first frame.
        frame: usize,
        /// What is wrong.
        message: String,
    },
    /// The solver could not proceed (for example a matrix that stays singular).
    #[error("solver: {0}")]
    Solver(String),
}

fn frame_suffix(frame: Option<usize>) -> String {
    match frame {
        Some(k) => format!(" (frame {k})"),
        None => String::new(),
    }
}

impl DrapeError {
    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        DrapeError::Io {
            path: path.into(),
            source,
        }
    }

    /// A format error for `path`, optionally tied to a frame.
    pub fn format(
        path: impl Into<PathBuf>,
        frame: Option<usize>,
        message: impl Into<String>,
    ) -> Self {
        DrapeError::Format {
            path: path.into(),
            frame,
            message: message.into(),
        }
    }
}

/// Shorthand for results of the library.
pub type Result<T, E = DrapeError> = std::result::Result<T, E>;
