//! `efds-operator`: the operator's commands to a running pipeline, and a watch of what
//! the watchdog and the PLC do.
//!
//! - `start | park | reset | estop`: publish one [`OperatorCommand`] to the watchdog
//!   (the same service the supervisor uses); with `--wait STATE`, wait until the
//!   watchdog reports that state and print its status.
//! - `status`: print the watchdog's and plc-udp's latest status as JSON.
//! - `watch`: for fault-injection tests: from now on, record the first time the watchdog
//!   leaves soft start/active (its state, reason and fault kind, and how far from the
//!   middle and how fast the approved path was just before), then the time the PLC
//!   reports parked with every actuator at the middle; print that as one JSON line.
//! - `tui`: the operator console ([`tui`]): state, faults, loop times, latency, strokes
//!   and tilt against their limits, live; keys for start, park, reset and e-stop.

mod tui;

use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use clap::{Parser, Subcommand};
use efds_config::Config;
use efds_runtime::clock::monotonic_ns;
use efds_runtime::ports::{
    create_node, quiet_iceoryx2_logging, Ipc, Node, PassiveSubscriber, SampleService,
};
use serde_json::{json, Value};
use shared_types::{
    ApprovedSetpoint, LimitKind, OperatorCommand, OperatorCommandKind, PlcLinkState, PlcState,
    PlcStatus, SampleHeader, StartRefusal, TransitionReason, WatchdogState, WatchdogStatus,
};

/// Operator commands and a safety watch for a running EFDS pipeline.
#[derive(Debug, Parser)]
#[command(name = "efds-operator", version)]
struct Args {
    /// The pipeline's config file (its service prefix and rig); default: built-in defaults.
    #[arg(long, value_name = "FILE")]
    config: Option<std::path::PathBuf>,
    /// Override `[pipeline] service_prefix`.
    #[arg(long, value_name = "PREFIX")]
    prefix: Option<String>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Soft start from parked to the live command.
    Start(Send),
    /// Smooth return to the middle.
    Park(Send),
    /// Clear a latched fault or an e-stop (then parked, or parking first).
    Reset(Send),
    /// Drives off at once.
    Estop(Send),
    /// Print the latest watchdog and PLC-link status as JSON.
    Status {
        /// How long to wait for a status, s.
        #[arg(long, default_value_t = 2.0)]
        timeout: f64,
    },
    /// Watch for the watchdog leaving motion and the PLC parking at the middle.
    Watch {
        /// Give up after this long, s (exit status 1).
        #[arg(long, default_value_t = 20.0)]
        timeout: f64,
        /// Distance from the middle within which an actuator counts as parked, m.
        #[arg(long, default_value_t = 1e-4)]
        tolerance_m: f64,
    },
    /// The operator console: the pipeline's state live, keys s start, p park, r reset,
    /// space/Esc e-stop, q quit. Waits for the pipeline (and for it to come back).
    Tui,
}

#[derive(Debug, clap::Args)]
struct Send {
    /// After sending, wait until the watchdog reports this state (parked, soft-start,
    /// active, parking, fault, e-stop) and print its status.
    #[arg(long, value_name = "STATE")]
    wait: Option<String>,
    /// How long `--wait` waits, s (exit status 1 when it passes).
    #[arg(long, default_value_t = 10.0)]
    timeout: f64,
}

fn main() -> ExitCode {
    efds_runtime::cli::exit_code("efds-operator", run())
}

/// How long a command waits for the pipeline's services (the supervisor creates them;
/// this tool never does, so that it can be started before the supervisor).
const PIPELINE_WAIT: Duration = Duration::from_secs(10);

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    let config = efds_runtime::cli::load_config(args.config.as_deref(), args.prefix.as_deref())?;
    quiet_iceoryx2_logging();
    let node = create_node(&format!("efds-operator-{}", std::process::id()))?;
    let prefix = config.pipeline.service_prefix.as_str();
    let (kind, send) = match &args.command {
        Command::Start(send) => (OperatorCommandKind::Start, send),
        Command::Park(send) => (OperatorCommandKind::Park, send),
        Command::Reset(send) => (OperatorCommandKind::Reset, send),
        Command::Estop(send) => (OperatorCommandKind::EStop, send),
        Command::Status { timeout } => return status(&node, prefix, *timeout),
        Command::Watch {
            timeout,
            tolerance_m,
        } => return watch(&node, &config, *timeout, *tolerance_m),
        Command::Tui => return tui::run(&node, &config),
    };
    let wanted = match &send.wait {
        Some(text) => Some(parse_state(text)?),
        None => None,
    };
    check_timeout(send.timeout)?;
    let watchdog = SampleService::<WatchdogStatus>::open_waiting(&node, prefix, PIPELINE_WAIT)?
        .passive_subscriber()?;
    // An e-stop goes on its own channel (no flood of other commands can push it out).
    let channel = if kind == OperatorCommandKind::EStop {
        shared_types::OPERATOR_ESTOP
    } else {
        shared_types::OPERATOR_COMMAND
    };
    let mut operator =
        SampleService::<OperatorCommand>::open_waiting_as(&node, prefix, channel, PIPELINE_WAIT)?
            .publisher()?;
    operator.publish(OperatorCommand {
        header: SampleHeader::for_sample::<OperatorCommand>(0, monotonic_ns()),
        command: kind.code(),
        reserved: 0,
    })?;
    let Some(wanted) = wanted else {
        // Stay a moment so that the watchdog surely takes the sample while this
        // publisher still exists.
        std::thread::sleep(Duration::from_millis(200));
        return Ok(());
    };
    let deadline = Instant::now() + Duration::from_secs_f64(send.timeout);
    let mut last = None;
    loop {
        // A passive subscriber (no listener): polled, so the 1 ms stages never wake it.
        std::thread::sleep(Duration::from_millis(5));
        if let Some(status) = watchdog.receive_latest()? {
            last = Some(status);
        }
        if last.is_some_and(|s| WatchdogState::from_code(s.state) == Some(wanted)) {
            println!("{}", watchdog_json(last.as_ref()));
            return Ok(());
        }
        if Instant::now() >= deadline {
            println!("{}", watchdog_json(last.as_ref()));
            bail!(
                "the watchdog did not reach {} within {} s",
                wanted.as_str(),
                send.timeout
            );
        }
    }
}

fn check_timeout(timeout_s: f64) -> anyhow::Result<()> {
    if !(timeout_s.is_finite() && timeout_s > 0.0 && timeout_s <= 3600.0) {
        bail!("--timeout {timeout_s}: expected a number of seconds in (0, 3600]");
    }
    Ok(())
}

fn parse_state(text: &str) -> anyhow::Result<WatchdogState> {
    (0..8)
        .filter_map(WatchdogState::from_code)
        .find(|s| s.as_str() == text)
        .with_context(|| {
            format!(
                "--wait {text:?}: expected parked, soft-start, active, parking, fault, e-stop or stopped"
            )
        })
}

fn watchdog_json(status: Option<&WatchdogStatus>) -> Value {
    let Some(w) = status else {
        return Value::Null;
    };
    let hits: serde_json::Map<String, Value> = LimitKind::ALL
        .iter()
        .map(|k| {
            (
                k.as_str().to_string(),
                json!(w.limit_hits[k.code() as usize]),
            )
        })
        .collect();
    json!({
        "state": WatchdogState::from_code(w.state).map_or("?", WatchdogState::as_str),
        "previous_state": WatchdogState::from_code(w.previous_state).map_or("?", WatchdogState::as_str),
        "reason": TransitionReason::from_code(w.reason).map_or("?", TransitionReason::as_str),
        "fault_limit": LimitKind::from_code(w.fault_limit).map(LimitKind::as_str),
        "t_last_transition_ns": w.t_last_transition_ns,
        "transitions": w.transitions,
        "commands_received": w.commands_received,
        "start_refusal": StartRefusal::from_code(w.start_refusal).map_or("?", StartRefusal::as_str),
        "operator_commands_dropped": w.operator_commands_dropped,
        "park_path_time_s": w.park_path_time_ns as f64 * 1e-9,
        "limit_hits": hits,
    })
}

fn plc_json(status: Option<&PlcStatus>) -> Value {
    let Some(p) = status else {
        return Value::Null;
    };
    json!({
        "plc_state": PlcState::from_code(p.plc_state).map_or("?", PlcState::as_str),
        "link_state": PlcLinkState::from_code(p.link_state).map_or("?", PlcLinkState::as_str),
        "actual_stroke_m": &p.actual_stroke_m[..],
        "datagrams_sent": p.datagrams_sent,
        "setpoints_rejected": p.setpoints_rejected,
        "rejected_by_kind": &p.rejected_by_kind[..],
        "setpoints_superseded": p.setpoints_superseded,
        "status_received": p.status_received,
        "status_sequence": p.status_sequence,
        "status_out_of_order": p.status_out_of_order,
        "status_restarts": p.status_restarts,
        "status_foreign": p.status_foreign,
        "last_sent_sequence": p.last_sent_sequence,
        "last_accepted_sequence": p.last_accepted_sequence,
        "t_last_status_ns": p.t_last_status_ns,
    })
}

fn status(node: &Node<Ipc>, prefix: &str, timeout_s: f64) -> anyhow::Result<()> {
    check_timeout(timeout_s)?;
    let watchdog = SampleService::<WatchdogStatus>::open_waiting(node, prefix, PIPELINE_WAIT)?
        .passive_subscriber()?;
    let plc = SampleService::<PlcStatus>::open_waiting(node, prefix, PIPELINE_WAIT)?
        .passive_subscriber()?;
    let deadline = Instant::now() + Duration::from_secs_f64(timeout_s);
    let (mut w, mut p) = (None, None);
    while Instant::now() < deadline && (w.is_none() || p.is_none()) {
        // A passive subscriber (no listener): polled, so the 1 ms stages never wake it.
        std::thread::sleep(Duration::from_millis(5));
        w = watchdog.receive_latest()?.or(w);
        p = plc.receive_latest()?.or(p);
    }
    println!(
        "{}",
        json!({ "watchdog": watchdog_json(w.as_ref()), "plc_link": plc_json(p.as_ref()) })
    );
    if w.is_none() {
        bail!("no watchdog status within {timeout_s} s: is the pipeline running with this prefix?");
    }
    Ok(())
}

fn live(state: Option<WatchdogState>) -> bool {
    matches!(
        state,
        Some(WatchdogState::SoftStart | WatchdogState::Active)
    )
}

fn watch(
    node: &Node<Ipc>,
    config: &Config,
    timeout_s: f64,
    tolerance_m: f64,
) -> anyhow::Result<()> {
    check_timeout(timeout_s)?;
    if !(tolerance_m.is_finite() && tolerance_m > 0.0 && tolerance_m < 0.1) {
        bail!("--tolerance-m {tolerance_m}: expected a distance in (0, 0.1) m");
    }
    let prefix = config.pipeline.service_prefix.as_str();
    let middle_m = config.platform.stroke_middle_m();
    let n = config.platform.actuator_count();
    let watchdog: PassiveSubscriber<WatchdogStatus> =
        SampleService::<WatchdogStatus>::open_waiting(node, prefix, PIPELINE_WAIT)?
            .passive_subscriber()?;
    let approved = SampleService::<ApprovedSetpoint>::open_waiting(node, prefix, PIPELINE_WAIT)?
        .passive_subscriber()?;
    let plc = SampleService::<PlcStatus>::open_waiting(node, prefix, PIPELINE_WAIT)?
        .passive_subscriber()?;
    let started_ns = monotonic_ns();
    let deadline = Instant::now() + Duration::from_secs_f64(timeout_s);
    // The approved path's farthest distance from the middle and its fastest speed, of
    // the last setpoint seen while the watchdog was still live.
    let mut path_at_fault = (0.0_f64, 0.0_f64);
    let mut fault: Option<WatchdogStatus> = None;
    let mut last_status: Option<WatchdogStatus> = None;
    let mut parked: Option<PlcStatus> = None;
    let mut was_live = false;
    while Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(1));
        while let Some(setpoint) = approved.receive()? {
            let k = (setpoint.actuator_count as usize).min(n);
            let path_now = (0..k).fold((0.0, 0.0), |(d, v), i| {
                (
                    f64::max(d, (setpoint.stroke_m[i] - middle_m).abs()),
                    f64::max(v, setpoint.stroke_velocity_m_s[i].abs()),
                )
            });
            let state = WatchdogState::from_code(setpoint.watchdog_state);
            if fault.is_none() && live(state) {
                path_at_fault = path_now;
            }
        }
        while let Some(status) = watchdog.receive()? {
            let state = WatchdogState::from_code(status.state);
            was_live |= live(state);
            if fault.is_none() && was_live && !live(state) {
                fault = Some(status);
            }
            last_status = Some(status);
        }
        if let (Some(fault_status), Some(status)) = (&fault, plc.receive_latest()?) {
            let at_middle = status.actual_stroke_m[..n]
                .iter()
                .all(|s| (s - middle_m).abs() <= tolerance_m);
            let ok = PlcLinkState::from_code(status.link_state) == Some(PlcLinkState::Ok);
            if ok
                && at_middle
                && PlcState::from_code(status.plc_state) == Some(PlcState::Parked)
                && status.t_last_status_ns > fault_status.t_last_transition_ns
            {
                parked = Some(status);
                break;
            }
        }
    }
    let t_fault_ns = fault.map(|f| f.t_last_transition_ns);
    let t_parked_ns = parked.map(|p| p.t_last_status_ns);
    let time_to_park_s = match (t_fault_ns, t_parked_ns) {
        (Some(f), Some(p)) => Some(p.saturating_sub(f) as f64 * 1e-9),
        _ => None,
    };
    println!(
        "{}",
        json!({
            "t_watch_start_ns": started_ns,
            "t_fault_ns": t_fault_ns,
            "t_parked_ns": t_parked_ns,
            "time_to_park_s": time_to_park_s,
            // The watchdog's own path time to park, as it publishes it.
            "path_time_to_park_s": last_status.map(|s| s.park_path_time_ns as f64 * 1e-9),
            "distance_at_fault_m": path_at_fault.0,
            "speed_at_fault_m_s": path_at_fault.1,
            "fault": watchdog_json(fault.as_ref()),
            "watchdog_now": watchdog_json(last_status.as_ref()),
            "plc_parked": plc_json(parked.as_ref()),
        })
    );
    if parked.is_none() {
        bail!("within {timeout_s} s the watchdog did not leave motion and the PLC did not park at the middle");
    }
    Ok(())
}
