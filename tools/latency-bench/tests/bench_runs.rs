//! Runs the tool for two seconds per mode at 1 kHz against the real binaries and checks
//! that its output is complete and sane: every mode and measure present, counts that
//! match the run, ordered percentiles, the files written. Not its speed.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

use serde_json::Value;

fn percentiles_ordered(summary: &Value, what: &str) {
    let keys = ["p50", "p90", "p99", "p999", "p9999", "max"];
    let known: Vec<f64> = keys.iter().filter_map(|k| summary[*k].as_f64()).collect();
    assert!(known.len() >= 4, "{what}: too few percentiles in {summary}");
    assert!(
        known.windows(2).all(|pair| pair[0] <= pair[1]),
        "{what}: percentiles not ordered: {summary}"
    );
    assert!(
        known.iter().all(|v| *v >= 0.0 && v.is_finite()),
        "{what}: {summary}"
    );
}

fn count(summary: &Value) -> u64 {
    summary["count"].as_u64().unwrap_or(0)
}

#[test]
fn two_seconds_per_mode_give_complete_sane_output() {
    // The pipeline's binaries, built once for all system tests in this profile.
    let profile_dir = efds_system_tests::binaries_dir();
    let out_dir = std::env::temp_dir().join(format!("latency-bench-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out_dir);
    let json_path = out_dir.join("result.json");
    std::fs::create_dir_all(&out_dir).unwrap();
    let duration_s = 2.0;
    let output = Command::new(env!("CARGO_BIN_EXE_latency-bench"))
        .args(["--duration", "2", "--rate-hz", "1000"])
        .arg("--out-dir")
        .arg(&out_dir)
        .arg("--json")
        .arg(&json_path)
        .arg("--bin-dir")
        .arg(profile_dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.success(),
        "stdout:\n{stdout}\nstderr:\n{stderr}"
    );
    let document: Value =
        serde_json::from_str(&std::fs::read_to_string(&json_path).unwrap()).unwrap();
    assert_eq!(document["rate_hz"], 1000);
    assert_eq!(document["duration_s"].as_f64(), Some(duration_s));
    assert!(document["machine"]["cpus"].as_u64().unwrap() >= 1);

    // A 2 s window at 1 kHz: 2000 ticks (a stalled machine may skip some, never add).
    let expected_ticks = 2000;
    for mode in [
        "iceoryx2",
        "threads_crossbeam",
        "udp_loopback",
        "timer_floor",
    ] {
        let result = &document["modes"][mode];
        assert!(result.is_object(), "mode {mode} missing: {document}");
        let ticks = result["ticks"].as_u64().unwrap();
        assert!(
            ticks > expected_ticks / 2 && ticks <= expected_ticks + 1,
            "{mode}: {ticks} ticks"
        );
        assert!(result["deadline_misses"].as_u64().is_some(), "{mode}");
        assert_eq!(result["payload_errors"], 0, "{mode}: {result}");
        percentiles_ordered(&result["timer_lateness_us"], &format!("{mode} lateness"));
        percentiles_ordered(&result["end_to_end_us"], &format!("{mode} end to end"));
        assert!(
            count(&result["timer_lateness_us"]) > expected_ticks / 2,
            "{mode}"
        );
        if mode == "timer_floor" {
            continue;
        }
        for hop in ["vehicle_mca", "mca_ik", "ik_watchdog", "watchdog_plc_udp"] {
            let summary = &result["hops_us"][hop];
            assert!(count(summary) > 0, "{mode} {hop}: {summary}");
            percentiles_ordered(summary, &format!("{mode} {hop}"));
        }
        let received = &result["end_to_end_received_us"];
        assert!(count(received) > expected_ticks / 2, "{mode}: {received}");
        percentiles_ordered(received, &format!("{mode} received"));
        percentiles_ordered(&result["period_jitter_us"], &format!("{mode} jitter"));
        // A datagram cannot reach the PLC before its tick's deadline plus the timer's
        // own lateness: the median end-to-end exceeds the median lateness.
        assert!(
            received["p50"].as_f64().unwrap()
                >= result["timer_lateness_us"]["p50"].as_f64().unwrap(),
            "{mode}: {result}"
        );
    }
    // The floor's end-to-end is its lateness, nothing more.
    let floor = &document["modes"]["timer_floor"];
    assert_eq!(floor["end_to_end_us"], floor["timer_lateness_us"]);
    assert!(document["added_over_timer_floor_us"]["iceoryx2"]["p50"].is_f64());
    assert!(document["goals"]["added_p50_at_most_50_us"]["met"].is_boolean());
    // The bare ping-pong ran one ping per tick and every transport goal could be judged.
    let pingpong = &document["modes"]["iceoryx2_pingpong"];
    let ticks = pingpong["ticks"].as_u64().unwrap();
    assert!(
        ticks > expected_ticks / 2 && ticks <= expected_ticks + 1,
        "pingpong: {ticks} ticks"
    );
    for hop in ["ping_hop", "pong_hop"] {
        let summary = &pingpong["pingpong_us"][hop];
        assert!(
            count(summary) > expected_ticks / 2,
            "pingpong {hop}: {summary}"
        );
        percentiles_ordered(summary, &format!("pingpong {hop}"));
    }
    for goal in [
        "hops_within_1_2x_crossbeam",
        "hops_below_udp",
        "hops_within_2_us_of_pingpong",
        "added_within_1_2x_crossbeam",
        "added_below_udp",
        "misses_within_floor_plus_10_percent",
    ] {
        assert!(
            document["goals"][goal]["met"].is_boolean(),
            "{goal}: {}",
            document["goals"]
        );
    }

    // Every file the JSON names exists and is not empty: the logs and the plot.
    let files: Vec<&str> = document["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    for file in &files {
        let size = std::fs::metadata(file).map(|m| m.len()).unwrap_or(0);
        assert!(size > 0, "{file} is missing or empty");
    }
    let log = files
        .iter()
        .find(|f| f.ends_with("iceoryx2_vehicle_mca.hlog"))
        .expect("a log of the first hop");
    let text = std::fs::read_to_string(log).unwrap();
    assert!(text.contains("#[MaxValueDivisor: 1000"), "{text}");
    assert!(
        text.lines().any(|l| l.starts_with("Tag=vehicle_mca,")),
        "{text}"
    );
    assert!(files.iter().any(|f| f.ends_with(".png")), "{files:?}");
    // The table names every mode.
    for mode in [
        "iceoryx2",
        "threads_crossbeam",
        "udp_loopback",
        "timer_floor",
    ] {
        assert!(stdout.contains(&format!("{mode}:")), "{stdout}");
    }
    let _ = std::fs::remove_dir_all(&out_dir);
}
