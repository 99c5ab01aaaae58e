//! Closed-loop tests of the scripted driver against an independent vehicle written here: a
//! kinematic bicycle (wheelbase 2.34 m, steering ratio 16, reference point at the rear
//! axle) with a first-order speed response `v̇ = 3·throttle − 9·brake − 0.03·v` (m/s²),
//! stepped at 1 ms with the driver's output held for 20 ms.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use efds_config::InputParams;
use shared_types::{buttons, DriverInput, InputSource, VehicleMotion};

use crate::course::{DoubleLaneChangeCourse, COURSE_LENGTH_M};
use crate::{BrakingPhase, DriverSource, InputCore, InputError};

const WHEELBASE_M: f64 = 2.34;
const STEERING_RATIO: f64 = 16.0;
const TICK_S: f64 = 0.001;
const TICKS_PER_INPUT: u64 = 20;
const INPUT_PERIOD_S: f64 = 0.02;

/// The test vehicle.
#[derive(Debug, Clone, Copy, Default)]
struct KinematicCar {
    x_m: f64,
    y_m: f64,
    yaw_rad: f64,
    speed_m_s: f64,
    yaw_rate_rad_s: f64,
    tick: u64,
}

impl KinematicCar {
    fn step(&mut self, input: &DriverInput) {
        let road_wheel_rad = input.steering_wheel_angle_rad / STEERING_RATIO;
        let acceleration_m_s2 =
            3.0 * input.throttle_ratio - 9.0 * input.brake_ratio - 0.03 * self.speed_m_s;
        self.x_m += self.speed_m_s * self.yaw_rad.cos() * TICK_S;
        self.y_m += self.speed_m_s * self.yaw_rad.sin() * TICK_S;
        self.yaw_rate_rad_s = self.speed_m_s * road_wheel_rad.tan() / WHEELBASE_M;
        self.yaw_rad += self.yaw_rate_rad_s * TICK_S;
        self.speed_m_s = (self.speed_m_s + acceleration_m_s2 * TICK_S).max(0.0);
        self.tick += 1;
    }

    fn motion(&self) -> VehicleMotion {
        let mut motion = VehicleMotion {
            angular_velocity_rad_s: [0.0, 0.0, self.yaw_rate_rad_s],
            position_world_m: [self.x_m, self.y_m],
            yaw_rad: self.yaw_rad,
            speed_m_s: self.speed_m_s,
            standstill: u32::from(self.speed_m_s < 0.1),
            ..VehicleMotion::default()
        };
        motion.header.tick = self.tick;
        motion.header.t_origin_ns = self.tick * 1_000_000;
        motion
    }
}

/// One 1 ms sample of a closed-loop run.
#[derive(Debug, Clone, Copy)]
struct Record {
    car: KinematicCar,
    input: DriverInput,
}

/// Run the driver and the car together for `duration_s`, recording every 1 ms, or until
/// `stop` says so.
fn run(
    core: &mut InputCore,
    mut car: KinematicCar,
    duration_s: f64,
    stop: impl Fn(&KinematicCar) -> bool,
) -> Vec<Record> {
    let ticks = (duration_s / TICK_S) as u64;
    let mut records = Vec::with_capacity(ticks as usize);
    let mut input = DriverInput::default();
    for tick in 0..ticks {
        if tick % TICKS_PER_INPUT == 0 {
            let t_s = (tick / TICKS_PER_INPUT) as f64 * INPUT_PERIOD_S;
            input = core.step(t_s, Some(&car.motion()));
        }
        car.step(&input);
        records.push(Record { car, input });
        if stop(&car) {
            break;
        }
    }
    records
}

/// The driver's outputs (one per 20 ms) of a run.
fn inputs(records: &[Record]) -> Vec<DriverInput> {
    records
        .iter()
        .step_by(TICKS_PER_INPUT as usize)
        .map(|record| record.input)
        .collect()
}

fn max_steering_rate_rad_s(inputs: &[DriverInput]) -> f64 {
    inputs
        .windows(2)
        .map(|pair| (pair[1].steering_wheel_angle_rad - pair[0].steering_wheel_angle_rad).abs())
        .fold(0.0, f64::max)
        / INPUT_PERIOD_S
}

fn lane_change_params() -> InputParams {
    InputParams::default()
}

#[test]
fn double_lane_change_stays_in_every_lane_for_two_repetitions_at_the_set_speed() {
    let params = lane_change_params();
    let mut core = InputCore::new(&params, STEERING_RATIO, None).unwrap();
    let period_m = COURSE_LENGTH_M + params.recovery_m;
    let end_x_m = params.run_up_m + period_m + COURSE_LENGTH_M;
    let records = run(&mut core, KinematicCar::default(), 120.0, |car| {
        car.x_m > end_x_m
    });
    assert!(
        records.last().unwrap().car.x_m > end_x_m,
        "the run did not reach the end of the second course"
    );

    // Independent lane geometry: W = 1.73 m, widths 1.1·W + 0.25 = 2.153 m (0 … 15 m,
    // centre 0), 1.2·W + 0.25 = 2.326 m (45 … 70 m, centre 3.5), 1.3·W + 0.25 = 2.499 m
    // (95 … 125 m, centre 0); the vehicle's centre may be (width − W)/2 off the centre.
    let lanes = [
        (0.0, 15.0, 0.0, 2.153),
        (45.0, 70.0, 3.5, 2.326),
        (95.0, 125.0, 0.0, 2.499),
    ];
    let set_speed_m_s = 60.0 / 3.6;
    let mut worst_lane_use: f64 = 0.0;
    let mut samples_in_lanes = [0_usize; 2];
    for record in &records {
        let x_m = record.car.x_m - params.run_up_m;
        if x_m < 0.0 {
            continue;
        }
        let speed_error = (record.car.speed_m_s - set_speed_m_s).abs() / set_speed_m_s;
        assert!(
            speed_error <= 0.02,
            "speed {} m/s at x = {} m is not within 2 % of {set_speed_m_s}",
            record.car.speed_m_s,
            record.car.x_m
        );
        let repetition = (x_m / period_m).floor() as usize;
        let s_m = x_m - repetition as f64 * period_m;
        for (start_m, end_m, centre_m, width_m) in lanes {
            if s_m >= start_m && s_m <= end_m {
                let tolerance_m = 0.5 * (width_m - 1.73);
                let off_m = (record.car.y_m - centre_m).abs();
                worst_lane_use = worst_lane_use.max(off_m / tolerance_m);
                assert!(
                    off_m <= tolerance_m,
                    "repetition {repetition}: y = {} m at s = {s_m} m, lane centre {centre_m} ± {tolerance_m}",
                    record.car.y_m
                );
                if let Some(count) = samples_in_lanes.get_mut(repetition) {
                    *count += 1;
                }
            }
        }
    }
    // At 16.7 m/s the lane sections (15 + 25 + 30 m) take ≈ 4.2 s: ≥ 4000 samples each.
    assert!(
        samples_in_lanes.iter().all(|count| *count > 4000),
        "{samples_in_lanes:?}"
    );
    assert!(worst_lane_use < 1.0, "{worst_lane_use}");

    let inputs = inputs(&records);
    let rate_limit_rad_s = params.steering_wheel_rate_limit_deg_s.to_radians();
    assert!(max_steering_rate_rad_s(&inputs) <= rate_limit_rad_s * (1.0 + 1e-9));
    for input in &inputs {
        assert!(
            !(input.throttle_ratio > 0.0 && input.brake_ratio > 0.0),
            "{input:?}"
        );
        assert!(
            (0.0..=1.0).contains(&input.throttle_ratio) && (0.0..=1.0).contains(&input.brake_ratio)
        );
        assert!(input.steering_wheel_angle_rad.abs() <= 3.0 * std::f64::consts::PI);
        assert_eq!(input.finished, 0);
        assert_eq!(input.source, InputSource::Scripted.code());
        assert_eq!((input.gear, input.clutch_ratio, input.buttons), (1, 0.0, 0));
    }
    println!(
        "worst lane use {worst_lane_use:.3} of the tolerance, max steering rate {:.1} °/s",
        max_steering_rate_rad_s(&inputs).to_degrees()
    );
}

#[test]
fn reference_path_of_the_driver_passes_through_the_lane_centres() {
    let params = lane_change_params();
    let core = InputCore::new(&params, STEERING_RATIO, None).unwrap();
    let DriverSource::Scripted(driver) = core.source() else {
        panic!("scripted source expected");
    };
    let path = driver.path();
    // Course starts at the run-up, 150 m; middles of sections 1, 3, 5, 6 (0, 3.5, 0, 0 m)
    // in the first and the fifth repetition (period 125 + 75 = 200 m).
    for repetition in [0.0, 4.0] {
        for (s_m, centre_m) in [(7.5, 0.0), (57.5, 3.5), (102.5, 0.0), (117.5, 0.0)] {
            let y_m = path.lateral_m(150.0 + repetition * 200.0 + s_m);
            assert!((y_m - centre_m).abs() < 1e-9, "s {s_m}: {y_m}");
        }
    }
    assert_eq!(
        path.lateral_m(150.0 + 57.5),
        DoubleLaneChangeCourse::new(1.73, params.path_offset_at_cones_m).lateral_m(57.5)
    );
}

#[test]
fn steering_wheel_rate_and_angle_limits_hold_when_they_bind() {
    // 2 m to the right of the straight of `braking`, from standstill: the pure pursuit
    // asks for about 500° of wheel at once, so both limits bind. (Far lower rates, 50 °/s,
    // make any steering loop oscillate at speed: the limit is a driver's, not a fault's.)
    let params = InputParams {
        scenario: efds_config::input::Scenario::Braking,
        steering_wheel_rate_limit_deg_s: 200.0,
        max_steering_wheel_angle_deg: 90.0,
        ..InputParams::default()
    };
    let mut core = InputCore::new(&params, STEERING_RATIO, None).unwrap();
    let car = KinematicCar {
        y_m: -2.0,
        ..KinematicCar::default()
    };
    let records = run(&mut core, car, 20.0, |_| false);
    let inputs = inputs(&records);
    let max_rate_deg_s = max_steering_rate_rad_s(&inputs).to_degrees();
    assert!(max_rate_deg_s <= 200.0 * (1.0 + 1e-9), "{max_rate_deg_s}");
    assert!(
        max_rate_deg_s >= 200.0 * 0.999,
        "the rate limit never bound: {max_rate_deg_s}"
    );
    let max_angle_deg = inputs
        .iter()
        .map(|input| input.steering_wheel_angle_rad.abs().to_degrees())
        .fold(0.0, f64::max);
    assert!(max_angle_deg <= 90.0 + 1e-9, "{max_angle_deg}");
    assert!(
        max_angle_deg >= 90.0 - 1e-9,
        "the angle limit never bound: {max_angle_deg}"
    );
    // And the car still ends up on the line.
    assert!(records.last().unwrap().car.y_m.abs() < 0.05);
}

fn braking_params(brake_ratio: f64) -> InputParams {
    InputParams {
        scenario: efds_config::input::Scenario::Braking,
        braking_brake_ratio: brake_ratio,
        ..InputParams::default()
    }
}

#[test]
fn braking_reaches_100_km_h_then_brakes_at_the_configured_ratio_to_a_stop_and_repeats() {
    for brake_ratio in [1.0, 0.7] {
        let params = braking_params(brake_ratio);
        let mut core = InputCore::new(&params, STEERING_RATIO, None).unwrap();
        let records = run(&mut core, KinematicCar::default(), 70.0, |_| false);
        let inputs = inputs(&records);
        let speed_at = |index: usize| records[index * TICKS_PER_INPUT as usize].car.speed_m_s;

        // Brake onsets: an output with the brake after one with the throttle.
        let onsets: Vec<usize> = (1..inputs.len())
            .filter(|&i| inputs[i].brake_ratio > 0.0 && inputs[i - 1].throttle_ratio > 0.0)
            .collect();
        let mut completed_stops = 0;
        for &onset in &onsets {
            // 100 km/h = 27.78 m/s, within 2 %.
            let speed_m_s = speed_at(onset);
            assert!(
                (speed_m_s - 100.0 / 3.6).abs() <= 0.02 * 100.0 / 3.6,
                "ratio {brake_ratio}: braking from {speed_m_s} m/s"
            );
            // From the onset to standstill: the configured brake, no throttle.
            let Some(stop) = (onset..inputs.len()).find(|&i| speed_at(i) < 0.1) else {
                continue; // the run ended while braking
            };
            completed_stops += 1;
            for input in &inputs[onset..=stop] {
                assert_eq!(
                    (input.brake_ratio, input.throttle_ratio),
                    (brake_ratio, 0.0)
                );
            }
            // v̇ = −9·b − 0.03·v from v0 stops after t = ln(1 + 0.03·v0/(9·b))/0.03 (to
            // 0.1 m/s: (1/0.03)·ln((9b + 0.03·v0)/(9b + 0.003))).
            let a_m_s2 = 9.0 * brake_ratio;
            let expected_s = ((a_m_s2 + 0.03 * speed_m_s) / (a_m_s2 + 0.03 * 0.1)).ln() / 0.03;
            let found_s = (stop - onset) as f64 * INPUT_PERIOD_S;
            assert!(
                (found_s - expected_s).abs() <= 2.0 * INPUT_PERIOD_S,
                "ratio {brake_ratio}: stopped after {found_s} s, expected {expected_s} s"
            );
            // Standing still on the brake for braking_standstill_s (3 s), then away again.
            if let Some(away) = (stop..inputs.len()).find(|&i| inputs[i].throttle_ratio > 0.0) {
                let stood_s = (away - stop) as f64 * INPUT_PERIOD_S;
                assert!(
                    (stood_s - 3.0).abs() <= 2.0 * INPUT_PERIOD_S,
                    "stood {stood_s} s"
                );
                for input in &inputs[stop..away] {
                    assert_eq!(input.brake_ratio, brake_ratio);
                }
            }
        }
        assert!(
            completed_stops >= 2,
            "ratio {brake_ratio}: {completed_stops} stops"
        );
        for input in &inputs {
            assert!(
                !(input.throttle_ratio > 0.0 && input.brake_ratio > 0.0),
                "{input:?}"
            );
            assert_eq!(input.finished, 0);
        }
        // Straight ahead: the lane keeping keeps the car on y = 0.
        let max_y_m = records.iter().map(|r| r.car.y_m.abs()).fold(0.0, f64::max);
        assert!(max_y_m < 1e-9, "{max_y_m}");
    }
}

#[test]
fn braking_holds_the_speed_for_the_hold_time_before_braking() {
    let params = braking_params(1.0);
    let mut core = InputCore::new(&params, STEERING_RATIO, None).unwrap();
    let mut car = KinematicCar::default();
    let mut input = DriverInput::default();
    let mut settled_at_s = None;
    for tick in 0..60_000_u64 {
        if tick % TICKS_PER_INPUT == 0 {
            let t_s = (tick / TICKS_PER_INPUT) as f64 * INPUT_PERIOD_S;
            input = core.step(t_s, Some(&car.motion()));
            let DriverSource::Scripted(driver) = core.source() else {
                panic!("scripted");
            };
            match driver.braking_phase() {
                Some(BrakingPhase::Cruise {
                    settled_at_s: Some(at_s),
                }) => settled_at_s = Some(at_s),
                Some(BrakingPhase::Brake) => {
                    let at_s = settled_at_s.expect("settled before braking");
                    // Braking starts braking_hold_s (3 s) after arriving within 1 %.
                    assert!(
                        (t_s - at_s - 3.0).abs() <= INPUT_PERIOD_S + 1e-9,
                        "{t_s} {at_s}"
                    );
                    return;
                }
                _ => {}
            }
        }
        car.step(&input);
    }
    panic!("never braked");
}

#[test]
fn without_a_vehicle_the_driver_releases_the_pedals() {
    let mut core = InputCore::new(&lane_change_params(), STEERING_RATIO, None).unwrap();
    let input = core.step(0.0, None);
    assert_eq!(
        (
            input.throttle_ratio,
            input.brake_ratio,
            input.steering_wheel_angle_rad
        ),
        (0.0, 0.0, 0.0)
    );
    assert_eq!((input.header.tick, input.finished), (0, 0));
    let mut motion = KinematicCar::default().motion();
    motion.speed_m_s = f64::NAN;
    let input = core.step(0.02, Some(&motion));
    assert_eq!((input.throttle_ratio, input.brake_ratio), (0.0, 0.0));
    // A usable sample: the driver pulls away, and the header names the vehicle's tick.
    let car = KinematicCar {
        tick: 40,
        ..KinematicCar::default()
    };
    let input = core.step(0.04, Some(&car.motion()));
    assert!(input.throttle_ratio > 0.0);
    assert_eq!(
        (input.header.tick, input.header.t_origin_ns),
        (40, 40_000_000)
    );
    assert_eq!(
        input.header.layout_version,
        <DriverInput as shared_types::Sample>::LAYOUT_VERSION
    );
    assert_eq!(input.t_input_s, 0.04);
}

#[test]
fn requested_buttons_appear_once() {
    let mut core = InputCore::new(&lane_change_params(), STEERING_RATIO, None).unwrap();
    core.request_start();
    assert_eq!(core.step(0.0, None).buttons, buttons::START);
    assert_eq!(core.step(0.02, None).buttons, 0);
    core.request_park();
    core.request_estop();
    assert_eq!(
        core.step(0.04, None).buttons,
        buttons::PARK | buttons::ESTOP
    );
    core.request_reset();
    assert_eq!(core.step(0.06, None).buttons, buttons::RESET);
    assert_eq!(core.step(0.08, None).buttons, 0);
}

#[test]
fn csv_source_plays_back_through_the_core() {
    let params = InputParams {
        source: efds_config::input::InputSourceKind::Csv,
        csv_path: "drive.csv".into(),
        ..InputParams::default()
    };
    assert!(matches!(
        InputCore::new(&params, STEERING_RATIO, None),
        Err(InputError::MissingCsvText)
    ));
    let text = "t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio,clutch_ratio,buttons\n\
                0,0,0,0,0,0\n0.1,0.2,0.5,0,0.5,2\n0.2,0.2,0,0.3,0,0\n";
    let mut core = InputCore::new(&params, STEERING_RATIO, Some(text)).unwrap();
    // t = 0.04 s: 40 % of row 1 → 2: steering 0.08 rad, throttle 0.2, clutch 0.2.
    let input = core.step(0.04, None);
    assert!((input.steering_wheel_angle_rad - 0.08).abs() < 1e-12);
    assert!((input.throttle_ratio - 0.2).abs() < 1e-12);
    assert!((input.clutch_ratio - 0.2).abs() < 1e-12);
    assert_eq!(
        (input.finished, input.source, input.buttons),
        (0, InputSource::CsvPlayback.code(), 0)
    );
    // t = 0.12 s: buttons of row 2 (park), plus a requested e-stop.
    core.request_estop();
    let input = core.step(0.12, None);
    assert_eq!(input.buttons, buttons::PARK | buttons::ESTOP);
    // From 0.2 s on: the last row, finished.
    for t_s in [0.2, 0.22, 5.0] {
        let input = core.step(t_s, None);
        assert_eq!(
            (
                input.steering_wheel_angle_rad,
                input.throttle_ratio,
                input.brake_ratio,
                input.finished
            ),
            (0.2, 0.0, 0.3, 1)
        );
    }
    let bad = "t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio\n0,0,0,-0.1\n";
    let message = InputCore::new(&params, STEERING_RATIO, Some(bad))
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("line 2") && message.contains("brake_ratio") && message.contains("-0.1")
    );
}

#[test]
fn every_config_scenario_is_implemented() {
    let names: Vec<&str> = crate::ScenarioKind::ALL
        .map(crate::ScenarioKind::name)
        .to_vec();
    assert_eq!(
        names,
        [
            "double-lane-change",
            "braking",
            "steady-state-circle",
            "step-steer",
            "city"
        ]
    );
    for scenario in crate::ScenarioKind::ALL {
        let params = InputParams {
            scenario,
            ..InputParams::default()
        };
        let core = InputCore::new(&params, STEERING_RATIO, None).unwrap();
        drop(core);
    }
    let params = InputParams {
        vehicle_width_m: 9.0,
        ..InputParams::default()
    };
    assert!(matches!(
        InputCore::new(&params, STEERING_RATIO, None),
        Err(InputError::Config(_))
    ));
    assert!(matches!(
        InputCore::new(&InputParams::default(), f64::NAN, None),
        Err(InputError::SteeringRatio(_))
    ));
}

#[test]
fn a_recordings_start_and_reset_buttons_are_not_passed_on() {
    let params = InputParams {
        source: efds_config::input::InputSourceKind::Csv,
        csv_path: "drive.csv".into(),
        ..InputParams::default()
    };
    let all = buttons::START | buttons::PARK | buttons::ESTOP | buttons::RESET;
    let text = format!(
        "t_s,steering_wheel_angle_rad,throttle_ratio,brake_ratio,clutch_ratio,buttons\n\
         0,0,0,0,0,{all}\n1,0,0,0,0,{all}\n"
    );
    let mut core = InputCore::new(&params, STEERING_RATIO, Some(&text)).unwrap();
    let input = core.step(0.5, None);
    assert_eq!(input.buttons, buttons::PARK | buttons::ESTOP);
}
