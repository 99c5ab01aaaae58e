//! The live view (`[recording] live_view`, `efds-live`): a client of the Foxglove WebSocket
//! protocol written from its public description (python/tools/foxglove_client.py) sees
//! every service advertised with its JSON schema, gets messages with exactly the schema's
//! fields, never faster than the configured rate per publisher, while the run goes on and
//! ends cleanly.

use std::process::Command;

use efds_system_tests::TestRig;
use serde_json::Value;

fn free_tcp_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .unwrap_or(0)
}

/// Waits for the supervisor and kills it if the test fails first.
struct Supervisor(Option<std::process::Child>);

impl Drop for Supervisor {
    fn drop(&mut self) {
        if let Some(mut child) = self.0.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

#[test]
fn a_foxglove_client_sees_every_channel_with_its_schema_at_the_configured_rate() {
    let python = std::env::var("EFDS_PYTHON").unwrap_or_else(|_| "python3".into());
    let has_websockets = Command::new(&python)
        .args(["-c", "import websockets.sync.client"])
        .status()
        .is_ok_and(|s| s.success());
    if !has_websockets {
        eprintln!("skipped: {python} lacks the websockets package (pip install websockets; CI installs it)");
        return;
    }
    let port = free_tcp_port();
    let rate_hz = 50.0;
    let rig = TestRig::new(
        "live",
        &format!(
            "[recording]\nlive_view = true\nlive_view_address = \"127.0.0.1:{port}\"\nlive_view_rate_hz = {rate_hz:.1}\n"
        ),
    );
    let report_path = rig.path("report.json");
    let mut supervisor = Supervisor(Some(rig.spawn_supervisor(&[
        "--duration",
        "10",
        "--quiet",
        "--report",
        report_path.to_str().unwrap(),
    ])));
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the tests crate is in the workspace");
    let topics = [
        "/vehicle_motion",
        "/platform_pose",
        "/approved_setpoint",
        "/watchdog_status",
        "/plc_status",
        "/stage_heartbeat",
    ];
    let output = Command::new(&python)
        .arg(repo.join("python/tools/foxglove_client.py"))
        .arg(format!("ws://127.0.0.1:{port}"))
        .args(["--seconds", "3", "--connect-timeout", "20", "--topics"])
        .args(topics)
        .output()
        .expect("python runs");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "foxglove_client.py: {stdout}\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let view: Value = serde_json::from_str(stdout.trim()).expect("one JSON line");
    // Every service is advertised, JSON with its JSON schema.
    for spec in shared_types::ALL_SERVICES {
        let channel = &view["channels"][format!("/{}", spec.name)];
        let kind = efds_recording::channels::by_topic(spec.name)
            .expect("recorded")
            .kind;
        assert_eq!(channel["encoding"], "json", "{}: {channel}", spec.name);
        assert_eq!(channel["schemaEncoding"], "jsonschema", "{}", spec.name);
        assert_eq!(channel["schemaName"], kind.schema_name(), "{}", spec.name);
    }
    assert_eq!(
        view["channels"].as_object().map(|c| c.len()),
        Some(shared_types::ALL_SERVICES.len())
    );
    for topic in topics {
        let received = &view["received"][topic];
        let count = received["count"].as_u64().unwrap_or(0);
        assert!(count > 0, "no {topic} message in 3 s: {received}");
        assert_eq!(received["mismatch"], Value::Null, "{topic}");
    }
    // One publisher each: the decimation holds the rate on the samples' publish times.
    for topic in [
        "/vehicle_motion",
        "/platform_pose",
        "/approved_setpoint",
        "/watchdog_status",
    ] {
        let received = &view["received"][topic];
        let rate = received["rate_hz"].as_f64().unwrap_or(f64::INFINITY);
        assert!(
            rate <= rate_hz * 1.001,
            "{topic} at {rate} Hz, above the live view's {rate_hz} Hz"
        );
        assert!(received["count"].as_u64().unwrap_or(0) >= 10, "{received}");
    }
    let pose = &view["received"]["/platform_pose"]["last"];
    assert!(pose["pose"]["pitch_rad"].is_number(), "{pose}");
    assert!(view["received"]["/vehicle_motion"]["last"]["header"]["tick"].as_u64() > Some(0));

    let child = supervisor.0.take().expect("running");
    let output = child.wait_with_output().expect("the supervisor ends");
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(&report_path).expect("a report"))
            .expect("JSON");
    assert_eq!(
        report["live_view"],
        "ok",
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert_eq!(report["plc"]["violations"], 0);
}
