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

/// Force feedback through the whole pipeline, checked from its recording: a supervisor run
/// of the double lane change with `[input.haptics] enabled` and `output = "record"` (this
/// machine has no wheel and no uinput; the recorded `wheel_feedback` samples are exactly
/// what the haptics loop hands to its sink, the evdev wheel on a rig). Each step's torque
/// must be the vehicle model's torque of the tick it names, through the first-order
/// low-pass, the gain, the fade and the hard limit, recomputed here from the config; the
/// loop must run at its configured 500 Hz; the force may rise only while the watchdog
/// drives; each lane departure warning is an event of its own and vibrates the wheel for
/// its duration at the configured amplitude.
#[test]
fn force_feedback_follows_the_model_torque_and_lane_departures_vibrate_the_wheel() {
    use shared_types::{
        LaneDepartureWarning, VehicleMotion, WatchdogState, WatchdogStatus, WheelFeedback,
        WheelOutput,
    };
    // A shorter run-up than the default 150 m: the first lane change at about 12.6 s of
    // vehicle time, the second about 3.2 s later (replay, same config).
    let rig = TestRig::new(
        "haptics",
        "[input]\nrun_up_m = 105.0\n\n[input.haptics]\nenabled = true\noutput = \"record\"\nfade_s = 0.2\n",
    );
    let config = efds_config::Config::load(&rig.config).expect("the rig's config loads");
    let haptics = &config.input.haptics;
    let out = rig.path("haptics.mcap");
    let report_path = rig.path("report.json");
    let supervisor = rig.spawn_supervisor(&[
        "--duration",
        "23",
        "--quiet",
        "--record",
        out.to_str().unwrap(),
        "--report",
        report_path.to_str().unwrap(),
    ]);
    // After both warnings of the first lane change (about 12.6 s and 15.8 s, 1 s each): an
    // operator's emergency stop, 4 s before the run's end (room for a slow start or a stall).
    std::thread::sleep(std::time::Duration::from_secs(19));
    let estop_output = rig.operator(&["estop"]);
    let output = supervisor.wait_with_output().expect("the supervisor ends");
    let stderr = String::from_utf8_lossy(&output.stderr);
    let report: Value = serde_json::from_str(
        &std::fs::read_to_string(&report_path)
            .unwrap_or_else(|err| panic!("no report ({err}): {stderr}")),
    )
    .expect("JSON");
    assert_eq!(report["recording"]["outcome"], "ok", "{stderr}");
    let file = efds_recording::read::RecordingFile::open(&out).expect("opens");
    let (wheel, undecodable) = file
        .samples::<WheelFeedback>("wheel_feedback")
        .expect("wheel_feedback recorded");
    assert_eq!(undecodable, 0);
    let (motions, _) = file
        .samples::<VehicleMotion>("vehicle_motion")
        .expect("vehicle_motion recorded");
    let (statuses, _) = file
        .samples::<WatchdogStatus>("watchdog_status")
        .expect("watchdog_status recorded");

    // The loop's rate: the median wake-to-wake interval is the configured period.
    let mut intervals_ns: Vec<u64> = wheel
        .windows(2)
        .map(|w| w[1].header.t_input_receive_ns - w[0].header.t_input_receive_ns)
        .collect();
    intervals_ns.sort_unstable();
    let median_ns = intervals_ns[intervals_ns.len() / 2] as f64;
    let period_ns = 1e9 / haptics.rate_hz;
    assert!(
        (median_ns - period_ns).abs() < 0.1 * period_ns,
        "median period {median_ns} ns against {period_ns} ns"
    );
    assert!(wheel.len() > 5000, "{} steps recorded", wheel.len());
    assert!(wheel
        .iter()
        .all(|w| w.output == WheelOutput::Record.code() && w.device_errors == 0));

    // The model's torque is the vehicle's of the tick named, or 0 when that motion was
    // stale (a machine stall).
    let torque_of_tick: std::collections::HashMap<u64, f64> = motions
        .iter()
        .map(|m| (m.header.tick, m.steering_wheel_torque_nm))
        .collect();
    let mut matched = 0;
    for w in wheel.iter().filter(|w| w.header.tick > 0) {
        // (A motion the recorder did not get cannot be compared.)
        if let Some(model) = torque_of_tick.get(&w.header.tick).copied() {
            if model == w.model_torque_nm {
                matched += 1;
            } else {
                assert_eq!(
                    w.model_torque_nm, 0.0,
                    "tick {}: {w:?} against {model}",
                    w.header.tick
                );
            }
        }
    }
    assert!(
        matched * 10 > wheel.len() * 8,
        "{matched} of {}",
        wheel.len()
    );

    // Low-pass, gain, fade and limit, recomputed step by step from the config.
    let dt_s = (1e9 / haptics.rate_hz).round() * 1e-9;
    let alpha = 1.0 - (-std::f64::consts::TAU * haptics.torque_filter_hz * dt_s).exp();
    let mut steps_checked = 0;
    for pair in wheel.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        let expected = (haptics.gain * (b.filtered_torque_nm + b.vibration_nm) * b.fade)
            .clamp(-haptics.max_torque_nm, haptics.max_torque_nm);
        assert!((b.torque_nm - expected).abs() < 1e-12, "{b:?}");
        let level = (b.torque_nm / haptics.device_max_torque_nm * 32767.0).round();
        assert_eq!(f64::from(b.level), level, "{b:?}");
        if b.header.sequence != a.header.sequence + 1 {
            continue; // a sample the recorder did not get
        }
        steps_checked += 1;
        let filtered = a.filtered_torque_nm + alpha * (b.model_torque_nm - a.filtered_torque_nm);
        assert!(
            (b.filtered_torque_nm - filtered).abs() < 1e-12,
            "{a:?} -> {b:?}"
        );
        // The force rises only while the watchdog soft-starts or drives, by its fade rate.
        if b.fade > a.fade {
            assert!(
                b.fade - a.fade <= dt_s / haptics.fade_s + 1e-12,
                "{a:?} -> {b:?}"
            );
            assert!(
                matches!(
                    WatchdogState::from_code(b.watchdog_state),
                    Some(WatchdogState::Active | WatchdogState::SoftStart)
                ),
                "the force rose without the watchdog driving: {b:?}"
            );
        }
    }
    assert!(steps_checked * 10 > wheel.len() * 9, "{steps_checked}");

    // From the first step that saw the e-stop on, the force is 0 (the e-stop stays
    // latched to the end of the run).
    let estop = WatchdogState::EStop.code();
    let first = wheel
        .iter()
        .position(|w| w.watchdog_state == estop)
        .unwrap_or_else(|| {
            panic!(
                "no step saw the e-stop: efds-operator said {}{}",
                String::from_utf8_lossy(&estop_output.stdout),
                String::from_utf8_lossy(&estop_output.stderr)
            )
        });
    assert!(
        statuses.iter().any(|s| s.state == estop),
        "the watchdog's e-stop is recorded too"
    );
    let after = &wheel[first..];
    assert!(after.len() > 100, "{} steps after the e-stop", after.len());
    for w in after {
        assert_eq!((w.fade, w.torque_nm, w.level), (0.0, 0.0, 0), "{w:?}");
    }
    let peak_nm = wheel.iter().fold(0.0_f64, |m, w| m.max(w.torque_nm.abs()));
    let stalled = efds_system_tests::report_shows_a_stall(&report);
    if !stalled {
        assert!(
            wheel.iter().any(|w| w.fade == 1.0),
            "never faded in: {}",
            report["watchdog"]
        );
        assert!(
            peak_nm > 0.3,
            "the lane change's torque reached only {peak_nm} N·m"
        );
    }

    // Lane departure warnings: one event each, the wheel vibrating for its duration.
    let (warnings, _) = file
        .samples::<LaneDepartureWarning>("lane_departure_warning")
        .expect("the lane change leaves the lane: a warning recorded");
    let speed_m_s = config.input.lane_change_speed_m_s();
    for (k, warning) in warnings.iter().enumerate() {
        assert_eq!(warning.count, k as u64 + 1, "{warning:?}");
        assert!(warning.wheel <= 1 && warning.side.abs() == 1, "{warning:?}");
        assert!(
            (warning.speed_m_s - speed_m_s).abs() < 0.1 * speed_m_s,
            "{warning:?}"
        );
        assert!(warning.t_vehicle_s > 10.0, "{warning:?}");
        assert_eq!(
            warning.duration_s,
            config.input.lane_departure.vibration_duration_s
        );
    }
    let vibrating: Vec<&WheelFeedback> = wheel.iter().filter(|w| w.warning_active == 1).collect();
    assert!(wheel
        .iter()
        .filter(|w| w.warning_active == 0)
        .all(|w| w.vibration_nm == 0.0));
    let expected_steps = warnings.len() as f64 * haptics.rate_hz;
    let got = vibrating.len() as f64;
    assert!(
        got > 0.6 * expected_steps && got < 1.2 * expected_steps,
        "{got} vibrating steps for {} warnings",
        warnings.len()
    );
    let vibration_peak = vibrating
        .iter()
        .fold(0.0_f64, |m, w| m.max(w.vibration_nm.abs()));
    assert!(
        (vibration_peak - haptics.vibration_amplitude_nm).abs()
            < 0.03 * haptics.vibration_amplitude_nm,
        "{vibration_peak}"
    );
}
