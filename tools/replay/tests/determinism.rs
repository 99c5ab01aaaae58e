#![allow(clippy::expect_used)] // a test asserts by panicking
//! The replay tool: byte-identical traces for the same input, the columns users rely on,
//! and a run that really moves the platform within its limits.

mod common;

#[test]
fn two_runs_give_byte_identical_traces() {
    let dir = common::temp_dir("test", "determinism");
    let (a, b) = (dir.join("a"), dir.join("b"));
    for out in [&a, &b] {
        let output = common::replay(
            &["--scenario", "double-lane-change", "--duration", "12"],
            out,
        );
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
    }
    let trace_a = std::fs::read(a.join("trace.csv")).expect("trace a");
    let trace_b = std::fs::read(b.join("trace.csv")).expect("trace b");
    assert_eq!(trace_a.len(), trace_b.len());
    assert!(trace_a == trace_b, "traces differ");
    // 12 s at 1 ms: a header and 12000 rows.
    let text = String::from_utf8(trace_a).expect("utf-8");
    assert_eq!(text.lines().count(), 12_001);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_trace_has_the_documented_columns_and_moves_the_platform_within_limits() {
    let dir = common::temp_dir("test", "columns");
    let output = common::replay(&["--scenario", "braking", "--duration", "25"], &dir);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let text = std::fs::read_to_string(dir.join("trace.csv")).expect("trace");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let required = [
        "t_s",
        "f_x_m_s2",
        "f_y_m_s2",
        "f_z_m_s2",
        "roll_rate_rad_s",
        "pitch_rate_rad_s",
        "yaw_rate_rad_s",
        "speed_m_s",
        "platform_roll_rad",
        "platform_pitch_rad",
        "platform_heave_m",
        "stroke1_m",
        "stroke2_m",
        "stroke3_m",
    ];
    for (index, name) in required.iter().enumerate() {
        assert_eq!(header[index], *name);
    }
    let column = |name: &str| header.iter().position(|h| *h == name).expect(name);
    let (speed, pitch, fx) = (
        column("speed_m_s"),
        column("platform_pitch_rad"),
        column("f_x_m_s2"),
    );
    let strokes = [
        column("stroke1_m"),
        column("stroke2_m"),
        column("stroke3_m"),
    ];
    let mut max_speed: f64 = 0.0;
    let mut max_pitch: f64 = 0.0;
    let mut min_fx: f64 = 0.0;
    // Every column is a number but the watchdog's state (a name).
    let state = column("watchdog_state");
    for line in lines {
        let values: Vec<f64> = line
            .split(',')
            .enumerate()
            .map(|(index, v)| {
                if index == state {
                    0.0
                } else {
                    v.parse().expect("number")
                }
            })
            .collect();
        assert_eq!(values.len(), header.len(), "{line}");
        max_speed = max_speed.max(values[speed]);
        max_pitch = max_pitch.max(values[pitch]);
        min_fx = min_fx.min(values[fx]);
        for index in strokes {
            assert!(
                (0.0..=0.35).contains(&values[index]),
                "stroke {}",
                values[index]
            );
        }
    }
    // The braking scenario reaches 100 km/h (27.78 m/s) and brakes hard: the driver is
    // pushed forward (f_x well below 0) and the platform pitches nose down (> 0) to cue it.
    assert!(max_speed > 27.0, "max speed {max_speed}");
    assert!(min_fx < -6.0, "min f_x {min_fx}");
    assert!(max_pitch > 1.0_f64.to_radians(), "max pitch {max_pitch}");
    assert!(
        max_pitch <= 7.0_f64.to_radians() + 1e-9,
        "max pitch {max_pitch}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_unknown_scenario_is_named() {
    let dir = common::temp_dir("test", "unknown");
    let output = common::replay(&["--scenario", "moon-landing", "--duration", "1"], &dir);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("moon-landing"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}
