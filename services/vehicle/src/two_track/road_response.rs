//! The road's share of the body motion: a linear small-angle 7-DOF ride model (heave,
//! roll, pitch and 4 wheel verticals, docs/models.md §4.2 eq. 3.57–3.60 with this car's
//! springs, dampers, anti-roll bars and tyres), driven by the road heights alone.
//!
//! It is the linearisation of the two-track model's vertical dynamics about the static
//! equilibrium with no tyre forces in the road plane, integrated with the same
//! semi-implicit Euler at the same sub-step. The two-track model subtracts it from its
//! output, and reports its vertical specific force at the head as the road vibration.
//!
//! ```text
//! s_i = z_Ri − (z + y_i·φ − x_i·θ)              suspension deflection
//! F_i = k_s·s_i + c_s·ṡ_i + k_b·(s_i − s_opp)   force on the body corner (up)
//! m_s·z̈ = Σ F_i
//! I_x·φ̈ = Σ y_i·F_i + m_s·g·d·φ                 (d: depth of the spring seats under the CG)
//! I_y·θ̈ = −Σ x_i·F_i + m_s·g·d·θ
//! m_u·z̈_Ri = k_t·(z_qi − z_Ri) − F_i
//! ```

use crate::GRAVITY_M_S2;

use super::{OPPOSITE, WHEELS};

/// The numbers of the ride model.
#[derive(Debug, Clone, Copy)]
pub(super) struct RoadResponseConstants {
    pub(super) step_s: f64,
    pub(super) sprung_mass_kg: f64,
    pub(super) roll_inertia_kg_m2: f64,
    pub(super) pitch_inertia_kg_m2: f64,
    /// Depth of the spring force points under the CG, m.
    pub(super) gravity_moment_arm_m: f64,
    pub(super) wheel_x_m: [f64; WHEELS],
    pub(super) wheel_y_m: [f64; WHEELS],
    pub(super) unsprung_mass_kg: [f64; WHEELS],
    pub(super) spring_n_m: [f64; WHEELS],
    pub(super) damper_ns_m: [f64; WHEELS],
    pub(super) anti_roll_bar_n_m: [f64; WHEELS],
    pub(super) tyre_vertical_n_m: f64,
    /// The driver's head relative to the CG, body axes, m.
    pub(super) head_m: [f64; 3],
}

/// The state of the ride model: deviations from the static equilibrium.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(super) struct RoadResponseState {
    pub(super) heave_m: f64,
    pub(super) heave_m_s: f64,
    pub(super) roll_rad: f64,
    pub(super) roll_rate_rad_s: f64,
    pub(super) pitch_rad: f64,
    pub(super) pitch_rate_rad_s: f64,
    pub(super) wheel_z_m: [f64; WHEELS],
    pub(super) wheel_z_m_s: [f64; WHEELS],
    pub(super) heave_acceleration_m_s2: f64,
    pub(super) roll_acceleration_rad_s2: f64,
    pub(super) pitch_acceleration_rad_s2: f64,
}

/// What the two-track model takes out of its output.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(super) struct RoadShare {
    /// Specific force at the head due to the road (linearised), body axes, m/s².
    pub(super) specific_force_head_m_s2: [f64; 3],
    pub(super) roll_rad: f64,
    pub(super) pitch_rad: f64,
    pub(super) roll_rate_rad_s: f64,
    pub(super) pitch_rate_rad_s: f64,
    pub(super) roll_acceleration_rad_s2: f64,
    pub(super) pitch_acceleration_rad_s2: f64,
}

/// The ride model driven by the road alone.
#[derive(Debug, Clone, Copy)]
pub(super) struct RoadResponse {
    constants: RoadResponseConstants,
    pub(super) state: RoadResponseState,
}

impl RoadResponse {
    pub(super) fn new(constants: RoadResponseConstants) -> Self {
        Self {
            constants,
            state: RoadResponseState::default(),
        }
    }

    pub(super) fn reset(&mut self) {
        self.state = RoadResponseState::default();
    }

    /// One sub-step with the road heights `road_m` under the wheels.
    pub(super) fn step(&mut self, road_m: &[f64; WHEELS]) {
        let k = &self.constants;
        let h = k.step_s;
        let mut s = self.state;
        // A flat road leaves the model at rest: nothing to do.
        if s == RoadResponseState::default() && road_m.iter().all(|&z| z == 0.0) {
            return;
        }
        let mut deflection = [0.0; WHEELS];
        let mut deflection_rate = [0.0; WHEELS];
        for i in 0..WHEELS {
            let (x, y) = (k.wheel_x_m[i], k.wheel_y_m[i]);
            deflection[i] = s.wheel_z_m[i] - (s.heave_m + y * s.roll_rad - x * s.pitch_rad);
            deflection_rate[i] =
                s.wheel_z_m_s[i] - (s.heave_m_s + y * s.roll_rate_rad_s - x * s.pitch_rate_rad_s);
        }
        let (mut heave_n, mut roll_nm, mut pitch_nm) = (0.0, 0.0, 0.0);
        for i in 0..WHEELS {
            let force_n = k.spring_n_m[i] * deflection[i]
                + k.damper_ns_m[i] * deflection_rate[i]
                + k.anti_roll_bar_n_m[i] * (deflection[i] - deflection[OPPOSITE[i]]);
            heave_n += force_n;
            roll_nm += k.wheel_y_m[i] * force_n;
            pitch_nm -= k.wheel_x_m[i] * force_n;
            let wheel_acceleration = (k.tyre_vertical_n_m * (road_m[i] - s.wheel_z_m[i]) - force_n)
                / k.unsprung_mass_kg[i];
            s.wheel_z_m_s[i] += h * wheel_acceleration;
            s.wheel_z_m[i] += h * s.wheel_z_m_s[i];
        }
        let lean_nm_rad = k.sprung_mass_kg * GRAVITY_M_S2 * k.gravity_moment_arm_m;
        s.heave_acceleration_m_s2 = heave_n / k.sprung_mass_kg;
        s.roll_acceleration_rad_s2 = (roll_nm + lean_nm_rad * s.roll_rad) / k.roll_inertia_kg_m2;
        s.pitch_acceleration_rad_s2 =
            (pitch_nm + lean_nm_rad * s.pitch_rad) / k.pitch_inertia_kg_m2;
        s.heave_m_s += h * s.heave_acceleration_m_s2;
        s.roll_rate_rad_s += h * s.roll_acceleration_rad_s2;
        s.pitch_rate_rad_s += h * s.pitch_acceleration_rad_s2;
        s.heave_m += h * s.heave_m_s;
        s.roll_rad += h * s.roll_rate_rad_s;
        s.pitch_rad += h * s.pitch_rate_rad_s;
        self.state = s;
    }

    /// The road's share of the output, linearised: gravity seen through the road's roll
    /// and pitch, the heave acceleration, and the angular accelerations on the head's
    /// lever arm (`ω̇ × r`; the centripetal term is second order).
    pub(super) fn output(&self) -> RoadShare {
        let s = &self.state;
        let [head_x, head_y, head_z] = self.constants.head_m;
        let (roll_acc, pitch_acc) = (s.roll_acceleration_rad_s2, s.pitch_acceleration_rad_s2);
        RoadShare {
            specific_force_head_m_s2: [
                -GRAVITY_M_S2 * s.pitch_rad + pitch_acc * head_z,
                GRAVITY_M_S2 * s.roll_rad - roll_acc * head_z,
                s.heave_acceleration_m_s2 + roll_acc * head_y - pitch_acc * head_x,
            ],
            roll_rad: s.roll_rad,
            pitch_rad: s.pitch_rad,
            roll_rate_rad_s: s.roll_rate_rad_s,
            pitch_rate_rad_s: s.pitch_rate_rad_s,
            roll_acceleration_rad_s2: roll_acc,
            pitch_acceleration_rad_s2: pitch_acc,
        }
    }
}
