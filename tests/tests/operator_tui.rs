//! The operator console (`efds-operator tui`) in a real terminal: tmux runs it in a
//! 120×40 pane over a driving pipeline; the test reads the screen with `capture-pane`,
//! presses keys with `send-keys`, and checks what the watchdog did through
//! `efds-operator status`: `p` parks, space e-stops, `r` resets (each on the screen too),
//! `q` ends the console with the terminal restored (raw mode off, alternate screen left).
//!
//! Needs tmux (`.ci/run` installs it).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};

use efds_system_tests::{binaries_dir, read_json, signal, stalled_out, unique_name, TestRig};
use serde_json::Value;

const WAIT: Duration = Duration::from_secs(20);

/// A tmux server of its own (`-L`), killed when dropped, with the supervisor.
struct Tmux {
    socket: String,
    session: String,
    supervisor: Option<Child>,
}

impl Tmux {
    fn run(&self, args: &[&str]) -> Output {
        Command::new("tmux")
            .args(["-L", &self.socket])
            .args(args)
            .output()
            .unwrap_or_else(|err| panic!("cannot run tmux {args:?}: {err}"))
    }

    fn screen(&self) -> String {
        let output = self.run(&["capture-pane", "-p", "-t", &self.session]);
        String::from_utf8_lossy(&output.stdout).into_owned()
    }

    fn keys(&self, keys: &str) {
        let output = self.run(&["send-keys", "-t", &self.session, keys]);
        assert!(output.status.success(), "tmux send-keys {keys}: {output:?}");
    }

    /// Poll the screen until `wanted` holds; panics with the last screen after `timeout`.
    fn until_screen(&self, what: &str, timeout: Duration, wanted: impl Fn(&str) -> bool) -> String {
        let deadline = Instant::now() + timeout;
        loop {
            let screen = self.screen();
            if wanted(&screen) {
                return screen;
            }
            assert!(
                Instant::now() < deadline,
                "the console did not show {what} within {timeout:?}; its screen:\n{screen}"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    fn session_alive(&self) -> bool {
        self.run(&["has-session", "-t", &self.session])
            .status
            .success()
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = Command::new("tmux")
            .args(["-L", &self.socket, "kill-server"])
            .output();
        if let Some(mut supervisor) = self.supervisor.take() {
            // Not `signal`: an assertion here would abort an unwinding test.
            let _ = supervisor.kill();
            let _ = supervisor.wait();
        }
    }
}

fn require_tmux() {
    let found = Command::new("tmux").arg("-V").output();
    assert!(
        found.as_ref().is_ok_and(|o| o.status.success()),
        "this test runs the console in tmux, which is not installed ({found:?}): install it \
         (apt-get install tmux; .ci/run installs it on CI)"
    );
}

/// Wait until `efds-operator status` says the watchdog is in one of `states`, or the
/// machine-stall outcome (`plc-fault`, the PLC parking by itself) when `stall_is_safe`.
fn until_state(rig: &TestRig, states: &[&str], stall_is_safe: bool) -> Value {
    let deadline = Instant::now() + WAIT;
    loop {
        let status = rig.status();
        let state = status["watchdog"]["state"].as_str().unwrap_or("");
        if states.contains(&state) {
            return status;
        }
        if stall_is_safe && stalled_out(&status) {
            eprintln!(
                "a machine stall made the PLC time out (watchdog plc-fault, PLC {}): a safe outcome of the park, accepted",
                status["plc_link"]["plc_state"]
            );
            return status;
        }
        assert!(
            Instant::now() < deadline,
            "the watchdog did not reach {states:?} within {WAIT:?}: {status}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn quote(path: &Path) -> String {
    format!("'{}'", path.display().to_string().replace('\'', r"'\''"))
}

/// The console's own line for the watchdog's state (the PLC's line says `plc: …`).
fn shows_watchdog(screen: &str, state: &str) -> bool {
    screen.contains(&format!("watchdog: {state} "))
}

#[test]
fn the_console_shows_the_pipeline_parks_e_stops_resets_and_quits_with_the_terminal_restored() {
    require_tmux();
    let started = Instant::now();
    let rig = TestRig::new("tui", "");
    let report_path = rig.path("report.json");
    let name = unique_name("tui");
    let mut tmux = Tmux {
        socket: name.clone(),
        session: "console".into(),
        supervisor: Some(rig.spawn_supervisor(&[
            "--duration",
            "120",
            "--quiet",
            "--report",
            report_path.to_str().unwrap_or_default(),
        ])),
    };
    let active = rig.until_active(WAIT.as_secs_f64());
    assert_eq!(active["watchdog"]["state"], "active", "{active}");

    // The console in a 120×40 terminal; a wrapper records its exit status and the
    // terminal's mode after it, then waits for the test to look.
    let rc_path = rig.path("tui.rc");
    let stty_path = rig.path("tui.stty");
    let done_path: PathBuf = rig.path("tui.done");
    let stderr_path = rig.path("tui.stderr");
    let command = format!(
        "{} --config {} tui 2>{}; echo $? >{}; stty -a >{}; while [ ! -e {} ]; do sleep 0.1; done",
        quote(&binaries_dir().join("efds-operator")),
        quote(&rig.config),
        quote(&stderr_path),
        quote(&rc_path),
        quote(&stty_path),
        quote(&done_path),
    );
    let output = tmux.run(&[
        "new-session",
        "-d",
        "-s",
        "console",
        "-x",
        "120",
        "-y",
        "40",
        &command,
    ]);
    assert!(output.status.success(), "tmux new-session: {output:?}");

    let screen = tmux.until_screen("the watchdog active", WAIT, |s| {
        shows_watchdog(s, "active") && s.contains("connected")
    });
    for part in ["Strokes", "Tilt", "Stages", "e2e", "keys:"] {
        assert!(screen.contains(part), "no {part} on the screen:\n{screen}");
    }
    eprintln!("the console, driving:\n{screen}");
    // A machine stall between the start and here is answered as everywhere else.
    let active = rig.until_active(WAIT.as_secs_f64());
    assert_eq!(active["watchdog"]["state"], "active", "{active}");

    // `p`: the watchdog leaves active for parking (then parked).
    tmux.keys("p");
    let parked = until_state(&rig, &["parking", "parked"], true);
    let state = parked["watchdog"]["state"]
        .as_str()
        .unwrap_or("?")
        .to_string();
    eprintln!("after p: {}", parked["watchdog"]);
    if state != "fault" {
        let reason = parked["watchdog"]["reason"].as_str().unwrap_or("?");
        assert!(
            reason == "park-command" || reason == "park-done",
            "left active for another reason: {parked}"
        );
    }
    let screen = tmux.until_screen("the park", WAIT, |s| {
        s.contains("PARK SENT")
            && ["parking", "parked", "fault"]
                .iter()
                .any(|st| shows_watchdog(s, st))
    });
    eprintln!("the console after p:\n{screen}");

    // Space: e-stop, at once, and said so on the screen.
    tmux.keys("Space");
    let estop = until_state(&rig, &["e-stop"], false);
    assert_eq!(estop["watchdog"]["reason"], "e-stop-command", "{estop}");
    let screen = tmux.until_screen("the e-stop", WAIT, |s| {
        s.contains("E-STOP SENT") && shows_watchdog(s, "e-stop")
    });
    eprintln!("the console after space:\n{screen}");

    // `r`: the reset, where the platform stands (parked at the middle, or stopped
    // away from it when the e-stop came while parking); nothing moves (docs/safety.md).
    tmux.keys("r");
    let reset = until_state(&rig, &["parked", "stopped"], false);
    assert_eq!(reset["watchdog"]["reason"], "reset", "{reset}");
    let screen = tmux.until_screen("the reset", WAIT, |s| {
        s.contains("RESET SENT") && (shows_watchdog(s, "parked") || shows_watchdog(s, "stopped"))
    });
    eprintln!("the console after r:\n{screen}");

    // `q`: the console ends with status 0 and the terminal back in its normal mode.
    tmux.keys("q");
    let deadline = Instant::now() + WAIT;
    while !rc_path.exists() {
        assert!(
            Instant::now() < deadline,
            "the console did not end on q; its screen:\n{}",
            tmux.screen()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    // The wrapper writes the status, then stty's output: wait for the latter.
    while std::fs::read_to_string(&stty_path).map_or(true, |t| !t.contains("speed")) {
        assert!(
            Instant::now() < deadline,
            "stty -a did not run after the console"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let rc = std::fs::read_to_string(&rc_path).unwrap_or_default();
    let stderr = std::fs::read_to_string(&stderr_path).unwrap_or_default();
    assert_eq!(
        rc.trim(),
        "0",
        "the console's exit status; its stderr: {stderr}"
    );
    let stty = std::fs::read_to_string(&stty_path).unwrap_or_default();
    let flags: Vec<&str> = stty.split_whitespace().collect();
    for flag in ["icanon", "echo", "isig", "opost"] {
        assert!(
            flags.contains(&flag),
            "raw mode was not left: no `{flag}` in stty -a:\n{stty}"
        );
    }
    let alternate = tmux.run(&["display-message", "-p", "-t", "console", "#{alternate_on}"]);
    assert_eq!(
        String::from_utf8_lossy(&alternate.stdout).trim(),
        "0",
        "the alternate screen was not left"
    );
    let after = tmux.screen();
    assert!(
        !after.contains("EFDS operator"),
        "the console's screen is still shown after it ended:\n{after}"
    );
    std::fs::write(&done_path, "").unwrap_or_default();
    let deadline = Instant::now() + WAIT;
    while tmux.session_alive() {
        assert!(Instant::now() < deadline, "the tmux session did not close");
        std::thread::sleep(Duration::from_millis(50));
    }

    // The drive ends clean at the PLC: nothing unsafe was sent.
    let supervisor = tmux.supervisor.take().expect("the supervisor");
    signal(supervisor.id(), "INT");
    let output = supervisor.wait_with_output().expect("supervisor ends");
    let report = read_json(&report_path);
    assert_eq!(
        report["plc"]["violations"].as_u64(),
        Some(0),
        "{}\n{}",
        report["plc"],
        String::from_utf8_lossy(&output.stderr)
    );
    eprintln!(
        "operator_tui: {:.1} s wall, plc-sim {} datagrams, 0 violations",
        started.elapsed().as_secs_f64(),
        report["plc"]["datagrams_received"]
    );
}
