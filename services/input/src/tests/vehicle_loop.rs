//! Closed-loop tests of the scripted scenarios with the pipeline's own vehicle model
//! (`efds_vehicle::VehicleModel` with the default `[vehicle]` parameters, whichever model
//! is the default), stepped at 1 ms with the driver's output held for 20 ms, as the
//! pipeline runs them. The oracles are independent of both: the ISO 3888-1 lane geometry,
//! a_y = v²/R on a circle, the ISO 7401 rise time, standstill at a stop line.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use efds_config::{Config, InputParams};
use efds_vehicle::VehicleModel;
use shared_types::{DriverInput, VehicleMotion};

use crate::{CirclePhase, CityPhase, DriverSource, InputCore, StepSteerPhase};

const TICK_S: f64 = 0.001;
const TICKS_PER_INPUT: u64 = 20;
const INPUT_PERIOD_S: f64 = 0.02;

fn vehicle() -> (VehicleModel, f64) {
    let config = Config::default();
    (
        VehicleModel::new(&config.vehicle, TICK_S).expect("default vehicle"),
        config.vehicle.steering_ratio,
    )
}

/// One 1 ms sample of a run.
#[derive(Debug, Clone, Copy)]
struct Record {
    motion: VehicleMotion,
    input: DriverInput,
}

/// Run driver and vehicle for `duration_s` (or until `stop`), one record per 1 ms; the
/// core's state can be looked at every input period through `observe`.
fn run(
    params: &InputParams,
    duration_s: f64,
    mut observe: impl FnMut(&InputCore, &VehicleMotion) -> bool,
) -> Vec<Record> {
    let (mut model, steering_ratio) = vehicle();
    let mut core = InputCore::new(params, steering_ratio, None).unwrap();
    let ticks = (duration_s / TICK_S) as u64;
    let mut records = Vec::with_capacity(ticks as usize);
    let mut motion = model.step(&DriverInput::default());
    let mut input = DriverInput::default();
    for tick in 0..ticks {
        if tick % TICKS_PER_INPUT == 0 {
            let t_s = (tick / TICKS_PER_INPUT) as f64 * INPUT_PERIOD_S;
            input = core.step(t_s, Some(&motion));
            if observe(&core, &motion) {
                break;
            }
        }
        motion = model.step(&input);
        records.push(Record { motion, input });
    }
    records
}

/// The lateral specific force in the level (road) frame, m/s²: the body-frame specific
/// force rotated back by the roll angle (docs/models.md §0: roll positive right side down, so
/// the body's y axis points up-left in a left turn).
fn level_lateral_m_s2(motion: &VehicleMotion) -> f64 {
    let [_, f_y, f_z] = motion.specific_force_head_m_s2;
    f_y * motion.roll_rad.cos() - f_z * motion.roll_rad.sin()
}

#[test]
fn steady_state_circle_holds_r_40_m_and_a_y_equals_v2_over_r_while_the_speed_rises() {
    let params = InputParams {
        scenario: efds_config::input::Scenario::SteadyStateCircle,
        ..InputParams::default()
    };
    let radius_m = 40.0;
    let mut ramp_started = false;
    let records = run(&params, 150.0, |core, _| {
        let DriverSource::Scripted(driver) = core.source() else {
            panic!("scripted");
        };
        ramp_started |= matches!(driver.circle_phase(), Some(CirclePhase::Ramp { .. }));
        driver.finished()
    });
    assert!(ramp_started, "the speed ramp never started");
    let last = records.last().unwrap();
    let end_m_s = 55.0 / 3.6;
    assert!(
        (last.motion.speed_m_s - end_m_s).abs() < 0.02 * end_m_s,
        "ended at {} m/s",
        last.motion.speed_m_s
    );
    // Independent oracle: the circle's centre is (0, 40); from 20 km/h on (after the
    // run-up has settled) the car stays on the circle and a_y = v²/R.
    let mut worst_radius_error_m: f64 = 0.0;
    let mut worst_a_y_error: f64 = 0.0;
    let mut samples = 0;
    let mut max_a_y_m_s2: f64 = 0.0;
    for record in records.iter().skip(20_000) {
        let motion = &record.motion;
        let [x_m, y_m] = motion.position_world_m;
        let r_m = (x_m * x_m + (y_m - radius_m).powi(2)).sqrt();
        worst_radius_error_m = worst_radius_error_m.max((r_m - radius_m).abs());
        let v_m_s = motion.speed_m_s;
        let expected_m_s2 = v_m_s * v_m_s / radius_m;
        let a_y_m_s2 = level_lateral_m_s2(motion);
        max_a_y_m_s2 = max_a_y_m_s2.max(a_y_m_s2);
        worst_a_y_error = worst_a_y_error.max((a_y_m_s2 - expected_m_s2).abs() / expected_m_s2);
        samples += 1;
    }
    println!(
        "steady-state circle: {samples} samples, worst |r − 40| = {worst_radius_error_m:.3} m, \
         worst |a_y − v²/R|/(v²/R) = {:.2} %, max a_y {max_a_y_m_s2:.2} m/s², {} s",
        100.0 * worst_a_y_error,
        records.len() as f64 * TICK_S
    );
    assert!(samples > 50_000, "{samples}");
    assert!(worst_radius_error_m < 0.5, "{worst_radius_error_m}");
    assert!(worst_a_y_error < 0.05, "{worst_a_y_error}");
    // It is a real ramp: the end a_y is v²/R at 55 km/h = 5.83 m/s².
    assert!(max_a_y_m_s2 > 5.5, "{max_a_y_m_s2}");
}

#[test]
fn double_lane_change_at_80_km_h_passes_the_cones_with_the_vehicle_model() {
    let params = InputParams {
        lane_change_speed_km_h: 80.0,
        run_up_m: 250.0,
        ..InputParams::default()
    };
    let end_x_m = params.run_up_m + 125.0 + 5.0;
    let records = run(&params, 40.0, |_, motion| {
        motion.position_world_m[0] > end_x_m
    });
    assert!(records.last().unwrap().motion.position_world_m[0] > end_x_m - 1.0);
    // ISO 3888-1, W = 1.73 m: lanes 2.153 m (0…15 m, centre 0), 2.326 m (45…70 m, centre
    // 3.5), 2.499 m (95…125 m, centre 0); the centre of gravity may be (width − W)/2 off.
    let lanes = [
        (0.0, 15.0, 0.0, 2.153),
        (45.0, 70.0, 3.5, 2.326),
        (95.0, 125.0, 0.0, 2.499),
    ];
    let mut worst_use: f64 = 0.0;
    let mut in_lanes = 0;
    let mut max_a_y: f64 = 0.0;
    for record in &records {
        let [x_m, y_m] = record.motion.position_world_m;
        let s_m = x_m - params.run_up_m;
        max_a_y = max_a_y.max(level_lateral_m_s2(&record.motion).abs());
        for (start_m, end_m, centre_m, width_m) in lanes {
            if (start_m..=end_m).contains(&s_m) {
                let tolerance_m = 0.5 * (width_m - 1.73);
                let off_m = (y_m - centre_m).abs();
                worst_use = worst_use.max(off_m / tolerance_m);
                in_lanes += 1;
                assert!(
                    off_m <= tolerance_m,
                    "y = {y_m:.3} m at s = {s_m:.2} m: lane centre {centre_m} ± {tolerance_m:.4}"
                );
            }
        }
        // At the set speed through the course (within 3 %).
        if (0.0..=125.0).contains(&s_m) {
            let v = record.motion.speed_m_s;
            assert!(
                (v - 80.0 / 3.6).abs() < 0.03 * 80.0 / 3.6,
                "{v} m/s at s = {s_m}"
            );
        }
    }
    println!(
        "double lane change at 80 km/h: worst lane use {worst_use:.3} of the tolerance, \
         max |a_y| {max_a_y:.2} m/s², {in_lanes} samples in lanes"
    );
    // 70 m of lanes at 22.2 m/s: ≈ 3150 samples.
    assert!(in_lanes > 3000, "{in_lanes}");
    assert!(worst_use < 1.0);
}

#[test]
fn step_steer_ramps_within_the_iso_7401_time_then_stops_and_finishes() {
    let params = InputParams {
        scenario: efds_config::input::Scenario::StepSteer,
        ..InputParams::default()
    };
    let target_rad = params.step_steer_wheel_angle_deg.to_radians();
    let mut steer_start_s = None;
    let mut finished_at_speed_m_s = None;
    let records = run(&params, 60.0, |core, motion| {
        let DriverSource::Scripted(driver) = core.source() else {
            panic!("scripted");
        };
        if let Some(StepSteerPhase::Steer { since_s, .. }) = driver.step_steer_phase() {
            steer_start_s.get_or_insert(since_s);
        }
        if driver.finished() {
            finished_at_speed_m_s = Some(motion.speed_m_s);
        }
        driver.finished()
    });
    let start_s = steer_start_s.expect("the step happened");
    let inputs: Vec<(f64, DriverInput)> = records
        .iter()
        .step_by(TICKS_PER_INPUT as usize)
        .map(|r| (r.input.t_input_s, r.input))
        .collect();
    // ISO 7401: 10 % → 90 % of the angle within 0.15 s; the angle is reached and held.
    let first_at = |fraction: f64| {
        inputs
            .iter()
            .find(|(t, input)| {
                *t >= start_s && input.steering_wheel_angle_rad >= fraction * target_rad
            })
            .map(|(t, _)| *t)
            .expect("reached")
    };
    let rise_s = first_at(0.9) - first_at(0.1);
    let full_s = first_at(1.0 - 1e-12) - start_s;
    println!("step steer: 10-90 % in {rise_s:.3} s, full angle after {full_s:.3} s");
    assert!(rise_s <= 0.15 + 1e-9, "{rise_s}");
    assert!(
        full_s <= params.step_steer_ramp_s + INPUT_PERIOD_S + 1e-9,
        "{full_s}"
    );
    // At 80 km/h before the step; throttle frozen and angle held during it.
    let at_step = records
        .iter()
        .find(|r| r.input.t_input_s >= start_s)
        .unwrap();
    assert!((at_step.motion.speed_m_s - 80.0 / 3.6).abs() < 0.01 * 80.0 / 3.6);
    let during: Vec<&DriverInput> = inputs
        .iter()
        .filter(|(t, _)| {
            *t >= start_s && *t < start_s + params.step_steer_ramp_s + params.step_steer_duration_s
        })
        .map(|(_, input)| input)
        .collect();
    let throttle = during[0].throttle_ratio;
    assert!(during
        .iter()
        .all(|i| i.throttle_ratio == throttle && i.brake_ratio == 0.0));
    // The car turns left and its yaw rate settles: the last second of the hold within 2 %
    // of its mean.
    let hold_end_s = start_s + params.step_steer_ramp_s + params.step_steer_duration_s;
    let last_second: Vec<f64> = records
        .iter()
        .filter(|r| r.motion.t_s > hold_end_s - 1.0 && r.motion.t_s < hold_end_s)
        .map(|r| r.motion.angular_velocity_rad_s[2])
        .collect();
    let mean = last_second.iter().sum::<f64>() / last_second.len() as f64;
    assert!(mean > 0.05, "yaw rate {mean}");
    assert!(last_second.iter().all(|r| (r - mean).abs() < 0.02 * mean));
    // Then it brakes to a standstill: finished.
    let speed_m_s = finished_at_speed_m_s.expect("finished");
    assert!(speed_m_s < 0.1, "{speed_m_s}");
}

#[test]
fn city_loop_stops_at_both_stop_lines_and_completes_the_loop() {
    let params = InputParams {
        scenario: efds_config::input::Scenario::City,
        ..InputParams::default()
    };
    let mut laps = 0;
    let mut standing_periods = [0_u32; 2];
    let mut stop_positions = Vec::new();
    let mut stop_lines = [0.0; 2];
    let mut next_stop = 0;
    let records = run(&params, 200.0, |core, motion| {
        let DriverSource::Scripted(driver) = core.source() else {
            panic!("scripted");
        };
        let (phase, done_laps, stops) = driver.city_progress().expect("city");
        stop_lines = driver.city_stop_lines_m().expect("city");
        if let CityPhase::Standing { .. } = phase {
            let index = (stops % 2) as usize;
            if standing_periods[index] == 0 {
                stop_positions.push(motion.position_world_m);
            }
            standing_periods[index] += 1;
            // Standing means standing: below 0.1 m/s.
            assert!(motion.speed_m_s < 0.1, "{}", motion.speed_m_s);
        }
        next_stop = stops;
        laps = done_laps;
        laps >= 1 && stops >= 2
    });
    let _ = next_stop;
    let duration_s = records.len() as f64 * TICK_S;
    println!(
        "city: lap done after {duration_s:.1} s, stood {:?} periods at the stop lines {stop_lines:?}, \
         stopped at {stop_positions:?}",
        standing_periods
    );
    assert!(laps >= 1, "no lap in {duration_s} s");
    // The stop time is 3 s = 150 periods at each line.
    for periods in standing_periods {
        assert!(periods >= 150, "{standing_periods:?}");
    }
    // Independent geometry of the stop lines: the loop fits a square of side 120 m with
    // 12 m corners and starts at (0, 0) at the start of its first straight, so the square
    // spans x = −12 … 108, y = 0 … 120; the lines are in the middle of straights 2
    // (x = 108, y = 60) and 4 (x = −12, y = 60).
    assert_eq!(stop_positions.len(), 2);
    for (position, line) in stop_positions.iter().zip([[108.0, 60.0], [-12.0, 60.0]]) {
        let distance_m = ((position[0] - line[0]).powi(2) + (position[1] - line[1]).powi(2)).sqrt();
        assert!(
            distance_m < 2.0,
            "stopped at {position:?}, line at {line:?}"
        );
    }
    // On the loop all the way: within 1 m of the square's sides or corner arcs.
    let track = crate::track::Track::square_loop(120.0, 12.0);
    let worst_m = records
        .iter()
        .map(|r| track.position_of(r.motion.position_world_m).lateral_m.abs())
        .fold(0.0, f64::max);
    println!("city: worst distance from the loop {worst_m:.3} m");
    assert!(worst_m < 1.0, "{worst_m}");
}
