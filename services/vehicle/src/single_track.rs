//! The nonlinear single-track core (`[vehicle] model = "single-track"`), kept for
//! comparison with the 14-DOF two-track model: load-transfer roll and pitch, no road.

use super::*;
use crate::steering::{FrontTyre, SteeringColumn, SteeringConstants};

/// Constants derived once from the parameters.
#[derive(Debug, Clone, Copy)]
struct Constants {
    tick_period_s: f64,
    substeps: u32,
    substep_s: f64,
    mass_kg: f64,
    sprung_mass_kg: f64,
    yaw_inertia_kg_m2: f64,
    roll_inertia_kg_m2: f64,
    pitch_inertia_kg_m2: f64,
    front_m: f64,
    rear_m: f64,
    wheelbase_m: f64,
    cg_height_m: f64,
    roll_arm_m: f64,
    pitch_arm_m: f64,
    /// k_φ − m_s·g·h_φ, N·m/rad.
    roll_net_stiffness_nm_rad: f64,
    roll_damping_nms_rad: f64,
    /// k_θ − m_s·g·h_θ, N·m/rad.
    pitch_net_stiffness_nm_rad: f64,
    pitch_damping_nms_rad: f64,
    static_load_front_n: f64,
    static_load_rear_n: f64,
    wheel_radius_m: f64,
    front_spin_inertia_kg_m2: f64,
    rear_spin_inertia_kg_m2: f64,
    tyre: MagicFormula,
    lateral_b_front: f64,
    lateral_b_rear: f64,
    /// T_max·i·η: the front axle torque below the power limit, N·m.
    max_axle_torque_nm: f64,
    /// η·P_max: the power at the wheels, W.
    max_wheel_power_w: f64,
    max_brake_front_nm: f64,
    max_brake_rear_nm: f64,
    /// ½·ρ·c_w·A, N/(m/s)².
    drag_n_per_m2_s2: f64,
    rolling_resistance: f64,
    steering_ratio: f64,
    steer_limit_rad: f64,
    /// 1 − exp(−h/τ) of the input low-pass.
    input_gain: f64,
    slip_speed_floor_m_s: f64,
    head_m: [f64; 3],
    steering: SteeringConstants,
}

impl Constants {
    fn new(params: &VehicleParams, tick_period_s: f64) -> Self {
        let substeps = params.integration_substeps.max(1);
        let substep_s = tick_period_s / f64::from(substeps);
        let wheelbase_m = params.wheelbase_m();
        let weight_n = params.mass_kg * GRAVITY_M_S2;
        let roll_arm_m = params.cg_height_m - params.roll_centre_height_m;
        let pitch_arm_m = params.cg_height_m - params.pitch_centre_height_m;
        let input_gain = if params.input_time_constant_s > 0.0 {
            1.0 - (-substep_s / params.input_time_constant_s).exp()
        } else {
            1.0
        };
        Self {
            tick_period_s,
            substeps,
            substep_s,
            mass_kg: params.mass_kg,
            sprung_mass_kg: params.sprung_mass_kg,
            yaw_inertia_kg_m2: params.yaw_inertia_kg_m2,
            roll_inertia_kg_m2: params.roll_inertia_kg_m2,
            pitch_inertia_kg_m2: params.pitch_inertia_kg_m2,
            front_m: params.cg_to_front_axle_m,
            rear_m: params.cg_to_rear_axle_m,
            wheelbase_m,
            cg_height_m: params.cg_height_m,
            roll_arm_m,
            pitch_arm_m,
            roll_net_stiffness_nm_rad: params.roll_stiffness_nm_rad
                - params.sprung_mass_kg * GRAVITY_M_S2 * roll_arm_m,
            roll_damping_nms_rad: params.roll_damping_nms_rad,
            pitch_net_stiffness_nm_rad: params.pitch_stiffness_nm_rad
                - params.sprung_mass_kg * GRAVITY_M_S2 * pitch_arm_m,
            pitch_damping_nms_rad: params.pitch_damping_nms_rad,
            static_load_front_n: weight_n * params.cg_to_rear_axle_m / wheelbase_m,
            static_load_rear_n: weight_n * params.cg_to_front_axle_m / wheelbase_m,
            wheel_radius_m: params.wheel_radius_m,
            front_spin_inertia_kg_m2: params.front_axle_spin_inertia_kg_m2,
            rear_spin_inertia_kg_m2: params.rear_axle_spin_inertia_kg_m2,
            tyre: MagicFormula {
                longitudinal_b: params.tyre_longitudinal_b,
                c: params.tyre_c,
                d: params.tyre_d,
                e: params.tyre_e,
                friction: params.road_friction_coefficient,
            },
            lateral_b_front: params.tyre_lateral_b_front,
            lateral_b_rear: params.tyre_lateral_b_rear,
            max_axle_torque_nm: params.engine_max_torque_nm
                * params.drivetrain_ratio
                * params.drivetrain_efficiency,
            max_wheel_power_w: params.engine_max_power_w * params.drivetrain_efficiency,
            max_brake_front_nm: params.brake_max_torque_nm * params.brake_front_share,
            max_brake_rear_nm: params.brake_max_torque_nm * (1.0 - params.brake_front_share),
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
                params.two_track.tyre_vertical_stiffness_n_m,
                params.steering_ratio,
                params.front_steer_limit_rad(),
            ),
        }
    }

    /// The fastest explicit decay rate: lateral and yaw slip damping at the slip speed
    /// floor, and the body's share of the longitudinal slip mode, 1/s.
    fn stiffest_explicit_rate_1_s(&self) -> f64 {
        let peak = self.tyre.friction * self.tyre.d * self.tyre.c;
        let cornering_front = peak * self.lateral_b_front * self.static_load_front_n;
        let cornering_rear = peak * self.lateral_b_rear * self.static_load_rear_n;
        let floor = self.slip_speed_floor_m_s;
        let lateral = (cornering_front + cornering_rear) / (self.mass_kg * floor)
            + (cornering_front * self.front_m * self.front_m
                + cornering_rear * self.rear_m * self.rear_m)
                / (self.yaw_inertia_kg_m2 * floor);
        let longitudinal =
            peak * self.tyre.longitudinal_b * (self.static_load_front_n + self.static_load_rear_n)
                / (self.mass_kg * floor);
        lateral.max(longitudinal)
    }

    /// Wheel torque of the drive at front-axle spin `spin_rad_s` ≥ 0 and full throttle, N·m.
    fn full_drive_torque_nm(&self, spin_rad_s: f64) -> f64 {
        if spin_rad_s * self.max_axle_torque_nm > self.max_wheel_power_w {
            self.max_wheel_power_w / spin_rad_s
        } else {
            self.max_axle_torque_nm
        }
    }
}

/// The integrated state.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct State {
    pub(crate) position_x_m: f64,
    pub(crate) position_y_m: f64,
    pub(crate) yaw_rad: f64,
    /// Forward speed u in the yaw frame, m/s, ≥ 0.
    pub(crate) forward_m_s: f64,
    /// Lateral speed v in the yaw frame, m/s.
    pub(crate) lateral_m_s: f64,
    pub(crate) yaw_rate_rad_s: f64,
    pub(crate) front_spin_rad_s: f64,
    pub(crate) rear_spin_rad_s: f64,
    pub(crate) roll_rad: f64,
    pub(crate) roll_rate_rad_s: f64,
    pub(crate) pitch_rad: f64,
    pub(crate) pitch_rate_rad_s: f64,
    /// Low-passed input.
    pub(crate) steering_wheel_angle_rad: f64,
    pub(crate) throttle_ratio: f64,
    pub(crate) brake_ratio: f64,
    pub(crate) clutch_ratio: f64,
    /// Values of the last sub-step (outputs, and a_x for the load transfer).
    pub(crate) front_steer_rad: f64,
    pub(crate) acceleration_x_m_s2: f64,
    pub(crate) acceleration_y_m_s2: f64,
    pub(crate) yaw_acceleration_rad_s2: f64,
    pub(crate) roll_acceleration_rad_s2: f64,
    pub(crate) pitch_acceleration_rad_s2: f64,
    /// The last accepted input, held over a rejected field.
    pub(crate) held: HeldInput,
    /// The steering column (the angle the tyres see, the felt torque).
    pub(crate) column: SteeringColumn,
}

/// The single-track core: a pure core, stepped once per tick with the held driver input.
#[derive(Debug, Clone)]
pub struct SingleTrackModel {
    constants: Constants,
    pub(crate) initial: State,
    pub(crate) state: State,
    pub(crate) tick: u64,
    pub(crate) input_faults: u64,
}

impl SingleTrackModel {
    /// A model at rest (or rolling at `initial_speed_m_s`) for ticks of `tick_period_s`
    /// (1 ms in the pipeline). Validates the parameters and that the integration sub-step
    /// is stable.
    pub fn new(params: &VehicleParams, tick_period_s: f64) -> Result<Self, VehicleError> {
        params.validate()?;
        if !(tick_period_s.is_finite() && tick_period_s > 0.0 && tick_period_s <= MAX_TICK_PERIOD_S)
        {
            return Err(VehicleError::InvalidTickPeriod { tick_period_s });
        }
        let constants = Constants::new(params, tick_period_s);
        // Explicit Euler is stable below 2/λ; 1/λ also keeps the slip decay monotonic.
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
            front_spin_rad_s: spin_rad_s,
            rear_spin_rad_s: spin_rad_s,
            held: HeldInput {
                drive_engaged: true,
                ..HeldInput::default()
            },
            ..State::default()
        };
        Ok(Self {
            constants,
            initial,
            state: initial,
            tick: 0,
            input_faults: 0,
        })
    }

    /// Advance one tick with the held driver input; returns the motion at the end of the tick.
    pub fn step(&mut self, input: &DriverInput) -> shared_types::VehicleMotion {
        let held = self.accept(input);
        for _ in 0..self.constants.substeps {
            self.substep(&held);
        }
        self.tick = self.tick.saturating_add(1);
        self.motion()
    }

    /// Back to the initial state (time, position, speed, input filter and counters).
    pub fn reset(&mut self) {
        self.state = self.initial;
        self.tick = 0;
        self.input_faults = 0;
    }

    /// Forward speed over ground along the vehicle's x axis, m/s.
    pub fn speed_m_s(&self) -> f64 {
        self.state.forward_m_s
    }

    /// Ticks whose input had a non-finite field (replaced by the last good value) or a
    /// pedal outside 0…1 (clamped).
    pub fn input_fault_count(&self) -> u64 {
        self.input_faults
    }

    /// Let go of the steering wheel or take it again (see [`VehicleModel::set_hands_off`]).
    pub fn set_hands_off(&mut self, hands_off: bool) {
        self.state.column.set_hands_off(hands_off);
    }

    /// The steering column after the last tick.
    pub fn steering_column(&self) -> SteeringColumn {
        self.state.column
    }

    /// Check the input (see [`accept_input`]).
    fn accept(&mut self, input: &DriverInput) -> HeldInput {
        let held = accept_input(input, &self.state.held, &mut self.input_faults);
        self.state.held = held;
        held
    }

    /// One wheel's spin step and the longitudinal force the body receives.
    ///
    /// Linearly implicit in the spin (the tyre force is linearised in ω), then the brake as
    /// dry friction: if it can stop the wheel within the step, the wheel is held at zero.
    fn axle_step(&self, axle: &AxleInput) -> AxleStep {
        let k = &self.constants;
        SpinStep {
            step_s: k.substep_s,
            wheel_radius_m: k.wheel_radius_m,
            slip_speed_floor_m_s: k.slip_speed_floor_m_s,
        }
        .step(&k.tyre, axle)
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

        let transfer_n = k.mass_kg * s.acceleration_x_m_s2 * k.cg_height_m / k.wheelbase_m;
        let load_front_n = (k.static_load_front_n - transfer_n).max(0.0);
        let load_rear_n = (k.static_load_rear_n + transfer_n).max(0.0);

        let (u, v, r) = (s.forward_m_s, s.lateral_m_s, s.yaw_rate_rad_s);
        let front_lateral_m_s = v + k.front_m * r;
        let front_forward_wheel = u * cos_steer + front_lateral_m_s * sin_steer;
        let front_lateral_wheel = -u * sin_steer + front_lateral_m_s * cos_steer;
        let rear_lateral_wheel = v - k.rear_m * r;
        let slip_angle_front = (-front_lateral_wheel / front_forward_wheel.abs().max(floor)).atan();
        let slip_angle_rear = (-rear_lateral_wheel / u.abs().max(floor)).atan();

        let drive_nm = if held.drive_engaged {
            s.throttle_ratio * (1.0 - s.clutch_ratio) * k.full_drive_torque_nm(s.front_spin_rad_s)
        } else {
            0.0
        };
        let front = self.axle_step(&AxleInput {
            spin_rad_s: s.front_spin_rad_s,
            wheel_forward_m_s: front_forward_wheel,
            slip_angle_rad: slip_angle_front,
            normal_load_n: load_front_n,
            lateral_b: k.lateral_b_front,
            spin_inertia_kg_m2: k.front_spin_inertia_kg_m2,
            drive_nm,
            brake_nm: s.brake_ratio * k.max_brake_front_nm,
        });
        let rear = self.axle_step(&AxleInput {
            spin_rad_s: s.rear_spin_rad_s,
            wheel_forward_m_s: u,
            slip_angle_rad: slip_angle_rear,
            normal_load_n: load_rear_n,
            lateral_b: k.lateral_b_rear,
            spin_inertia_kg_m2: k.rear_spin_inertia_kg_m2,
            drive_nm: 0.0,
            brake_nm: s.brake_ratio * k.max_brake_rear_nm,
        });

        // The axle's tyre stands for two equal wheels: each carries half of it.
        let (cornering_n_rad, peak_n) = k
            .tyre
            .cornering_stiffness_and_peak_n(k.lateral_b_front, 0.5 * load_front_n);
        let moment_nm = k.steering.steer_axis_moment_nm(&FrontTyre {
            lateral_force_n: 0.5 * front.lateral_n,
            slip_angle_rad: slip_angle_front,
            normal_load_n: 0.5 * load_front_n,
            cornering_stiffness_n_rad: cornering_n_rad,
            peak_force_n: peak_n,
        });
        s.column
            .finish_substep(&k.steering, [moment_nm, moment_nm], u, h);

        let drag_n = k.drag_n_per_m2_s2 * u * u;
        let rolling_n =
            k.rolling_resistance * (load_front_n + load_rear_n) * (u / floor).clamp(0.0, 1.0);
        let front_x_n = front.longitudinal_n * cos_steer - front.lateral_n * sin_steer;
        let front_y_n = front.longitudinal_n * sin_steer + front.lateral_n * cos_steer;
        let force_x_n = front_x_n + rear.longitudinal_n - drag_n - rolling_n;
        let force_y_n = front_y_n + rear.lateral_n;
        let yaw_moment_nm = k.front_m * front_y_n - k.rear_m * rear.lateral_n;

        let acceleration_x = force_x_n / k.mass_kg;
        let acceleration_y = force_y_n / k.mass_kg;
        let yaw_acceleration = yaw_moment_nm / k.yaw_inertia_kg_m2;
        s.forward_m_s = (u + h * (acceleration_x + v * r)).max(0.0);
        s.lateral_m_s = v + h * (acceleration_y - u * r);
        s.yaw_rate_rad_s = r + h * yaw_acceleration;
        s.front_spin_rad_s = front.spin_rad_s;
        s.rear_spin_rad_s = rear.spin_rad_s;

        s.yaw_rad = wrap_angle(s.yaw_rad + h * s.yaw_rate_rad_s);
        let (sin_yaw, cos_yaw) = s.yaw_rad.sin_cos();
        s.position_x_m += h * (s.forward_m_s * cos_yaw - s.lateral_m_s * sin_yaw);
        s.position_y_m += h * (s.forward_m_s * sin_yaw + s.lateral_m_s * cos_yaw);

        let roll_acceleration = (k.sprung_mass_kg * k.roll_arm_m * acceleration_y
            - k.roll_net_stiffness_nm_rad * s.roll_rad
            - k.roll_damping_nms_rad * s.roll_rate_rad_s)
            / k.roll_inertia_kg_m2;
        s.roll_rate_rad_s += h * roll_acceleration;
        s.roll_rad += h * s.roll_rate_rad_s;
        let pitch_acceleration = (-k.sprung_mass_kg * k.pitch_arm_m * acceleration_x
            - k.pitch_net_stiffness_nm_rad * s.pitch_rad
            - k.pitch_damping_nms_rad * s.pitch_rate_rad_s)
            / k.pitch_inertia_kg_m2;
        s.pitch_rate_rad_s += h * pitch_acceleration;
        s.pitch_rad += h * s.pitch_rate_rad_s;

        s.front_steer_rad = steer_rad;
        s.acceleration_x_m_s2 = acceleration_x;
        s.acceleration_y_m_s2 = acceleration_y;
        s.yaw_acceleration_rad_s2 = yaw_acceleration;
        s.roll_acceleration_rad_s2 = roll_acceleration;
        s.pitch_acceleration_rad_s2 = pitch_acceleration;

        for value in [
            &mut s.forward_m_s,
            &mut s.lateral_m_s,
            &mut s.yaw_rate_rad_s,
            &mut s.front_spin_rad_s,
            &mut s.rear_spin_rad_s,
            &mut s.roll_rad,
            &mut s.roll_rate_rad_s,
            &mut s.pitch_rad,
            &mut s.pitch_rate_rad_s,
            &mut s.steering_wheel_angle_rad,
            &mut s.throttle_ratio,
            &mut s.brake_ratio,
            &mut s.clutch_ratio,
        ] {
            if value.abs() < FLUSH_BELOW {
                *value = 0.0;
            }
        }
        self.state = s;
    }

    fn motion(&self) -> VehicleMotion {
        let k = &self.constants;
        let s = &self.state;
        let angles = BodyAngles {
            roll_rad: s.roll_rad,
            pitch_rad: s.pitch_rad,
            roll_rate_rad_s: s.roll_rate_rad_s,
            pitch_rate_rad_s: s.pitch_rate_rad_s,
            yaw_rate_rad_s: s.yaw_rate_rad_s,
            roll_acceleration_rad_s2: s.roll_acceleration_rad_s2,
            pitch_acceleration_rad_s2: s.pitch_acceleration_rad_s2,
            yaw_acceleration_rad_s2: s.yaw_acceleration_rad_s2,
        };
        let (omega, omega_dot) = kinematics::body_rates(&angles);
        let specific_force = kinematics::specific_force_at_head(
            [s.acceleration_x_m_s2, s.acceleration_y_m_s2],
            GRAVITY_M_S2,
            s.roll_rad,
            s.pitch_rad,
            omega,
            omega_dot,
            k.head_m,
        );
        let standstill = s.forward_m_s < STANDSTILL_SPEED_M_S;
        VehicleMotion {
            // The tick count is exact in f64 up to 2^53 ticks (285 000 years at 1 ms).
            t_s: self.tick as f64 * k.tick_period_s,
            specific_force_head_m_s2: specific_force,
            angular_velocity_rad_s: omega,
            angular_acceleration_rad_s2: omega_dot,
            roll_rad: s.roll_rad,
            pitch_rad: s.pitch_rad,
            yaw_rad: s.yaw_rad,
            speed_m_s: s.forward_m_s,
            position_world_m: [s.position_x_m, s.position_y_m],
            // Meaningless while crawling: reported as 0 at standstill.
            sideslip_rad: if standstill {
                0.0
            } else {
                s.lateral_m_s.atan2(s.forward_m_s)
            },
            road_vertical_acceleration_m_s2: 0.0,
            front_steer_angle_rad: s.front_steer_rad,
            standstill: u32::from(standstill),
            steering_wheel_torque_nm: s.column.torque_nm,
            ..VehicleMotion::default()
        }
    }
}
