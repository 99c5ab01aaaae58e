//! The `kinematics` tool over its CLI and library, against independent numbers.
#![allow(clippy::expect_used, clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

use efds_config::PlatformParams;
use efds_ik::Ik;
use serde_json::Value;

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
}

fn run(args: &[&str]) -> (bool, Value, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_kinematics"))
        .args(args)
        .output()
        .expect("run kinematics");
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    let json = serde_json::from_str(&stdout).unwrap_or(Value::Null);
    (
        out.status.success(),
        json,
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

#[test]
fn default_rig_reaches_seven_degrees_and_its_full_heave() {
    let mut ik = Ik::new(&PlatformParams::default()).unwrap();
    let w = efds_kinematics::workspace(&mut ik);
    let range = |key: &str| {
        let r = &w.dof[key];
        (r["min"].as_f64().unwrap(), r["max"].as_f64().unwrap())
    };
    let (roll, pitch, heave) = (range("roll_deg"), range("pitch_deg"), range("heave_m"));
    assert!(roll.0 <= -7.0 && roll.1 >= 7.0, "{roll:?}");
    assert!(pitch.0 <= -7.0 && pitch.1 >= 7.0, "{pitch:?}");
    // Pure heave moves every stroke one to one from the 0.175 m middle: ±0.175 m exactly.
    assert!(
        (heave.0 + 0.175).abs() < 1e-6 && (heave.1 - 0.175).abs() < 1e-6,
        "{heave:?}"
    );
    // The grid at heave 0 contains the whole ±7° square.
    let level = w.roll_pitch.iter().find(|s| s.heave_m == 0.0).unwrap();
    assert!(level.square_deg >= 7.0, "{}", level.square_deg);
}

#[test]
fn ik_and_fk_commands_print_the_documented_json() {
    let config = repo("config/default.toml");
    let config = config.to_str().unwrap();
    let (ok, json, err) = run(&["ik", "--geometry", config, "--pose", "heave_m=0.05"]);
    assert!(ok, "{err}");
    for key in [
        "legs_m",
        "strokes_m",
        "parasitic",
        "reachable",
        "violations",
        "condition_number",
    ] {
        assert!(json.get(key).is_some(), "missing {key}: {json}");
    }
    // Pure heave of the default rig: every leg 0.6 + 0.05 m, stroke 0.175 + 0.05 m.
    for (leg, stroke) in json["legs_m"]
        .as_array()
        .unwrap()
        .iter()
        .zip(json["strokes_m"].as_array().unwrap())
    {
        assert!((leg.as_f64().unwrap() - 0.65).abs() < 1e-12);
        assert!((stroke.as_f64().unwrap() - 0.225).abs() < 1e-12);
    }
    assert_eq!(json["reachable"], Value::Bool(true));

    let (ok, json, err) = run(&[
        "fk",
        "--geometry",
        config,
        "--strokes-m",
        "0.225,0.225,0.225",
    ]);
    assert!(ok, "{err}");
    let pose = &json["pose"];
    assert!(
        (pose["heave_m"].as_f64().unwrap() - 0.05).abs() < 1e-9,
        "{json}"
    );
    assert!(pose["roll_deg"].as_f64().unwrap().abs() < 1e-7);
    assert!(pose["pitch_deg"].as_f64().unwrap().abs() < 1e-7);

    // Too far: the rear actuator over-extends, and the verdict names it.
    let (ok, json, _) = run(&["ik", "--geometry", config, "--pose", "pitch_deg=15"]);
    assert!(ok);
    assert_eq!(json["reachable"], Value::Bool(false));
    let violation = json["violations"][0].as_str().unwrap();
    assert!(
        violation.contains("actuator 1") && violation.contains("above max"),
        "{violation}"
    );
}

#[test]
fn every_rig_file_is_read_by_the_tool() {
    for (rig, n) in [
        ("psu3", 3),
        ("spu3", 3),
        ("spu4", 4),
        ("stewart6", 6),
        ("post4", 4),
    ] {
        let path = repo(&format!("config/rigs/{rig}.toml"));
        let (ok, json, err) = run(&[
            "ik",
            "--geometry",
            path.to_str().unwrap(),
            "--pose",
            "roll_deg=2",
        ]);
        assert!(ok, "{rig}: {err}");
        assert_eq!(json["strokes_m"].as_array().unwrap().len(), n, "{rig}");
        assert_eq!(json["reachable"], Value::Bool(true), "{rig}");
    }
}

#[test]
fn post4_posts_stand_below_the_wheels_of_a_rigid_car() {
    let path = repo("config/rigs/post4.toml");
    let path = path.to_str().unwrap();
    // Roll 2 deg: the left posts rise and the right ones sink by half the track times
    // sin(roll) (the posts are vertical); the front and rear posts of a side are equal.
    let (ok, json, err) = run(&["ik", "--geometry", path, "--pose", "roll_deg=2"]);
    assert!(ok, "{err}");
    let strokes: Vec<f64> = json["strokes_m"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let half_track_m = 0.325;
    let lift_m = half_track_m * 2f64.to_radians().sin();
    let expected = [
        0.125 + lift_m,
        0.125 + lift_m,
        0.125 - lift_m,
        0.125 - lift_m,
    ];
    for (i, (s, e)) in strokes.iter().zip(expected).enumerate() {
        assert!(
            (s - e).abs() < 1e-9,
            "post {}: {s} m, closed form {e} m",
            i + 1
        );
    }
    // Pure warp (the diagonals against each other): no rigid pose, so FK reports it as warp
    // and the pose stays level.
    let (ok, json, err) = run(&[
        "fk",
        "--geometry",
        path,
        "--strokes-m",
        "0.13,0.12,0.12,0.13",
    ]);
    assert!(ok, "{err}");
    assert!(
        (json["warp_m"].as_f64().unwrap() - 0.01).abs() < 1e-9,
        "{json}"
    );
    assert!(
        json["pose"]["roll_deg"].as_f64().unwrap().abs() < 1e-9,
        "{json}"
    );
    assert!(
        json["pose"]["pitch_deg"].as_f64().unwrap().abs() < 1e-9,
        "{json}"
    );
    // The workspace: heave alone reaches half the stroke either way.
    let (ok, json, err) = run(&["workspace", "--geometry", path]);
    assert!(ok, "{err}");
    assert_eq!(json["mechanism"], "post4");
    let heave = &json["dof"]["heave_m"];
    assert!(
        (heave["max"].as_f64().unwrap() - 0.125).abs() < 1e-6,
        "{heave}"
    );
    assert!(
        (heave["min"].as_f64().unwrap() + 0.125).abs() < 1e-6,
        "{heave}"
    );
}

#[test]
fn bad_input_is_named() {
    let config = repo("config/default.toml");
    let config = config.to_str().unwrap();
    let (ok, _, err) = run(&["ik", "--geometry", config, "--pose", "heave=0.1"]);
    assert!(
        !ok && err.contains("heave") && err.contains("heave_m"),
        "{err}"
    );
    let (ok, _, err) = run(&["fk", "--geometry", config, "--strokes-m", "0.1,0.2"]);
    assert!(
        !ok && err.contains("2 strokes") && err.contains("3 actuators"),
        "{err}"
    );

    let dir = std::env::temp_dir().join(format!("efds-kinematics-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(repo("config/rigs/psu3.toml")).unwrap();
    let short = dir.join("short_link.toml");
    std::fs::write(
        &short,
        text.replace("link_length_m = 0.35", "link_length_m = 0.1"),
    )
    .unwrap();
    let (ok, _, err) = run(&[
        "ik",
        "--geometry",
        short.to_str().unwrap(),
        "--pose",
        "heave_m=0",
    ]);
    assert!(
        !ok && err.contains("short_link.toml") && err.contains("actuator 1"),
        "{err}"
    );
    let unknown = dir.join("unknown_key.toml");
    std::fs::write(
        &unknown,
        text.replace("[platform]", "[other]\nx = 1\n[platform]\nwheels = 4"),
    )
    .unwrap();
    let (ok, _, err) = run(&[
        "ik",
        "--geometry",
        unknown.to_str().unwrap(),
        "--pose",
        "heave_m=0",
    ]);
    assert!(!ok && err.contains("wheels"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn workspace_png_is_written() {
    let dir = std::env::temp_dir().join(format!("efds-kinematics-png-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("ws.png");
    let rig = repo("config/rigs/spu4.toml");
    let (ok, json, err) = run(&[
        "workspace",
        "--geometry",
        rig.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(json["dof"]["yaw_deg"]["max"].as_f64().unwrap() > 0.0);
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
    std::fs::remove_dir_all(&dir).unwrap();
}
