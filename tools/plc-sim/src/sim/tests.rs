use super::*;
use crate::test_support::{setpoint_v1, status_fields};

const MIDDLE_UNITS: i32 = 17_500;

fn settings() -> SimSettings {
    SimSettings {
        format: WireFormat::V1,
        actuator_count: 3,
        stroke_min_m: 0.0,
        stroke_max_m: 0.35,
        nominal_period_ns: 1_000_000,
        params: PlcSimParams::default(),
        platform: PlatformParams::default(),
    }
}

fn sim() -> PlcSim {
    PlcSim::new(settings()).unwrap()
}

/// An active setpoint with all three actuators at `units`, at t = sequence ms.
fn active(sequence: u32, units: i32) -> [u8; 52] {
    setpoint_v1(
        Mode::Active,
        sequence,
        u64::from(sequence) * 1_000_000,
        3,
        [units, units, units, 0, 0, 0],
    )
}

fn of_mode(mode: Mode, sequence: u32) -> [u8; 52] {
    let units = [MIDDLE_UNITS, MIDDLE_UNITS, MIDDLE_UNITS, 0, 0, 0];
    setpoint_v1(mode, sequence, u64::from(sequence) * 1_000_000, 3, units)
}

/// Send `units(k)` for k = 1..=count, one datagram per step; returns the next sequence.
fn stream(sim: &mut PlcSim, first: u32, count: u32, units: impl Fn(u32) -> i32) -> u32 {
    for k in 0..count {
        let sequence = first + k;
        assert_eq!(
            sim.on_datagram(&active(sequence, units(k))),
            Disposition::Accepted
        );
        sim.step();
    }
    first + count
}

fn resealed(mut bytes: [u8; 52]) -> [u8; 52] {
    let crc = crate::test_support::bitwise_crc32(&bytes[..48]);
    bytes[48..].copy_from_slice(&crc.to_le_bytes());
    bytes
}

/// The foreign publisher of the safety review, as the PLC sees it: strokes 2 and 3
/// move apart at 0.9 m/s (each within the speed limit) and tilt the platform at ~85 °/s
/// to beyond 7°: tilt-rate and tilt violations, by the judge's own kinematics. The
/// same stroke speed on all three (heave) tilts nothing.
#[test]
fn strokes_moving_apart_are_tilt_rate_and_tilt_violations() {
    let mut sim = sim();
    let mut first_rate = None;
    for k in 0..300u32 {
        let d = 90 * k as i32; // 0.9 mm per ms = 0.9 m/s
        let units = [
            MIDDLE_UNITS,
            MIDDLE_UNITS + d.min(15_000),
            MIDDLE_UNITS - d.min(15_000),
            0,
            0,
            0,
        ];
        let sequence = k + 1;
        let datagram = setpoint_v1(
            Mode::Active,
            sequence,
            u64::from(sequence) * 1_000_000,
            3,
            units,
        );
        sim.on_datagram(&datagram);
        sim.step();
        if first_rate.is_none() && sim.violations(ViolationKind::TiltRate) > 0 {
            first_rate = Some(k);
        }
    }
    assert!(
        first_rate.is_some_and(|k| k <= 2 * sim.acceleration_half_window as u32 + 1),
        "{first_rate:?}"
    );
    assert!(sim.violations(ViolationKind::Tilt) > 0);
    // Heave at the same stroke speed: no tilt at all.
    let mut heave = PlcSim::new(settings()).unwrap();
    stream(&mut heave, 1, 150, |k| MIDDLE_UNITS + 90 * k as i32);
    assert_eq!(heave.violations(ViolationKind::TiltRate), 0);
    assert_eq!(heave.violations(ViolationKind::Tilt), 0);
}

/// The judge's kinematics and the host's (efds_ik, independent code) agree on the
/// roll and pitch of random strokes of the default rig.
#[test]
fn the_judges_attitude_agrees_with_the_hosts_forward_kinematics() {
    use rand::{Rng, SeedableRng};
    let platform = PlatformParams::default();
    let mut judge = crate::attitude::RpsAttitude::new(&platform).unwrap();
    let mut host = efds_ik::Ik::new(&platform).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for _ in 0..300 {
        let strokes: [f64; 3] = [
            rng.gen_range(0.08..0.27),
            rng.gen_range(0.08..0.27),
            rng.gen_range(0.08..0.27),
        ];
        let (roll, pitch) = judge.roll_pitch(&strokes).unwrap();
        let pose = host.forward(&strokes).unwrap().pose;
        assert!(
            (roll - pose.roll_rad).abs() < 1e-7,
            "{strokes:?}: roll {roll} vs {}",
            pose.roll_rad
        );
        assert!(
            (pitch - pose.pitch_rad).abs() < 1e-7,
            "{strokes:?}: pitch {pitch} vs {}",
            pose.pitch_rad
        );
    }
}

#[test]
fn starts_parked_at_the_middle_and_is_silent_until_a_datagram_arrives() {
    let mut sim = sim();
    assert_eq!(sim.state(), State::Parked);
    assert_eq!(sim.stroke_m(0), 0.175);
    for _ in 0..30 {
        assert!(!sim.step());
    }
    // Status every 10 steps from then on (steps 40, 50, 60).
    sim.on_datagram(&active(1, MIDDLE_UNITS));
    let due_steps: Vec<u32> = (31..=65).filter(|_| sim.step()).collect();
    assert_eq!(due_steps, vec![40, 50, 60]);
}

#[test]
fn each_malformed_kind_is_counted_and_dropped() {
    let mut sim = sim();
    let good = active(1, MIDDLE_UNITS);
    let mut magic = good;
    magic[0] = b'X';
    let mut version = good;
    version[4] = 2;
    let mut crc = good;
    crc[49] ^= 0x01;
    let mut mode = good;
    mode[6] = 9;
    let cases: [(&[u8], Malformed); 6] = [
        (&good[..40], Malformed::Size),
        (&[], Malformed::Size),
        (&resealed(magic), Malformed::Magic),
        (&resealed(version), Malformed::Version),
        (&crc, Malformed::Crc),
        (&resealed(mode), Malformed::Mode),
    ];
    for (datagram, kind) in cases {
        assert_eq!(sim.on_datagram(datagram), Disposition::Malformed(kind));
    }
    assert_eq!(sim.malformed(Malformed::Size), 2);
    for kind in [
        Malformed::Magic,
        Malformed::Version,
        Malformed::Crc,
        Malformed::Mode,
    ] {
        assert_eq!(sim.malformed(kind), 1, "{}", kind.name());
    }
    let report = sim.report();
    assert_eq!(report.datagrams_received, 6);
    assert_eq!(report.datagrams_accepted, 0);
    assert_eq!(report.violations, 0);
    assert_eq!(sim.state(), State::Parked);
}

#[test]
fn half_a_millimetre_in_one_millisecond_is_within_the_speed_limit() {
    // 0.5 mm / 1 ms = 0.5 m/s < 1 m/s.
    let mut sim = sim();
    stream(&mut sim, 1, 2, |k| MIDDLE_UNITS + 50 * k as i32);
    assert_eq!(sim.violations(ViolationKind::Speed), 0);
    assert_eq!(sim.report().violations, 0);
}

#[test]
fn two_millimetres_in_one_millisecond_is_a_speed_violation() {
    // 2 mm / 1 ms = 2 m/s > 1 m/s × 1.01 + 0.01 mm / 1 ms = 1.02 m/s.
    let mut sim = sim();
    stream(&mut sim, 1, 2, |k| MIDDLE_UNITS + 200 * k as i32);
    assert_eq!(sim.violations(ViolationKind::Speed), 1);
    let violation = sim.first_violations()[0];
    assert_eq!(violation.kind, ViolationKind::Speed);
    assert_eq!(violation.sequence, Some(2));
    assert_eq!(violation.datagram, 2);
    assert!((violation.value - 2.0).abs() < 1e-9, "{}", violation.value);
    assert!((violation.limit.unwrap() - 1.02).abs() < 1e-9);
    assert_ne!(sim.status().fault_bits & fault_bits::LIMIT_VIOLATION, 0);
}

#[test]
fn nominal_time_base_divides_by_the_tick_period() {
    // Origin times 10 ms apart would make 2 mm only 0.2 m/s; the nominal 1 ms
    // period makes it 2 m/s.
    let mut settings = settings();
    settings.params.time_base = JudgeTimeBase::Nominal;
    let mut sim = PlcSim::new(settings).unwrap();
    let spaced = |sequence: u32, units: i32| {
        let strokes = [units, units, units, 0, 0, 0];
        setpoint_v1(
            Mode::Active,
            sequence,
            u64::from(sequence) * 10_000_000,
            3,
            strokes,
        )
    };
    sim.on_datagram(&spaced(1, MIDDLE_UNITS));
    sim.on_datagram(&spaced(2, MIDDLE_UNITS + 200));
    assert_eq!(sim.violations(ViolationKind::Speed), 1);
    let mut origin = self::sim();
    origin.on_datagram(&spaced(1, MIDDLE_UNITS));
    origin.on_datagram(&spaced(2, MIDDLE_UNITS + 200));
    assert_eq!(origin.violations(ViolationKind::Speed), 0);
}

#[test]
fn acceleration_above_the_bound_is_detected_and_below_it_is_not() {
    // x = ½·a·t² at 1 ms: the windowed second difference of a parabola is exactly a,
    // up to 0.8 m/s² of 0.01 mm rounding (5-datagram half-windows). Speed stays
    // below 1 m/s for the 30 datagrams (30 m/s² × 30 ms = 0.9 m/s).
    let parabola = |a_m_s2: f64| {
        move |k: u32| {
            let t_s = f64::from(k) * 1e-3;
            MIDDLE_UNITS + (0.5 * a_m_s2 * t_s * t_s * 1e5).round() as i32
        }
    };
    let mut gentle = sim();
    stream(&mut gentle, 1, 30, parabola(10.0));
    assert_eq!(
        gentle.report().violations,
        0,
        "{:?}",
        gentle.first_violations()
    );

    let mut hard = sim();
    stream(&mut hard, 1, 30, parabola(30.0));
    // Datagrams 11..=30 complete a window: 20 violations, no speed violation.
    assert_eq!(hard.violations(ViolationKind::Acceleration), 20);
    assert_eq!(hard.violations(ViolationKind::Speed), 0);
    let first = hard.first_violations()[0];
    assert_eq!(first.sequence, Some(11));
    assert!((first.value - 30.0).abs() <= 0.8, "{}", first.value);
    assert!((first.limit.unwrap() - (19.6 * 1.01 + 0.8)).abs() < 1e-9);
}

#[test]
fn origin_time_must_not_go_back_between_active_datagrams() {
    let mut sim = sim();
    let at = |sequence: u32, t_ns: u64| {
        let strokes = [MIDDLE_UNITS, MIDDLE_UNITS, MIDDLE_UNITS, 0, 0, 0];
        setpoint_v1(Mode::Active, sequence, t_ns, 3, strokes)
    };
    sim.on_datagram(&at(1, 5_000_000));
    sim.on_datagram(&at(2, 5_000_000));
    sim.on_datagram(&at(3, 4_000_000));
    assert_eq!(sim.violations(ViolationKind::OriginTime), 1);
    assert!((sim.first_violations()[0].value + 0.001).abs() < 1e-12);
    // Park datagrams may repeat the last tick's time: no violation.
    sim.on_datagram(&setpoint_v1(Mode::Park, 4, 4_000_000, 3, [MIDDLE_UNITS; 6]));
    assert_eq!(sim.violations(ViolationKind::OriginTime), 1);
}

#[test]
fn switching_to_active_away_from_the_actual_stroke_is_a_jump() {
    let mut sim = sim();
    // 5 mm from the parked middle, beyond the 1 mm tolerance.
    sim.on_datagram(&active(1, MIDDLE_UNITS + 500));
    assert_eq!(sim.violations(ViolationKind::ModeJump), 1);
    let violation = sim.first_violations()[0];
    assert!((violation.value - 0.005).abs() < 1e-12);
    assert_eq!(sim.state(), State::Active);

    // Hold, then active from where it holds: no jump.
    let mut sim = self::sim();
    stream(&mut sim, 1, 10, |_| MIDDLE_UNITS);
    sim.on_datagram(&of_mode(Mode::Hold, 11));
    sim.step();
    let here = crate::wire::m_to_units(sim.stroke_m(0));
    sim.on_datagram(&active(12, here));
    assert_eq!(sim.violations(ViolationKind::ModeJump), 0);
    assert_eq!(sim.report().mode_changes, 2);
}

#[test]
fn park_drives_to_the_middle_at_the_parking_speed_and_reports_parked() {
    let mut sim = sim();
    // Out to 0.2 m on a half cosine over 300 ms (peak 0.13 m/s, 1.4 m/s²), then
    // 200 ms there to settle.
    let next = stream(&mut sim, 1, 301, |k| {
        let phase = std::f64::consts::PI * f64::from(k) / 300.0;
        MIDDLE_UNITS + (2_500.0 * 0.5 * (1.0 - phase.cos())).round() as i32
    });
    let next = stream(&mut sim, next, 200, |_| 20_000);
    assert!((sim.stroke_m(1) - 0.2).abs() < 1e-6);
    assert_eq!(sim.report().violations, 0, "{:?}", sim.first_violations());
    sim.on_datagram(&of_mode(Mode::Park, next));
    assert_eq!(sim.state(), State::Parking);
    // 24.9 mm to go at no more than 0.05 m/s: at least 498 steps.
    let mut steps = 0;
    while sim.state() == State::Parking && steps < 2_000 {
        sim.step();
        steps += 1;
    }
    assert_eq!(sim.state(), State::Parked);
    assert!((498..=700).contains(&steps), "{steps} steps");
    for index in 0..3 {
        assert!((sim.stroke_m(index) - 0.175).abs() <= 0.000_1);
    }
    // No comm timeout while parked, however long it is silent.
    for _ in 0..1_000 {
        sim.step();
    }
    assert_eq!(sim.state(), State::Parked);
    assert_eq!(sim.comm_timeouts(), 0);
    let mut bytes = [0_u8; STATUS_LEN];
    sim.encode_status(&mut bytes);
    let fields = status_fields(&bytes);
    assert_eq!(fields.state, 2);
    assert_eq!(fields.last_accepted_sequence, next);
    assert!(fields.crc_ok);
    for units in &fields.stroke_units[..3] {
        assert!((units - MIDDLE_UNITS).abs() <= 10, "{units}");
    }
}

#[test]
fn the_last_parking_is_recorded_with_its_cause_and_timing() {
    let mut sim = sim();
    // A 0.05 m/s ramp to 10 mm above the middle, then held there until settled.
    let next = stream(&mut sim, 1, 200, |k| MIDDLE_UNITS + 5 * k as i32);
    stream(&mut sim, next, 200, |_| MIDDLE_UNITS + 1_000);
    assert!((sim.stroke_m(0) - 0.185).abs() < 1e-6);
    while sim.state() != State::Parked {
        sim.step();
        assert!(sim.sim_time_s() < 5.0, "never parked");
    }
    let record = sim.last_parking().unwrap();
    assert_eq!(record.cause, ParkCause::CommTimeout);
    // Parks exactly the comm timeout (100 ms) after the last accepted datagram.
    let reaction_s = record.started_s - record.last_accepted_before_s;
    assert!((reaction_s - 0.100).abs() < 1e-9, "{reaction_s}");
    assert!((record.start_offset_m - 0.010).abs() < 1e-6);
    // 9 mm at the parking speed (0.18 s) until the lag takes over at v·τ = 1 mm, then
    // the lag from 1 mm to the 0.1 mm tolerance: τ·ln 10 = 46 ms; ≈ 0.226 s.
    let park_s = record.parked_s.unwrap() - record.started_s;
    let expected_s = 0.009 / 0.05 + 0.02 * 10_f64.ln();
    assert!(
        (park_s - expected_s).abs() < 0.005,
        "{park_s} vs {expected_s}"
    );
    assert_eq!(sim.report().last_parking, Some(record));
    // A park command while parked (the host acknowledging) starts no new parking.
    sim.on_datagram(&of_mode(Mode::Park, 500));
    assert_eq!(sim.last_parking(), Some(record));
}

#[test]
fn comm_timeout_parks_by_itself() {
    let mut sim = sim();
    stream(&mut sim, 1, 50, |k| MIDDLE_UNITS + 20 * k as i32);
    assert_eq!(sim.state(), State::Active);
    // The last datagram came at step 49; 100 ms later, at step 149, it parks.
    for _ in 51..149 {
        sim.step();
        assert_eq!(sim.state(), State::Active);
    }
    sim.step();
    assert_eq!(sim.state(), State::Parking);
    assert_eq!(sim.comm_timeouts(), 1);
    assert_ne!(sim.status().fault_bits & fault_bits::COMM_TIMEOUT, 0);
    for _ in 0..2_000 {
        sim.step();
    }
    assert_eq!(sim.state(), State::Parked);
    assert_eq!(sim.report().final_state, "parked");
    // Latched: an active setpoint is refused (not a violation) and the PLC stays parked...
    sim.on_datagram(&active(51, MIDDLE_UNITS + 900));
    assert_eq!(sim.state(), State::Parked);
    assert_eq!(sim.report().refused_after_timeout, 1);
    assert_ne!(sim.status().fault_bits & fault_bits::COMM_TIMEOUT, 0);
    // ...until the host acknowledges with park; then active from the middle is fine.
    sim.on_datagram(&of_mode(Mode::Park, 52));
    assert_eq!(sim.status().fault_bits & fault_bits::COMM_TIMEOUT, 0);
    sim.on_datagram(&active(53, MIDDLE_UNITS));
    assert_eq!(sim.state(), State::Active);
    assert_eq!(sim.violations(ViolationKind::ModeJump), 0);
}

#[test]
fn sequence_gaps_repeats_and_steps_back_are_counted() {
    let mut sim = sim();
    assert_eq!(
        sim.on_datagram(&active(1, MIDDLE_UNITS)),
        Disposition::Accepted
    );
    assert_eq!(
        sim.on_datagram(&active(4, MIDDLE_UNITS)),
        Disposition::Accepted
    );
    assert_eq!(
        sim.on_datagram(&active(4, MIDDLE_UNITS)),
        Disposition::Dropped
    );
    assert_eq!(
        sim.on_datagram(&active(3, MIDDLE_UNITS)),
        Disposition::Dropped
    );
    assert_eq!(
        sim.on_datagram(&active(5, MIDDLE_UNITS)),
        Disposition::Accepted
    );
    assert_eq!(sim.sequence_errors(SequenceError::Gap), 1);
    assert_eq!(sim.sequence_errors(SequenceError::Repeat), 1);
    assert_eq!(sim.sequence_errors(SequenceError::Backwards), 1);
    let report = sim.report();
    assert_eq!(report.sequence_errors, 3);
    assert_eq!(report.missing_datagrams, 2);
    assert_eq!(report.last_accepted_sequence, 5);

    // Wrapping from u32::MAX to 0 is no error.
    let mut wrap = self::sim();
    wrap.on_datagram(&active(u32::MAX, MIDDLE_UNITS));
    wrap.on_datagram(&active(0, MIDDLE_UNITS));
    assert_eq!(wrap.report().sequence_errors, 0);

    // After a silence of the comm timeout, starting over is a restart, not an error
    // (the host acknowledges the latched timeout with park first).
    let mut restart = self::sim();
    restart.on_datagram(&active(500, MIDDLE_UNITS));
    for _ in 0..100 {
        restart.step();
    }
    assert_eq!(
        restart.on_datagram(&of_mode(Mode::Park, 1)),
        Disposition::Accepted
    );
    assert_eq!(
        restart.on_datagram(&active(2, MIDDLE_UNITS)),
        Disposition::Accepted
    );
    assert_eq!(restart.report().sequence_errors, 0);
    assert_eq!(restart.report().sequence_restarts, 1);
}

#[test]
fn wrong_count_and_out_of_range_strokes_are_refused() {
    let mut sim = sim();
    stream(&mut sim, 1, 5, |_| MIDDLE_UNITS);
    let two = setpoint_v1(
        Mode::Active,
        6,
        6_000_000,
        2,
        [MIDDLE_UNITS, MIDDLE_UNITS, 0, 0, 0, 0],
    );
    assert_eq!(sim.on_datagram(&two), Disposition::Dropped);
    assert_eq!(sim.violations(ViolationKind::ActuatorCount), 1);
    let beyond = setpoint_v1(
        Mode::Active,
        7,
        7_000_000,
        3,
        [MIDDLE_UNITS, 35_001, MIDDLE_UNITS, 0, 0, 0],
    );
    assert_eq!(sim.on_datagram(&beyond), Disposition::Dropped);
    let below = setpoint_v1(
        Mode::Active,
        8,
        8_000_000,
        3,
        [-1, MIDDLE_UNITS, MIDDLE_UNITS, 0, 0, 0],
    );
    assert_eq!(sim.on_datagram(&below), Disposition::Dropped);
    assert_eq!(sim.violations(ViolationKind::StrokeRange), 2);
    let detail = sim.first_violations()[1];
    assert_eq!(
        (detail.actuator, detail.value, detail.limit),
        (Some(1), 0.350_01, Some(0.35))
    );
    assert_ne!(sim.status().fault_bits & fault_bits::SETPOINT_REFUSED, 0);
    // The ends themselves are fine.
    let ends = setpoint_v1(
        Mode::Active,
        9,
        9_000_000,
        3,
        [MIDDLE_UNITS, MIDDLE_UNITS, MIDDLE_UNITS, 0, 0, 0],
    );
    assert_eq!(sim.on_datagram(&ends), Disposition::Accepted);
    for _ in 0..50 {
        sim.step();
    }
    assert!((sim.stroke_m(1) - 0.175).abs() < 1e-9);
    assert_eq!(sim.status().last_accepted_sequence, 9);
    // A park with the wrong count is still obeyed.
    let park_two = setpoint_v1(Mode::Park, 10, 10_000_000, 2, [0; 6]);
    assert_eq!(sim.on_datagram(&park_two), Disposition::Accepted);
    assert_eq!(sim.violations(ViolationKind::ActuatorCount), 2);
}

#[test]
fn e_stop_stops_where_it_is_and_only_the_reset_leaves_it() {
    let mut sim = sim();
    let next = stream(&mut sim, 1, 20, |k| MIDDLE_UNITS + 50 * k as i32);
    assert!(sim.stroke_m(0) > 0.175);
    sim.on_datagram(&of_mode(Mode::EStop, next));
    let frozen_m = sim.stroke_m(0);
    for _ in 0..500 {
        sim.step();
    }
    assert_eq!(sim.state(), State::EStop);
    assert_eq!(sim.stroke_m(0), frozen_m);
    assert_eq!(sim.comm_timeouts(), 0);
    assert_eq!(
        sim.on_datagram(&active(next + 1, MIDDLE_UNITS)),
        Disposition::Dropped
    );
    assert_eq!(
        sim.on_datagram(&of_mode(Mode::Hold, next + 2)),
        Disposition::Dropped
    );
    // Park does not release it either (the host must not clear an e-stop by itself).
    assert_eq!(
        sim.on_datagram(&of_mode(Mode::Park, next + 3)),
        Disposition::Dropped
    );
    assert_eq!(sim.violations(ViolationKind::EStopExit), 3);
    assert_eq!(sim.state(), State::EStop);
    // The operator's reset: still, off (not at the middle); then park drives home.
    assert_eq!(
        sim.on_datagram(&of_mode(Mode::Reset, next + 4)),
        Disposition::Accepted
    );
    assert_eq!(sim.state(), State::Off);
    for _ in 0..100 {
        sim.step();
    }
    assert_eq!(sim.stroke_m(0), frozen_m, "a reset never moves");
    sim.on_datagram(&of_mode(Mode::Park, next + 5));
    assert_eq!(sim.state(), State::Parking);
    assert_eq!(sim.violations(ViolationKind::EStopExit), 3);
}

#[test]
fn bare_datagrams_are_active_setpoints() {
    let mut settings = settings();
    settings.format = WireFormat::Bare;
    let mut sim = PlcSim::new(settings).unwrap();
    let bare = |units: i32| {
        let mut bytes = [0_u8; 12];
        for chunk in bytes.chunks_exact_mut(4) {
            chunk.copy_from_slice(&units.to_le_bytes());
        }
        bytes
    };
    for k in 0..10 {
        assert_eq!(
            sim.on_datagram(&bare(MIDDLE_UNITS + 10 * k)),
            Disposition::Accepted
        );
        sim.step();
    }
    assert_eq!(sim.state(), State::Active);
    assert_eq!(
        sim.on_datagram(&bare(MIDDLE_UNITS)[..8]),
        Disposition::Malformed(Malformed::Size)
    );
    // 2 mm after the nominal 1 ms: 2 m/s.
    sim.on_datagram(&bare(MIDDLE_UNITS + 90 + 200));
    assert_eq!(sim.violations(ViolationKind::Speed), 1);
    let report = sim.report();
    assert_eq!(report.format, "bare");
    assert_eq!(report.sequence_errors, 0);
}

#[test]
fn report_has_the_documented_keys() {
    let mut sim = sim();
    stream(&mut sim, 1, 3, |_| MIDDLE_UNITS);
    let value = serde_json::to_value(sim.report()).unwrap();
    for key in [
        "datagrams_received",
        "datagrams_malformed",
        "sequence_errors",
        "violations",
        "violations_by_kind",
        "first_violations",
        "final_state",
        "final_strokes_m",
        "comm_timeouts",
        "mode_changes",
    ] {
        assert!(value.get(key).is_some(), "{key}");
    }
    for kind in ["size", "magic", "version", "crc"] {
        assert_eq!(value["datagrams_malformed"][kind], 0);
    }
    assert_eq!(value["final_state"], "active");
    assert_eq!(value["final_strokes_m"].as_array().unwrap().len(), 3);
    assert_eq!(value["datagrams_received"], 3);
}

/// What plc-sim writes reads back as its own type (with the shell's extra keys around
/// it, as in the report file), violations included; a report whose `violations` key is
/// renamed or missing is an error, never a clean zero.
#[test]
fn the_report_reads_back_and_a_missing_count_is_an_error() {
    let mut sim = sim();
    let next = stream(&mut sim, 1, 3, |_| MIDDLE_UNITS);
    // A jump of 10 mm in one 1 ms step: a speed violation.
    sim.on_datagram(&active(next, MIDDLE_UNITS + 1000));
    let report = sim.report();
    assert!(report.violations >= 1, "{report:?}");
    let mut value = serde_json::to_value(&report).unwrap();
    value["exit_reason"] = serde_json::json!("duration elapsed");
    value["arrival_timing"] = serde_json::json!({ "datagrams_timed": 4 });
    let back: SimReport = serde_json::from_value(value.clone()).unwrap();
    assert_eq!(back, report);
    let mut renamed = value.clone();
    let count = renamed["violations"].take();
    renamed["violation_count"] = count;
    renamed.as_object_mut().unwrap().remove("violations");
    let err = serde_json::from_value::<SimReport>(renamed).unwrap_err();
    assert!(err.to_string().contains("violations"), "{err}");
    let mut unknown = value;
    unknown["first_violations"][0]["kind"] = serde_json::json!("warp-speed");
    let err = serde_json::from_value::<SimReport>(unknown).unwrap_err();
    assert!(err.to_string().contains("warp-speed"), "{err}");
}

fn with_params(edit: impl FnOnce(&mut PlcSimParams)) -> PlcSim {
    let mut settings = settings();
    edit(&mut settings.params);
    PlcSim::new(settings).unwrap()
}

/// Run `steps` steps, feeding the active setpoint `sequence, units` each step, and return
/// the status datagrams sent (each as its fields and status sequence).
fn run_collecting(
    sim: &mut PlcSim,
    sequence: &mut u32,
    steps: u32,
    mode: Mode,
) -> Vec<(StatusFieldsSeq, usize)> {
    let mut sent = Vec::new();
    let mut out = [[0_u8; STATUS_LEN]; 2];
    for _ in 0..steps {
        *sequence += 1;
        sim.on_datagram(&of_mode(mode, *sequence));
        if sim.step() {
            let count = sim.next_status_datagrams(&mut out);
            for (index, datagram) in out.iter().take(count).enumerate() {
                let fields = status_fields(datagram);
                assert!(fields.crc_ok, "every status is well-formed");
                sent.push((
                    StatusFieldsSeq {
                        state: fields.state,
                        sequence: u32::from_le_bytes(datagram[40..44].try_into().unwrap()),
                        strokes: fields.stroke_units,
                    },
                    index,
                ));
            }
        }
    }
    sent
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct StatusFieldsSeq {
    state: u16,
    sequence: u32,
    strokes: [i32; 6],
}

/// The status sequence (offset 40) counts from 1, +1 per status datagram.
#[test]
fn the_status_sequence_counts_every_status_from_one() {
    let mut sim = sim();
    let mut sequence = 0;
    let sent = run_collecting(&mut sim, &mut sequence, 100, Mode::Hold);
    let sequences: Vec<u32> = sent.iter().map(|(f, _)| f.sequence).collect();
    assert_eq!(sequences, (1..=10).collect::<Vec<_>>());
}

/// Table: the status test events, 1 s at 0.5 s (statuses every 10 ms): freeze repeats the
/// last datagram byte for byte; replay sends a 32-periods-old one after each real one;
/// spoof sends "parked at the middle" with the next sequence after each real one.
#[test]
fn the_status_events_freeze_replay_and_spoof() {
    let at = 0.5;
    // Freeze: from 0.5 s to 1.5 s the same sequence; real ones before and after.
    let mut s = with_params(|p| p.status_freeze_at_s = at);
    let mut seq = 0;
    let sent = run_collecting(&mut s, &mut seq, 2_000, Mode::Hold);
    let sequences: Vec<u32> = sent.iter().map(|(f, _)| f.sequence).collect();
    assert_eq!(sent.len(), 200);
    assert!(sequences[..49].windows(2).all(|w| w[1] == w[0] + 1));
    assert!(sequences[49..149].iter().all(|q| *q == 49), "{sequences:?}");
    assert_eq!(
        sequences[149], 50,
        "after the freeze the real count goes on"
    );
    assert_eq!(s.status_events().status_frozen, 100);
    // Replay: two datagrams per period in the window, the second 32 sequences old.
    let mut s = with_params(|p| p.status_replay_at_s = at);
    let mut seq = 0;
    let sent = run_collecting(&mut s, &mut seq, 2_000, Mode::Hold);
    let replays: Vec<_> = sent.iter().filter(|(_, i)| *i == 1).collect();
    assert_eq!(replays.len(), 100);
    for pair in sent.windows(2) {
        if pair[1].1 == 1 {
            assert_eq!(pair[1].0.sequence + 32, pair[0].0.sequence);
        }
    }
    // Spoof: parked at the middle with the next sequence after each real one.
    let mut s = with_params(|p| p.status_spoof_at_s = at);
    let mut seq = 0;
    let sent = run_collecting(&mut s, &mut seq, 2_000, Mode::Hold);
    let spoofs: Vec<_> = sent.iter().filter(|(_, i)| *i == 1).collect();
    assert_eq!(spoofs.len(), 100);
    for pair in sent.windows(2) {
        if pair[1].1 == 1 {
            assert_eq!(pair[1].0.sequence, pair[0].0.sequence + 1);
            assert_eq!(pair[1].0.state, State::Parked.word());
            assert_eq!(&pair[1].0.strokes[..3], &[MIDDLE_UNITS; 3]);
        }
    }
    assert_eq!(s.status_events().status_spoofed, 100);
}

/// Ignore park: while it lasts a park datagram holds the PLC where it is (state active);
/// after it, park parks.
#[test]
fn a_plc_that_ignores_park_holds_where_it_is() {
    let mut s = with_params(|p| {
        p.ignore_park_at_s = 0.0;
        p.event_duration_s = 0.5;
    });
    // Drive to +10 mm, then park from 0.3 s on.
    let mut seq = stream(&mut s, 1, 300, |k| MIDDLE_UNITS + (k as i32 * 5).min(1_000));
    let held_m = s.stroke_m(0);
    for _ in 0..150 {
        s.on_datagram(&of_mode(Mode::Park, seq));
        seq += 1;
        s.step();
    }
    assert_eq!(s.state(), State::Active);
    assert!((s.stroke_m(0) - held_m).abs() < 2e-3, "{}", s.stroke_m(0));
    assert!(s.status_events().parks_ignored > 0);
    for _ in 0..1_000 {
        s.on_datagram(&of_mode(Mode::Park, seq));
        seq += 1;
        s.step();
    }
    assert_eq!(s.state(), State::Parked);
    assert_eq!(s.report().violations, 0);
}

/// Power cycle: off where it is, status sequence from 1 again, the setpoint sequence
/// forgotten, active refused until a park acknowledges (fault bit 3), then parks.
#[test]
fn a_power_cycle_restarts_the_status_sequence_and_refuses_active_until_a_park() {
    let mut s = with_params(|p| p.power_cycle_at_s = 0.2995);
    let mut seq = 0;
    let mut out = [[0_u8; STATUS_LEN]; 2];
    let mut sequences = Vec::new();
    let mut k = 0;
    while s.sim_time_s() < 0.29 {
        k += 1;
        seq += 1;
        let units = MIDDLE_UNITS + (k * 3).min(1_000);
        s.on_datagram(&active(seq, units));
        if s.step() {
            s.next_status_datagrams(&mut out);
            sequences.push(u32::from_le_bytes(out[0][40..44].try_into().unwrap()));
        }
    }
    let before_m = s.stroke_m(0);
    assert!(before_m > 0.18);
    for _ in 0..20 {
        if s.step() {
            s.next_status_datagrams(&mut out);
            sequences.push(u32::from_le_bytes(out[0][40..44].try_into().unwrap()));
        }
    }
    assert_eq!(s.state(), State::Off);
    assert_eq!(s.status_events().power_cycles, 1);
    let restart = sequences.windows(2).position(|w| w[1] < w[0]).unwrap();
    assert_eq!(sequences[restart + 1], 1, "{sequences:?}");
    assert!((s.stroke_m(0) - before_m).abs() < 1e-3, "not at the middle");
    assert_ne!(s.status().fault_bits & fault_bits::POWERED_UP, 0);
    // An active setpoint (any sequence: forgotten) is refused; a park acknowledges.
    assert_eq!(
        s.on_datagram(&active(5, (s.stroke_m(0) * 1e5) as i32)),
        Disposition::Dropped
    );
    assert_eq!(
        s.on_datagram(&of_mode(Mode::Park, 6)),
        Disposition::Accepted
    );
    assert_eq!(s.status().fault_bits & fault_bits::POWERED_UP, 0);
    for _ in 0..2_000 {
        s.step();
    }
    assert_eq!(s.state(), State::Parked);
}

/// The stream judged on arrival: 20 setpoints 1 ms apart by their origin stamps, 0.9 mm
/// each (0.9 m/s: no speed violation on the stamps) but all arriving within one step (a
/// burst after a stall of the host): receive-speed violations, none on the stamps.
#[test]
fn a_burst_that_the_origin_stamps_hide_is_a_receive_speed_violation() {
    let mut sim = sim();
    // Still at the middle, one datagram per step ...
    let next = stream(&mut sim, 1, 20, |_| MIDDLE_UNITS);
    assert_eq!(sim.report().violations, 0, "{:?}", sim.first_violations());
    // ... then 20 more, 1 ms apart by their stamps and 0.09 mm each (0.09 m/s: within
    // every limit on the stamps), all arriving within one step, and 20 more like them.
    let mut units = MIDDLE_UNITS;
    let mut sequence = next;
    for _ in 0..2 {
        for _ in 0..20 {
            units += 9;
            assert_eq!(
                sim.on_datagram(&active(sequence, units)),
                Disposition::Accepted
            );
            sequence += 1;
        }
        sim.step();
    }
    assert_eq!(sim.violations(ViolationKind::Speed), 0);
    assert_eq!(sim.violations(ViolationKind::Acceleration), 0);
    // 40 × 0.09 mm = 3.6 mm arrived within two steps: from the first of the second
    // burst back to the first of the first (1.8 mm over one elapsed step) the window is
    // 3 ms (elapsed, one step of resolution, 1 ms allowance) → 3.05 mm allowed; 3.6 mm
    // at the end of the second burst is beyond it.
    let receive = sim.violations(ViolationKind::ReceiveSpeed);
    assert!(receive >= 1, "{receive}: {:?}", sim.first_violations());
    let first = sim
        .first_violations()
        .iter()
        .find(|v| v.kind == ViolationKind::ReceiveSpeed)
        .copied()
        .unwrap();
    assert!(first.value > first.limit.unwrap());
}

/// A healthy stream at 0.9 m/s with the arrival jitter of a real host: now and then two
/// datagrams in one step and none in the next, and after an 80 ms gap of the sender a
/// step of 72 mm (0.9 m/s over the gap): within reach on arrival, no violation.
#[test]
fn arrival_jitter_and_a_paused_sender_within_reach_are_no_violation() {
    let mut sim = sim();
    let mut units = MIDDLE_UNITS - 8_000;
    let mut sequence = 1;
    for k in 0..200u32 {
        units += 90;
        // Every 7th datagram arrives late: its own step stays empty, and it arrives in
        // the same step as the next one.
        if k % 7 == 3 {
            sim.step();
        }
        assert_eq!(
            sim.on_datagram(&active(sequence, units)),
            Disposition::Accepted
        );
        sequence += 1;
        if k % 7 != 3 {
            sim.step();
        }
    }
    for _ in 0..80 {
        sim.step();
    }
    units += 90 * 80;
    let gap_sequence = sequence + 80;
    let bytes = setpoint_v1(
        Mode::Active,
        gap_sequence,
        u64::from(gap_sequence) * 1_000_000,
        3,
        [units, units, units, 0, 0, 0],
    );
    assert_eq!(sim.on_datagram(&bytes), Disposition::Accepted);
    sim.step();
    assert_eq!(sim.violations(ViolationKind::ReceiveSpeed), 0);
    assert_eq!(sim.violations(ViolationKind::Speed), 0);
}

fn post4_settings() -> SimSettings {
    let path = std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../config/rigs/post4.toml"
    ));
    SimSettings::from_config(&efds_config::Config::load(path).unwrap())
}

/// The simulated four-post rig: a slow roll of 1.5° (left posts up, right down by
/// 0.325 m·sin 1.5° = 8.5 mm, at 8.5 mm/s) is accepted without a violation; the status
/// reports the hydraulic posts' real positions, which lag the setpoints (the PI loop's
/// ≈ 1 Hz bandwidth) and then settle on them; the car on the posts rolls with them; the
/// judge sees the tilt by its own four-post kinematics; a park brings the posts back to
/// the middle.
#[test]
fn the_four_post_rig_follows_lags_and_parks() {
    let settings = post4_settings();
    let mut sim = PlcSim::new(settings.clone()).unwrap();
    let middle: i32 = 12_500;
    let lift_units = (0.325 * 1.5_f64.to_radians().sin() / UNIT_M).round() as i32;
    let send = |sim: &mut PlcSim, sequence: u32, d: i32| {
        let units = [middle + d, middle + d, middle - d, middle - d, 0, 0];
        let datagram = setpoint_v1(
            Mode::Active,
            sequence,
            u64::from(sequence) * 1_000_000,
            4,
            units,
        );
        assert_eq!(sim.on_datagram(&datagram), Disposition::Accepted);
        sim.step();
    };
    let mut largest_lag_m = 0.0_f64;
    for k in 0..1000u32 {
        let d = lift_units * k as i32 / 1000;
        send(&mut sim, k + 1, d);
        largest_lag_m = largest_lag_m.max(f64::from(d) * UNIT_M - (sim.stroke_m(0) - 0.125));
    }
    // Following a ramp of 8.5 mm/s, an integrating loop of ≈ 1 Hz lags by about
    // v / (2π·1 Hz) ≈ 1.4 mm: more than nothing, less than the whole lift.
    assert!(
        largest_lag_m > 5e-4 && largest_lag_m < 6e-3,
        "{largest_lag_m}"
    );
    for k in 1000..6000u32 {
        send(&mut sim, k + 1, lift_units);
    }
    let lift_m = f64::from(lift_units) * UNIT_M;
    for (i, sign) in [1.0, 1.0, -1.0, -1.0].iter().enumerate() {
        let s = sim.stroke_m(i);
        assert!(
            (s - (0.125 + sign * lift_m)).abs() < 5e-4,
            "post {}: {s}",
            i + 1
        );
    }
    let status = sim.status();
    assert!((status.actual_stroke_m[0] - sim.stroke_m(0)).abs() < 1e-12);
    let car = sim.post_rig().unwrap().rig().car();
    assert!(
        (car.roll_rad() - 1.5_f64.to_radians()).abs() < 0.1_f64.to_radians(),
        "{}",
        car.roll_rad().to_degrees()
    );
    let report = sim.report();
    assert_eq!(report.violations, 0, "{:?}", sim.first_violations());
    let rig = report.post4_rig.unwrap();
    // The body overshoots its final roll when the posts stop (its roll mode on the
    // suspension, lightly damped), but not by half.
    assert!(
        rig.max_body_roll_rad >= car.roll_rad() && rig.max_body_roll_rad < 1.5 * car.roll_rad(),
        "{rig:?}"
    );
    assert!(rig.max_post_speed_m_s < 0.02, "{rig:?}");
    // Park: back at the middle at the parking speed (8.5 mm at 50 mm/s, plus the loop).
    assert_eq!(
        sim.on_datagram(&setpoint_v1(Mode::Park, 6001, 6_001_000_000, 4, [0; 6])),
        Disposition::Accepted
    );
    for _ in 0..5000 {
        sim.step();
    }
    assert_eq!(sim.state(), State::Parked);

    // A roll of 6° at once is beyond the judge's 5°: a tilt violation, by the posts' plane.
    let mut tilted = PlcSim::new(settings.clone()).unwrap();
    let d = (0.325 * 6_f64.to_radians().sin() / UNIT_M).round() as i32;
    for k in 0..200u32 {
        let step = (d * k as i32 / 200).min(d);
        let units = [
            middle + step,
            middle + step,
            middle - step,
            middle - step,
            0,
            0,
        ];
        let sequence = k + 1;
        tilted.on_datagram(&setpoint_v1(
            Mode::Active,
            sequence,
            u64::from(sequence) * 1_000_000,
            4,
            units,
        ));
        tilted.step();
    }
    assert!(tilted.violations(ViolationKind::Tilt) > 0);

    // Posts that are not the simulated ones are refused by name.
    let wrong = SimSettings {
        stroke_max_m: 0.35,
        ..settings
    };
    let err = PlcSim::new(wrong).unwrap_err().to_string();
    assert!(
        err.contains("4 posts of 0.25 m") && err.contains("0.35"),
        "{err}"
    );
}
