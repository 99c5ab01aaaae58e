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
    /// A prismatic leg has zero length at this pose.
    #[error("leg of actuator {} (index {actuator_index}) has zero length at this pose", actuator_index + 1)]
    ZeroLeg {
        /// The actuator, 0-based.
        actuator_index: usize,
    },
    /// psu3: the fixed link of a slider is shorter than the horizontal distance from its
    /// slider axis to its platform joint, so no slider position reaches the joint.
    #[error(
        "link of actuator {} (index {actuator_index}) cannot reach its platform joint: \
         horizontal distance {horizontal_m:.6} m, link length {link_length_m:.6} m",
        actuator_index + 1
    )]
    LinkCannotReach {
        /// The actuator, 0-based.
        actuator_index: usize,
        /// Horizontal distance from the slider axis through A_i to B_i, m.
        horizontal_m: f64,
        /// `platform.link_length_m`.
        link_length_m: f64,
    },
    /// At the neutral pose an actuator is outside its stroke: the legs cannot reach.
    #[error(
        "at the neutral pose actuator {} (index {actuator_index}) needs stroke {stroke_m:.6} m, \
         outside [{stroke_min_m}, {stroke_max_m}] m: check platform.leg_length_at_zero_stroke_m \
         [{actuator_index}] and the joints",
        actuator_index + 1
    )]
    NeutralOutOfStroke {
        /// The actuator, 0-based.
        actuator_index: usize,
        /// The stroke the neutral pose needs, m.
        stroke_m: f64,
        /// `platform.stroke_min_m`.
        stroke_min_m: f64,
        /// `platform.stroke_max_m`.
        stroke_max_m: f64,
    },
    /// Forward kinematics got a wrong number of strokes.
    #[error("got {found} strokes; the mechanism has {expected} actuators")]
    StrokeCount {
        /// Strokes given.
        found: usize,
        /// Actuators of the mechanism.
        expected: usize,
    },
    /// Forward kinematics did not converge (the strokes may have no pose, or the Newton
    /// start was too far).
    #[error(
        "forward kinematics did not converge after {iterations} Newton iterations \
         (largest stroke residual {residual_m:e} m)"
    )]
    FkNotConverged {
        /// Iterations spent.
        iterations: u32,
        /// Largest |stroke(pose) − stroke|, m.
        residual_m: f64,
    },
    /// post4: a wheel of `[platform]` is not where the car on the rig has it.
    #[error(
        "platform.platform_joints_m[{index}] = ({:.4}, {:.4}) m is not the car's wheel {}: post4 needs the wheels of the car on the rig, ({:.4}, {:.4}) m from its centre of gravity (docs/four-post-rig.md)",
        configured_m[0], configured_m[1], index + 1, car_m[0], car_m[1]
    )]
    Post4Wheel {
        /// The wheel (0 front left, 1 rear left, 2 front right, 3 rear right).
        index: usize,
        /// The configured x, y, m.
        configured_m: [f64; 2],
        /// The car's x, y, m.
        car_m: [f64; 2],
    },
    /// post4: the inverse comfort model cannot be built.
    #[error("post4's inverse comfort model: {0}")]
    Post4Inverse(String),
}
