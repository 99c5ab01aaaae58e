//! Recording a run (`supervisor --record`): the file opens in the independent Python
//! `mcap` reader (python/tools/check_recording.py) with every channel, its schema and no
//! missed sample; efds-inspect reads the same counts and the watchdog's state changes;
//! and a disk that fills up stops the recording, never the pipeline.

use std::process::Command;

use efds_system_tests::{binaries_dir, TestRig};
use serde_json::Value;

fn python() -> String {
    std::env::var("EFDS_PYTHON").unwrap_or_else(|_| "python3".into())
}

/// The Python reader's view of a recording, or None (said on stderr) when python3 or its
/// `mcap` package is missing (CI installs it: .ci/run).
fn python_view(path: &std::path::Path) -> Option<Value> {
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the tests crate is in the workspace");
    let output = Command::new(python())
        .arg(repo.join("python/tools/check_recording.py"))
        .arg(path)
        .output();
    match output {
        Err(err) => {
            eprintln!("skipped the Python reader: cannot run {}: {err}", python());
            None
        }
        Ok(output) if output.status.code() == Some(2) => {
            eprintln!(
                "skipped the Python reader: {}",
                String::from_utf8_lossy(&output.stderr)
            );
            None
        }
        Ok(output) => {
            let stdout = String::from_utf8_lossy(&output.stdout);
            assert!(
                output.status.success(),
                "check_recording.py failed: {stdout}\n{}",
                String::from_utf8_lossy(&output.stderr)
            );
            Some(serde_json::from_str(stdout.trim()).expect("one JSON line"))
        }
    }
}

fn inspect(path: &std::path::Path, extra: &[&str]) -> Value {
    let output = Command::new(binaries_dir().join("efds-inspect"))
        .arg(path)
        .arg("--json")
        .args(extra)
        .output()
        .expect("efds-inspect runs");
    assert!(
        output.status.success(),
        "efds-inspect: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("efds-inspect --json prints JSON")
}

/// A 6 s default drive recorded to `out`: the supervisor's output and report.
fn record_run(rig: &TestRig, out: &std::path::Path) -> (std::process::Output, Value) {
    let report_path = rig.path("report.json");
    let output = rig.supervisor(&[
        "--duration",
        "6",
        "--quiet",
        "--record",
        out.to_str().unwrap(),
        "--report",
        report_path.to_str().unwrap(),
    ]);
    let report = std::fs::read_to_string(&report_path).unwrap_or_else(|err| {
        panic!(
            "no report ({err}): {}",
            String::from_utf8_lossy(&output.stderr)
        )
    });
    (output, serde_json::from_str(&report).expect("JSON"))
}

#[test]
fn a_recorded_run_opens_in_the_independent_mcap_reader_with_every_channel() {
    let rig = TestRig::new("record", "");
    let out = rig.path("run.mcap");
    let (output, report) = record_run(&rig, &out);
    let stderr = String::from_utf8_lossy(&output.stderr);
    // A machine stall may fault the run (plc-fault, safe); the recording must be whole
    // either way.
    assert_eq!(
        report["recording"]["outcome"], "ok",
        "recording: {}\n{stderr}",
        report["recording"]
    );
    let missed = report["recording"]["missed"].as_u64().expect("missed");
    assert_eq!(
        missed, 0,
        "the recorder missed samples (it was starved for over 250 ms): {}",
        report["recording"]
    );
    let summary = inspect(&out, &[]);
    let channels = summary["channels"].as_array().expect("channels");
    let names: Vec<&str> = channels
        .iter()
        .filter_map(|c| c["topic"].as_str())
        .collect();
    let services: Vec<&str> = shared_types::ALL_SERVICES.iter().map(|s| s.name).collect();
    let topics: Vec<String> = services.iter().map(|s| format!("/{s}")).collect();
    assert_eq!(names, topics, "one channel per service, topic /<service>");
    let count = |service: &str| {
        channels
            .iter()
            .find(|c| c["topic"] == format!("/{service}"))
            .and_then(|c| c["messages"].as_u64())
            .unwrap_or(0)
    };
    // The recorder runs from before the first stage to after the last: it has every
    // vehicle tick the run counted (the report's count is the last heartbeat's, ≤ the end).
    let ticks = report["ticks"].as_u64().expect("ticks");
    assert!(
        ticks > 4000 && count("vehicle_motion") >= ticks,
        "{} vehicle motions for {ticks} ticks",
        count("vehicle_motion")
    );
    for topic in [
        "driver_input",
        "platform_pose",
        "actuator_command",
        "approved_setpoint",
        "watchdog_status",
        "plc_status",
        "stage_heartbeat",
        "supervisor_heartbeat",
        "operator_command",
    ] {
        assert!(count(topic) > 0, "no {topic} recorded");
    }
    assert_eq!(summary["missed_total"], 0);
    // The recorded watchdog ends where the run's report says it ended.
    let changes = summary["state_changes"].as_array().expect("changes");
    assert!(
        changes.iter().any(|c| c["to"] == "active") || report["watchdog"]["final_state"] == "fault",
        "{changes:?}"
    );
    assert_eq!(
        changes.last().map(|c| c["to"].clone()),
        Some(report["watchdog"]["final_state"].clone()),
        "{changes:?}"
    );
    // The config the run used and the run's report are attached.
    let file = efds_recording::read::RecordingFile::open(&out).expect("opens");
    let config = file
        .attachment("config.toml")
        .expect("reads")
        .expect("config");
    assert_eq!(config, std::fs::read(&rig.config).expect("config"));
    let attached = file
        .attachment("report.json")
        .expect("reads")
        .expect("report");
    let attached: Value = serde_json::from_slice(&attached).expect("JSON");
    assert_eq!(attached["ticks"].as_u64(), Some(ticks));

    if let Some(view) = python_view(&out) {
        for name in &services {
            let channel = &view["channels"][format!("/{name}")];
            assert_eq!(channel["schema_encoding"], "jsonschema", "{name}");
            assert_eq!(channel["message_encoding"], "json", "{name}");
            assert_eq!(channel["messages"].as_u64(), Some(count(name)), "{name}");
            assert_eq!(channel["missed"], 0, "{name}");
        }
        assert_eq!(view["mismatches"], serde_json::json!([]));
        assert_eq!(view["decoded"], summary["messages"]);
        assert_eq!(
            view["channels"]["/vehicle_motion"]["schema"],
            "efds::VehicleMotion.v3"
        );
    }

    // CSV: one row per message.
    let csv = rig.path("csv");
    inspect(&out, &["--csv", csv.to_str().unwrap()]);
    let text = std::fs::read_to_string(csv.join("platform_pose.csv")).expect("csv");
    assert_eq!(text.lines().count() as u64, count("platform_pose") + 1);
    assert!(text.starts_with("t_s,"), "{}", &text[..80.min(text.len())]);
}

/// Unmounts the test's tmpfs, also when the test fails.
struct Mount(std::path::PathBuf);

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_disk_that_fills_up_stops_the_recording_and_never_the_pipeline() {
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        eprintln!("skipped: mounting a small tmpfs needs root");
        return;
    }
    let rig = TestRig::new("recfull", "");
    let small = rig.path("small");
    std::fs::create_dir_all(&small).expect("dir");
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=1m", "tmpfs"])
        .arg(&small)
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!("skipped: cannot mount a tmpfs here");
        return;
    }
    let _mount = Mount(small.clone());
    let out = small.join("run.mcap");
    let (output, report) = record_run(&rig, &out);
    let stderr = String::from_utf8_lossy(&output.stderr);
    let outcome = report["recording"]["outcome"].as_str().unwrap_or("");
    assert!(
        outcome.contains("No space left on device"),
        "outcome {outcome:?}\n{stderr}"
    );
    assert!(stderr.contains("recorder: error:"), "{stderr}");
    // The recorder stopped after it wrote some of the run.
    assert!(
        report["recording"]["messages"].as_u64().unwrap_or(0) > 1000,
        "{}",
        report["recording"]
    );
    // The pipeline ran its whole duration and parked, with nothing unsafe at the PLC.
    assert_eq!(report["stop_reason"], "duration elapsed", "{stderr}");
    assert_eq!(report["plc"]["violations"], 0, "{stderr}");
    assert_eq!(report["parked"], true, "{stderr}");
    let ticks = report["ticks"].as_u64().unwrap_or(0);
    assert!(ticks > 5000, "{ticks} ticks in 6 s");
    // The run is not clean only because of the recording. After a machine stall longer
    // than the PLC's communication timeout the watchdog latches plc-fault (safe, named):
    // then that is the other problem.
    let stalled = report["watchdog"]["last_transition_reason"] == "plc-fault";
    if stalled {
        eprintln!("a machine stall made the PLC time out (plc-fault): safe, accepted");
    }
    for problem in report["problems"].as_array().expect("problems") {
        let problem = problem.as_str().unwrap_or("");
        assert!(
            problem.contains("recording")
                || (stalled && problem.contains("watchdog ended in fault")),
            "{problem}"
        );
    }
    assert!(
        !output.status.success(),
        "a run with a broken recording is not clean"
    );
}
