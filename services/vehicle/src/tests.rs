//! Tests against independent numbers: docs/models.md §4.4's single-track oracle, static
//! balances of the roll and pitch models, the drag/power balance and stopping kinematics.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::*;

const TICK_S: f64 = 0.001;

fn input(steering_wheel_angle_rad: f64, throttle_ratio: f64, brake_ratio: f64) -> DriverInput {
    DriverInput {
        steering_wheel_angle_rad,
        throttle_ratio,
        brake_ratio,
        gear: 1,
        ..DriverInput::default()
    }
}

fn model(params: &VehicleParams) -> SingleTrackModel {
    let params = VehicleParams {
        model: VehicleModelKind::SingleTrack,
        ..params.clone()
    };
    SingleTrackModel::new(&params, TICK_S).expect("valid parameters")
}

#[test]
fn the_model_key_selects_the_core_and_two_track_is_the_default() {
    let params = VehicleParams::default();
    let vehicle = VehicleModel::new(&params, TICK_S).expect("valid parameters");
    assert_eq!(vehicle.kind(), VehicleModelKind::TwoTrack);
    let single = VehicleParams {
        model: VehicleModelKind::SingleTrack,
        ..VehicleParams::default()
    };
    let vehicle = VehicleModel::new(&single, TICK_S).expect("valid parameters");
    assert_eq!(vehicle.kind(), VehicleModelKind::SingleTrack);
}

/// A PI speed controller on the throttle, standing in for a driver holding the speed.
struct SpeedHold {
    target_m_s: f64,
    integral: f64,
}

impl SpeedHold {
    fn new(target_m_s: f64) -> Self {
        Self {
            target_m_s,
            integral: 0.0,
        }
    }

    fn throttle(&mut self, speed_m_s: f64) -> f64 {
        let error = self.target_m_s - speed_m_s;
        self.integral = (self.integral + 0.3 * error * TICK_S).clamp(0.0, 1.0);
        (0.5 * error + self.integral).clamp(0.0, 1.0)
    }
}

/// docs/models.md §4.4 test car: m 1564 kg, I_z 2230 kg·m², l_f 1.268 m, l_r 1.620 m and
/// B chosen per axle so that μ·D·B·C·Fz = 140 kN/rad at the static load. CG height 0
/// removes the load transfer; no drag or rolling resistance, so that the drive force
/// (and with it the combined-slip reduction of the front side force) stays negligible.
fn oracle_params() -> VehicleParams {
    let mut p = VehicleParams {
        mass_kg: 1564.0,
        yaw_inertia_kg_m2: 2230.0,
        cg_to_front_axle_m: 1.268,
        cg_to_rear_axle_m: 1.620,
        cg_height_m: 0.0,
        roll_centre_height_m: 0.0,
        pitch_centre_height_m: 0.0,
        drag_area_m2: 0.0,
        rolling_resistance_coefficient: 0.0,
        initial_speed_m_s: 80.0 / 3.6,
        ..VehicleParams::default()
    };
    let wheelbase = 1.268 + 1.620;
    let load_front = 1564.0 * 9.81 * 1.620 / wheelbase;
    let load_rear = 1564.0 * 9.81 * 1.268 / wheelbase;
    let per_unit_b = p.tyre_c * p.tyre_d * p.road_friction_coefficient;
    p.tyre_lateral_b_front = 140_000.0 / (per_unit_b * load_front);
    p.tyre_lateral_b_rear = 140_000.0 / (per_unit_b * load_rear);
    p
}

fn relative_error(value: f64, expected: f64) -> f64 {
    ((value - expected) / expected).abs()
}

#[test]
fn single_track_oracle_of_models_4_4() {
    let params = oracle_params();
    let mut vehicle = model(&params);
    let steer_rad = 0.3_f64.to_radians();
    let mut hold = SpeedHold::new(80.0 / 3.6);
    for _ in 0..15_000 {
        let throttle = hold.throttle(vehicle.speed_m_s());
        vehicle.step(&input(steer_rad * params.steering_ratio, throttle, 0.0));
    }
    let s = vehicle.state;
    assert!(relative_error(s.front_steer_rad, steer_rad) < 1e-12);
    assert!(
        relative_error(s.forward_m_s, 80.0 / 3.6) < 1e-3,
        "{}",
        s.forward_m_s
    );
    let yaw_gain = s.yaw_rate_rad_s / steer_rad;
    let lateral_gain = s.acceleration_y_m_s2 / steer_rad;
    // docs/models.md §4.4: r/δ = 6.2415 1/s, a_y/δ = 138.70 m/s²/rad, K = 1.3616e-3 rad/(m/s²).
    assert!(relative_error(yaw_gain, 6.2415) < 0.01, "r/δ = {yaw_gain}");
    assert!(
        relative_error(lateral_gain, 138.70) < 0.01,
        "a_y/δ = {lateral_gain}"
    );
    let wheelbase = 1.268 + 1.620;
    let understeer =
        (steer_rad - wheelbase * s.yaw_rate_rad_s / s.forward_m_s) / s.acceleration_y_m_s2;
    assert!(
        relative_error(understeer, 1.3616e-3) < 0.01,
        "K = {understeer}"
    );
}

#[test]
fn standing_still_level_senses_exactly_gravity_and_does_not_drift() {
    let mut vehicle = model(&VehicleParams::default());
    for tick in 0..10_000 {
        // Steering at standstill must not move the car either.
        let steering = if tick > 5_000 { 3.0 } else { 0.0 };
        let motion = vehicle.step(&input(steering, 0.0, 0.0));
        let f = motion.specific_force_head_m_s2;
        assert!(f[0].abs() < 1e-9 && f[1].abs() < 1e-9, "{f:?}");
        assert!((f[2] - 9.81).abs() < 1e-9, "{f:?}");
        assert_eq!(motion.position_world_m, [0.0, 0.0]);
        assert_eq!(motion.speed_m_s, 0.0);
        assert_eq!(
            (motion.roll_rad, motion.pitch_rad, motion.yaw_rad),
            (0.0, 0.0, 0.0)
        );
        assert_eq!(motion.angular_velocity_rad_s, [0.0; 3]);
        assert_eq!(motion.standstill, 1);
        assert_eq!(motion.road_vertical_acceleration_m_s2, 0.0);
        assert_eq!(motion.header, shared_types::SampleHeader::default());
    }
    assert!((vehicle.step(&input(0.0, 0.0, 0.0)).t_s - 10.001).abs() < 1e-9);
}

#[test]
fn braking_from_100_km_h_stops_within_the_tyre_peak_pitches_down_and_does_not_reverse() {
    let params = VehicleParams {
        initial_speed_m_s: 100.0 / 3.6,
        ..VehicleParams::default()
    };
    let v0 = params.initial_speed_m_s;
    let mut vehicle = model(&params);
    let brake = input(0.0, 0.0, 1.0);
    let mut previous_speed = v0;
    let mut previous_x = 0.0;
    let mut stop: Option<(f64, f64)> = None;
    let mut pitch_checked = false;
    for tick in 1..=6_000_u32 {
        let motion = vehicle.step(&brake);
        let t = f64::from(tick) * TICK_S;
        assert!(motion.speed_m_s >= 0.0);
        assert!(
            motion.speed_m_s <= previous_speed + 1e-12,
            "speeds up at {t} s"
        );
        assert!(
            motion.position_world_m[0] >= previous_x,
            "moves back at {t} s"
        );
        assert_eq!(motion.position_world_m[1], 0.0);
        if (0.5..2.5).contains(&t) {
            assert!(motion.specific_force_head_m_s2[0] < -8.0, "{t}: {motion:?}");
            assert!(motion.pitch_rad > 0.0);
        }
        if tick == 2_000 {
            // Static balance of the pitch model at the current deceleration (nearly
            // constant by now, the step response has decayed to e^(−ζ·ω·t) ≈ 0.2 %).
            let deceleration = (previous_speed - motion.speed_m_s) / TICK_S;
            let arm = params.cg_height_m - params.pitch_centre_height_m;
            let expected = params.sprung_mass_kg * deceleration * arm
                / (params.pitch_stiffness_nm_rad - params.sprung_mass_kg * 9.81 * arm);
            assert!(
                relative_error(motion.pitch_rad, expected) < 0.01,
                "θ {} vs {expected}",
                motion.pitch_rad
            );
            pitch_checked = true;
        }
        if stop.is_none() && motion.speed_m_s < 0.01 {
            stop = Some((t, motion.position_world_m[0]));
        }
        previous_speed = motion.speed_m_s;
        previous_x = motion.position_world_m[0];
    }
    assert!(pitch_checked);
    let (t_stop, distance) = stop.expect("the car stops");
    let final_x = previous_x;
    assert!(
        final_x - distance < 0.01,
        "creeps {} m after stopping",
        final_x - distance
    );
    assert!(previous_speed < 1e-6);

    let mean_deceleration = v0 / t_stop;
    // Bounded by the tyre peak μ·g plus what drag and rolling resistance add at most.
    let resistance = (0.5 * 1.2 * 0.65 * v0 * v0 + 0.012 * 1300.0 * 9.81) / 1300.0;
    assert!(
        mean_deceleration <= 9.81 + resistance,
        "{mean_deceleration}"
    );
    assert!(mean_deceleration > 0.9 * 9.81, "{mean_deceleration}");
    // Constant-deceleration kinematics with the measured mean.
    let kinematic = v0 * v0 / (2.0 * mean_deceleration);
    assert!(
        relative_error(distance, kinematic) < 0.03,
        "{distance} vs {kinematic}"
    );
    // Closed form of (m + ΣI_w/r²)·v̇ = −(T_b/r + f_r·m·g + ½ρc_wA·v²) with rolling wheels:
    // t = atan(v0·√(c/a0)) / √(a0·c).
    let radius = params.wheel_radius_m;
    let effective_mass = params.mass_kg
        + (params.front_axle_spin_inertia_kg_m2 + params.rear_axle_spin_inertia_kg_m2)
            / (radius * radius);
    let a0 = (params.brake_max_torque_nm / radius
        + params.rolling_resistance_coefficient * params.mass_kg * 9.81)
        / effective_mass;
    let c = 0.5 * params.air_density_kg_m3 * params.drag_area_m2 / effective_mass;
    let t_closed = (v0 * (c / a0).sqrt()).atan() / (a0 * c).sqrt();
    // The 30 ms input low-pass delays the stop by about one time constant.
    assert!(
        relative_error(t_stop, t_closed + params.input_time_constant_s) < 0.02,
        "{t_stop} vs {t_closed}"
    );
}

#[test]
fn steady_left_turn_rolls_right_side_down_by_the_static_balance() {
    let params = VehicleParams {
        initial_speed_m_s: 20.0,
        ..VehicleParams::default()
    };
    let mut vehicle = model(&params);
    let mut hold = SpeedHold::new(20.0);
    let mut motion = VehicleMotion::default();
    for _ in 0..10_000 {
        let throttle = hold.throttle(vehicle.speed_m_s());
        motion = vehicle.step(&input(0.45, throttle, 0.0));
    }
    let s = vehicle.state;
    // Steady state: v̇ = 0, so the CG's lateral acceleration is u·r.
    let lateral_acceleration = s.forward_m_s * s.yaw_rate_rad_s;
    assert!(
        (2.0..6.0).contains(&lateral_acceleration),
        "{lateral_acceleration}"
    );
    assert!(motion.roll_rad > 0.0);
    assert!(motion.specific_force_head_m_s2[1] > 0.0);
    assert!(motion.angular_velocity_rad_s[2] > 0.0);
    let arm = params.cg_height_m - params.roll_centre_height_m;
    let expected = params.sprung_mass_kg * lateral_acceleration * arm
        / (params.roll_stiffness_nm_rad - params.sprung_mass_kg * 9.81 * arm);
    assert!(
        relative_error(motion.roll_rad, expected) < 0.01,
        "φ {} vs {expected}",
        motion.roll_rad
    );
    // The default car understeers: r/δ below the neutral-steer v/L.
    let neutral = s.forward_m_s / params.wheelbase_m();
    assert!(s.yaw_rate_rad_s / s.front_steer_rad < neutral);
}

#[test]
fn top_speed_is_where_the_power_meets_drag_and_rolling_resistance() {
    let params = VehicleParams {
        initial_speed_m_s: 45.0,
        ..VehicleParams::default()
    };
    let mut vehicle = model(&params);
    let full = input(0.0, 1.0, 0.0);
    let mut speed_10_s_before_end = 0.0;
    for tick in 0..200_000 {
        vehicle.step(&full);
        if tick == 190_000 {
            speed_10_s_before_end = vehicle.speed_m_s();
        }
    }
    let top = vehicle.speed_m_s();
    assert!(
        relative_error(top, speed_10_s_before_end) < 5e-4,
        "not settled"
    );
    // η·P/v = ½·ρ·c_w·A·v² + f_r·m·g, solved by bisection.
    let wheel_power = params.engine_max_power_w * params.drivetrain_efficiency;
    let excess = |v: f64| {
        wheel_power / v
            - 0.5 * params.air_density_kg_m3 * params.drag_area_m2 * v * v
            - params.rolling_resistance_coefficient * params.mass_kg * 9.81
    };
    let (mut low, mut high) = (1.0, 200.0);
    for _ in 0..100 {
        let mid = 0.5 * (low + high);
        if excess(mid) > 0.0 {
            low = mid;
        } else {
            high = mid;
        }
    }
    assert!(relative_error(top, low) < 0.01, "{top} vs {low}");
    // ≈ 195 km/h, the class of a Golf IV 1.6 (≈ 188 km/h).
    assert!((50.0..58.0).contains(&low), "{low}");
}

fn bits(motion: &VehicleMotion) -> Vec<u64> {
    let mut out = vec![motion.t_s.to_bits()];
    for v in motion
        .specific_force_head_m_s2
        .iter()
        .chain(&motion.angular_velocity_rad_s)
        .chain(&motion.angular_acceleration_rad_s2)
        .chain(&motion.position_world_m)
    {
        out.push(v.to_bits());
    }
    for v in [
        motion.roll_rad,
        motion.pitch_rad,
        motion.yaw_rad,
        motion.speed_m_s,
        motion.sideslip_rad,
        motion.road_vertical_acceleration_m_s2,
        motion.front_steer_angle_rad,
        motion.steering_wheel_torque_nm,
    ] {
        out.push(v.to_bits());
    }
    out.push(u64::from(motion.standstill));
    out
}

/// A deterministic drive: pseudo-random steering and pedals, new every 20 ms.
fn scripted_inputs(count: usize) -> Vec<DriverInput> {
    let mut seed: u64 = 0x2545_f491_4f6c_dd1d;
    let mut next = move || {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (seed >> 11) as f64 / (1_u64 << 53) as f64
    };
    let mut held = input(0.0, 0.0, 0.0);
    (0..count)
        .map(|tick| {
            if tick % 20 == 0 {
                let phase = tick / 4000 % 3;
                held = input(
                    2.0 * (next() - 0.5),
                    if phase == 0 { next() } else { 0.2 * next() },
                    if phase == 2 { next() } else { 0.0 },
                );
            }
            held
        })
        .collect()
}

#[test]
fn same_inputs_give_bit_identical_outputs_and_reset_replays() {
    let inputs = scripted_inputs(20_000);
    let params = VehicleParams::default();
    let mut first = model(&params);
    let mut second = model(&params);
    let record: Vec<Vec<u64>> = inputs.iter().map(|i| bits(&first.step(i))).collect();
    for (i, expected) in inputs.iter().zip(&record) {
        assert_eq!(&bits(&second.step(i)), expected);
    }
    assert!(first.speed_m_s() > 1.0, "the script drives somewhere");
    first.reset();
    for (i, expected) in inputs.iter().zip(&record) {
        assert_eq!(&bits(&first.step(i)), expected);
    }
}

#[test]
fn throttle_pushes_the_driver_back_into_the_seat_and_squats() {
    let mut vehicle = model(&VehicleParams::default());
    let mut motion = VehicleMotion::default();
    for _ in 0..1_000 {
        motion = vehicle.step(&input(0.0, 1.0, 0.0));
    }
    assert!(motion.specific_force_head_m_s2[0] > 2.0, "{motion:?}");
    assert!(motion.pitch_rad < 0.0);
    // Torque-limited launch: (T·i·η/r − f_r·m·g)/(m + ΣI/r²) in the first second
    // (the front tyre has grip to spare: 3919 N against ≈ 5700 N of front load).
    let p = VehicleParams::default();
    let r = p.wheel_radius_m;
    let expected = (p.engine_max_torque_nm * p.drivetrain_ratio * p.drivetrain_efficiency / r
        - p.rolling_resistance_coefficient * p.mass_kg * 9.81)
        / (p.mass_kg
            + (p.front_axle_spin_inertia_kg_m2 + p.rear_axle_spin_inertia_kg_m2) / (r * r));
    assert!(
        relative_error(vehicle.state.acceleration_x_m_s2, expected) < 0.03,
        "{} vs {expected}",
        vehicle.state.acceleration_x_m_s2
    );
}

#[test]
fn neutral_gives_no_drive() {
    let mut vehicle = model(&VehicleParams::default());
    let neutral = DriverInput {
        gear: 0,
        ..input(0.0, 1.0, 0.0)
    };
    for _ in 0..1_000 {
        vehicle.step(&neutral);
    }
    assert_eq!(vehicle.speed_m_s(), 0.0);
}

#[test]
fn slow_full_lock_creep_follows_the_kinematic_path_without_oscillation() {
    for target in [0.3, 1.0, 3.0] {
        let params = VehicleParams {
            initial_speed_m_s: target,
            ..VehicleParams::default()
        };
        let mut vehicle = model(&params);
        let mut hold = SpeedHold::new(target);
        let steering = 2.0 * std::f64::consts::PI;
        let mut previous_rate = 0.0;
        let mut largest_change = 0.0_f64;
        for tick in 0..10_000 {
            let throttle = hold.throttle(vehicle.speed_m_s());
            vehicle.step(&input(steering, throttle, 0.0));
            let rate = vehicle.state.yaw_rate_rad_s;
            if tick > 5_000 {
                largest_change = largest_change.max((rate - previous_rate).abs());
            }
            previous_rate = rate;
        }
        let s = vehicle.state;
        // Kinematic single track: r = u·tan δ / L.
        let kinematic = s.forward_m_s * s.front_steer_rad.tan() / params.wheelbase_m();
        assert!(
            relative_error(s.yaw_rate_rad_s, kinematic) < 0.05,
            "{target} m/s: r {} vs {kinematic}",
            s.yaw_rate_rad_s
        );
        assert!(
            largest_change < 1e-3 * kinematic,
            "{target} m/s: {largest_change}"
        );
        // Then brake to a stop while steered: no yaw or lateral motion survives.
        for _ in 0..3_000 {
            vehicle.step(&input(steering, 0.0, 1.0));
        }
        let s = vehicle.state;
        assert!(
            s.forward_m_s < 1e-6 && s.lateral_m_s.abs() < 1e-6 && s.yaw_rate_rad_s.abs() < 1e-6
        );
        let parked = (s.position_x_m, s.position_y_m);
        for _ in 0..2_000 {
            vehicle.step(&input(steering, 0.0, 0.0));
        }
        let s = vehicle.state;
        assert!((s.position_x_m - parked.0).hypot(s.position_y_m - parked.1) < 1e-6);
    }
}

#[test]
fn input_is_smoothed_by_the_configured_first_order_lag() {
    let params = VehicleParams::default();
    let mut vehicle = model(&params);
    // After one time constant a step has reached 1 − 1/e of its height.
    let ticks = (params.input_time_constant_s / TICK_S).round() as usize;
    let mut motion = VehicleMotion::default();
    for _ in 0..ticks {
        motion = vehicle.step(&input(1.6, 0.0, 0.0));
    }
    let expected = 0.1 * (1.0 - (-1.0_f64).exp());
    assert!(relative_error(motion.front_steer_angle_rad, expected) < 1e-9);
}

#[test]
fn bad_input_is_counted_and_held() {
    let mut vehicle = model(&VehicleParams::default());
    vehicle.step(&input(0.5, 0.2, 0.0));
    assert_eq!(vehicle.input_fault_count(), 0);
    let motion = vehicle.step(&input(f64::NAN, f64::INFINITY, 2.0));
    assert_eq!(vehicle.input_fault_count(), 1);
    assert!(motion.front_steer_angle_rad.is_finite() && motion.front_steer_angle_rad > 0.0);
    assert_eq!(vehicle.state.held.steering_wheel_angle_rad, 0.5);
    assert_eq!(vehicle.state.held.throttle_ratio, 0.2);
    assert_eq!(vehicle.state.held.brake_ratio, 1.0);
}

#[test]
fn construction_rejects_bad_ticks_and_unstable_substeps() {
    let params = VehicleParams::default();
    for bad in [0.0, -1e-3, f64::NAN, 1.0] {
        assert!(matches!(
            SingleTrackModel::new(&params, bad),
            Err(VehicleError::InvalidTickPeriod { .. })
        ));
    }
    let coarse = VehicleParams {
        integration_substeps: 1,
        ..VehicleParams::default()
    };
    let err = SingleTrackModel::new(&coarse, 0.01).unwrap_err();
    assert!(matches!(err, VehicleError::SubstepTooLong { .. }), "{err}");
    let invalid = VehicleParams {
        mass_kg: -1.0,
        ..VehicleParams::default()
    };
    let text = SingleTrackModel::new(&invalid, TICK_S)
        .unwrap_err()
        .to_string();
    assert!(text.contains("vehicle.mass_kg"), "{text}");
}

#[test]
fn violent_driving_on_dry_and_icy_roads_stays_finite_and_bounded() {
    // Full-lock swerves, locked wheels and wheelspin: the limits of the tyre, not of the
    // integrator, must bound the motion (|f| within the tyre peak plus lever-arm terms).
    for friction in [1.0, 0.3] {
        let params = VehicleParams {
            road_friction_coefficient: friction,
            initial_speed_m_s: 35.0,
            ..VehicleParams::default()
        };
        let mut vehicle = model(&params);
        for tick in 0..30_000_u32 {
            let phase = tick / 2_000;
            let steering = if phase % 2 == 0 { 7.0 } else { -7.0 };
            let (throttle, brake) = match phase % 3 {
                0 => (1.0, 0.0),
                1 => (0.0, 1.0),
                _ => (0.0, 0.0),
            };
            let motion = vehicle.step(&input(steering, throttle, brake));
            let f = motion.specific_force_head_m_s2;
            assert!(bits(&motion).iter().all(|b| f64::from_bits(*b).is_finite()));
            assert!(motion.speed_m_s >= 0.0);
            assert!(
                f[0].hypot(f[1]) < 2.0 * 9.81 * friction + 5.0,
                "{tick}: {motion:?}"
            );
            assert!(motion.roll_rad.abs() < 0.15 && motion.pitch_rad.abs() < 0.1);
            assert!(vehicle.state.front_spin_rad_s >= 0.0 && vehicle.state.rear_spin_rad_s >= 0.0);
        }
    }
}

/// The front axle's static load, the contact half-length of one front tyre at half of it
/// (written out: the chord of the tyre's circle at its deflection) and the small-slip trail
/// a/3 + t_m of the oracle car, m.
fn oracle_front_trail_m(params: &VehicleParams) -> f64 {
    let wheelbase = params.wheelbase_m();
    let wheel_load_n = 0.5 * params.mass_kg * GRAVITY_M_S2 * params.cg_to_rear_axle_m / wheelbase;
    let deflection_m = wheel_load_n / params.two_track.tyre_vertical_stiffness_n_m;
    let r = params.wheel_radius_m;
    let half_length_m = (2.0 * r * deflection_m - deflection_m * deflection_m).sqrt();
    half_length_m / 3.0 + params.steering.mechanical_trail_m
}

#[test]
fn a_small_steady_steer_is_felt_as_the_trail_times_the_front_axle_force() {
    // Steady state of the linear single track: the front axle carries m·a_y·l_r/L, its
    // moment about the steer axes is −(a/3 + t_m) times that, through the ratio and shared
    // with the assist (G at 80 km/h): T = −(a/3 + t_m)·m·a_y·l_r/(L·i·(1 + G)).
    let params = oracle_params();
    let mut vehicle = model(&params);
    let steer_rad = 0.05_f64.to_radians();
    let mut hold = SpeedHold::new(80.0 / 3.6);
    let mut motion = VehicleMotion::default();
    for _ in 0..15_000 {
        let throttle = hold.throttle(vehicle.speed_m_s());
        motion = vehicle.step(&input(steer_rad * params.steering_ratio, throttle, 0.0));
    }
    let s = vehicle.state;
    let lateral_m_s2 = s.acceleration_y_m_s2;
    assert!(lateral_m_s2 > 0.0);
    let front_axle_n =
        params.mass_kg * lateral_m_s2 * params.cg_to_rear_axle_m / params.wheelbase_m();
    let st = &params.steering;
    let fade = (s.forward_m_s / st.assist_fade_speed_m_s).min(1.0);
    let gain = st.assist_gain_parking + (st.assist_gain_high_speed - st.assist_gain_parking) * fade;
    let expected_nm =
        -oracle_front_trail_m(&params) * front_axle_n / (params.steering_ratio * (1.0 + gain));
    assert!(
        relative_error(motion.steering_wheel_torque_nm, expected_nm) < 0.01,
        "torque {} N·m, expected {expected_nm} N·m (a_y {lateral_m_s2} m/s²)",
        motion.steering_wheel_torque_nm
    );
    assert_eq!(
        motion.steering_wheel_torque_nm,
        vehicle.steering_column().torque_nm
    );
}

/// The linearised single track with its steering column, hands off, at forward speed `u`:
/// states (v, r, θ, θ̇), `ẋ = f(x)`, in the oracle car's own stiffnesses.
fn linear_car_and_column(params: &VehicleParams, u: f64, x: [f64; 4]) -> [f64; 4] {
    let wheelbase = params.wheelbase_m();
    let (l_f, l_r) = (params.cg_to_front_axle_m, params.cg_to_rear_axle_m);
    let per_unit = params.tyre_c * params.tyre_d * params.road_friction_coefficient;
    let weight = params.mass_kg * GRAVITY_M_S2;
    let c_f = per_unit * params.tyre_lateral_b_front * weight * l_r / wheelbase;
    let c_r = per_unit * params.tyre_lateral_b_rear * weight * l_f / wheelbase;
    let [v, r, angle, rate] = x;
    let alpha_f = angle / params.steering_ratio - (v + l_f * r) / u;
    let alpha_r = -(v - l_r * r) / u;
    let (f_f, f_r) = (c_f * alpha_f, c_r * alpha_r);
    let st = &params.steering;
    [
        (f_f + f_r) / params.mass_kg - u * r,
        (l_f * f_f - l_r * f_r) / params.yaw_inertia_kg_m2,
        rate,
        (-oracle_front_trail_m(params) * f_f / params.steering_ratio - st.damping_nms_rad * rate)
            / st.inertia_kg_m2,
    ]
}

#[test]
fn a_released_wheel_returns_to_centre_as_the_linearised_car_and_column_predict() {
    // No friction: the released wheel then rings down like the linear system, which an
    // independent RK4 integration of the linearised car and column predicts from the state
    // at the release.
    let mut params = oracle_params();
    params.steering.friction_nm = 0.0;
    let mut vehicle = model(&params);
    let angle_rad = 1.0_f64.to_radians();
    let mut hold = SpeedHold::new(80.0 / 3.6);
    for _ in 0..10_000 {
        let throttle = hold.throttle(vehicle.speed_m_s());
        vehicle.step(&input(angle_rad, throttle, 0.0));
    }
    vehicle.set_hands_off(true);
    let s = vehicle.state;
    let u = s.forward_m_s;
    let mut x = [
        s.lateral_m_s,
        s.yaw_rate_rad_s,
        s.column.angle_rad,
        s.column.rate_rad_s,
    ];
    assert!((x[2] - angle_rad).abs() < 1e-6 * angle_rad, "{x:?}");
    let h = 1e-5;
    let per_tick = (TICK_S / h).round() as usize;
    let (mut worst, mut peaks_model, mut peaks_linear) = (0.0_f64, Vec::new(), Vec::new());
    let (mut last_model, mut last_linear) = (0.0, 0.0);
    for tick in 0..2000 {
        let throttle = hold.throttle(vehicle.speed_m_s());
        let motion = vehicle.step(&input(angle_rad, throttle, 0.0));
        assert_eq!(
            motion.steering_wheel_torque_nm, 0.0,
            "hands off: nothing felt"
        );
        for _ in 0..per_tick {
            let k1 = linear_car_and_column(&params, u, x);
            let k2 =
                linear_car_and_column(&params, u, std::array::from_fn(|i| x[i] + 0.5 * h * k1[i]));
            let k3 =
                linear_car_and_column(&params, u, std::array::from_fn(|i| x[i] + 0.5 * h * k2[i]));
            let k4 = linear_car_and_column(&params, u, std::array::from_fn(|i| x[i] + h * k3[i]));
            x = std::array::from_fn(|i| {
                x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            });
        }
        let column = vehicle.steering_column();
        worst = worst.max((column.angle_rad - x[2]).abs());
        if tick > 0 && last_model > 0.0 && column.rate_rad_s <= 0.0 {
            peaks_model.push(column.angle_rad);
        }
        if tick > 0 && last_linear > 0.0 && x[3] <= 0.0 {
            peaks_linear.push(x[2]);
        }
        last_model = column.rate_rad_s;
        last_linear = x[3];
    }
    // The whole 2 s trace within 3 % of the released angle.
    assert!(
        worst < 0.03 * angle_rad,
        "largest difference {:.3e} rad of {angle_rad:.3e} rad",
        worst
    );
    // Back at the centre, and ringing down with the linear system's decrement.
    let column = vehicle.steering_column();
    assert!(column.angle_rad.abs() < 0.02 * angle_rad, "{column:?}");
    assert!(
        peaks_model.len() >= 2 && peaks_linear.len() >= 2,
        "{peaks_model:?} {peaks_linear:?}"
    );
    let decrement = |peaks: &[f64]| (peaks[0] / peaks[1]).ln();
    assert!(
        (decrement(&peaks_model) - decrement(&peaks_linear)).abs() < 0.1 * decrement(&peaks_linear),
        "decrement {} vs the linear system's {}",
        decrement(&peaks_model),
        decrement(&peaks_linear)
    );
}

#[test]
fn the_two_track_car_pulls_a_steered_wheel_back_and_returns_it_when_released() {
    let params = VehicleParams {
        initial_speed_m_s: 20.0,
        ..VehicleParams::default()
    };
    let mut vehicle = VehicleModel::new(&params, TICK_S).expect("valid parameters");
    let mut hold = SpeedHold::new(20.0);
    let angle_rad = 10.0_f64.to_radians();
    let mut motion = VehicleMotion::default();
    for _ in 0..5000 {
        let throttle = hold.throttle(vehicle.speed_m_s());
        motion = vehicle.step(&input(angle_rad, throttle, 0.0));
    }
    // Steering left at speed: the wheel pulls clockwise, towards the centre.
    assert!(motion.steering_wheel_torque_nm < 0.0, "{motion:?}");
    // Per m/s² of lateral acceleration, within what drivers of compact cars feel on centre
    // (about 0.2–3 N·m per m/s²).
    let gradient = -motion.steering_wheel_torque_nm / motion.specific_force_head_m_s2[1].abs();
    assert!((0.2..3.0).contains(&gradient), "{gradient} N·m per m/s²");
    vehicle.set_hands_off(true);
    for _ in 0..3000 {
        let throttle = hold.throttle(vehicle.speed_m_s());
        motion = vehicle.step(&input(angle_rad, throttle, 0.0));
    }
    let column = vehicle.steering_column();
    assert!(column.angle_rad.abs() < 0.05 * angle_rad, "{column:?}");
    assert_eq!(motion.steering_wheel_torque_nm, 0.0);
    // Standing still there is no lateral force and nothing to feel.
    let mut parked = VehicleModel::new(&VehicleParams::default(), TICK_S).expect("valid");
    for _ in 0..500 {
        motion = parked.step(&input(0.0, 0.0, 1.0));
    }
    assert!(motion.steering_wheel_torque_nm.abs() < 1e-6, "{motion:?}");
}
