//! # The vehicle core
//!
//! The vehicle stage turns the held driver input into the motion felt at the driver's
//! head, once per tick (1 ms). [`VehicleModel`] runs one of two cores, chosen by
//! `[vehicle] model`:
//!
//! - `"two-track"` (default): the 14-DOF two-track model of docs/models.md §4.4, module
//!   [`two_track`] (body 6 DOF, 4 wheel spins, 4 wheel verticals on the road of
//!   [`VehicleModel::set_road`]); its documentation and docs/vehicle-model.md describe it.
//! - `"single-track"`: the nonlinear single-track model with load-transfer roll and pitch,
//!   [`SingleTrackModel`], described below. The road does not reach it (flat road).
//!
//! # The single-track core
//!
//! ## States
//! World position (x, y) of the CG and heading ψ; forward and lateral speed (u, v) and yaw
//! rate r in the yaw frame (the road plane, x along the heading); spin ω of the front and
//! rear axle; body roll φ and pitch θ with their rates; the low-passed driver input.
//!
//! ## Forces
//! - Tyres (module `tyre`): one Magic Formula tyre per axle on slip angle and slip ratio with
//!   combined slip on the normalised slip vector. Normal loads are the static distribution
//!   plus the longitudinal load transfer `m·a_x·h/L`, with `a_x` of the previous sub-step
//!   (the loads depend on the acceleration they produce; the loop gain is at most
//!   μ·h/L ≈ 0.24, so the one-sub-step lag is stable).
//! - Drivetrain: front-wheel drive. Wheel torque `throttle·(1 − clutch)·min(T_max·i·η,
//!   η·P_max/ω)`: the engine's torque limit in the one modelled gear `i`, and above the speed
//!   where that reaches the power limit, ideal shifting on the power limit. Gear ≤ 0 is
//!   neutral (no reverse in this version).
//! - Brakes: `brake·T_brake,max` split front/rear by `brake_front_share`, as dry friction on
//!   the wheel: a brake that can hold the wheel holds it at exactly zero spin.
//! - Aerodynamic drag `½·ρ·c_w·A·u²` and rolling resistance `f_r·(Fz_f + Fz_r)` on the body;
//!   the rolling resistance fades in linearly below the slip speed floor so that it cannot
//!   push a stopped car backwards.
//! - Steering: front road-wheel angle `δ = δ_H / i_L`, limited to the rack's end stop;
//!   the steering-wheel torque from the front tyres' aligning moments (module [`steering`]),
//!   and with hands off the steering wheel's own motion instead of the driver's angle.
//!   The input arrives every 20 ms and is held; every input channel passes a first-order
//!   low-pass (`input_time_constant_s`, exact discretisation) so that the 20 ms staircase
//!   does not reach the platform as a jerk train.
//!
//! ## Roll and pitch
//! The sprung mass rolls about the roll axis and pitches about the pitch centre as damped
//! second-order systems driven by the CG's lateral and longitudinal acceleration:
//!
//! ```text
//! I_φ·φ̈ = m_s·h_φ·a_y − (k_φ − m_s·g·h_φ)·φ − c_φ·φ̇,      h_φ = h − h_roll centre
//! I_θ·θ̈ = −m_s·h_θ·a_x − (k_θ − m_s·g·h_θ)·θ − c_θ·θ̇,     h_θ = h − h_pitch centre
//! ```
//!
//! (small angles; the gravity term is the body leaning over its axis). Their static
//! balances, `φ = m_s·h_φ·a_y/(k_φ − m_s·g·h_φ)` and `θ = −m_s·h_θ·a_x/(k_θ − m_s·g·h_θ)`,
//! are the tested closed forms. Braking (a_x < 0) pitches the nose down (θ > 0); a left
//! turn (a_y > 0) rolls the right side down (φ > 0). Roll and pitch do not feed back into
//! the tyre forces in this version (no lateral load transfer in a single track).
//!
//! ## Output
//! [`VehicleMotion`]: the specific force at the driver's head (`f = a − g_vec` in body
//! axes, with the head's lever arm to the CG and gravity seen through roll and pitch;
//! standing still on the level road: (0, 0, +9.81) m/s²), the body's angular velocity and
//! acceleration in body axes, the angles, speed, position, sideslip and steer angle. The
//! road is flat in this version: `road_vertical_acceleration_m_s2` is 0. The header is
//! left at its default: the process shell fills it. Accelerations are those of the last
//! integration sub-step of the tick.
//!
//! ## Low speed
//! Slip angle and slip ratio divide by the wheel's speed; below `slip_speed_floor_m_s`
//! they divide by the floor instead, which turns the tyre into a stiff damper around
//! standstill rather than a singularity. Standing still with no input every force is
//! exactly zero, so the model neither oscillates nor creeps. The forward speed is kept
//! ≥ 0 and the wheels never spin backwards: there is no reverse in this version, and
//! braking ends at zero speed.
//!
//! ## Integration
//! Semi-implicit (symplectic) Euler at `tick / integration_substeps`: velocities first,
//! then positions and angles with the new velocities. It keeps the body oscillators'
//! energy bounded, costs one force evaluation per sub-step, and its fixed points are
//! exactly the continuous equilibria, so steady states carry no integration bias. The
//! wheel spin is the one stiff mode (its time constant `I_w·v/(r_w²·C_x)` falls below
//! 0.1 ms near standstill): it is integrated linearly implicitly, with the tyre force
//! linearised in ω (`(I_w + h·r_w·∂F_x/∂ω)·Δω = h·(T − r_w·F_x)`), which is
//! unconditionally stable on the stable side of the tyre curve; the brake is applied
//! as dry friction after that step. The body sees the linearised force of the new spin,
//! so wheel and body exchange the same force. The remaining explicit modes (lateral and
//! yaw slip damping, at most `ΣC/(m·v_floor) + ΣC·l²/(I_z·v_floor)` ≈ 660 1/s with the
//! defaults) are checked against the sub-step in [`VehicleModel::new`].

pub mod external_relay;
mod input_hold;
mod kinematics;
mod single_track;
pub mod steering;
pub mod two_track;
mod tyre;
mod wheel;

use std::sync::Arc;

use efds_config::{ConfigError, VehicleModelKind, VehicleParams};
use efds_ride::surface::RoadSurface;
use shared_types::{DriverInput, VehicleMotion};

pub use input_hold::{InputHold, TickInput};
use kinematics::BodyAngles;
pub use single_track::SingleTrackModel;
use two_track::TwoTrackModel;
use tyre::MagicFormula;
use wheel::{SpinStep, WheelInput as AxleInput, WheelStep as AxleStep};

/// The vehicle model of the pipeline: the core `[vehicle] model` selects, behind one API.
#[derive(Debug, Clone)]
pub struct VehicleModel {
    core: Core,
}

#[derive(Debug, Clone)]
enum Core {
    // Boxed: both are large (about 1 and 2 kB) and of different sizes.
    SingleTrack(Box<SingleTrackModel>),
    TwoTrack(Box<TwoTrackModel>),
}

impl VehicleModel {
    /// A model at rest (or rolling at `initial_speed_m_s`) for ticks of `tick_period_s`
    /// (1 ms in the pipeline), on a flat road. Validates the parameters and that the
    /// integration sub-step is stable.
    pub fn new(params: &VehicleParams, tick_period_s: f64) -> Result<Self, VehicleError> {
        let core = match params.model {
            VehicleModelKind::SingleTrack => {
                Core::SingleTrack(Box::new(SingleTrackModel::new(params, tick_period_s)?))
            }
            VehicleModelKind::TwoTrack => {
                Core::TwoTrack(Box::new(TwoTrackModel::new(params, tick_period_s)?))
            }
        };
        Ok(Self { core })
    }

    /// The pipeline's vehicle: the model of `[vehicle]` at the config's tick period, on the
    /// road of `[road]` (an ISO 8608 class, a tabulated profile, an obstacle, or flat).
    /// What the vehicle process, the replay and the latency bench all build.
    pub fn from_config(config: &efds_config::Config) -> Result<Self, VehicleError> {
        let mut model = Self::new(&config.vehicle, config.tick_period_s())?;
        model.set_road(efds_ride::road_from_config(&config.road)?);
        Ok(model)
    }

    /// The road under the wheels (the default is flat). The two-track model samples it at
    /// each wheel's own travelled distance and track; the single track ignores it.
    pub fn set_road(&mut self, road: Box<dyn RoadSurface>) {
        if let Core::TwoTrack(model) = &mut self.core {
            model.set_road(Arc::from(road));
        }
    }

    /// Advance one tick with the held driver input; returns the motion at the end of the tick.
    pub fn step(&mut self, input: &DriverInput) -> VehicleMotion {
        match &mut self.core {
            Core::SingleTrack(model) => model.step(input),
            Core::TwoTrack(model) => model.step(input),
        }
    }

    /// Back to the initial state (time, position, speed, input filter and counters).
    pub fn reset(&mut self) {
        match &mut self.core {
            Core::SingleTrack(model) => model.reset(),
            Core::TwoTrack(model) => model.reset(),
        }
    }

    /// Forward speed over ground along the vehicle's x axis, m/s.
    pub fn speed_m_s(&self) -> f64 {
        match &self.core {
            Core::SingleTrack(model) => model.speed_m_s(),
            Core::TwoTrack(model) => model.speed_m_s(),
        }
    }

    /// Ticks whose input had a non-finite field (replaced by the last good value) or a
    /// pedal outside 0…1 (clamped).
    pub fn input_fault_count(&self) -> u64 {
        match &self.core {
            Core::SingleTrack(model) => model.input_fault_count(),
            Core::TwoTrack(model) => model.input_fault_count(),
        }
    }

    /// Let go of the steering wheel (`true`: it turns on its own under the tyres' aligning
    /// moments, module [`steering`]) or take it again (`false`, the default: the driver's
    /// angle steers).
    pub fn set_hands_off(&mut self, hands_off: bool) {
        match &mut self.core {
            Core::SingleTrack(model) => model.set_hands_off(hands_off),
            Core::TwoTrack(model) => model.set_hands_off(hands_off),
        }
    }

    /// The steering column after the last tick: the steering-wheel angle and rate the tyres
    /// saw, the torque felt at the wheel and the tyres' share of it.
    pub fn steering_column(&self) -> steering::SteeringColumn {
        match &self.core {
            Core::SingleTrack(model) => model.steering_column(),
            Core::TwoTrack(model) => model.steering_column(),
        }
    }

    /// Which core runs.
    pub fn kind(&self) -> VehicleModelKind {
        match &self.core {
            Core::SingleTrack(_) => VehicleModelKind::SingleTrack,
            Core::TwoTrack(_) => VehicleModelKind::TwoTrack,
        }
    }
}

/// Gravity, m/s² (docs/models.md §0): the one constant of shared-types.
pub use shared_types::GRAVITY_M_S2;

/// Below this forward speed the vehicle counts as standing still, m/s
/// (the definition of [`VehicleMotion::standstill`]).
pub const STANDSTILL_SPEED_M_S: f64 = 0.1;

/// Longest tick period accepted, s.
const MAX_TICK_PERIOD_S: f64 = 0.1;

/// States this close to zero are set to zero: a decaying oscillation would otherwise end in
/// subnormal numbers, which are slow on x86 and change nothing physical.
const FLUSH_BELOW: f64 = 1.0e-100;

/// Why a vehicle model could not be built.
#[derive(Debug, thiserror::Error)]
pub enum VehicleError {
    /// A parameter is out of range (the message names the `vehicle.*` key).
    #[error(transparent)]
    InvalidParams(#[from] ConfigError),
    /// The tick period is not a usable step.
    #[error("tick period {tick_period_s} s is not allowed: expected a finite number greater than 0 and at most {MAX_TICK_PERIOD_S} s")]
    InvalidTickPeriod {
        /// The period given, s.
        tick_period_s: f64,
    },
    /// The road of `[road]` could not be built (the message names the key or the file).
    #[error("cannot build the road: {0}")]
    Road(#[from] efds_ride::road::RoadError),
    /// The integration sub-step is too long for the stiffest explicit tyre mode.
    #[error("integration sub-step {substep_s} s is longer than {max_substep_s} s, the stable limit of the tyre slip modes at the slip speed floor: raise vehicle.integration_substeps or vehicle.slip_speed_floor_m_s")]
    SubstepTooLong {
        /// tick period / integration_substeps, s.
        substep_s: f64,
        /// The longest stable sub-step, s.
        max_substep_s: f64,
    },
}

/// The driver input after the checks, zero-order held between 20 ms samples.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct HeldInput {
    steering_wheel_angle_rad: f64,
    throttle_ratio: f64,
    brake_ratio: f64,
    clutch_ratio: f64,
    drive_engaged: bool,
}

/// Check the input; a non-finite field keeps its last good value (`last`), a pedal is
/// clamped to 0…1. Either counts one input fault in `faults`.
fn accept_input(input: &DriverInput, last: &HeldInput, faults: &mut u64) -> HeldInput {
    let mut fault = false;
    let mut take = |value: f64, last: f64, min: f64, max: f64| -> f64 {
        if !value.is_finite() {
            fault = true;
            last
        } else if value < min || value > max {
            fault = true;
            value.clamp(min, max)
        } else {
            value
        }
    };
    let held = HeldInput {
        steering_wheel_angle_rad: take(
            input.steering_wheel_angle_rad,
            last.steering_wheel_angle_rad,
            f64::MIN,
            f64::MAX,
        ),
        throttle_ratio: take(input.throttle_ratio, last.throttle_ratio, 0.0, 1.0),
        brake_ratio: take(input.brake_ratio, last.brake_ratio, 0.0, 1.0),
        clutch_ratio: take(input.clutch_ratio, last.clutch_ratio, 0.0, 1.0),
        drive_engaged: input.gear >= 1,
    };
    if fault {
        *faults = faults.saturating_add(1);
    }
    held
}

/// The angle in (−π, π].
fn wrap_angle(angle_rad: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if angle_rad > PI {
        angle_rad - TAU
    } else if angle_rad <= -PI {
        angle_rad + TAU
    } else {
        angle_rad
    }
}

#[cfg(test)]
mod tests;
