//! One wheel's (or one axle's) spin step, shared by the single-track and two-track cores.
//!
//! Linearly implicit in the spin: the tyre's longitudinal force is linearised in ω,
//! `(I_w + h·r_w·∂F_x/∂ω)·Δω = h·(T − r_w·F_x)`, which is unconditionally stable on the
//! stable side of the tyre curve (the spin mode's time constant `I_w·v/(r_w²·C_x)` falls
//! below 0.1 ms near standstill). The brake then acts as dry friction: a brake that can
//! stop the wheel within the step holds it at exactly zero spin.

use crate::tyre::MagicFormula;

/// What one wheel's spin step needs.
#[derive(Debug, Clone, Copy)]
pub(crate) struct WheelInput {
    /// Spin ω, rad/s, ≥ 0.
    pub(crate) spin_rad_s: f64,
    /// Speed of the wheel centre along the wheel, m/s.
    pub(crate) wheel_forward_m_s: f64,
    pub(crate) slip_angle_rad: f64,
    pub(crate) normal_load_n: f64,
    /// Magic Formula B on slip angle of this wheel, 1/rad.
    pub(crate) lateral_b: f64,
    pub(crate) spin_inertia_kg_m2: f64,
    pub(crate) drive_nm: f64,
    pub(crate) brake_nm: f64,
}

/// Result of one wheel's spin step.
#[derive(Debug, Clone, Copy)]
pub(crate) struct WheelStep {
    pub(crate) spin_rad_s: f64,
    /// Longitudinal force the body receives (that of the new spin, linearised), N.
    pub(crate) longitudinal_n: f64,
    pub(crate) lateral_n: f64,
}

/// The fixed numbers of the spin step.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SpinStep {
    /// Integration step, s.
    pub(crate) step_s: f64,
    pub(crate) wheel_radius_m: f64,
    /// Speed floor of the slip denominator, m/s.
    pub(crate) slip_speed_floor_m_s: f64,
}

impl SpinStep {
    /// Advance the spin of one wheel by one step with tyre `tyre`.
    pub(crate) fn step(&self, tyre: &MagicFormula, wheel: &WheelInput) -> WheelStep {
        let WheelInput {
            spin_rad_s,
            wheel_forward_m_s,
            slip_angle_rad,
            normal_load_n,
            lateral_b,
            spin_inertia_kg_m2,
            drive_nm,
            brake_nm,
        } = *wheel;
        let h = self.step_s;
        let radius = self.wheel_radius_m;
        let rim_m_s = spin_rad_s * radius;
        let slip_speed = wheel_forward_m_s
            .abs()
            .max(rim_m_s.abs())
            .max(self.slip_speed_floor_m_s);
        let slip_ratio = (rim_m_s - wheel_forward_m_s) / slip_speed;
        let force = tyre.forces(lateral_b, slip_ratio, slip_angle_rad, normal_load_n);
        // ∂F_x/∂ω, with the slip denominator held: an over-estimate while driving, which
        // only adds damping to the transient. The falling side of the curve stays explicit.
        let force_per_spin = force.longitudinal_slope_n.max(0.0) * radius / slip_speed;
        let effective_inertia = spin_inertia_kg_m2 + h * radius * force_per_spin;
        let free_spin =
            spin_rad_s + h * (drive_nm - radius * force.longitudinal_n) / effective_inertia;
        let brake_spin = h * brake_nm / effective_inertia;
        let new_spin = if free_spin.abs() <= brake_spin {
            0.0
        } else {
            free_spin - brake_spin.copysign(free_spin)
        };
        let new_spin = new_spin.max(0.0);
        WheelStep {
            spin_rad_s: new_spin,
            longitudinal_n: force.longitudinal_n + force_per_spin * (new_spin - spin_rad_s),
            lateral_n: force.lateral_n,
        }
    }
}
