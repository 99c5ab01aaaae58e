//! Faults of the link between plc-udp and the PLC, over real processes (supervisor, six
//! stages, plc-sim as the judge): datagram loss, corruption, duplication, reordering and
//! delay; the PLC unreachable for a while, killed, or never there; and malformed and
//! foreign status datagrams at plc-udp's status port. Each case asserts zero violations at
//! plc-sim, the watchdog's state and fault, parked at the middle within the time the
//! limits allow, and what the supervisor's report says.

mod link_support;

use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

use efds_system_tests::{child_pid, read_json, TestRig};
use link_support::{
    assert_plc_parked_safely, count, fault_status_datagram, load_config, print_matrix_row,
    send_from, signal,
};

fn run_supervisor(rig: &TestRig, duration_s: &str) -> (std::process::Output, serde_json::Value) {
    let report_path = rig.path("report.json");
    let output = rig.supervisor(&[
        "--duration",
        duration_s,
        "--quiet",
        "--report",
        report_path.to_str().unwrap_or_default(),
    ]);
    (output, read_json(&report_path))
}

fn stderr_of(output: &std::process::Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// 2 % loss, 2 % one-bit corruption, 2 % duplication, 2 % reordering, 2 ms delay and
/// 5 % status loss over 6 s of soft start and drive: plc-sim drops what it must (every
/// corrupted datagram is malformed, every duplicate a repeat, every reordered one a step
/// back), nothing it accepts breaks a limit, and the drive parks cleanly.
#[test]
fn a_lossy_corrupting_duplicating_reordering_link_breaks_no_limit() {
    let rig = TestRig::new(
        "link-impaired",
        "[plc_sim.impairments]\nfrom_s = 0.5\nduration_s = 6.0\nloss_ratio = 0.02\ncorrupt_ratio = 0.02\nduplicate_ratio = 0.02\nreorder_ratio = 0.02\ndelay_ms = 2\nstatus_loss_ratio = 0.05\nseed = 7\n",
    );
    let config = load_config(&rig.config);
    let (output, report) = run_supervisor(&rig, "8");
    let plc = &report["plc"];
    let impaired = &plc["impairments"];
    eprintln!("impairments {impaired}");
    eprintln!(
        "plc-sim: received {} accepted {} malformed {} sequence {} missing {}",
        plc["datagrams_received"],
        plc["datagrams_accepted"],
        plc["datagrams_malformed"],
        plc["sequence_errors_by_kind"],
        plc["missing_datagrams"]
    );
    print_matrix_row(
        "link: loss, corruption, duplication, reordering, delay",
        &report,
        None,
    );
    let parking = assert_plc_parked_safely(&config, &report, "park-command");
    print_matrix_row(
        "link: loss, corruption, duplication, reordering, delay",
        &report,
        Some(parking),
    );

    let window = count(
        &report,
        &["plc", "impairments", "impaired_window_datagrams"],
    );
    assert!(window >= 5000, "only {window} datagrams in the window");
    for kind in [
        "lost",
        "corrupted",
        "duplicated",
        "reordered",
        "status_lost",
    ] {
        let n = count(&report, &["plc", "impairments", kind]);
        // Datagrams: 2 % of ≥ 5000 is ≥ 100 expected; status (every 10 ms): 5 % of ≥ 500
        // is ≥ 25 expected. A quarter of that would mean it did not act.
        let at_least = if kind == "status_lost" { 8 } else { 40 };
        assert!(n >= at_least, "{kind}: {n}");
    }
    // A one-bit flip is always caught (CRC-32 detects every single-bit error).
    let malformed: u64 = plc["datagrams_malformed"]
        .as_object()
        .map(|m| m.values().filter_map(serde_json::Value::as_u64).sum())
        .unwrap_or(0);
    assert_eq!(
        malformed,
        count(&report, &["plc", "impairments", "corrupted"])
    );
    // Duplicates are repeats (unless corrupted), reordered datagrams steps back.
    let repeats = count(&report, &["plc", "sequence_errors_by_kind", "repeat"]);
    let duplicated = count(&report, &["plc", "impairments", "duplicated"]);
    assert!(
        (duplicated / 2..=duplicated).contains(&repeats),
        "{repeats}"
    );
    let backwards = count(&report, &["plc", "sequence_errors_by_kind", "backwards"]);
    let reordered = count(&report, &["plc", "impairments", "reordered"]);
    assert!(
        (reordered / 2..=reordered).contains(&backwards),
        "{backwards}"
    );
    assert_eq!(plc["comm_timeouts"].as_u64(), Some(0), "{plc}");

    // The pipeline did not notice: no fault, parked by the supervisor, clean exit.
    let watchdog = &report["watchdog"];
    assert_eq!(watchdog["final_state"], "parked", "{watchdog}");
    assert_eq!(
        watchdog["fault_limit"],
        serde_json::Value::Null,
        "{watchdog}"
    );
    assert_eq!(report["plc_link"]["status_malformed"].as_u64(), Some(0));
    assert_eq!(report["parked"], true);
    assert!(output.status.success(), "{}", stderr_of(&output));
}

/// The PLC unreachable for 400 ms while active (every datagram lost both ways): plc-sim
/// parks on its 100 ms comm timeout and refuses active setpoints until the host
/// acknowledges with park; when the link is back plc-udp sees the PLC parking and sends
/// park, the watchdog faults (plc-fault) and parks its path; nothing breaks a limit.
#[test]
fn the_plc_unreachable_mid_drive_parks_on_its_own_timeout_and_faults_the_watchdog() {
    let rig = TestRig::new(
        "link-blackout",
        "[plc_sim.impairments]\nfrom_s = 5.0\nduration_s = 0.4\nloss_ratio = 1.0\nstatus_loss_ratio = 1.0\n",
    );
    let config = load_config(&rig.config);
    let (output, report) = run_supervisor(&rig, "9");
    let plc = &report["plc"];
    eprintln!("plc-sim {plc}");
    print_matrix_row("link: PLC unreachable 400 ms", &report, None);
    let parking = assert_plc_parked_safely(&config, &report, "comm-timeout");
    print_matrix_row("link: PLC unreachable 400 ms", &report, Some(parking));
    let timeout_s = f64::from(config.plc_sim.comm_timeout_ms) * 1e-3;
    assert!(
        (parking.reaction_s - timeout_s).abs() <= 0.0015,
        "parked {} s after the last datagram, timeout {timeout_s} s",
        parking.reaction_s
    );
    assert_eq!(plc["comm_timeouts"].as_u64(), Some(1), "{plc}");
    assert!(count(&report, &["plc", "impairments", "lost"]) >= 300);
    // The watchdog latched the PLC's fault and the run is not clean.
    let watchdog = &report["watchdog"];
    assert_eq!(watchdog["final_state"], "fault", "{watchdog}");
    assert_eq!(
        watchdog["last_transition_reason"], "plc-fault",
        "{watchdog}"
    );
    assert_eq!(report["parked"], true, "the supervisor saw it parked");
    assert_eq!(output.status.code(), Some(1), "{}", stderr_of(&output));
}

/// Status datagrams from anywhere but the PLC's address and port (here a valid one
/// claiming a PLC fault, from the right address with another port and from another
/// address with the PLC's port), and malformed ones from the PLC itself (too short, wrong
/// magic, wrong version, wrong CRC, each claiming a fault): plc-udp counts every one and
/// believes none, so the watchdog never faults.
#[test]
fn garbage_and_foreign_status_datagrams_are_counted_and_ignored() {
    let rig = TestRig::new(
        "link-status",
        "[plc_sim.impairments]\nfrom_s = 0.5\nduration_s = 3.0\ngarbage_status_period_ms = 10\n",
    );
    let config = load_config(&rig.config);
    let host: SocketAddr = format!("127.0.0.1:{}", rig.host_port).parse().unwrap();
    let report_path = rig.path("report.json");
    let supervisor = rig.spawn_supervisor(&[
        "--duration",
        "6",
        "--quiet",
        "--report",
        report_path.to_str().unwrap_or_default(),
    ]);
    child_pid(supervisor.id(), "plc-udp", Duration::from_secs(20)).expect("plc-udp started");
    std::thread::sleep(Duration::from_millis(1500));
    let other_port = UdpSocket::bind("127.0.0.1:0").unwrap();
    // 127.0.0.2 is loopback too: the PLC's port on another address.
    let other_address = UdpSocket::bind(format!("127.0.0.2:{}", rig.plc_port)).unwrap();
    let datagram = fault_status_datagram();
    let period = Duration::from_millis(5);
    send_from(&other_port, host, &datagram, 200, period);
    send_from(&other_address, host, &datagram, 200, period);
    let output = supervisor.wait_with_output().expect("supervisor ends");
    let report = read_json(&report_path);
    let link = &report["plc_link"];
    eprintln!(
        "plc_link {link}\nimpairments {}",
        report["plc"]["impairments"]
    );
    print_matrix_row("status: garbage and foreign", &report, None);

    assert_eq!(link["status_foreign"].as_u64(), Some(400), "{link}");
    let garbage = count(&report, &["plc", "impairments", "garbage_status_sent"]);
    assert!(garbage >= 250, "{garbage}");
    assert_eq!(link["status_malformed"].as_u64(), Some(garbage), "{link}");
    assert!(count(&report, &["plc_link", "status_received"]) >= 300);
    let watchdog = &report["watchdog"];
    // A machine stall longer than the PLC's comm timeout (100 ms) makes the real PLC park
    // by itself, and the watchdog then rightly faults (plc-fault): a safe outcome of its
    // own, recognised by plc-sim's own count of comm timeouts. Without one, nothing may
    // have faulted the watchdog: the fake fault reports were all ignored.
    let stalled = count(&report, &["plc", "comm_timeouts"]) >= 1;
    if stalled {
        eprintln!(
            "a machine stall timed the PLC out during the drive: plc-fault is the safe answer"
        );
        assert_eq!(watchdog["final_state"], "fault", "{watchdog}");
        assert_eq!(
            watchdog["last_transition_reason"], "plc-fault",
            "{watchdog}"
        );
        assert_eq!(report["plc"]["last_parking"]["cause"], "comm-timeout");
        assert_eq!(
            report["plc"]["violations"].as_u64(),
            Some(0),
            "{}",
            report["plc"]
        );
        assert_eq!(output.status.code(), Some(1), "{}", stderr_of(&output));
        return;
    }
    assert_eq!(watchdog["final_state"], "parked", "{watchdog}");
    assert_eq!(
        watchdog["fault_limit"],
        serde_json::Value::Null,
        "{watchdog}"
    );
    let parking = assert_plc_parked_safely(&config, &report, "park-command");
    print_matrix_row("status: garbage and foreign", &report, Some(parking));
    assert!(output.status.success(), "{}", stderr_of(&output));
}

/// plc-sim (the PLC) killed mid-drive: plc-udp survives sending into nothing, its link
/// times out, the supervisor stops, parks the watchdog's path and reports that the PLC
/// never confirmed parked.
#[test]
fn the_plc_killed_mid_drive_is_reported_and_plc_udp_survives() {
    let rig = TestRig::new("link-plc-killed", "[supervisor]\npark_timeout_s = 2.0\n");
    let report_path = rig.path("report.json");
    let supervisor = rig.spawn_supervisor(&[
        "--duration",
        "30",
        "--quiet",
        "--report",
        report_path.to_str().unwrap_or_default(),
    ]);
    let plc_sim = child_pid(supervisor.id(), "plc-sim", Duration::from_secs(20)).expect("plc-sim");
    child_pid(supervisor.id(), "input", Duration::from_secs(20)).expect("input started");
    std::thread::sleep(Duration::from_secs(5));
    signal(plc_sim, "KILL");
    let output = supervisor.wait_with_output().expect("supervisor ends");
    let report = read_json(&report_path);
    eprintln!(
        "stop {} plc_link {}",
        report["stop_reason"], report["plc_link"]
    );
    print_matrix_row("PLC killed", &report, None);
    let reason = report["stop_reason"].as_str().unwrap_or_default();
    assert!(
        reason.contains("plc-sim") && reason.contains("signal 9"),
        "{reason}"
    );
    assert_eq!(report["parked"], false, "no PLC confirmed parked");
    assert_eq!(report["plc_link"]["link_state"], "timeout");
    let processes = report["processes"].as_array().cloned().unwrap_or_default();
    let plc_udp = processes.iter().find(|p| p["name"] == "plc-udp").unwrap();
    assert_eq!(plc_udp["exit"], "ok", "plc-udp survives an unreachable PLC");
    // The watchdog's own path went back to the middle: on the supervisor's park, or (if
    // the lost link was seen first) on its own plc-fault.
    let watchdog = &report["watchdog"];
    let parked = watchdog["final_state"] == "parked";
    let faulted_on_the_link =
        watchdog["final_state"] == "fault" && watchdog["last_transition_reason"] == "plc-fault";
    assert!(parked || faulted_on_the_link, "{watchdog}");
    assert_eq!(output.status.code(), Some(1), "{}", stderr_of(&output));
    let run_s = report["duration_s"].as_f64().unwrap_or(f64::NAN);
    assert!(run_s < 15.0, "ran {run_s} s");
}

/// No PLC at all (nothing listens on its address): plc-udp sends, hears nothing, reports
/// no status yet; the supervisor reports that the platform never confirmed parked. With
/// real hardware (`plc.simulated = false`) the config refuses `auto_start`, so the
/// operator starts: a start toward a PLC never heard is refused (`plc-not-parked`), and
/// nothing moves.
#[test]
fn no_plc_listening_is_reported_and_nothing_crashes() {
    let rig = TestRig::new(
        "link-no-plc",
        "[supervisor]
park_timeout_s = 1.0
auto_start = false
",
    );
    // Not simulated: the supervisor starts no plc-sim, and nothing binds the PLC's port.
    let text = std::fs::read_to_string(&rig.config).unwrap();
    std::fs::write(
        &rig.config,
        text.replace("[plc]\n", "[plc]\nsimulated = false\n"),
    )
    .unwrap();
    // Built before the clock starts, so the drive below is not raced by the build.
    let binaries = efds_system_tests::binaries_dir();
    let supervisor = std::thread::spawn({
        let rig_config = rig.config.clone();
        let report = rig.path("report.json");
        move || {
            let output = std::process::Command::new(binaries.join("supervisor"))
                .arg("--config")
                .arg(&rig_config)
                .args(["--duration", "4", "--quiet", "--report"])
                .arg(&report)
                .output()
                .unwrap();
            (output, report)
        }
    });
    // Send the start once the watchdog publishes its status (a start sent before it
    // runs would reach nobody), however long the machine takes to start the pipeline.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    while std::time::Instant::now() < deadline {
        let status = rig.operator(&["status", "--timeout", "0.5"]);
        let status: serde_json::Value =
            serde_json::from_slice(&status.stdout).unwrap_or(serde_json::Value::Null);
        if status["watchdog"]["state"].is_string() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let started = rig.operator(&["start"]);
    eprintln!(
        "efds-operator start: {}",
        String::from_utf8_lossy(&started.stdout)
    );
    let (output, report_path) = supervisor.join().unwrap();
    let report = read_json(&report_path);
    let link = &report["plc_link"];
    eprintln!("plc_link {link}");
    print_matrix_row("no PLC listening", &report, None);
    assert_eq!(link["link_state"], "no-status-yet", "{link}");
    assert_eq!(link["status_received"].as_u64(), Some(0));
    assert!(
        count(&report, &["plc_link", "datagrams_sent"]) >= 3000,
        "{link}"
    );
    assert_eq!(report["parked"], false);
    // A PLC never heard does not follow: the start is refused, the path never moved.
    let watchdog = &report["watchdog"];
    assert_eq!(watchdog["final_state"], "parked", "{watchdog}");
    assert_eq!(watchdog["start_refusal"], "plc-not-parked", "{watchdog}");
    let processes = report["processes"].as_array().cloned().unwrap_or_default();
    for process in &processes {
        assert_eq!(process["exit"], "ok", "{process}");
    }
    assert_eq!(output.status.code(), Some(1), "{}", stderr_of(&output));
}
