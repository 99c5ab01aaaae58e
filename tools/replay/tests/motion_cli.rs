#![allow(clippy::expect_used)] // a test asserts by panicking
//! `replay --motion FILE.csv --mca mca1|mca2 --out DIR`: recorded vehicle motion at any
//! sample rate, resampled to the tick; trace, metrics.json and the PNG plots come out;
//! a bad CSV is refused naming line and column.

mod common;

const G: f64 = 9.81;

/// 100 Hz: standing still for 1 s, a 0.5 s ramp into a sustained 3 m/s² braking, 40 s.
fn braking_csv() -> String {
    let mut text = String::from(
        "t_s,f_x_m_s2,f_y_m_s2,f_z_m_s2,roll_rate_rad_s,pitch_rate_rad_s,yaw_rate_rad_s\n",
    );
    for k in 0..=4000 {
        let t = f64::from(k) * 0.01;
        let f_x = -3.0 * ((t - 1.0) / 0.5).clamp(0.0, 1.0);
        text.push_str(&format!("{t},{f_x},0,{G},0,0,0\n"));
    }
    text
}

#[test]
fn recorded_braking_settles_at_the_tilt_angle_and_writes_metrics_and_plots() {
    let dir = common::temp_dir("motion", "braking");
    let csv = dir.join("braking.csv");
    std::fs::write(&csv, braking_csv()).expect("csv");
    for mca in ["mca1", "mca2"] {
        let out = dir.join(mca);
        let output = common::replay(
            &["--motion", csv.to_str().expect("utf-8"), "--mca", mca],
            &out,
        );
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let trace = std::fs::read_to_string(out.join("trace.csv")).expect("trace");
        // 40 s at 1 ms (the recording's length): a header and 40 000 rows.
        assert_eq!(trace.lines().count(), 40_001);
        let header: Vec<&str> = trace.lines().next().expect("header").split(',').collect();
        let pitch = header
            .iter()
            .position(|h| *h == "platform_pitch_rad")
            .expect("pitch");
        let fx = header.iter().position(|h| *h == "f_x_m_s2").expect("f_x");
        let last: Vec<&str> = trace.lines().last().expect("row").split(',').collect();
        // Resampled: halfway up the ramp (t = 1.25 s) f_x is −1.5 m/s².
        let row_1250: Vec<&str> = trace.lines().nth(1250).expect("row").split(',').collect();
        let fx_1250: f64 = row_1250[fx].parse().expect("number");
        assert!((fx_1250 + 1.5).abs() < 1e-9, "{fx_1250}");
        // Sustained: the pitch settles at asin(k·a/g) = asin(0.2·3/9.81) = 3.5065°.
        let settled: f64 = last[pitch].parse().expect("number");
        let expected = (0.2 * 3.0 / G).asin();
        assert!(
            (settled - expected).abs() < 1e-4,
            "{mca}: {settled} vs {expected}"
        );

        let metrics: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join("metrics.json")).expect("metrics"),
        )
        .expect("json");
        assert_eq!(metrics["mca"], mca);
        assert_eq!(metrics["vestibular"], "meiry");
        for axis in ["roll", "pitch", "heave", "f_x", "f_y"] {
            assert!(metrics[axis]["rmse"].is_number(), "{axis}: {metrics}");
            assert!(metrics[axis]["false_cues"]["count"].is_u64(), "{axis}");
            assert!(metrics[axis]["limit_fraction"].is_number(), "{axis}");
        }
        // The cue is felt the same way as the braking (positive correlation), without a
        // false cue, and the platform's cue comes later (positive delay).
        assert!(
            metrics["f_x"]["correlation"]
                .as_f64()
                .expect("f_x correlation")
                > 0.0
        );
        assert_eq!(metrics["f_x"]["false_cues"]["count"], 0);
        assert!(metrics["f_x"]["delay_s"].as_f64().expect("f_x delay") > 0.0);
        for png in ["roll_pitch.png", "perceived.png", "strokes.png"] {
            let bytes = std::fs::read(out.join(png)).expect(png);
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{png}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_motion_csv_and_a_bad_mca_are_named() {
    let dir = common::temp_dir("motion", "bad");
    let csv = dir.join("bad.csv");
    std::fs::write(
        &csv,
        "t_s,f_x_m_s2,f_y_m_s2,f_z_m_s2,roll_rate_rad_s,pitch_rate_rad_s,yaw_rate_rad_s\n0,0,0,9.81,0,0,0\n0.1,0,x1,9.81,0,0,0\n",
    )
    .expect("csv");
    let output = common::replay(
        &["--motion", csv.to_str().expect("utf-8")],
        &dir.join("out"),
    );
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("line 3") && stderr.contains("f_y_m_s2") && stderr.contains("x1"),
        "{stderr}"
    );
    let output = common::replay(
        &["--scenario", "braking", "--duration", "1", "--mca", "mca3"],
        &dir.join("out"),
    );
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("mca3") && stderr.contains("mca1, mca2 or mpc"),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
