//! Which stroke limits a solution violates.

use core::fmt;

use shared_types::MAX_ACTUATORS;

/// The number of actuators of a 3-RPS platform.
pub const RPS3_ACTUATORS: usize = 3;

/// Which end of the stroke was passed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StrokeLimit {
    /// The stroke is below `stroke_min_m` (the leg would have to be shorter than retracted).
    BelowMin,
    /// The stroke is above `stroke_max_m` (the leg would have to be longer than extended).
    AboveMax,
}

/// One actuator outside its stroke.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrokeViolation {
    /// Index of the actuator into `stroke_m` (0-based; actuator 1 of the rig is index 0).
    pub actuator_index: usize,
    /// The limit passed.
    pub limit: StrokeLimit,
    /// The stroke the pose needs, m (unclamped).
    pub stroke_m: f64,
    /// The limit it passes, m.
    pub limit_m: f64,
    /// How far beyond the limit, m (> 0).
    pub excess_m: f64,
}

impl fmt::Display for StrokeViolation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let side = match self.limit {
            StrokeLimit::BelowMin => "below min",
            StrokeLimit::AboveMax => "above max",
        };
        write!(
            f,
            "actuator {} (index {}): stroke {:.6} m {side} {:.6} m by {:.6} m",
            self.actuator_index + 1,
            self.actuator_index,
            self.stroke_m,
            self.limit_m,
            self.excess_m
        )
    }
}

/// The stroke limits a solution violates, per actuator (empty = reachable).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Violations {
    /// `stroke[i]`: the violation of actuator index i, if any.
    pub stroke: [Option<StrokeViolation>; MAX_ACTUATORS],
}

impl Violations {
    /// Check each stroke against `[min, max]`, m. A stroke within `tolerance_m` outside a
    /// limit is accepted, so that rounding at exactly the limit does not flip the verdict.
    pub(crate) fn check(
        stroke_m: &[f64],
        stroke_min_m: f64,
        stroke_max_m: f64,
        tolerance_m: f64,
    ) -> Self {
        let mut violations = Self::default();
        for (actuator_index, (slot, &stroke)) in
            violations.stroke.iter_mut().zip(stroke_m).enumerate()
        {
            *slot = if stroke < stroke_min_m - tolerance_m {
                Some(StrokeViolation {
                    actuator_index,
                    limit: StrokeLimit::BelowMin,
                    stroke_m: stroke,
                    limit_m: stroke_min_m,
                    excess_m: stroke_min_m - stroke,
                })
            } else if stroke > stroke_max_m + tolerance_m {
                Some(StrokeViolation {
                    actuator_index,
                    limit: StrokeLimit::AboveMax,
                    stroke_m: stroke,
                    limit_m: stroke_max_m,
                    excess_m: stroke - stroke_max_m,
                })
            } else {
                None
            };
        }
        violations
    }

    /// True when no limit is violated.
    pub fn is_empty(&self) -> bool {
        self.stroke.iter().all(Option::is_none)
    }

    /// Number of actuators outside their stroke.
    pub fn count(&self) -> usize {
        self.stroke.iter().flatten().count()
    }

    /// The violations, in actuator order.
    pub fn iter(&self) -> impl Iterator<Item = &StrokeViolation> + '_ {
        self.stroke.iter().flatten()
    }

    /// The violation of actuator `actuator_index` (0-based), if any.
    pub fn for_actuator(&self, actuator_index: usize) -> Option<&StrokeViolation> {
        self.stroke.get(actuator_index).and_then(Option::as_ref)
    }
}

impl fmt::Display for Violations {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_empty() {
            return f.write_str("within the stroke limits");
        }
        for (n, violation) in self.iter().enumerate() {
            if n > 0 {
                f.write_str("; ")?;
            }
            write!(f, "{violation}")?;
        }
        Ok(())
    }
}
