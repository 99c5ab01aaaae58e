//! # The 14-DOF two-track vehicle model (docs/models.md §4.4, eq. 3.71–3.78)
//!
//! ## Degrees of freedom
//! The sprung body has 6: position of its CG (x, y in the world, heave z from the static
//! equilibrium), Cardan angles ψ, θ, φ (`R = Rz(ψ)·Ry(θ)·Rx(φ)`, docs/models.md §0). Each wheel
//! has 2: its spin ρ̇ and its vertical travel z_R (world, from the static equilibrium).
//! Wheels are numbered as docs/models.md §4.2: 1 front left, 2 rear left, 3 front right,
//! 4 rear right (index 0–3 here). The body's velocities are kept as the CG's horizontal
//! velocity (u, v) in the yaw frame (road plane, x along the heading), its vertical
//! velocity w and its angular velocity ω = (p, q, r) in body axes, with
//! `ω = T_ω·(ψ̇, θ̇, φ̇)` (docs/models.md §4.4) turned back into Cardan rates to integrate the angles.
//!
//! ## Equations
//! - Linear momentum (eq. 3.71): the whole car (mass m = sprung + 4 unsprung) moves in the
//!   road plane under the tyre forces, drag and rolling resistance:
//!   `m·(u̇ − v·ψ̇) = ΣF_x`, `m·(v̇ + u·ψ̇) = ΣF_y`; the sprung body heaves under its springs:
//!   `m_s·ẇ = ΣF_s,i − m_s·g`.
//! - Angular momentum about the sprung CG, Euler's equations in body axes:
//!   `I·ω̇ + ω × (I·ω) = M`, `I = diag(I_x, I_y, I_z)`. Roll and pitch moments come from the
//!   forces the body carries: the suspension forces (vertical, at each corner) and the share
//!   `m_s/m` of the tyre's horizontal forces that accelerates the sprung mass, transmitted by
//!   the links at the roll-centre height (lateral) and pitch-centre height (longitudinal).
//!   The yaw moment of the full tyre forces drives the whole car's yaw inertia `I_z`.
//!   Spring forces act at the roll-centre height too, so a rolled body leans over its roll
//!   axis (the `m_s·g·(h − h_rc)·φ` destabilising moment of the single track) by geometry.
//! - Suspension, per corner: wheel rate spring `k_s`, damper `c_s`, anti-roll bar `k_b` on
//!   the left−right travel difference of the axle, acting along the world vertical between
//!   the wheel and the body corner. The part of the tyre's horizontal force the links carry
//!   (roll-centre and pitch-centre geometry) goes straight to the wheels as the vertical
//!   force pairs `±F_y,axle·h_rc/T` and `±ΣF_x·h_pc/(2L)`, so that the total load transfer is
//!   that of a rigid car (`m·a·h/T`, `m·a·h/L`) split between springs and links.
//! - Tyres: vertical spring `k_t` on the road height under the wheel, lifting off at zero
//!   load; horizontal forces by the combined-slip Magic Formula of `tyre` with a
//!   load-dependent peak `D·(1 − s·(Fz/Fz0 − 1))`; wheel spin `I_w·ρ̈ = T_drive − T_brake −
//!   r_w·F_x` (eq. 3.78). Slip is taken from the wheel's contact-point velocity in the road
//!   plane; the front wheels steer by `δ = δ_H / i_L` (both the same angle: no Ackermann).
//! - Drivetrain: front drive through an open differential (the axle torque of the single
//!   track, `throttle·(1 − clutch)·min(T_max·i·η, η·P_max/ω̄)` with ω̄ the mean front spin,
//!   split equally left/right). Brakes: `brake·T_max` split front/rear by
//!   `brake_front_share`, equally left/right. Drag and rolling resistance act at the CG
//!   (no pitch moment from them).
//!
//! ## Road
//! Each wheel samples its track (left wheels the left track) at its own travelled
//! distance: the rear wheels at the distance s the car has travelled, the front wheels at
//! s + wheelbase, so the rear axle sees the front profile delayed by wheelbase / speed and
//! every distance is ≥ 0.
//!
//! ## Road-induced motion, kept apart
//! A linear small-angle copy of the vertical dynamics (heave, roll, pitch, 4 wheel
//! verticals: the 7-DOF ride model of docs/models.md §4.2 with this car's springs, dampers, bars
//! and tyres) is driven by the road heights alone (module `road_response`). By
//! superposition (the suspension is linear) it is the road's share of the body motion. The
//! output reports the full model minus that share as the manoeuvre motion (specific force,
//! angles, rates), and the share's vertical specific force at the head (heave plus the roll
//! and pitch lever arms) as `road_vertical_acceleration_m_s2`. On a flat road the copy stays
//! exactly at rest and the output is the full model. The road's roll and pitch vibration is
//! not reported (VehicleMotion has a vertical channel only).
//!
//! ## Integration
//! Semi-implicit (symplectic) Euler at `tick / integration_substeps` (0.5 ms by default):
//! velocities first, then positions and angles with the new velocities. For the lightly
//! damped oscillators (body ~1.2 Hz, wheel hop ~13 Hz) it keeps the energy bounded
//! (explicit Euler would pump them up), its stability limit `h < 2/ω` is 24 ms for wheel
//! hop, it costs one force evaluation per sub-step, and its fixed points are exactly the
//! continuous equilibria. The stiff wheel spin is integrated linearly implicitly (module
//! `wheel`); the tyre slip damping at the slip speed floor and the wheel-hop frequency are
//! checked against the sub-step in [`TwoTrackModel::new`]. Below the slip speed floor the
//! slips divide by the floor: the tyre becomes a stiff damper at standstill, and with no
//! input every force is exactly zero, so the car standing still on a flat road neither
//! oscillates nor creeps. There is no reverse: forward speed and spins stay ≥ 0.

mod road_response;
#[cfg(test)]
mod tests;

use std::sync::Arc;

use efds_config::VehicleParams;
use efds_ride::surface::{FlatRoad, RoadSurface, RoadTrack};
use shared_types::{DriverInput, VehicleMotion};

use crate::steering::{FrontTyre, SteeringColumn, SteeringConstants};
use crate::tyre::MagicFormula;
use crate::wheel::{SpinStep, WheelInput};
use crate::{
    accept_input, wrap_angle, HeldInput, VehicleError, FLUSH_BELOW, GRAVITY_M_S2,
    MAX_TICK_PERIOD_S, STANDSTILL_SPEED_M_S,
};

use road_response::{RoadResponse, RoadResponseConstants};

/// Number of wheels.
const WHEELS: usize = 4;
/// The wheel across the axle from wheel i (1 ↔ 3, 2 ↔ 4).
const OPPOSITE: [usize; WHEELS] = [2, 3, 0, 1];
/// Front wheels (steered, driven).
const FRONT: [bool; WHEELS] = [true, false, true, false];
/// The road track under wheel i.
const TRACK: [RoadTrack; WHEELS] = [
    RoadTrack::Left,
    RoadTrack::Left,
    RoadTrack::Right,
    RoadTrack::Right,
];

/// Constants derived once from the parameters.
#[derive(Debug, Clone, Copy)]
struct Constants {
    tick_period_s: f64,
    substeps: u32,
    substep_s: f64,
    mass_kg: f64,
    sprung_mass_kg: f64,
    /// m_s / m: the share of the horizontal tyre force that accelerates the body.
    sprung_share: f64,
    /// Body inertias (I_x, I_y about the sprung CG; I_z of the whole car), kg·m².
    inertia_kg_m2: [f64; 3],
    wheelbase_m: f64,
    /// Wheel positions relative to the CG in body axes, m.
    wheel_x_m: [f64; WHEELS],
    wheel_y_m: [f64; WHEELS],
    /// Track width of wheel i's axle, m.
    track_m: [f64; WHEELS],
    /// Depth of the roll centre under the CG (the height where lateral and spring forces
    /// reach the body), m.
    roll_arm_m: f64,
    /// Depth of the pitch centre under the CG, m.
    pitch_arm_m: f64,
    roll_centre_height_m: f64,
    pitch_centre_height_m: f64,
    unsprung_mass_kg: [f64; WHEELS],
    spring_n_m: [f64; WHEELS],
    damper_ns_m: [f64; WHEELS],
    anti_roll_bar_n_m: [f64; WHEELS],
    tyre_vertical_n_m: f64,
    /// Static spring force on each body corner, N.
    static_spring_n: [f64; WHEELS],
    /// Static tyre load of each wheel, N.
    static_load_n: [f64; WHEELS],
    /// Distance ahead of the rear axle where wheel i meets the road, m.
    road_offset_m: [f64; WHEELS],
    spin: SpinStep,
    tyre: MagicFormula,
    lateral_b: [f64; WHEELS],
    load_sensitivity: f64,
    nominal_load_n: f64,
    spin_inertia_kg_m2: [f64; WHEELS],
    max_brake_nm: [f64; WHEELS],
    /// T_max·i·η: the front axle torque below the power limit, N·m.
    max_axle_torque_nm: f64,
    /// η·P_max: the power at the wheels, W.
    max_wheel_power_w: f64,
    drag_n_per_m2_s2: f64,
    rolling_resistance: f64,
    steering_ratio: f64,
    steer_limit_rad: f64,
    input_gain: f64,
    slip_speed_floor_m_s: f64,
    head_m: [f64; 3],
    steering: SteeringConstants,
}

impl Constants {
    fn new(params: &VehicleParams, tick_period_s: f64) -> Self {
        let t = &params.two_track;
        let substeps = params.integration_substeps.max(1);
        let substep_s = tick_period_s / f64::from(substeps);
        let wheelbase_m = params.wheelbase_m();
        let (l_f, l_r) = (params.cg_to_front_axle_m, params.cg_to_rear_axle_m);
        let by_axle = |front: f64, rear: f64| [front, rear, front, rear];
        let sprung_weight_n = params.sprung_mass_kg * GRAVITY_M_S2;
        let static_spring_n = by_axle(
            0.5 * sprung_weight_n * l_r / wheelbase_m,
            0.5 * sprung_weight_n * l_f / wheelbase_m,
        );
        let unsprung_mass_kg = by_axle(t.unsprung_mass_front_kg, t.unsprung_mass_rear_kg);
        let mut static_load_n = [0.0; WHEELS];
        for i in 0..WHEELS {
            static_load_n[i] = static_spring_n[i] + unsprung_mass_kg[i] * GRAVITY_M_S2;
        }
        let input_gain = if params.input_time_constant_s > 0.0 {
            1.0 - (-substep_s / params.input_time_constant_s).exp()
        } else {
            1.0
        };
        let half_front = 0.5 * t.front_track_m;
        let half_rear = 0.5 * t.rear_track_m;
        let mass_kg =
            params.sprung_mass_kg + 2.0 * (t.unsprung_mass_front_kg + t.unsprung_mass_rear_kg);
        Self {
            tick_period_s,
            substeps,
            substep_s,
            mass_kg,
            sprung_mass_kg: params.sprung_mass_kg,
            sprung_share: params.sprung_mass_kg / mass_kg,
            inertia_kg_m2: [
                params.roll_inertia_kg_m2,
                params.pitch_inertia_kg_m2,
                params.yaw_inertia_kg_m2,
            ],
            wheelbase_m,
            wheel_x_m: by_axle(l_f, -l_r),
            wheel_y_m: [half_front, half_rear, -half_front, -half_rear],
            track_m: by_axle(t.front_track_m, t.rear_track_m),
            roll_arm_m: params.cg_height_m - params.roll_centre_height_m,
            pitch_arm_m: params.cg_height_m - params.pitch_centre_height_m,
            roll_centre_height_m: params.roll_centre_height_m,
            pitch_centre_height_m: params.pitch_centre_height_m,
            unsprung_mass_kg,
            spring_n_m: by_axle(t.spring_rate_front_n_m, t.spring_rate_rear_n_m),
            damper_ns_m: by_axle(t.damper_rate_front_ns_m, t.damper_rate_rear_ns_m),
            anti_roll_bar_n_m: by_axle(t.anti_roll_bar_front_n_m, t.anti_roll_bar_rear_n_m),
            tyre_vertical_n_m: t.tyre_vertical_stiffness_n_m,
            static_spring_n,
            static_load_n,
            road_offset_m: by_axle(wheelbase_m, 0.0),
            spin: SpinStep {
                step_s: substep_s,
                wheel_radius_m: params.wheel_radius_m,
                slip_speed_floor_m_s: params.slip_speed_floor_m_s,
            },
            tyre: MagicFormula {
                longitudinal_b: params.tyre_longitudinal_b,
                c: params.tyre_c,
                d: params.tyre_d,
                e: params.tyre_e,
                friction: params.road_friction_coefficient,
            },
            lateral_b: by_axle(params.tyre_lateral_b_front, params.tyre_lateral_b_rear),
            load_sensitivity: t.tyre_load_sensitivity,
            nominal_load_n: t.tyre_nominal_load_n,
            spin_inertia_kg_m2: by_axle(
                0.5 * params.front_axle_spin_inertia_kg_m2,
                0.5 * params.rear_axle_spin_inertia_kg_m2,
            ),
            max_brake_nm: by_axle(
                0.5 * params.brake_max_torque_nm * params.brake_front_share,
                0.5 * params.brake_max_torque_nm * (1.0 - params.brake_front_share),
            ),
            max_axle_torque_nm: params.engine_max_torque_nm
                * params.drivetrain_ratio
                * params.drivetrain_efficiency,
            max_wheel_power_w: params.engine_max_power_w * params.drivetrain_efficiency,
            drag_n_per_m2_s2: 0.5 * params.air_density_kg_m3 * params.drag_area_m2,
            rolling_resistance: params.rolling_resistance_coefficient,
            steering_ratio: params.steering_ratio,
            steer_limit_rad: params.front_steer_limit_rad(),
            input_gain,
            slip_speed_floor_m_s: params.slip_speed_floor_m_s,
            head_m: params.head_position_m,
            steering: SteeringConstants::new(
                &params.steering,
                params.wheel_radius_m,
                t.tyre_vertical_stiffness_n_m,
                params.steering_ratio,
                params.front_steer_limit_rad(),
            ),
        }
    }

    /// The tyre of a wheel at normal load `load_n`: the peak factor falls with the load.
    fn tyre_at(&self, load_n: f64) -> MagicFormula {
        let scale = (1.0 - self.load_sensitivity * (load_n / self.nominal_load_n - 1.0)).max(0.0);
        MagicFormula {
            d: self.tyre.d * scale,
            ..self.tyre
        }
    }

    /// Cornering stiffness `μ·B·C·D(Fz)·Fz` of wheel i at its static load, N/rad.
    fn static_cornering_stiffness_n_rad(&self, wheel: usize) -> f64 {
        let load_n = self.static_load_n[wheel];
        let tyre = self.tyre_at(load_n);
        tyre.friction * tyre.d * tyre.c * self.lateral_b[wheel] * load_n
    }

    /// The fastest explicit mode, 1/s: tyre slip damping at the slip speed floor
    /// (lateral, yaw, and the body's share of the longitudinal slip) and wheel hop.
    fn stiffest_explicit_rate_1_s(&self) -> f64 {
        let floor = self.slip_speed_floor_m_s;
        let (mut lateral, mut yaw, mut longitudinal) = (0.0, 0.0, 0.0);
        for i in 0..WHEELS {
            let cornering = self.static_cornering_stiffness_n_rad(i);
            lateral += cornering / (self.mass_kg * floor);
            yaw +=
                cornering * self.wheel_x_m[i] * self.wheel_x_m[i] / (self.inertia_kg_m2[2] * floor);
            let tyre = self.tyre_at(self.static_load_n[i]);
            longitudinal +=
                tyre.friction * tyre.d * tyre.c * tyre.longitudinal_b * self.static_load_n[i]
                    / (self.mass_kg * floor);
        }
        let mut hop = 0.0_f64;
        for i in 0..WHEELS {
            let stiffness =
                self.tyre_vertical_n_m + self.spring_n_m[i] + 2.0 * self.anti_roll_bar_n_m[i];
            hop = hop.max((stiffness / self.unsprung_mass_kg[i]).sqrt());
        }
        (lateral + yaw).max(longitudinal).max(hop)
    }

    /// Front axle torque of the drive at mean front spin `spin_rad_s` ≥ 0, full throttle.
    fn full_drive_torque_nm(&self, spin_rad_s: f64) -> f64 {
        if spin_rad_s * self.max_axle_torque_nm > self.max_wheel_power_w {
            self.max_wheel_power_w / spin_rad_s
        } else {
            self.max_axle_torque_nm
        }
    }
}

/// The integrated state. Heave, wheel travel and spring deflections are deviations from
/// the static equilibrium on a level road.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct State {
    position_x_m: f64,
    position_y_m: f64,
    /// Heave of the CG above its static height, m.
    heave_m: f64,
    yaw_rad: f64,
    pitch_rad: f64,
    roll_rad: f64,
    /// Forward speed u of the CG in the yaw frame, m/s, ≥ 0.
    forward_m_s: f64,
    /// Lateral speed v of the CG in the yaw frame, m/s.
    lateral_m_s: f64,
    /// Vertical speed of the CG, m/s.
    heave_m_s: f64,
    /// Angular velocity (p, q, r) in body axes, rad/s.
    omega_rad_s: [f64; 3],
    /// Wheel spins, rad/s, ≥ 0.
    spin_rad_s: [f64; WHEELS],
    /// Wheel vertical travel, m (world z, up).
    wheel_z_m: [f64; WHEELS],
    wheel_z_m_s: [f64; WHEELS],
    /// Distance the car has travelled (the rear wheels' road distance), m.
    travelled_m: f64,
    /// Low-passed input.
    steering_wheel_angle_rad: f64,
    throttle_ratio: f64,
    brake_ratio: f64,
    clutch_ratio: f64,
    /// Values of the last sub-step (outputs).
    front_steer_rad: f64,
    /// CG acceleration: yaw-frame horizontal (x, y) and world vertical, m/s².
    acceleration_m_s2: [f64; 3],
    /// ω̇ in body axes, rad/s².
    omega_dot_rad_s2: [f64; 3],
    /// Tyre normal loads, N.
    normal_load_n: [f64; WHEELS],
    /// The last accepted input, held over a rejected field.
    held: HeldInput,
    /// The steering column (the angle the tyres see, the felt torque).
    column: SteeringColumn,
}

/// The 14-DOF two-track model: a pure core, stepped once per tick.
#[derive(Clone)]
pub struct TwoTrackModel {
    constants: Constants,
    initial: State,
    state: State,
    road_response: RoadResponse,
    road: Arc<dyn RoadSurface>,
    tick: u64,
    input_faults: u64,
}

impl std::fmt::Debug for TwoTrackModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TwoTrackModel")
            .field("constants", &self.constants)
            .field("state", &self.state)
            .field("road_response", &self.road_response)
            .field("tick", &self.tick)
            .field("input_faults", &self.input_faults)
            .finish_non_exhaustive()
    }
}

impl TwoTrackModel {
    /// A model at rest (or rolling at `initial_speed_m_s`) in its static equilibrium on a
    /// flat road, for ticks of `tick_period_s`. Validates the parameters and that the
    /// integration sub-step is stable.
    pub fn new(params: &VehicleParams, tick_period_s: f64) -> Result<Self, VehicleError> {
        params.validate()?;
        if !(tick_period_s.is_finite() && tick_period_s > 0.0 && tick_period_s <= MAX_TICK_PERIOD_S)
        {
            return Err(VehicleError::InvalidTickPeriod { tick_period_s });
        }
        let constants = Constants::new(params, tick_period_s);
        let max_substep_s = 1.0 / constants.stiffest_explicit_rate_1_s();
        if constants.substep_s > max_substep_s {
            return Err(VehicleError::SubstepTooLong {
                substep_s: constants.substep_s,
                max_substep_s,
            });
        }
        let spin_rad_s = params.initial_speed_m_s / params.wheel_radius_m;
        let initial = State {
            forward_m_s: params.initial_speed_m_s,
            spin_rad_s: [spin_rad_s; WHEELS],
            normal_load_n: constants.static_load_n,
            held: HeldInput {
                drive_engaged: true,
                ..HeldInput::default()
            },
            ..State::default()
        };
        let road_response = RoadResponse::new(RoadResponseConstants {
            step_s: constants.substep_s,
            sprung_mass_kg: constants.sprung_mass_kg,
            roll_inertia_kg_m2: constants.inertia_kg_m2[0],
            pitch_inertia_kg_m2: constants.inertia_kg_m2[1],
            gravity_moment_arm_m: constants.roll_arm_m,
            wheel_x_m: constants.wheel_x_m,
            wheel_y_m: constants.wheel_y_m,
            unsprung_mass_kg: constants.unsprung_mass_kg,
            spring_n_m: constants.spring_n_m,
            damper_ns_m: constants.damper_ns_m,
            anti_roll_bar_n_m: constants.anti_roll_bar_n_m,
            tyre_vertical_n_m: constants.tyre_vertical_n_m,
            head_m: constants.head_m,
        });
        Ok(Self {
            constants,
            initial,
            state: initial,
            road_response,
            road: Arc::new(FlatRoad),
            tick: 0,
            input_faults: 0,
        })
    }

    /// The road under the wheels (default: flat).
    pub fn set_road(&mut self, road: Arc<dyn RoadSurface>) {
        self.road = road;
    }

    /// Advance one tick with the held driver input; returns the motion at the end of the tick.
    pub fn step(&mut self, input: &DriverInput) -> VehicleMotion {
        let held = accept_input(input, &self.state.held, &mut self.input_faults);
        self.state.held = held;
        for _ in 0..self.constants.substeps {
            self.substep(&held);
        }
        self.tick = self.tick.saturating_add(1);
        self.motion()
    }

    /// Back to the initial state (time, position, speed, input filter and counters).
    pub fn reset(&mut self) {
        self.state = self.initial;
        self.road_response.reset();
        self.tick = 0;
        self.input_faults = 0;
    }

    /// Forward speed over ground along the vehicle's x axis, m/s.
    pub fn speed_m_s(&self) -> f64 {
        self.state.forward_m_s
    }

    /// Ticks whose input had a non-finite field or a pedal outside 0…1.
    pub fn input_fault_count(&self) -> u64 {
        self.input_faults
    }

    /// Let go of the steering wheel or take it again (see
    /// [`crate::VehicleModel::set_hands_off`]).
    pub fn set_hands_off(&mut self, hands_off: bool) {
        self.state.column.set_hands_off(hands_off);
    }

    /// The steering column after the last tick.
    pub fn steering_column(&self) -> SteeringColumn {
        self.state.column
    }

    fn substep(&mut self, held: &HeldInput) {
        let k = self.constants;
        let h = k.substep_s;
        let floor = k.slip_speed_floor_m_s;
        let mut s = self.state;

        s.steering_wheel_angle_rad +=
            k.input_gain * (held.steering_wheel_angle_rad - s.steering_wheel_angle_rad);
        s.throttle_ratio += k.input_gain * (held.throttle_ratio - s.throttle_ratio);
        s.brake_ratio += k.input_gain * (held.brake_ratio - s.brake_ratio);
        s.clutch_ratio += k.input_gain * (held.clutch_ratio - s.clutch_ratio);
        let wheel_angle_rad = s.column.angle_for_substep(s.steering_wheel_angle_rad, h);
        let steer_rad =
            (wheel_angle_rad / k.steering_ratio).clamp(-k.steer_limit_rad, k.steer_limit_rad);
        let (sin_steer, cos_steer) = steer_rad.sin_cos();

        let (sin_roll, cos_roll) = s.roll_rad.sin_cos();
        let (sin_pitch, cos_pitch) = s.pitch_rad.sin_cos();
        // Third row of R: world z of a body-axes vector.
        let row_z = [-sin_pitch, sin_roll * cos_pitch, cos_roll * cos_pitch];
        let omega = s.omega_rad_s;
        let yaw_rate = (sin_roll * omega[1] + cos_roll * omega[2]) / cos_pitch;

        // Road under each wheel.
        let mut road_m = [0.0; WHEELS];
        for (i, height) in road_m.iter_mut().enumerate() {
            *height = self
                .road
                .height_m(TRACK[i], s.travelled_m + k.road_offset_m[i]);
        }

        // Suspension: deflection (wheel up relative to the body corner) and its rate.
        let mut deflection_m = [0.0; WHEELS];
        let mut deflection_m_s = [0.0; WHEELS];
        for i in 0..WHEELS {
            let corner = [k.wheel_x_m[i], k.wheel_y_m[i], -k.roll_arm_m];
            let corner_z = s.heave_m + dot(row_z, corner) + k.roll_arm_m;
            let corner_z_m_s = s.heave_m_s + dot(row_z, cross(omega, corner));
            deflection_m[i] = s.wheel_z_m[i] - corner_z;
            deflection_m_s[i] = s.wheel_z_m_s[i] - corner_z_m_s;
        }
        // Spring, damper and bar force on each body corner beyond the static one, N (up).
        let mut suspension_n = [0.0; WHEELS];
        for i in 0..WHEELS {
            suspension_n[i] = k.spring_n_m[i] * deflection_m[i]
                + k.damper_ns_m[i] * deflection_m_s[i]
                + k.anti_roll_bar_n_m[i] * (deflection_m[i] - deflection_m[OPPOSITE[i]]);
        }

        // Tyres: normal loads, then the spin step and the horizontal forces.
        let mut load_n = [0.0; WHEELS];
        for i in 0..WHEELS {
            load_n[i] =
                (k.static_load_n[i] + k.tyre_vertical_n_m * (road_m[i] - s.wheel_z_m[i])).max(0.0);
        }
        let mean_front_spin = 0.5 * (s.spin_rad_s[0] + s.spin_rad_s[2]);
        let axle_drive_nm = if held.drive_engaged {
            s.throttle_ratio * (1.0 - s.clutch_ratio) * k.full_drive_torque_nm(mean_front_spin)
        } else {
            0.0
        };
        let (u, v) = (s.forward_m_s, s.lateral_m_s);
        let mut force_x_n = [0.0; WHEELS];
        let mut force_y_n = [0.0; WHEELS];
        let mut new_spin = [0.0; WHEELS];
        // The front wheels' moments about their steer axes (left, right), N·m.
        let mut steer_axis_nm = [0.0; 2];
        for i in 0..WHEELS {
            let contact_x = u - yaw_rate * k.wheel_y_m[i];
            let contact_y = v + yaw_rate * k.wheel_x_m[i];
            let (sin_d, cos_d) = if FRONT[i] {
                (sin_steer, cos_steer)
            } else {
                (0.0, 1.0)
            };
            let wheel_forward = contact_x * cos_d + contact_y * sin_d;
            let wheel_lateral = -contact_x * sin_d + contact_y * cos_d;
            let slip_angle = (-wheel_lateral / wheel_forward.abs().max(floor)).atan();
            let tyre = k.tyre_at(load_n[i]);
            let step = k.spin.step(
                &tyre,
                &WheelInput {
                    spin_rad_s: s.spin_rad_s[i],
                    wheel_forward_m_s: wheel_forward,
                    slip_angle_rad: slip_angle,
                    normal_load_n: load_n[i],
                    lateral_b: k.lateral_b[i],
                    spin_inertia_kg_m2: k.spin_inertia_kg_m2[i],
                    drive_nm: if FRONT[i] { 0.5 * axle_drive_nm } else { 0.0 },
                    brake_nm: s.brake_ratio * k.max_brake_nm[i],
                },
            );
            new_spin[i] = step.spin_rad_s;
            if FRONT[i] {
                let (cornering_n_rad, peak_n) =
                    tyre.cornering_stiffness_and_peak_n(k.lateral_b[i], load_n[i]);
                steer_axis_nm[usize::from(k.wheel_y_m[i] < 0.0)] =
                    k.steering.steer_axis_moment_nm(&FrontTyre {
                        lateral_force_n: step.lateral_n,
                        slip_angle_rad: slip_angle,
                        normal_load_n: load_n[i],
                        cornering_stiffness_n_rad: cornering_n_rad,
                        peak_force_n: peak_n,
                    });
            }
            force_x_n[i] = step.longitudinal_n * cos_d - step.lateral_n * sin_d;
            force_y_n[i] = step.longitudinal_n * sin_d + step.lateral_n * cos_d;
        }

        // The whole car in the road plane.
        let total_load_n: f64 = load_n.iter().sum();
        let drag_n = k.drag_n_per_m2_s2 * u * u;
        let rolling_n = k.rolling_resistance * total_load_n * (u / floor).clamp(0.0, 1.0);
        let tyre_x_n: f64 = force_x_n.iter().sum();
        let tyre_y_n: f64 = force_y_n.iter().sum();
        let acceleration_x = (tyre_x_n - drag_n - rolling_n) / k.mass_kg;
        let acceleration_y = tyre_y_n / k.mass_kg;
        let acceleration_z = suspension_n.iter().sum::<f64>() / k.sprung_mass_kg;

        // Moments on the body in body axes.
        let mut moment = [0.0; 3];
        let mut yaw_moment_nm = 0.0;
        for i in 0..WHEELS {
            let (x, y) = (k.wheel_x_m[i], k.wheel_y_m[i]);
            // Vertical spring force and the body's share of the lateral force, at the
            // roll centre under the corner. The static spring force's moment at level
            // attitude (zero by the static balance) is taken out exactly.
            let spring_n = k.static_spring_n[i] + suspension_n[i];
            let at_roll_centre = tilt_to_body(
                sin_roll,
                cos_roll,
                sin_pitch,
                cos_pitch,
                [0.0, k.sprung_share * force_y_n[i], spring_n],
            );
            let arm = [x, y, -k.roll_arm_m];
            let m = cross(arm, at_roll_centre);
            // The body's share of the longitudinal force, at the pitch centre.
            let at_pitch_centre = tilt_to_body(
                sin_roll,
                cos_roll,
                sin_pitch,
                cos_pitch,
                [k.sprung_share * force_x_n[i], 0.0, 0.0],
            );
            let mp = cross([x, y, -k.pitch_arm_m], at_pitch_centre);
            let level = [y * k.static_spring_n[i], -x * k.static_spring_n[i]];
            moment[0] += m[0] + mp[0] - level[0];
            moment[1] += m[1] + mp[1] - level[1];
            yaw_moment_nm += x * force_y_n[i] - y * force_x_n[i];
        }
        moment[2] = yaw_moment_nm;
        let inertia = k.inertia_kg_m2;
        let momentum = [
            inertia[0] * omega[0],
            inertia[1] * omega[1],
            inertia[2] * omega[2],
        ];
        let gyroscopic = cross(omega, momentum);
        let omega_dot = [
            (moment[0] - gyroscopic[0]) / inertia[0],
            (moment[1] - gyroscopic[1]) / inertia[1],
            (moment[2] - gyroscopic[2]) / inertia[2],
        ];

        // Wheels: tyre load beyond the static one, minus the suspension force, plus the
        // link forces (roll-centre and pitch-centre share of the load transfer).
        let mut wheel_acceleration = [0.0; WHEELS];
        for i in 0..WHEELS {
            let axle_y_n = force_y_n[i] + force_y_n[OPPOSITE[i]];
            let lateral_link_n =
                k.wheel_y_m[i].signum() * axle_y_n * k.roll_centre_height_m / k.track_m[i];
            let longitudinal_link_n =
                if FRONT[i] { 0.5 } else { -0.5 } * tyre_x_n * k.pitch_centre_height_m
                    / k.wheelbase_m;
            wheel_acceleration[i] = (load_n[i] - k.static_load_n[i] - suspension_n[i]
                + lateral_link_n
                + longitudinal_link_n)
                / k.unsprung_mass_kg[i];
        }

        // Semi-implicit Euler: velocities, then positions and angles.
        s.forward_m_s = (u + h * (acceleration_x + v * yaw_rate)).max(0.0);
        s.lateral_m_s = v + h * (acceleration_y - u * yaw_rate);
        s.heave_m_s += h * acceleration_z;
        for (axis, rate) in s.omega_rad_s.iter_mut().enumerate() {
            *rate += h * omega_dot[axis];
        }
        for i in 0..WHEELS {
            s.wheel_z_m_s[i] += h * wheel_acceleration[i];
            s.wheel_z_m[i] += h * s.wheel_z_m_s[i];
        }
        s.spin_rad_s = new_spin;

        let [p, q, r] = s.omega_rad_s;
        let new_yaw_rate = (sin_roll * q + cos_roll * r) / cos_pitch;
        let pitch_rate = cos_roll * q - sin_roll * r;
        let roll_rate = p + sin_pitch * new_yaw_rate;
        s.yaw_rad = wrap_angle(s.yaw_rad + h * new_yaw_rate);
        s.pitch_rad += h * pitch_rate;
        s.roll_rad += h * roll_rate;
        s.heave_m += h * s.heave_m_s;
        let (sin_yaw, cos_yaw) = s.yaw_rad.sin_cos();
        s.position_x_m += h * (s.forward_m_s * cos_yaw - s.lateral_m_s * sin_yaw);
        s.position_y_m += h * (s.forward_m_s * sin_yaw + s.lateral_m_s * cos_yaw);
        s.travelled_m += h * s.forward_m_s;

        s.column.finish_substep(&k.steering, steer_axis_nm, u, h);
        s.front_steer_rad = steer_rad;
        s.acceleration_m_s2 = [acceleration_x, acceleration_y, acceleration_z];
        s.omega_dot_rad_s2 = omega_dot;
        s.normal_load_n = load_n;
        flush_subnormal(&mut s);
        self.state = s;
        self.road_response.step(&road_m);
    }

    fn motion(&self) -> VehicleMotion {
        let k = &self.constants;
        let s = &self.state;
        let (sin_roll, cos_roll) = s.roll_rad.sin_cos();
        let (sin_pitch, cos_pitch) = s.pitch_rad.sin_cos();
        let [a_x, a_y, a_z] = s.acceleration_m_s2;
        let at_cg = tilt_to_body(
            sin_roll,
            cos_roll,
            sin_pitch,
            cos_pitch,
            [a_x, a_y, a_z + GRAVITY_M_S2],
        );
        let omega = s.omega_rad_s;
        let omega_dot = s.omega_dot_rad_s2;
        let tangential = cross(omega_dot, k.head_m);
        let centripetal = cross(omega, cross(omega, k.head_m));
        let road = self.road_response.output();
        let mut specific_force = [0.0; 3];
        for axis in 0..3 {
            specific_force[axis] = at_cg[axis] + tangential[axis] + centripetal[axis]
                - road.specific_force_head_m_s2[axis];
        }
        let standstill = s.forward_m_s < STANDSTILL_SPEED_M_S;
        VehicleMotion {
            // The tick count is exact in f64 up to 2^53 ticks (285 000 years at 1 ms).
            t_s: self.tick as f64 * k.tick_period_s,
            specific_force_head_m_s2: specific_force,
            angular_velocity_rad_s: [
                omega[0] - road.roll_rate_rad_s,
                omega[1] - road.pitch_rate_rad_s,
                omega[2],
            ],
            angular_acceleration_rad_s2: [
                omega_dot[0] - road.roll_acceleration_rad_s2,
                omega_dot[1] - road.pitch_acceleration_rad_s2,
                omega_dot[2],
            ],
            roll_rad: s.roll_rad - road.roll_rad,
            pitch_rad: s.pitch_rad - road.pitch_rad,
            yaw_rad: s.yaw_rad,
            speed_m_s: s.forward_m_s,
            position_world_m: [s.position_x_m, s.position_y_m],
            // Meaningless while crawling: reported as 0 at standstill.
            sideslip_rad: if standstill {
                0.0
            } else {
                s.lateral_m_s.atan2(s.forward_m_s)
            },
            road_vertical_acceleration_m_s2: road.specific_force_head_m_s2[2],
            front_steer_angle_rad: s.front_steer_rad,
            standstill: u32::from(standstill),
            steering_wheel_torque_nm: s.column.torque_nm,
            ..VehicleMotion::default()
        }
    }
}

/// A vector given in the yaw frame (x, y in the road plane, z up) in body axes:
/// `Rx(φ)ᵀ·Ry(θ)ᵀ·v`.
fn tilt_to_body(
    sin_roll: f64,
    cos_roll: f64,
    sin_pitch: f64,
    cos_pitch: f64,
    v: [f64; 3],
) -> [f64; 3] {
    let pitched_x = cos_pitch * v[0] - sin_pitch * v[2];
    let pitched_z = sin_pitch * v[0] + cos_pitch * v[2];
    [
        pitched_x,
        cos_roll * v[1] + sin_roll * pitched_z,
        -sin_roll * v[1] + cos_roll * pitched_z,
    ]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Decaying oscillations would otherwise end in subnormal numbers (slow on x86).
fn flush_subnormal(s: &mut State) {
    let flush = |value: &mut f64| {
        if value.abs() < FLUSH_BELOW {
            *value = 0.0;
        }
    };
    for value in [
        &mut s.heave_m,
        &mut s.pitch_rad,
        &mut s.roll_rad,
        &mut s.forward_m_s,
        &mut s.lateral_m_s,
        &mut s.heave_m_s,
        &mut s.steering_wheel_angle_rad,
        &mut s.throttle_ratio,
        &mut s.brake_ratio,
        &mut s.clutch_ratio,
    ] {
        flush(value);
    }
    for value in s
        .omega_rad_s
        .iter_mut()
        .chain(s.spin_rad_s.iter_mut())
        .chain(s.wheel_z_m.iter_mut())
        .chain(s.wheel_z_m_s.iter_mut())
    {
        flush(value);
    }
}
