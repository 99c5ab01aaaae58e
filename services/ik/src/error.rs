//! Why the IK could not produce a solution.

/// An IK failure: the configuration cannot be used, or one pose has no solution.
///
/// A pose that has a solution outside the stroke limits is not an error: it is an
/// [`crate::IkSolution`] with [`crate::Violations`].
#[derive(Debug, thiserror::Error)]
pub enum IkError {
    /// The `[platform]` section failed its own validation.
    #[error("invalid [platform] parameters: {0}")]
    Config(#[from] efds_config::ConfigError),
    /// The configured mechanism is not implemented by this IK.
    #[error("mechanism `{mechanism}` is not implemented by this IK stage (only `rps3` is)")]
    UnsupportedMechanism {
        /// The config name of the mechanism.
        mechanism: &'static str,
    },
    /// A field of the input pose or rate is NaN or infinite.
    #[error("input `{field}` is not finite")]
    NotFinite {
        /// The field, e.g. `pose.roll_rad`.
        field: &'static str,
    },
    /// Newton's method found no parasitic x, y, yaw that satisfy the three revolute
    /// constraints (from the warm start nor from the neutral solution).
    #[error(
        "the revolute-joint constraints were not solved after {iterations} Newton iterations \
         (largest residual {residual_m:e} m)"
    )]
    NotConverged {
        /// Newton iterations spent on the last attempt.
        iterations: u32,
        /// The largest |(B_i − A_i)·u_i| left, m (may be NaN).
        residual_m: f64,
    },
    /// The constraints do not determine the parasitic x, y, yaw at the solution
    /// (their Jacobian is singular), so neither the parasitic rates nor the stroke
    /// velocities are defined.
    #[error("the revolute-joint constraints are singular at this pose")]
    ConstraintSingular,
    /// A leg has zero length or the 3×3 Jacobian d strokes / d(heave, roll, pitch) is
    /// singular: the mechanism is at a singularity.
    #[error("the leg Jacobian is singular at this pose (condition number {condition_number:e})")]
    Singular {
        /// The condition number found (infinite for a zero-length leg).
        condition_number: f64,
    },
}
