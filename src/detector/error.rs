//! The detector's error.

use crate::files::FileError;

/// Why hands could not be detected.
#[derive(Debug, thiserror::Error)]
pub enum DetectError {
    /// An image or video file could not be read or decoded.
    #[error(transparent)]
    File(#[from] FileError),
    /// A network failed to load or run (a damaged build, not bad input).
    #[error("the {network} network: {problem}")]
    Network {
        /// Which network.
        network: String,
        /// What tract said.
        problem: String,
    },
    /// The image cannot be searched for hands.
    #[error("{0}")]
    Image(String),
}
