//! Runs the tool for 8 s in windows of 3 s against the real binaries and checks that its
//! output is complete and sane: three windows, counts above zero that add up, ordered
//! percentiles, the memory of every process at the start and the end, no violation, a
//! verdict that matches the exit status. Not its speed.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

use serde_json::Value;

const PROCESSES: [&str; 8] = [
    "supervisor",
    "input",
    "vehicle",
    "mca",
    "ik",
    "watchdog",
    "plc-udp",
    "plc-sim",
];

fn percentiles_ordered(summary: &Value, what: &str) {
    let keys = ["p50_us", "p99_us", "p999_us", "p9999_us", "max_us"];
    let values: Vec<f64> = keys
        .iter()
        .map(|k| {
            summary[*k]
                .as_f64()
                .unwrap_or_else(|| panic!("{what}: no {k} in {summary}"))
        })
        .collect();
    assert!(
        values.windows(2).all(|pair| pair[0] <= pair[1]),
        "{what}: percentiles not ordered: {summary}"
    );
    assert!(values[0] > 0.0, "{what}: {summary}");
}

#[test]
fn eight_seconds_in_three_windows_give_complete_sane_output() {
    // The pipeline's binaries, built once for all system tests in this profile.
    let profile_dir = efds_system_tests::binaries_dir();
    let out_dir = std::env::temp_dir().join(format!("soak-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out_dir);
    let output = Command::new(env!("CARGO_BIN_EXE_soak"))
        .args(["--duration", "8", "--window-s", "3"])
        .arg("--out-dir")
        .arg(&out_dir)
        .arg("--bin-dir")
        .arg(profile_dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    let context = format!("stdout:\n{stdout}\nstderr:\n{stderr}");
    let code = output.status.code();
    assert!(matches!(code, Some(0 | 1)), "exit {code:?}\n{context}");
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("soak.json")).unwrap()).unwrap();

    // Never a violation, whatever the machine did; the verdict matches the exit status.
    assert_eq!(summary["supervisor"]["plc_violations"], 0, "{context}");
    let problems = summary["problems"].as_array().unwrap();
    assert_eq!(
        code == Some(0),
        problems.is_empty(),
        "{problems:?}\n{context}"
    );
    assert_eq!(summary["clean"].as_bool(), Some(problems.is_empty()));
    assert!(stdout.contains("verdict: "), "{context}");

    // [0, 3), [3, 6), [6, 8).
    let windows = summary["windows"].as_array().unwrap();
    assert_eq!(windows.len(), 3, "{context}");
    let mut ticks = 0;
    for (index, (window, (from_s, to_s))) in windows
        .iter()
        .zip([(0.0, 3.0), (3.0, 6.0), (6.0, 8.0)])
        .enumerate()
    {
        let what = format!("window {index}");
        assert_eq!(window["window"], index.to_string());
        assert!(
            (window["from_s"].as_f64().unwrap() - from_s).abs() < 0.1,
            "{what}: {window}"
        );
        assert!(
            (window["to_s"].as_f64().unwrap() - to_s).abs() < 0.1,
            "{what}: {window}"
        );
        let window_ticks = window["ticks"].as_u64().unwrap();
        assert!(window_ticks > 0, "{what}: {window}");
        ticks += window_ticks;
        assert!(window["tick_rate_hz"].as_f64().unwrap() > 0.0, "{what}");
        assert!(window["datagrams_sent"].as_u64().unwrap() > 0, "{what}");
        assert!(window["deadline_misses"].as_u64().is_some(), "{what}");
        assert!(window["timer_deadline_misses"].as_u64().is_some(), "{what}");
        let e2e = &window["end_to_end"];
        assert!(e2e["count"].as_u64().unwrap() > 0, "{what}: {e2e}");
        assert!(e2e["late"].as_u64().unwrap() <= e2e["count"].as_u64().unwrap());
        percentiles_ordered(e2e, &what);
        assert_eq!(
            window["rss_kb_at_end"].as_object().unwrap().len(),
            PROCESSES.len()
        );
    }
    let overall = &summary["overall"];
    assert_eq!(overall["ticks"].as_u64(), Some(ticks));
    let window_counts: u64 = windows
        .iter()
        .map(|w| w["end_to_end"]["count"].as_u64().unwrap())
        .sum();
    assert_eq!(overall["end_to_end"]["count"].as_u64(), Some(window_counts));
    percentiles_ordered(&overall["end_to_end"], "overall");
    assert!(summary["end_to_end_before_first_window"].is_object());

    // The memory of every process, at the start and at the end.
    let memory = summary["memory"].as_array().unwrap();
    for name in PROCESSES {
        let row = memory
            .iter()
            .find(|r| r["name"] == name)
            .unwrap_or_else(|| panic!("no memory row of {name}: {memory:?}"));
        for at in ["start", "end"] {
            assert!(
                row[at]["rss_kb"].as_u64().unwrap_or(0) > 0,
                "{name} {at}: {row}"
            );
            assert!(
                row[at]["pid"].as_u64().unwrap_or(0) > 0,
                "{name} {at}: {row}"
            );
        }
    }

    // What the supervisor said, and the files the soak leaves.
    let supervisor = &summary["supervisor"];
    assert!(
        supervisor["ticks"].as_u64().unwrap() >= ticks,
        "{supervisor}"
    );
    assert!(supervisor["plc_datagrams_received"].as_u64().unwrap() > 0);
    assert_eq!(
        supervisor["process_exits"].as_object().unwrap().len(),
        8,
        "{supervisor}"
    );
    for file in [
        "config.toml",
        "supervisor.log",
        "supervisor-report.json",
        "end-to-end.hlog",
    ] {
        assert!(
            out_dir.join(file).is_file(),
            "no {file} in {}",
            out_dir.display()
        );
    }
    let _ = std::fs::remove_dir_all(&out_dir);
}

#[test]
fn bad_arguments_are_refused_by_name() {
    let output = Command::new(env!("CARGO_BIN_EXE_soak"))
        .args(["--duration", "0"])
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("--duration 0"), "{stderr}");
    let output = Command::new(env!("CARGO_BIN_EXE_soak"))
        .args(["--duration", "5", "--window-s", "0"])
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("--window-s 0"));
}
