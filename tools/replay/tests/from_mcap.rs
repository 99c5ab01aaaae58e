#![allow(clippy::expect_used, clippy::unwrap_used)] // a test asserts by panicking
//! `replay --from-mcap FILE.mcap`: the recorded `vehicle_motion` of an MCAP recording
//! gives the same cue as the same motion written as a CSV for `replay --motion`;
//! undecodable samples are counted on stderr; bad files and flag clashes are refused.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use efds_recording::channels::RECORDED;
use efds_recording::write::{Recording, RunInfo};
use shared_types::{SampleHeader, VehicleMotion};

const G: f64 = 9.81;

fn replay(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_replay"))
        .args(args)
        .output()
        .expect("replay runs")
}

fn channel(topic: &str) -> usize {
    RECORDED
        .iter()
        .position(|c| c.service.name == topic)
        .unwrap()
}

/// 100 Hz for 5 s: standing still for 0.5 s, a 0.2 s ramp into a constant 3 m/s²
/// deceleration, with a little pitch rate during the ramp.
fn braking() -> Vec<(f64, [f64; 6])> {
    (0..=500)
        .map(|k| {
            let t = f64::from(k) * 0.01;
            let ramp = ((t - 0.5) / 0.2).clamp(0.0, 1.0);
            let q = if (0.5..0.7).contains(&t) { 0.02 } else { 0.0 };
            (t, [-3.0 * ramp, 0.0, G, 0.0, q, 0.0])
        })
        .collect()
}

fn motion(sequence: u32, t_s: f64, row: [f64; 6]) -> VehicleMotion {
    VehicleMotion {
        header: SampleHeader {
            tick: u64::from(sequence),
            t_origin_ns: 1_000_000_000 + u64::from(sequence) * 10_000_000,
            t_publish_ns: 1_000_000_000 + u64::from(sequence) * 10_000_000 + 50_000,
            sequence,
            ..SampleHeader::default()
        },
        t_s,
        specific_force_head_m_s2: [row[0], row[1], row[2]],
        angular_velocity_rad_s: [row[3], row[4], row[5]],
        speed_m_s: 20.0,
        ..VehicleMotion::default()
    }
}

/// An MCAP recording of `samples` on `topic`, each sample once, sample `repeat` twice,
/// and one more sample with a NaN speed (undecodable) after sample `nan_after`.
fn write_mcap(
    path: &Path,
    topic: &str,
    samples: &[(f64, [f64; 6])],
    repeat: Option<usize>,
    nan_after: Option<usize>,
) {
    let info = RunInfo {
        prefix: "efds/test".into(),
        git_version: "v-test".into(),
        config_toml: String::new(),
        t_start_monotonic_ns: 1_000_000_000,
        ..RunInfo::default()
    };
    let file = std::fs::File::create(path).unwrap();
    let mut recording = Recording::create(std::io::BufWriter::new(file), &info).unwrap();
    let index = channel(topic);
    let mut sequence = 0;
    for (i, (t, row)) in samples.iter().enumerate() {
        sequence += 1;
        let sample = motion(sequence, *t, *row);
        recording.write(index, 1, &sample).unwrap();
        if repeat == Some(i) {
            recording.write(index, 1, &sample).unwrap();
        }
        if nan_after == Some(i) {
            sequence += 1;
            let bad = VehicleMotion {
                speed_m_s: f64::NAN,
                ..motion(sequence, t + 0.005, *row)
            };
            recording.write(index, 1, &bad).unwrap();
        }
    }
    recording.finish(None, None).unwrap();
}

fn write_csv(path: &Path, samples: &[(f64, [f64; 6])]) {
    let mut text = String::from(
        "t_s,f_x_m_s2,f_y_m_s2,f_z_m_s2,roll_rate_rad_s,pitch_rate_rad_s,yaw_rate_rad_s\n",
    );
    for (t, r) in samples {
        // `{}` prints the shortest text that reads back as the same f64.
        text.push_str(&format!(
            "{t},{},{},{},{},{},{}\n",
            r[0], r[1], r[2], r[3], r[4], r[5]
        ));
    }
    std::fs::write(path, text).unwrap();
}

fn rows(trace: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(trace).expect("trace");
    let mut lines = text.lines();
    let header = lines
        .next()
        .expect("header")
        .split(',')
        .map(String::from)
        .collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|f| f.parse::<f64>().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    (header, rows)
}

/// Equal JSON, numbers within 1e-9 (serde_json reads a number back to within an ulp,
/// not always to the same f64, so the MCAP's values can differ from the CSV's by that).
fn assert_close(at: &str, a: &serde_json::Value, b: &serde_json::Value) {
    use serde_json::Value;
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= 1e-9, "{at}: {x} from MCAP, {y} from CSV");
        }
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(x.len(), y.len(), "{at}");
            for (key, value) in x {
                assert_close(&format!("{at}.{key}"), value, &y[key]);
            }
        }
        _ => assert_eq!(a, b, "{at}"),
    }
}

#[test]
fn a_recorded_braking_gives_the_same_cue_as_its_csv() {
    let dir = common::temp_dir("from-mcap", "same");
    let samples = braking();
    let mcap = dir.join("braking.mcap");
    let csv = dir.join("braking.csv");
    write_mcap(&mcap, "vehicle_motion", &samples, Some(100), Some(200));
    write_csv(&csv, &samples);
    for mca in ["mca1", "mca2"] {
        let (a, b) = (
            dir.join(format!("{mca}-mcap")),
            dir.join(format!("{mca}-csv")),
        );
        let from_mcap = replay(&[
            "--from-mcap",
            mcap.to_str().unwrap(),
            "--mca",
            mca,
            "--out",
            a.to_str().unwrap(),
        ]);
        let stderr = String::from_utf8_lossy(&from_mcap.stderr);
        assert!(from_mcap.status.success(), "{stderr}");
        // 501 samples + the repeat + the NaN one = 503 were recorded.
        assert!(
            stderr.contains("1 of 503 /vehicle_motion samples did not decode"),
            "{stderr}"
        );
        assert!(
            stderr.contains("1 repeated /vehicle_motion samples"),
            "{stderr}"
        );
        let from_csv = replay(&[
            "--motion",
            csv.to_str().unwrap(),
            "--mca",
            mca,
            "--out",
            b.to_str().unwrap(),
        ]);
        assert!(
            from_csv.status.success(),
            "{}",
            String::from_utf8_lossy(&from_csv.stderr)
        );
        let (header_a, rows_a) = rows(&a.join("trace.csv"));
        let (header_b, rows_b) = rows(&b.join("trace.csv"));
        assert_eq!(header_a, header_b);
        // --duration defaults to the recording's length: 5 s of 1 ms ticks.
        assert_eq!(rows_a.len(), 5000);
        assert_eq!(rows_b.len(), 5000);
        let pitch = header_a
            .iter()
            .position(|c| c == "platform_pitch_rad")
            .unwrap();
        let mut largest_pitch: f64 = 0.0;
        for (ra, rb) in rows_a.iter().zip(&rows_b) {
            for (column, (x, y)) in header_a.iter().zip(ra.iter().zip(rb)) {
                assert!(
                    (x.is_nan() && y.is_nan()) || (x - y).abs() <= 1e-9,
                    "{mca} t = {} s, {column}: {x} from MCAP, {y} from CSV",
                    ra[0]
                );
            }
            largest_pitch = largest_pitch.max(ra[pitch].abs());
        }
        // The braking was cued: the platform pitched (tilt coordination), not a
        // comparison of two empty traces.
        assert!(largest_pitch > 0.01, "{mca}: {largest_pitch} rad");
        let metrics = |dir: &Path| -> serde_json::Value {
            serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).unwrap())
                .unwrap()
        };
        assert_close("metrics", &metrics(&a), &metrics(&b));
        assert!(a.join("perceived.png").is_file());
    }
}

#[test]
fn bad_recordings_are_refused_naming_file_and_topic() {
    let dir = common::temp_dir("from-mcap", "bad");
    let out = dir.join("out");
    let run = |mcap: &Path| {
        let output = replay(&[
            "--from-mcap",
            mcap.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(!output.status.success());
        String::from_utf8_lossy(&output.stderr).into_owned()
    };
    let text = dir.join("text.mcap");
    std::fs::write(&text, "t_s,f_x\n").unwrap();
    let err = run(&text);
    assert!(
        err.contains("text.mcap") && err.contains("not a readable MCAP"),
        "{err}"
    );
    // Vehicle motion on the external channel only: none on vehicle_motion.
    let external = dir.join("external.mcap");
    write_mcap(&external, "vehicle_motion_external", &braking(), None, None);
    let err = run(&external);
    assert!(
        err.contains("external.mcap") && err.contains("no messages on /vehicle_motion"),
        "{err}"
    );
    let short = dir.join("short.mcap");
    write_mcap(&short, "vehicle_motion", &braking()[..1], None, None);
    let err = run(&short);
    assert!(
        err.contains("short.mcap") && err.contains("vehicle_motion") && err.contains("at least 2"),
        "{err}"
    );
    // Time going back in the recording.
    let mut back = braking();
    back[50].0 = 0.2;
    let back_path = dir.join("back.mcap");
    write_mcap(&back_path, "vehicle_motion", &back, None, None);
    let err = run(&back_path);
    assert!(
        err.contains("back.mcap")
            && err.contains("motion sample 50")
            && err.contains("time must increase"),
        "{err}"
    );
}

#[test]
fn from_mcap_conflicts_with_the_other_sources() {
    for other in [
        ["--motion", "m.csv"],
        ["--scenario", "braking"],
        ["--driver-csv", "d.csv"],
    ] {
        let output = replay(&[
            "--from-mcap",
            "x.mcap",
            other[0],
            other[1],
            "--out",
            "/nonexistent",
        ]);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!output.status.success());
        assert!(
            stderr.contains("cannot be used with"),
            "{other:?}: {stderr}"
        );
    }
}
