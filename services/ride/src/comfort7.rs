//! The seven-DOF comfort model (eq. 3.57–3.60, 3.68, Table 3.12, docs/models.md §4.2): body
//! heave z_v, roll φ_v and pitch θ_v, and four wheel verticals z_R1..4 on spring-damper
//! suspensions and linear tyres.
//!
//! Wheel numbering as the 14-DOF model: 1 front left, 2 rear left, 3 front right, 4 rear
//! right. Conventions of docs/models.md §0: z up, roll positive right side down, pitch positive
//! nose down. A corner's attachment height follows the third row of `R = Rz·Ry·Rx`:
//!
//! ```text
//! z_Ai = z_v − sin θ·r_x,i + sin φ·cos θ·r_y,i        (eq. 3.68 with r_z0 = 0)
//! F_i  = k_A·(l0_A,i − (z_Ai − z_Ri)) + c_A·(ż_Ri − ż_Ai)        suspension, up on the body
//! T_i  = max(0, k_R·(l0_R,i − (z_Ri − z_qi)))                     tyre, up on the wheel
//! m_v·z̈_v   = Σ F_i − m_v·g
//! θ_xx·φ̈_v = Σ F_i·∂z_Ai/∂φ      (= (S_v/2)(F1 + F2 − F3 − F4) at small angles)
//! θ_yy·θ̈_v = Σ F_i·∂z_Ai/∂θ      (= −l_v(F1 + F3) + l_h(F2 + F4) at small angles)
//! m_R·z̈_Ri = T_i − F_i − m_R·g
//! ```
//!
//! Choices the dissertation does not make (documented here and in [`ComfortParams`]):
//! - The body's centre of gravity lies in the plane of the suspension attachments
//!   (r_z0 = 0), at z_A0 = 0.54 m above the road at rest; the moments use the exact lever
//!   arms ∂z_Ai/∂φ, ∂z_Ai/∂θ (generalised forces), which reduce to the printed ones.
//! - Absolute heights with gravity: the unloaded spring lengths of docs/models.md §4.3,
//!   `l0_A,i = m_Ai·g/k_A + (z_A0 − z_R0)`, `l0_R,i = (m_R + m_Ai)·g/k_R + (z_R0 − z_q0)`,
//!   with m_Ai the body mass the corner carries (front `m_v·l_h/(2L)`, rear `m_v·l_v/(2L)`;
//!   the print's `(m_R + m_v)` in l0_R is read as the corner's share), so that the car rests
//!   level at the printed heights. The tyre cannot pull: it lifts off.
//! - Inertias for a 1300 kg compact car: θ_xx = 450 kg·m² (radius of gyration 0.59 m),
//!   θ_yy = 1850 kg·m² (1.19 m).
//! - S_v = 0.65 m as printed (the roll lever arm is S_v/2, eq. 3.58), although a Golf IV's
//!   track is ≈ 1.5 m: the printed value is kept so the model is the dissertation's.
//! - The driver's seat: 0.35 m behind and 0.35 m left of the centre of gravity (left-hand
//!   drive); its vertical motion is the seat-base input of the seated human.
//!
//! Integration: RK4 at the caller's step, with the road sampled at each wheel's distance at
//! the start, middle and end of the step (front wheels at s, rear at s − (l_v + l_h), so the
//! rear axle sees the front profile delayed by wheelbase/speed). The wheel hop mode
//! (≈ 9.3 Hz) gives ω·dt = 0.06 at 1 ms.

use crate::surface::{RoadSurface, RoadTrack};
use crate::GRAVITY_M_S2;

/// Table 3.12 plus the documented choices (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComfortParams {
    /// Body mass m_v, kg.
    pub body_mass_kg: f64,
    /// Body roll inertia θ_xx about the centre of gravity, kg·m² (our choice).
    pub roll_inertia_kg_m2: f64,
    /// Body pitch inertia θ_yy about the centre of gravity, kg·m² (our choice).
    pub pitch_inertia_kg_m2: f64,
    /// Wheel mass m_R, kg.
    pub wheel_mass_kg: f64,
    /// Suspension spring k_A per corner, N/m.
    pub spring_n_m: f64,
    /// Suspension damper c_A per corner, N·s/m.
    pub damper_n_s_m: f64,
    /// Tyre stiffness k_R, N/m.
    pub tyre_n_m: f64,
    /// Centre of gravity to front axle l_v, m.
    pub cg_to_front_axle_m: f64,
    /// Centre of gravity to rear axle l_h, m.
    pub cg_to_rear_axle_m: f64,
    /// S_v: the lateral distance between the left and right attachments, m.
    pub track_width_m: f64,
    /// Attachment (and centre-of-gravity) height at rest z_A0, m.
    pub attachment_height_m: f64,
    /// Wheel centre height at rest z_R0, m.
    pub wheel_centre_height_m: f64,
    /// Seat position ahead of the centre of gravity, m (negative: behind).
    pub seat_x_m: f64,
    /// Seat position left of the centre of gravity, m.
    pub seat_y_m: f64,
}

impl Default for ComfortParams {
    fn default() -> Self {
        Self {
            body_mass_kg: 1300.0,
            roll_inertia_kg_m2: 450.0,
            pitch_inertia_kg_m2: 1850.0,
            wheel_mass_kg: 30.0,
            spring_n_m: 17_000.0,
            damper_n_s_m: 5401.0,
            tyre_n_m: 85_000.0,
            cg_to_front_axle_m: 1.11,
            cg_to_rear_axle_m: 1.23,
            track_width_m: 0.65,
            attachment_height_m: 0.54,
            wheel_centre_height_m: 0.34,
            seat_x_m: -0.35,
            seat_y_m: 0.35,
        }
    }
}

/// The corners in wheel order 1 FL, 2 RL, 3 FR, 4 RR.
pub const CORNER_TRACKS: [RoadTrack; 4] = [
    RoadTrack::Left,
    RoadTrack::Left,
    RoadTrack::Right,
    RoadTrack::Right,
];

impl ComfortParams {
    /// Wheelbase l_v + l_h, m.
    pub fn wheelbase_m(&self) -> f64 {
        self.cg_to_front_axle_m + self.cg_to_rear_axle_m
    }

    /// Corner positions (r_x, r_y) relative to the centre of gravity, m.
    pub fn corner_positions_m(&self) -> [(f64, f64); 4] {
        let half = 0.5 * self.track_width_m;
        let (front, rear) = (self.cg_to_front_axle_m, -self.cg_to_rear_axle_m);
        [(front, half), (rear, half), (front, -half), (rear, -half)]
    }

    /// Body mass each corner carries at rest, kg.
    pub fn corner_body_mass_kg(&self) -> [f64; 4] {
        let wheelbase = self.wheelbase_m();
        let front = 0.5 * self.body_mass_kg * self.cg_to_rear_axle_m / wheelbase;
        let rear = 0.5 * self.body_mass_kg * self.cg_to_front_axle_m / wheelbase;
        [front, rear, front, rear]
    }

    /// Unloaded suspension spring lengths l0_A,i = m_Ai·g/k_A + (z_A0 − z_R0), m: the car
    /// rests level at the printed heights (module docs).
    pub fn spring_free_lengths_m(&self) -> [f64; 4] {
        self.corner_body_mass_kg().map(|m| {
            m * GRAVITY_M_S2 / self.spring_n_m
                + (self.attachment_height_m - self.wheel_centre_height_m)
        })
    }

    /// Unloaded tyre lengths l0_R,i = (m_R + m_Ai)·g/k_R + (z_R0 − z_q0), m (z_q0 = 0).
    pub fn tyre_free_lengths_m(&self) -> [f64; 4] {
        self.corner_body_mass_kg().map(|m| {
            (self.wheel_mass_kg + m) * GRAVITY_M_S2 / self.tyre_n_m + self.wheel_centre_height_m
        })
    }

    /// Distance behind the front axle of each wheel, m (0 front, wheelbase rear).
    fn corner_lag_m(&self) -> [f64; 4] {
        let wheelbase = self.wheelbase_m();
        [0.0, wheelbase, 0.0, wheelbase]
    }
}

/// Generalised coordinates: [z_v (m), φ_v (rad), θ_v (rad), z_R1 … z_R4 (m)], absolute.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComfortState {
    /// Positions.
    pub position: [f64; 7],
    /// Their rates.
    pub velocity: [f64; 7],
}

impl ComfortState {
    fn axpy(&self, rate: &ComfortState, h: f64) -> ComfortState {
        let mut out = *self;
        for i in 0..7 {
            out.position[i] += h * rate.position[i];
            out.velocity[i] += h * rate.velocity[i];
        }
        out
    }
}

/// The seat point's vertical motion relative to rest.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SeatPointMotion {
    /// Displacement from rest, m (up).
    pub displacement_m: f64,
    /// Velocity, m/s.
    pub velocity_m_s: f64,
    /// Acceleration, m/s².
    pub acceleration_m_s2: f64,
}

/// Where a corner's suspension attachment is for the body at heave z_v, roll φ_v and pitch
/// θ_v (and their rates), with its lever arms ∂z_A/∂φ and ∂z_A/∂θ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CornerAttachment {
    /// Height z_A, m.
    pub height_m: f64,
    /// Its rate ż_A, m/s.
    pub rate_m_s: f64,
    /// ∂z_A/∂φ, m/rad: the roll moment of a vertical force at the corner per newton.
    pub lever_roll_m: f64,
    /// ∂z_A/∂θ, m/rad: the pitch moment per newton.
    pub lever_pitch_m: f64,
}

impl CornerAttachment {
    /// The attachment at (r_x, r_y) from the centre of gravity for body positions
    /// `[z_v, φ_v, θ_v]` and rates (eq. 3.68 with r_z0 = 0).
    #[inline]
    pub fn of(body: [f64; 3], body_rate: [f64; 3], r_x: f64, r_y: f64) -> Self {
        let (sin_roll, cos_roll) = body[1].sin_cos();
        let (sin_pitch, cos_pitch) = body[2].sin_cos();
        let lever_roll_m = cos_roll * cos_pitch * r_y;
        let lever_pitch_m = -cos_pitch * r_x - sin_roll * sin_pitch * r_y;
        Self {
            height_m: body[0] - sin_pitch * r_x + sin_roll * cos_pitch * r_y,
            rate_m_s: body_rate[0] + lever_roll_m * body_rate[1] + lever_pitch_m * body_rate[2],
            lever_roll_m,
            lever_pitch_m,
        }
    }
}

/// The seven-DOF body.
#[derive(Debug, Clone, PartialEq)]
pub struct ComfortModel {
    params: ComfortParams,
    corners_m: [(f64, f64); 4],
    lag_m: [f64; 4],
    spring_free_length_m: [f64; 4],
    tyre_free_length_m: [f64; 4],
    state: ComfortState,
    rest_seat_height_m: f64,
    acceleration: [f64; 7],
    tyre_force_n: [f64; 4],
}

impl ComfortModel {
    /// At rest on a flat road at height 0.
    pub fn new(params: ComfortParams) -> Self {
        let spring_free_length_m = params.spring_free_lengths_m();
        let tyre_free_length_m = params.tyre_free_lengths_m();
        let z_r = params.wheel_centre_height_m;
        let state = ComfortState {
            position: [params.attachment_height_m, 0.0, 0.0, z_r, z_r, z_r, z_r],
            velocity: [0.0; 7],
        };
        let mut model = Self {
            params,
            corners_m: params.corner_positions_m(),
            lag_m: params.corner_lag_m(),
            spring_free_length_m,
            tyre_free_length_m,
            state,
            rest_seat_height_m: 0.0,
            acceleration: [0.0; 7],
            tyre_force_n: [0.0; 4],
        };
        model.rest_seat_height_m = model.seat_height_m(&state);
        let (rate, tyres) = model.derivative_and_tyres(&state, [0.0; 4]);
        model.acceleration = rate.velocity;
        model.tyre_force_n = tyres;
        model
    }

    /// The parameters.
    pub fn params(&self) -> &ComfortParams {
        &self.params
    }

    /// The state.
    pub fn state(&self) -> &ComfortState {
        &self.state
    }

    /// Replace the state (tests, initial conditions).
    pub fn set_state(&mut self, state: ComfortState) {
        self.state = state;
    }

    /// Accelerations of the seven coordinates at the end of the last step.
    pub fn acceleration(&self) -> [f64; 7] {
        self.acceleration
    }

    /// Tyre forces T_1..4 at the end of the last step, N (up on the wheels).
    pub fn tyre_force_n(&self) -> [f64; 4] {
        self.tyre_force_n
    }

    /// Body heave from rest, m.
    pub fn heave_m(&self) -> f64 {
        self.state.position[0] - self.params.attachment_height_m
    }

    /// Body roll φ_v, rad (positive: right side down).
    pub fn roll_rad(&self) -> f64 {
        self.state.position[1]
    }

    /// Body pitch θ_v, rad (positive: nose down).
    pub fn pitch_rad(&self) -> f64 {
        self.state.position[2]
    }

    fn seat_height_m(&self, state: &ComfortState) -> f64 {
        let (x, y) = (self.params.seat_x_m, self.params.seat_y_m);
        let sin_roll = state.position[1].sin();
        let (sin_pitch, cos_pitch) = state.position[2].sin_cos();
        state.position[0] - sin_pitch * x + sin_roll * cos_pitch * y
    }

    /// The vertical motion of the seat point at the end of the last step.
    pub fn seat(&self) -> SeatPointMotion {
        let (x, y) = (self.params.seat_x_m, self.params.seat_y_m);
        let p = &self.state.position;
        let v = &self.state.velocity;
        let a = &self.acceleration;
        let (sin_roll, cos_roll) = p[1].sin_cos();
        let (sin_pitch, cos_pitch) = p[2].sin_cos();
        let d_roll = cos_roll * cos_pitch * y;
        let d_pitch = -cos_pitch * x - sin_roll * sin_pitch * y;
        let d_roll_roll = -sin_roll * cos_pitch * y;
        let d_roll_pitch = -cos_roll * sin_pitch * y;
        let d_pitch_pitch = sin_pitch * x - sin_roll * cos_pitch * y;
        SeatPointMotion {
            displacement_m: self.seat_height_m(&self.state) - self.rest_seat_height_m,
            velocity_m_s: v[0] + d_roll * v[1] + d_pitch * v[2],
            acceleration_m_s2: a[0]
                + d_roll * a[1]
                + d_pitch * a[2]
                + d_roll_roll * v[1] * v[1]
                + 2.0 * d_roll_pitch * v[1] * v[2]
                + d_pitch_pitch * v[2] * v[2],
        }
    }

    /// The rates of `state` with the road at `road_m` under wheels 1..4.
    #[inline]
    pub fn derivative(&self, state: &ComfortState, road_m: [f64; 4]) -> ComfortState {
        self.derivative_and_tyres(state, road_m).0
    }

    #[inline]
    fn derivative_and_tyres(
        &self,
        state: &ComfortState,
        road_m: [f64; 4],
    ) -> (ComfortState, [f64; 4]) {
        let p = &self.params;
        let q = &state.position;
        let qd = &state.velocity;
        let mut heave_force_n = -p.body_mass_kg * GRAVITY_M_S2;
        let mut roll_moment_nm = 0.0;
        let mut pitch_moment_nm = 0.0;
        let mut rate = ComfortState {
            position: *qd,
            velocity: [0.0; 7],
        };
        let mut tyres = [0.0; 4];
        for i in 0..4 {
            let (r_x, r_y) = self.corners_m[i];
            let corner = CornerAttachment::of([q[0], q[1], q[2]], [qd[0], qd[1], qd[2]], r_x, r_y);
            let (lever_roll, lever_pitch) = (corner.lever_roll_m, corner.lever_pitch_m);
            let (z_a, zd_a) = (corner.height_m, corner.rate_m_s);
            let (z_r, zd_r) = (q[3 + i], qd[3 + i]);
            let suspension_n = p.spring_n_m * (self.spring_free_length_m[i] - (z_a - z_r))
                + p.damper_n_s_m * (zd_r - zd_a);
            let tyre_n = (p.tyre_n_m * (self.tyre_free_length_m[i] - (z_r - road_m[i]))).max(0.0);
            tyres[i] = tyre_n;
            heave_force_n += suspension_n;
            roll_moment_nm += suspension_n * lever_roll;
            pitch_moment_nm += suspension_n * lever_pitch;
            rate.velocity[3 + i] = (tyre_n - suspension_n) / p.wheel_mass_kg - GRAVITY_M_S2;
        }
        rate.velocity[0] = heave_force_n / p.body_mass_kg;
        rate.velocity[1] = roll_moment_nm / p.roll_inertia_kg_m2;
        rate.velocity[2] = pitch_moment_nm / p.pitch_inertia_kg_m2;
        (rate, tyres)
    }

    /// The road heights under wheels 1..4 when the front axle is at `front_distance_m`.
    #[inline]
    pub fn road_under_wheels_m<R: RoadSurface + ?Sized>(
        &self,
        road: &R,
        front_distance_m: f64,
    ) -> [f64; 4] {
        let mut heights = [0.0; 4];
        for i in 0..4 {
            heights[i] = road.height_m(CORNER_TRACKS[i], front_distance_m - self.lag_m[i]);
        }
        heights
    }

    /// One RK4 step of `dt_s` while the front axle moves from `front_distance_m` at
    /// `speed_m_s` (constant over the step) on `road`.
    pub fn step<R: RoadSurface + ?Sized>(
        &mut self,
        road: &R,
        front_distance_m: f64,
        speed_m_s: f64,
        dt_s: f64,
    ) {
        let start = self.road_under_wheels_m(road, front_distance_m);
        let middle = self.road_under_wheels_m(road, front_distance_m + 0.5 * speed_m_s * dt_s);
        let end = self.road_under_wheels_m(road, front_distance_m + speed_m_s * dt_s);
        self.step_with_road(start, middle, end, dt_s);
    }

    /// One RK4 step of `dt_s` with the road heights under wheels 1..4 at the start, middle
    /// and end of the step.
    pub fn step_with_road(
        &mut self,
        start_m: [f64; 4],
        middle_m: [f64; 4],
        end_m: [f64; 4],
        dt_s: f64,
    ) {
        let s0 = self.state;
        let k1 = self.derivative(&s0, start_m);
        let k2 = self.derivative(&s0.axpy(&k1, 0.5 * dt_s), middle_m);
        let k3 = self.derivative(&s0.axpy(&k2, 0.5 * dt_s), middle_m);
        let k4 = self.derivative(&s0.axpy(&k3, dt_s), end_m);
        let mut next = s0;
        let h6 = dt_s / 6.0;
        for i in 0..7 {
            next.position[i] += h6
                * (k1.position[i] + 2.0 * k2.position[i] + 2.0 * k3.position[i] + k4.position[i]);
            next.velocity[i] += h6
                * (k1.velocity[i] + 2.0 * k2.velocity[i] + 2.0 * k3.velocity[i] + k4.velocity[i]);
        }
        self.state = next;
        let (rate, tyres) = self.derivative_and_tyres(&next, end_m);
        self.acceleration = rate.velocity;
        self.tyre_force_n = tyres;
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests;
