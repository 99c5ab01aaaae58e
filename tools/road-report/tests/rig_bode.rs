//! `rig-bode` end to end: the four curves, the −3 dB points the model is tuned to, the
//! PNG, and bad arguments refused by name.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

use serde_json::Value;

#[test]
fn the_sweep_gives_four_curves_a_one_hertz_loop_and_a_png() {
    let dir = std::env::temp_dir().join(format!("rig-bode-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("bode.png");
    let output = Command::new(env!("CARGO_BIN_EXE_rig-bode"))
        .args([
            "--json",
            "--points",
            "9",
            "--from-hz",
            "0.25",
            "--to-hz",
            "4",
        ])
        .arg("--png")
        .arg(&png)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let curves: Value = serde_json::from_slice(&output.stdout).unwrap();
    let curves = curves.as_array().unwrap();
    assert_eq!(curves.len(), 4);
    for curve in curves {
        assert_eq!(curve["frequency_hz"].as_array().unwrap().len(), 9);
    }
    // 5 mm without feed-forward: the dissertation's ~1 Hz; with it, beyond 4 Hz.
    let plain = curves[0]["minus_3_db_hz"].as_f64().unwrap();
    assert!((0.7..=1.4).contains(&plain), "{plain}");
    assert!(curves[1]["minus_3_db_hz"].is_null(), "{}", curves[1]);
    // 100 mm: bound by the valve's speed, below 1 Hz either way.
    for curve in &curves[2..] {
        assert!(curve["minus_3_db_hz"].as_f64().unwrap() < 1.0, "{curve}");
    }
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_range_is_refused_by_name() {
    let output = Command::new(env!("CARGO_BIN_EXE_rig-bode"))
        .args(["--from-hz", "5", "--to-hz", "1"])
        .output()
        .unwrap();
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("--from-hz 5 --to-hz 1 is not allowed"),
        "{stderr}"
    );
}
