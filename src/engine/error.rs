//! The engine's error type: bad input, a cell that became too small, an instability, a broken
//! checkpoint. Every failure of the engine is one of these, with a message that names the cause
//! and, for instabilities, the likely fix. The engine never panics on user input.

/// Everything that can go wrong in the engine.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EngineError {
    /// The packing, material or parameters are not usable (message says which value and why).
    #[error("invalid engine input: {0}")]
    InvalidInput(String),
    /// The cell became thinner than the safe multiple of the largest particle diameter.
    #[error(
        "the cell width along {axis} ({width_m:.6e} m) fell below the safe minimum \
         ({min_width_m:.6e} m = 4 x the largest particle diameter): the path compresses \
         or shears the cell too far for this sample; use more particles or a shorter path"
    )]
    CellTooSmall {
        /// Axis (`x`, `y` or `z`) along which the cell width is too small.
        axis: char,
        /// Current perpendicular width of the cell along that axis (m).
        width_m: f64,
        /// The smallest width allowed (m).
        min_width_m: f64,
    },
    /// The run became numerically unstable and was stopped.
    #[error("the simulation became unstable: {cause}; fix: {fix}")]
    Unstable {
        /// What was detected (NaN, runaway overlap, time step too large).
        cause: String,
        /// The likely fix (smaller time step, softer stiffness, slower rate).
        fix: String,
    },
    /// A checkpoint could not be read.
    #[error("cannot read checkpoint: {0}")]
    Checkpoint(String),
}
