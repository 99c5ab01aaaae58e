//! `watchdog`: the one door to the PLC. Woken by each actuator command; without commands
//! it runs on its own about every period, so that it can hold and park by itself.

use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use efds_runtime::cli::{start_stage, StageArgs};
use efds_runtime::clock::{fallback_wait, monotonic_ns};
use efds_runtime::heartbeat::HeartbeatSender;
use efds_runtime::ports::SampleService;
use efds_runtime::stats::LoopStats;
use efds_watchdog::Watchdog;
use shared_types::{
    ActuatorCommand, ApprovedSetpoint, DriverInput, OperatorCommand, OperatorCommandKind,
    PlcStatus, StageHeartbeat, StageId, WatchdogStatus, OPERATOR_ESTOP, SUPERVISOR_HEARTBEAT,
};

/// The EFDS safety watchdog (started by the supervisor).
#[derive(Debug, Parser)]
#[command(name = "watchdog", version)]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    let context = start_stage(StageId::Watchdog, &args.stage)?;
    let prefix = context.prefix();
    let node = &context.node;
    let commands = SampleService::<ActuatorCommand>::open_or_create(node, prefix)?.subscriber()?;
    // Side inputs are passive (no listener): drained each turn, they never wake anyone.
    let operator =
        SampleService::<OperatorCommand>::open_or_create(node, prefix)?.passive_subscriber()?;
    // The operator's e-stops come apart (no flood of other commands can push one out).
    let estop = SampleService::<OperatorCommand>::open_or_create_as(node, prefix, OPERATOR_ESTOP)?
        .passive_subscriber()?;
    let driver =
        SampleService::<DriverInput>::open_or_create(node, prefix)?.passive_subscriber()?;
    let plc = SampleService::<PlcStatus>::open_or_create(node, prefix)?.passive_subscriber()?;
    let mut approved =
        SampleService::<ApprovedSetpoint>::open_or_create(node, prefix)?.publisher()?;
    let mut status = SampleService::<WatchdogStatus>::open_or_create(node, prefix)?.publisher()?;
    let mut heartbeat = HeartbeatSender::new(&context)?;
    // The supervisor's own liveness (passive: it never wakes the watchdog).
    let supervisor =
        SampleService::<StageHeartbeat>::open_or_create_as(node, prefix, SUPERVISOR_HEARTBEAT)?
            .passive_subscriber()?;

    let config = &context.config;
    let period_ns = u64::from(config.pipeline.tick_period_us) * 1000;
    let mut watchdog = Watchdog::new(&config.watchdog, &config.platform, config.tick_period_s())
        .context("the watchdog cannot judge this rig's attitude")?;
    let mut stats = LoopStats::new()?;
    let mut last_step_ns = 0u64;
    let mut last_command_ns = 0u64;
    let mut unknown_operator_commands = 0u64;
    let mut last_tick = 0;
    let mut slow_steps = 0_u64;
    if context.supervised() {
        watchdog.supervise(monotonic_ns());
    }
    heartbeat.maybe_send(monotonic_ns(), 0, &stats, true)?;
    let mut supervisor_gone_reported = false;

    while !context.shutdown.requested() {
        // Woken by the IK; the fallback clock keeps the watchdog stepping when the chain
        // upstream is silent: half a period after the next command is due, then once
        // per period (efds_runtime::clock::fallback_wait).
        commands.wait(fallback_wait(
            monotonic_ns(),
            last_command_ns,
            last_step_ns,
            period_ns,
        ))?;
        // The command is taken first (the hop from the IK ends here), the side inputs
        // after it; all of them reach the core before its step, e-stops first.
        let mut next_command = commands.receive()?.map(|c| (c, monotonic_ns()));
        // Every operator command and button edge goes into the core's queue (an e-stop
        // first, never dropped); the next step applies them. E-stops first.
        while let Some(sample) = estop.receive()? {
            if OperatorCommandKind::from_code(sample.command) == Some(OperatorCommandKind::EStop) {
                watchdog.push_operator(OperatorCommandKind::EStop);
            } else {
                unknown_operator_commands += 1;
                if unknown_operator_commands.is_power_of_two() {
                    eprintln!(
                        "watchdog: refused command code {} on the e-stop channel (only 2, e-stop); {unknown_operator_commands} refused so far",
                        sample.command
                    );
                }
            }
        }
        while let Some(sample) = operator.receive()? {
            match OperatorCommandKind::from_code(sample.command) {
                Some(kind) => watchdog.push_operator(kind),
                None => {
                    unknown_operator_commands += 1;
                    if unknown_operator_commands.is_power_of_two() {
                        eprintln!(
                            "watchdog: refused operator command code {} (known: 0 start, 1 park, 2 e-stop, 3 reset); {unknown_operator_commands} refused so far",
                            sample.command
                        );
                    }
                }
            }
        }
        while let Some(input) = driver.receive()? {
            watchdog.note_driver_input(&input);
        }
        if let Some(latest) = plc.receive_latest()? {
            watchdog.note_plc_status(&latest);
        }
        if let Some(beat) = supervisor.receive_latest()? {
            watchdog.note_supervisor_beat(beat.header.t_publish_ns);
        }
        if context.orphaned.requested() && !supervisor_gone_reported {
            supervisor_gone_reported = true;
            watchdog.note_supervisor_gone();
            eprintln!("watchdog: the supervisor is gone: parking, then leaving");
        }
        let mut stepped = false;
        while let Some((command, received_ns)) = next_command {
            let started_ns = monotonic_ns();
            let mut output = watchdog.step(started_ns, None, Some(&command), None);
            let stepped_ns = monotonic_ns();
            // The hop from the IK to the watchdog travels with the setpoint.
            output.setpoint.header.t_input_publish_ns = command.header.t_publish_ns;
            output.setpoint.header.t_input_receive_ns = received_ns;
            approved.publish(output.setpoint)?;
            let published_ns = status.publish(output.status)?;
            stats.record_loop(published_ns.saturating_sub(started_ns));
            let done_ns = monotonic_ns();
            if done_ns.saturating_sub(started_ns) > SLOW_STEP_NS {
                slow_steps += 1;
                if slow_steps.is_power_of_two() {
                    let (a, st) = (approved.last_timing(), status.last_timing());
                    let ms = |ns: u64| ns as f64 * 1e-6;
                    eprintln!(
                        "watchdog: a step took {:.1} ms (tick {}): core {:.1}, approved setpoint loan/send/notify {:.1}/{:.1}/{:.1}, status loan/send/notify {:.1}/{:.1}/{:.1} ms; {slow_steps} slow steps so far",
                        ms(done_ns - started_ns),
                        command.header.tick,
                        ms(stepped_ns - started_ns),
                        ms(a.loan_ns),
                        ms(a.send_ns),
                        ms(a.notify_ns),
                        ms(st.loan_ns),
                        ms(st.send_ns),
                        ms(st.notify_ns),
                    );
                }
            }
            if published_ns > command.header.t_origin_ns + period_ns {
                stats.deadline_misses += 1;
            }
            last_step_ns = started_ns;
            last_command_ns = started_ns;
            last_tick = command.header.tick;
            stepped = true;
            next_command = commands.receive()?.map(|c| (c, monotonic_ns()));
        }
        let now_ns = monotonic_ns();
        if watchdog.operator_pending()
            || (!stepped && now_ns.saturating_sub(last_step_ns) >= period_ns)
        {
            let output = watchdog.step(now_ns, None, None, None);
            approved.publish(output.setpoint)?;
            status.publish(output.status)?;
            last_step_ns = now_ns;
        }
        heartbeat.maybe_send(now_ns, last_tick, &stats, false)?;
        if watchdog.may_leave() {
            eprintln!(
                "watchdog: parked ({}) after the supervisor's death: leaving",
                watchdog.state().as_str()
            );
            break;
        }
    }
    Ok(())
}

/// A step (core and both publishes) slower than this is reported with where its time
/// went (the 100 ms stall of the loaded soak, docs/performance.md), ns.
const SLOW_STEP_NS: u64 = 20_000_000;

fn main() -> ExitCode {
    efds_runtime::cli::exit_code("watchdog", run())
}
