//! Tests of the two-track model against independent numbers: the linear single-track
//! formula of docs/models.md §4.4 with the model's own cornering stiffnesses, the circle's
//! kinematics, the friction limit of braking, the energy balance of free motion, the sign
//! conventions of docs/models.md §0 and the rear-axle delay of the road.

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

fn model(params: &VehicleParams) -> TwoTrackModel {
    TwoTrackModel::new(params, TICK_S).expect("valid parameters")
}

fn at_speed(speed_m_s: f64) -> VehicleParams {
    VehicleParams {
        initial_speed_m_s: speed_m_s,
        ..VehicleParams::default()
    }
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

/// A road of a few sinusoids per track (wavelengths 0.7–12 m, a few mm to 1 cm).
struct SineRoad;

impl RoadSurface for SineRoad {
    fn height_m(&self, track: RoadTrack, distance_m: f64) -> f64 {
        let phase = match track {
            RoadTrack::Left => 0.0,
            RoadTrack::Right => 1.3,
        };
        let tau = std::f64::consts::TAU;
        0.01 * (tau * distance_m / 12.0 + phase).sin()
            + 0.004 * (tau * distance_m / 3.1 + 2.0 * phase).sin()
            + 0.002 * (tau * distance_m / 0.7 + 0.5 * phase).sin()
    }
}

/// A 3 cm half-cosine bump, 0.6 m long, starting 10 m ahead on both tracks.
struct Bump;

impl RoadSurface for Bump {
    fn height_m(&self, _track: RoadTrack, distance_m: f64) -> f64 {
        let start_m = 10.0 + 2.34;
        let along = distance_m - start_m;
        if (0.0..0.6).contains(&along) {
            0.015 * (1.0 - (std::f64::consts::TAU * along / 0.6).cos())
        } else {
            0.0
        }
    }
}

#[test]
fn standing_still_on_a_flat_road_senses_exactly_gravity_and_does_not_creep() {
    let mut vehicle = model(&VehicleParams::default());
    let mut motion = VehicleMotion::default();
    for _ in 0..5000 {
        motion = vehicle.step(&input(0.0, 0.0, 0.0));
    }
    let [f_x, f_y, f_z] = motion.specific_force_head_m_s2;
    assert!(f_x.abs() < 1e-12 && f_y.abs() < 1e-12, "{f_x} {f_y}");
    assert!((f_z - GRAVITY_M_S2).abs() < 1e-12, "{f_z}");
    assert_eq!(motion.speed_m_s, 0.0);
    assert_eq!(motion.position_world_m, [0.0, 0.0]);
    assert_eq!(motion.road_vertical_acceleration_m_s2, 0.0);
    assert_eq!(motion.standstill, 1);
    assert!(vehicle.state.heave_m.abs() < 1e-12 && vehicle.state.pitch_rad.abs() < 1e-12);
}

#[test]
fn small_steer_at_80_km_h_matches_the_linear_single_track_with_its_own_stiffnesses() {
    let params = at_speed(80.0 / 3.6);
    let mut vehicle = model(&params);
    let k = vehicle.constants;
    // Linearised axle cornering stiffnesses μ·B·C·D(Fz)·Fz at the static wheel loads.
    let c_front = k.static_cornering_stiffness_n_rad(0) + k.static_cornering_stiffness_n_rad(2);
    let c_rear = k.static_cornering_stiffness_n_rad(1) + k.static_cornering_stiffness_n_rad(3);
    let (l_f, l_r) = (params.cg_to_front_axle_m, params.cg_to_rear_axle_m);
    let wheelbase = l_f + l_r;
    let understeer = k.mass_kg / wheelbase * (l_r / c_front - l_f / c_rear);
    // B front 8 < B rear 10 with near-equal static loads: the parameters imply understeer.
    assert!(understeer > 0.0, "{understeer}");

    let steer_rad = 0.25_f64.to_radians();
    let mut hold = SpeedHold::new(80.0 / 3.6);
    for _ in 0..8000 {
        let throttle = hold.throttle(vehicle.speed_m_s());
        vehicle.step(&input(steer_rad * params.steering_ratio, throttle, 0.0));
    }
    let s = vehicle.state;
    let speed = s.forward_m_s;
    let yaw_gain = s.omega_rad_s[2] / steer_rad;
    let lateral_gain = s.acceleration_m_s2[1] / steer_rad;
    let expected_yaw_gain = speed / (wheelbase + understeer * speed * speed);
    let expected_lateral_gain = speed * expected_yaw_gain;
    let yaw_error = (yaw_gain / expected_yaw_gain - 1.0).abs();
    let lateral_error = (lateral_gain / expected_lateral_gain - 1.0).abs();
    println!(
        "v {speed:.3} m/s, K {understeer:.4e}: r/δ {yaw_gain:.4} vs {expected_yaw_gain:.4} \
         ({yaw_error:.4}), a_y/δ {lateral_gain:.3} vs {expected_lateral_gain:.3} ({lateral_error:.4})"
    );
    assert!((speed - 80.0 / 3.6).abs() < 0.1, "{speed}");
    assert!(yaw_error < 0.05, "{yaw_error}");
    assert!(lateral_error < 0.05, "{lateral_error}");
    // The measured understeer gradient has the sign of the parameters' one.
    let measured = (speed / yaw_gain - wheelbase) / (speed * speed);
    assert!(measured > 0.0, "{measured}");
}

#[test]
fn steady_state_circle_of_40_m_has_a_y_equal_to_v_squared_over_r() {
    let params = at_speed(12.0);
    let mut vehicle = model(&params);
    let radius = 40.0;
    let centre = [0.0, radius];
    let wheelbase = params.wheelbase_m();
    let mut hold = SpeedHold::new(12.0);
    let mut integral = 0.0;
    let (mut sum_ay, mut sum_v2_over_r, mut worst_radius_error, mut samples) =
        (0.0, 0.0, 0.0_f64, 0.0);
    let mut motion = VehicleMotion::default();
    for tick in 0..25_000 {
        let [x, y] = motion.position_world_m;
        let (dx, dy) = (x - centre[0], y - centre[1]);
        let distance = dx.hypot(dy);
        let outside = distance - radius;
        // The tangent of a left (counter-clockwise) circle, and the course of the car.
        let desired_course = dy.atan2(dx) + std::f64::consts::FRAC_PI_2;
        let course = motion.yaw_rad + motion.sideslip_rad;
        let course_error = wrap_angle(desired_course - course);
        integral += 0.02 * outside * TICK_S;
        let road_wheel = wheelbase / radius + 0.03 * outside + 0.8 * course_error + integral;
        let throttle = hold.throttle(vehicle.speed_m_s());
        motion = vehicle.step(&input(road_wheel * params.steering_ratio, throttle, 0.0));
        if tick >= 20_000 {
            let s = &vehicle.state;
            let speed_sq = s.forward_m_s.powi(2) + s.lateral_m_s.powi(2);
            sum_ay += s.acceleration_m_s2[1];
            sum_v2_over_r += speed_sq / distance;
            worst_radius_error = worst_radius_error.max(outside.abs());
            samples += 1.0;
        }
    }
    let (a_y, expected) = (sum_ay / samples, sum_v2_over_r / samples);
    println!("a_y {a_y:.4} m/s² vs v²/R {expected:.4}, radius error ≤ {worst_radius_error:.3} m");
    assert!(worst_radius_error < 0.3, "{worst_radius_error}");
    assert!((a_y / expected - 1.0).abs() < 0.01, "{a_y} {expected}");
    // A left turn rolls the right side down (docs/models.md §0), in the output too.
    assert!(vehicle.state.roll_rad > 0.0 && motion.roll_rad > 0.0);
    assert!(motion.specific_force_head_m_s2[1] > 0.0);
}

#[test]
fn braking_from_100_km_h_stays_below_the_friction_limit_and_pitches_nose_down() {
    let params = at_speed(100.0 / 3.6);
    let mu_g = params.road_friction_coefficient * GRAVITY_M_S2;
    let v0 = params.initial_speed_m_s;
    let mut vehicle = model(&params);
    let (mut peak_deceleration, mut min_pitch_while_braking) = (0.0_f64, f64::MAX);
    let mut stopped_after = None;
    let mut motion = VehicleMotion::default();
    for tick in 0..10_000 {
        motion = vehicle.step(&input(0.0, 0.0, 1.0));
        let deceleration = -vehicle.state.acceleration_m_s2[0];
        peak_deceleration = peak_deceleration.max(deceleration);
        if tick > 500 && vehicle.state.forward_m_s > 2.0 {
            min_pitch_while_braking = min_pitch_while_braking.min(motion.pitch_rad);
        }
        if vehicle.state.forward_m_s == 0.0 && stopped_after.is_none() {
            stopped_after = Some(tick);
        }
    }
    let distance = vehicle.state.travelled_m;
    let bound = v0 * v0 / (2.0 * mu_g);
    println!(
        "peak deceleration {peak_deceleration:.3} m/s² (μg {mu_g}), stop {distance:.2} m \
         (≥ {bound:.2}), pitch while braking ≥ {min_pitch_while_braking:.4} rad"
    );
    assert!(stopped_after.is_some());
    assert!(peak_deceleration < mu_g, "{peak_deceleration}");
    assert!(distance >= bound, "{distance} {bound}");
    assert!(distance >= v0 * v0 / (2.0 * peak_deceleration));
    // Not wildly longer: the brake demands 0.95 g, reached after the 30 ms pedal lag.
    assert!(distance < 1.15 * bound, "{distance}");
    assert!(min_pitch_while_braking > 0.005, "{min_pitch_while_braking}");
    // And it stays stopped, straight, without creeping backwards.
    assert!(motion.speed_m_s < 1e-6 && motion.standstill == 1);
    assert!(motion.position_world_m[1].abs() < 1e-6);
}

/// Kinetic + potential + spring energy of the state on a flat road, J.
fn energy(vehicle: &TwoTrackModel) -> f64 {
    let k = &vehicle.constants;
    let s = &vehicle.state;
    let (sin_roll, cos_roll) = s.roll_rad.sin_cos();
    let (sin_pitch, cos_pitch) = s.pitch_rad.sin_cos();
    let row_z = [-sin_pitch, sin_roll * cos_pitch, cos_roll * cos_pitch];
    let mut e = 0.5 * k.mass_kg * (s.forward_m_s.powi(2) + s.lateral_m_s.powi(2))
        + 0.5 * k.sprung_mass_kg * s.heave_m_s.powi(2)
        + k.sprung_mass_kg * GRAVITY_M_S2 * s.heave_m;
    for axis in 0..3 {
        e += 0.5 * k.inertia_kg_m2[axis] * s.omega_rad_s[axis].powi(2);
    }
    let mut deflection = [0.0; WHEELS];
    for i in 0..WHEELS {
        let corner = [k.wheel_x_m[i], k.wheel_y_m[i], -k.roll_arm_m];
        let corner_z = s.heave_m + dot(row_z, corner) + k.roll_arm_m;
        deflection[i] = s.wheel_z_m[i] - corner_z;
        let z = s.wheel_z_m[i];
        e += 0.5 * k.unsprung_mass_kg[i] * s.wheel_z_m_s[i].powi(2)
            + 0.5 * k.spin_inertia_kg_m2[i] * s.spin_rad_s[i].powi(2)
            + k.unsprung_mass_kg[i] * GRAVITY_M_S2 * z
            + k.static_spring_n[i] * deflection[i]
            + 0.5 * k.spring_n_m[i] * deflection[i].powi(2)
            - k.static_load_n[i] * z
            + 0.5 * k.tyre_vertical_n_m * z * z;
    }
    for (left, right) in [(0, 2), (1, 3)] {
        e += 0.5 * k.anti_roll_bar_n_m[left] * (deflection[left] - deflection[right]).powi(2);
    }
    e
}

#[test]
fn free_motion_after_a_disturbance_only_loses_energy_and_settles() {
    let mut vehicle = model(&VehicleParams::default());
    vehicle.state.heave_m_s = 0.3;
    vehicle.state.omega_rad_s = [0.4, -0.3, 0.0];
    vehicle.state.wheel_z_m_s = [0.5, -0.2, 0.0, 0.3];
    let start = energy(&vehicle);
    let mut last = start;
    let mut worst_rise = 0.0_f64;
    for _ in 0..4000 {
        vehicle.step(&input(0.0, 0.0, 0.0));
        let now = energy(&vehicle);
        worst_rise = worst_rise.max(now - last);
        last = now;
    }
    println!("energy {start:.4} J → {last:.3e} J, worst rise per tick {worst_rise:.3e} J");
    assert!(start > 50.0, "{start}");
    // Semi-implicit Euler's energy wobbles by O(h·ω) within a wheel-hop period; the
    // dampers take far more per tick. Allow 0.1 % of the start per tick.
    assert!(worst_rise < 1e-3 * start, "{worst_rise}");
    assert!(last < 1e-4 * start, "{last}");
    assert!(vehicle.state.forward_m_s < 1e-3);
}

#[test]
fn a_bump_under_the_front_wheels_raises_the_nose_first_and_the_rear_follows_after_l_over_u() {
    let params = at_speed(10.0);
    let mut vehicle = model(&params);
    vehicle.set_road(Arc::new(Bump));
    let mut first_pitch = None;
    let (mut front_peak, mut rear_peak) = ((0.0, 0), (0.0, 0));
    let mut road_vibration = 0.0_f64;
    for tick in 0..2500 {
        let motion = vehicle.step(&input(0.0, 0.0, 0.0));
        let s = &vehicle.state;
        if first_pitch.is_none() && s.pitch_rad.abs() > 1e-4 {
            first_pitch = Some(s.pitch_rad);
        }
        if s.wheel_z_m[0] > front_peak.0 {
            front_peak = (s.wheel_z_m[0], tick);
        }
        if s.wheel_z_m[1] > rear_peak.0 {
            rear_peak = (s.wheel_z_m[1], tick);
        }
        road_vibration = road_vibration.max(motion.road_vertical_acceleration_m_s2.abs());
    }
    let first_pitch = first_pitch.expect("the bump pitches the body");
    // Pitch is positive nose down (docs/models.md §0): the nose rises first.
    assert!(first_pitch < 0.0, "{first_pitch}");
    let speed = vehicle.state.forward_m_s;
    let delay_s = f64::from(rear_peak.1 - front_peak.1) * TICK_S;
    let expected_s = params.wheelbase_m() / speed;
    println!("first pitch {first_pitch:.2e}, rear delay {delay_s:.3} s vs {expected_s:.3} s");
    assert!(
        (delay_s - expected_s).abs() < 0.01,
        "{delay_s} {expected_s}"
    );
    assert!(road_vibration > 1.0, "{road_vibration}");
}

#[test]
fn the_road_share_leaves_the_manoeuvre_motion_and_goes_to_the_vibration_channel() {
    let params = at_speed(20.0);
    let mut rough = model(&params);
    rough.set_road(Arc::new(SineRoad));
    let mut flat = model(&params);
    let (mut body_pitch_sq, mut output_pitch_sq, mut vibration_sq) = (0.0, 0.0, 0.0);
    let (mut output_fz_diff_sq, mut n) = (0.0, 0.0);
    for tick in 0..6000 {
        let drive = input(0.0, 0.1, 0.0);
        let on_rough = rough.step(&drive);
        let on_flat = flat.step(&drive);
        if tick >= 1000 {
            body_pitch_sq += rough.state.pitch_rad.powi(2);
            output_pitch_sq += (on_rough.pitch_rad - on_flat.pitch_rad).powi(2);
            vibration_sq += on_rough.road_vertical_acceleration_m_s2.powi(2);
            output_fz_diff_sq += (on_rough.specific_force_head_m_s2[2]
                - on_flat.specific_force_head_m_s2[2])
                .powi(2);
            n += 1.0;
        }
    }
    let rms = |sum: f64| (sum / n).sqrt();
    println!(
        "pitch rms body {:.2e} rad, output − flat {:.2e} rad; vibration rms {:.3} m/s², \
         f_z − flat {:.3e} m/s²",
        rms(body_pitch_sq),
        rms(output_pitch_sq),
        rms(vibration_sq),
        rms(output_fz_diff_sq)
    );
    assert!(rms(vibration_sq) > 0.3);
    assert!(rms(output_pitch_sq) < 0.05 * rms(body_pitch_sq));
    assert!(rms(output_fz_diff_sq) < 0.05 * rms(vibration_sq));
}

#[test]
fn throttle_squats_and_the_head_is_pushed_back() {
    let mut vehicle = model(&VehicleParams::default());
    let mut motion = VehicleMotion::default();
    for _ in 0..2000 {
        motion = vehicle.step(&input(0.0, 1.0, 0.0));
    }
    assert!(motion.specific_force_head_m_s2[0] > 2.0, "{motion:?}");
    assert!(motion.pitch_rad < 0.0, "{}", motion.pitch_rad);
    assert!(motion.speed_m_s > 5.0);
}

#[test]
fn same_inputs_give_bit_identical_outputs_and_reset_replays() {
    let params = at_speed(15.0);
    let mut first = model(&params);
    let mut second = model(&params);
    first.set_road(Arc::new(SineRoad));
    second.set_road(Arc::new(SineRoad));
    let drive = |tick: u32| input(0.8 * (f64::from(tick) * 0.003).sin(), 0.3, 0.0);
    let mut recorded = Vec::new();
    for tick in 0..2000 {
        let a = first.step(&drive(tick));
        let b = second.step(&drive(tick));
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
        recorded.push(format!("{a:?}"));
    }
    first.reset();
    for (tick, expected) in (0..2000).zip(&recorded) {
        assert_eq!(&format!("{:?}", first.step(&drive(tick))), expected);
    }
}

#[test]
fn bad_input_is_counted_and_held() {
    let mut vehicle = model(&VehicleParams::default());
    vehicle.step(&input(0.5, 0.2, 0.0));
    vehicle.step(&input(f64::NAN, 2.0, 0.0));
    assert_eq!(vehicle.input_fault_count(), 1);
    assert_eq!(vehicle.state.held.steering_wheel_angle_rad, 0.5);
    assert_eq!(vehicle.state.held.throttle_ratio, 1.0);
}

#[test]
fn violent_driving_stays_finite() {
    for friction in [1.0, 0.2] {
        let params = VehicleParams {
            road_friction_coefficient: friction,
            initial_speed_m_s: 30.0,
            ..VehicleParams::default()
        };
        let mut vehicle = model(&params);
        vehicle.set_road(Arc::new(SineRoad));
        for tick in 0..8000_u32 {
            let t = f64::from(tick) * TICK_S;
            let steer = 8.0 * (2.0 * t).sin();
            let brake = if (t % 2.0) > 1.5 { 1.0 } else { 0.0 };
            let motion = vehicle.step(&input(steer, 1.0 - brake, brake));
            for value in motion.specific_force_head_m_s2 {
                assert!(value.is_finite() && value.abs() < 100.0, "{motion:?}");
            }
            assert!(motion.roll_rad.abs() < 0.3 && motion.pitch_rad.abs() < 0.3);
        }
    }
}

#[test]
fn construction_rejects_bad_ticks_and_unstable_substeps() {
    let params = VehicleParams::default();
    for bad in [0.0, -1.0, f64::NAN, 1.0] {
        assert!(matches!(
            TwoTrackModel::new(&params, bad),
            Err(VehicleError::InvalidTickPeriod { .. })
        ));
    }
    let coarse = VehicleParams {
        integration_substeps: 1,
        slip_speed_floor_m_s: 0.05,
        ..VehicleParams::default()
    };
    assert!(matches!(
        TwoTrackModel::new(&coarse, 0.01),
        Err(VehicleError::SubstepTooLong { .. })
    ));
}
