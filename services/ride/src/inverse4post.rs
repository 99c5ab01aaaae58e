//! The inverse comfort model of the four-post full-vehicle rig (eq. 3.66–3.70,
//! docs/models.md §4.3): from the wanted body motion (heave, roll, pitch and their first
//! and second derivatives) to the heights of the four posts under the wheels, through the
//! car's own suspension and tyres, so that the body of [`crate::comfort7::ComfortModel`]
//! standing on the posts moves as wanted.
//!
//! Per step, with the conventions and parameters of [`crate::comfort7`]:
//!
//! 1. The suspension forces F_1..4 the body needs: the body's three equations
//!    (`m_v·z̈_v = ΣF_i − m_v·g`, `θ_xx·φ̈_v = ΣF_i·∂z_Ai/∂φ`, `θ_yy·θ̈_v = ΣF_i·∂z_Ai/∂θ`, with
//!    the exact lever arms) and no warp (`F_1 − F_2 − F_3 + F_4 = 0`, as at rest: the body is
//!    rigid, so a warp of the four forces would move nothing and only load the car).
//!    The print instead gives each corner a share m_Ai of the body mass
//!    (`ż_Ri = (m_Ai·z̈_Ai + k_A(z_Ai − z_Ri))/c_A + ż_Ai`); that is the same law for a body
//!    whose inertias are those of four point masses, which ours (θ_xx = 450 kg·m² against
//!    Σ m_Ai·(S_v/2)² = 137 kg·m²) are not, so the shares would roll and pitch the forward
//!    model wrongly.
//! 2. The wheel height z_Ri from the suspension law
//!    `F_i = k_A(l0_A,i − (z_Ai − z_Ri)) + c_A(ż_Ri − ż_Ai)`, a first-order equation in z_Ri
//!    (stable: its pole is −k_A/c_A = −3.1 s⁻¹) integrated by the trapezoid rule; z̈_Ri by a
//!    backward difference of ż_Ri.
//! 3. The tyre force the wheel needs, `T_i = m_R·(z̈_Ri + g) + F_i`, and the post height
//!    under it from the tyre law `T_i = k_R(l0_R,i − (z_Ri − z_qi))`:
//!    `z_qi = z_Ri − l0_R,i + T_i/k_R`. A tyre cannot pull: a wanted motion that needs
//!    `T_i < 0` would lift the wheel off its post; such steps are counted
//!    ([`InverseComfort::lift_off_steps`]) and the post height is still the one computed.
//!
//! The post heights are relative to the rig at rest (all four at 0, the car standing level
//! at the printed heights). The check (tests): the forward model on these posts follows
//! the wanted motion, for wanted sinusoids over 0.2–5 Hz and for the body motion the same
//! car has on an ISO 8608 road.

use nalgebra::{Matrix4, Vector4};

use crate::comfort7::{ComfortModel, ComfortParams, CornerAttachment};
use crate::GRAVITY_M_S2;

/// The wanted body motion at one instant: `[heave from rest (m), roll φ_v (rad, right side
/// down), pitch θ_v (rad, nose down)]`, their rates and their accelerations.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BodyMotion {
    /// Heave from rest, roll, pitch.
    pub position: [f64; 3],
    /// Their rates.
    pub velocity: [f64; 3],
    /// Their accelerations.
    pub acceleration: [f64; 3],
}

impl BodyMotion {
    /// The body motion of a forward model at the end of its last step: what a rig standing
    /// in for that car is asked to reproduce.
    pub fn of(model: &ComfortModel) -> Self {
        let velocity = &model.state().velocity;
        let acceleration = model.acceleration();
        Self {
            position: [model.heave_m(), model.roll_rad(), model.pitch_rad()],
            velocity: [velocity[0], velocity[1], velocity[2]],
            acceleration: [acceleration[0], acceleration[1], acceleration[2]],
        }
    }
}

/// Why the inverse model cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InverseError {
    /// The corner geometry gives no unique set of four forces (the corners on a line).
    #[error("the corner positions {corners_m:?} m give no unique set of suspension forces: the four corners must span a plane")]
    DegenerateCorners {
        /// The corners (r_x, r_y), m.
        corners_m: [(f64, f64); 4],
    },
    /// A step that is not positive and finite.
    #[error("the inverse model's step {dt_s} s is not allowed: expected a positive finite step")]
    Step {
        /// The step given.
        dt_s: f64,
    },
}

/// The inverse model: stepped once per tick with the wanted body motion of that tick.
#[derive(Debug, Clone, PartialEq)]
pub struct InverseComfort {
    params: ComfortParams,
    corners_m: [(f64, f64); 4],
    spring_free_length_m: [f64; 4],
    tyre_free_length_m: [f64; 4],
    wheel_height_m: [f64; 4],
    wheel_rate_m_s: [f64; 4],
    /// g_i of the last step (the part of ż_Ri that does not depend on z_Ri).
    last_drive_m_s: [f64; 4],
    suspension_n: [f64; 4],
    tyre_n: [f64; 4],
    lift_off_steps: u64,
}

impl InverseComfort {
    /// At rest: the car standing level on the four posts at 0.
    pub fn new(params: ComfortParams) -> Result<Self, InverseError> {
        let corners_m = params.corner_positions_m();
        let rest = Self::forces_matrix(&corners_m, [params.attachment_height_m, 0.0, 0.0]);
        if rest.try_inverse().is_none() {
            return Err(InverseError::DegenerateCorners { corners_m });
        }
        let spring_free_length_m = params.spring_free_lengths_m();
        let wheel_height_m = [params.wheel_centre_height_m; 4];
        let mut model = Self {
            params,
            corners_m,
            spring_free_length_m,
            tyre_free_length_m: params.tyre_free_lengths_m(),
            wheel_height_m,
            wheel_rate_m_s: [0.0; 4],
            last_drive_m_s: [0.0; 4],
            suspension_n: [0.0; 4],
            tyre_n: [0.0; 4],
            lift_off_steps: 0,
        };
        // The drive term at rest, so that the first step starts from equilibrium.
        let rest_motion = BodyMotion::default();
        let forces = model.suspension_forces_n(&rest_motion);
        for i in 0..4 {
            let corner = model.corner(&rest_motion, i);
            model.last_drive_m_s[i] = model.drive_m_s(i, &corner, forces[i]);
        }
        model.suspension_n = forces;
        Ok(model)
    }

    /// The rows of the force equations for the body at `[z_v, φ_v, θ_v]`: heave, roll,
    /// pitch and warp.
    fn forces_matrix(corners_m: &[(f64, f64); 4], body: [f64; 3]) -> Matrix4<f64> {
        let mut matrix = Matrix4::zeros();
        for (i, &(r_x, r_y)) in corners_m.iter().enumerate() {
            let corner = CornerAttachment::of(body, [0.0; 3], r_x, r_y);
            matrix[(0, i)] = 1.0;
            matrix[(1, i)] = corner.lever_roll_m;
            matrix[(2, i)] = corner.lever_pitch_m;
        }
        // Warp: F1 − F2 − F3 + F4 (1 FL, 2 RL, 3 FR, 4 RR).
        matrix[(3, 0)] = 1.0;
        matrix[(3, 1)] = -1.0;
        matrix[(3, 2)] = -1.0;
        matrix[(3, 3)] = 1.0;
        matrix
    }

    fn body(&self, wanted: &BodyMotion) -> [f64; 3] {
        [
            self.params.attachment_height_m + wanted.position[0],
            wanted.position[1],
            wanted.position[2],
        ]
    }

    fn corner(&self, wanted: &BodyMotion, i: usize) -> CornerAttachment {
        let (r_x, r_y) = self.corners_m[i];
        CornerAttachment::of(self.body(wanted), wanted.velocity, r_x, r_y)
    }

    /// The four suspension forces (up on the body, N) the wanted accelerations need.
    fn suspension_forces_n(&self, wanted: &BodyMotion) -> [f64; 4] {
        let p = &self.params;
        let matrix = Self::forces_matrix(&self.corners_m, self.body(wanted));
        let needed = Vector4::new(
            p.body_mass_kg * (wanted.acceleration[0] + GRAVITY_M_S2),
            p.roll_inertia_kg_m2 * wanted.acceleration[1],
            p.pitch_inertia_kg_m2 * wanted.acceleration[2],
            0.0,
        );
        // Checked at construction at rest; a pose far enough from rest to make the
        // system singular (corners in a line after ±90° of roll) keeps the last forces.
        match matrix.lu().solve(&needed) {
            Some(forces) => [forces[0], forces[1], forces[2], forces[3]],
            None => self.suspension_n,
        }
    }

    /// ż_Ri = g_i − (k_A/c_A)·z_Ri: the part g_i that does not depend on z_Ri.
    fn drive_m_s(&self, i: usize, corner: &CornerAttachment, force_n: f64) -> f64 {
        let p = &self.params;
        corner.rate_m_s
            + (force_n - p.spring_n_m * (self.spring_free_length_m[i] - corner.height_m))
                / p.damper_n_s_m
    }

    /// One step of `dt_s` to the wanted motion at its end: the four post heights
    /// (wheels 1 FL, 2 RL, 3 FR, 4 RR), m, up from the rig at rest.
    pub fn step(&mut self, wanted: &BodyMotion, dt_s: f64) -> Result<[f64; 4], InverseError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(InverseError::Step { dt_s });
        }
        let p = self.params;
        let forces = self.suspension_forces_n(wanted);
        let decay = p.spring_n_m / p.damper_n_s_m;
        let mut posts_m = [0.0; 4];
        let mut lifted = false;
        for (i, post_m) in posts_m.iter_mut().enumerate() {
            let corner = self.corner(wanted, i);
            let drive = self.drive_m_s(i, &corner, forces[i]);
            // Trapezoid rule on ż = g − a·z, implicit in the new z.
            let previous_rate = self.wheel_rate_m_s[i];
            let height = (self.wheel_height_m[i]
                + 0.5 * dt_s * (self.last_drive_m_s[i] - decay * self.wheel_height_m[i] + drive))
                / (1.0 + 0.5 * dt_s * decay);
            let rate = drive - decay * height;
            let wheel_acceleration = (rate - previous_rate) / dt_s;
            let tyre_n = p.wheel_mass_kg * (wheel_acceleration + GRAVITY_M_S2) + forces[i];
            lifted |= tyre_n < 0.0;
            *post_m = height - self.tyre_free_length_m[i] + tyre_n / p.tyre_n_m;
            self.wheel_height_m[i] = height;
            self.wheel_rate_m_s[i] = rate;
            self.last_drive_m_s[i] = drive;
            self.tyre_n[i] = tyre_n;
        }
        self.suspension_n = forces;
        if lifted {
            self.lift_off_steps += 1;
        }
        Ok(posts_m)
    }

    /// The suspension forces of the last step, N (up on the body).
    pub fn suspension_force_n(&self) -> [f64; 4] {
        self.suspension_n
    }

    /// The tyre forces of the last step, N (up on the wheels; negative: it would lift off).
    pub fn tyre_force_n(&self) -> [f64; 4] {
        self.tyre_n
    }

    /// The wheel centre heights of the last step, m (absolute, as in the forward model).
    pub fn wheel_height_m(&self) -> [f64; 4] {
        self.wheel_height_m
    }

    /// Steps whose wanted motion needed a tyre to pull (a wheel lifting off its post).
    pub fn lift_off_steps(&self) -> u64 {
        self.lift_off_steps
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests;
