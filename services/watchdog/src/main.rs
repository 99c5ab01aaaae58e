//! `watchdog`: the one door to the PLC. Woken by each actuator command; without commands
//! it runs on its own about every period, so that it can hold and park by itself.

use std::process::ExitCode;

use clap::Parser;
use core::time::Duration;
use efds_runtime::cli::{start_stage, StageArgs};
use efds_runtime::clock::monotonic_ns;
use efds_runtime::heartbeat::HeartbeatSender;
use efds_runtime::ports::SampleService;
use efds_runtime::stats::LoopStats;
use efds_watchdog::{plc_state_from_status, Watchdog};
use shared_types::{
    buttons, ActuatorCommand, ApprovedSetpoint, DriverInput, OperatorCommand, OperatorCommandKind,
    PlcState, PlcStatus, StageId, WatchdogStatus,
};

/// The EFDS safety watchdog (started by the supervisor).
#[derive(Debug, Parser)]
#[command(name = "watchdog", version)]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
}

/// Operator intents from the driver's buttons, on their rising edges.
fn button_commands(previous: u32, now: u32) -> Option<OperatorCommandKind> {
    let pressed = now & !previous;
    if pressed & buttons::ESTOP != 0 {
        Some(OperatorCommandKind::EStop)
    } else if pressed & buttons::PARK != 0 {
        Some(OperatorCommandKind::Park)
    } else if pressed & buttons::RESET != 0 {
        Some(OperatorCommandKind::Reset)
    } else if pressed & buttons::START != 0 {
        Some(OperatorCommandKind::Start)
    } else {
        None
    }
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    let context = start_stage(StageId::Watchdog, &args.stage)?;
    let prefix = context.prefix();
    let node = &context.node;
    let commands = SampleService::<ActuatorCommand>::open_or_create(node, prefix)?.subscriber()?;
    let operator = SampleService::<OperatorCommand>::open_or_create(node, prefix)?.subscriber()?;
    let driver = SampleService::<DriverInput>::open_or_create(node, prefix)?.subscriber()?;
    let plc = SampleService::<PlcStatus>::open_or_create(node, prefix)?.subscriber()?;
    let mut approved =
        SampleService::<ApprovedSetpoint>::open_or_create(node, prefix)?.publisher()?;
    let mut status = SampleService::<WatchdogStatus>::open_or_create(node, prefix)?.publisher()?;
    let mut heartbeat = HeartbeatSender::new(&context)?;

    let config = &context.config;
    let period_ns = u64::from(config.pipeline.tick_period_us) * 1000;
    let mut watchdog = Watchdog::new(&config.watchdog, &config.platform, config.tick_period_s());
    let mut stats = LoopStats::new()?;
    let mut last_step_ns = 0u64;
    let mut last_buttons = 0u32;
    let mut plc_state: Option<PlcState> = None;
    let mut last_tick = 0;
    heartbeat.maybe_send(monotonic_ns(), 0, &stats, true)?;

    while !context.shutdown.requested() {
        // Woken by the IK; the 1 ms timeout (rounded up by epoll) is the fallback clock
        // that keeps the watchdog stepping when the chain upstream is silent.
        commands.wait(Duration::from_millis(1))?;
        // At most one operator command per wake-up (they are rare; the rest stay queued
        // in the subscriber's buffer for the next wake-up), so nothing here allocates.
        let mut operator_command = None;
        if let Some(sample) = operator.receive()? {
            operator_command = OperatorCommandKind::from_code(sample.command);
        }
        operator.clear_notifications()?;
        while let Some(input) = driver.receive()? {
            watchdog.note_driver_input(input.header.t_publish_ns);
            if operator_command.is_none() {
                operator_command = button_commands(last_buttons, input.buttons);
            }
            last_buttons = input.buttons;
        }
        driver.clear_notifications()?;
        if let Some(latest) = plc.receive_latest()? {
            // Only a live link tells the PLC's state; a lost or silent link is a PLC that
            // does not follow (None only until plc-udp's first status sample).
            plc_state = Some(plc_state_from_status(&latest));
        }
        plc.clear_notifications()?;

        let mut stepped = false;
        while let Some(command) = commands.receive()? {
            let started_ns = monotonic_ns();
            let mut output = watchdog.step(
                started_ns,
                operator_command.take(),
                Some(&command),
                plc_state,
            );
            // The hop from the IK to the watchdog travels with the setpoint.
            output.setpoint.header.t_input_publish_ns = command.header.t_publish_ns;
            output.setpoint.header.t_input_receive_ns = started_ns;
            approved.publish(output.setpoint)?;
            let published_ns = status.publish(output.status)?;
            stats.record_loop(published_ns.saturating_sub(started_ns));
            if published_ns > command.header.t_origin_ns + period_ns {
                stats.deadline_misses += 1;
            }
            last_step_ns = started_ns;
            last_tick = command.header.tick;
            stepped = true;
        }
        let now_ns = monotonic_ns();
        if operator_command.is_some()
            || (!stepped && now_ns.saturating_sub(last_step_ns) >= period_ns)
        {
            let output = watchdog.step(now_ns, operator_command.take(), None, plc_state);
            approved.publish(output.setpoint)?;
            status.publish(output.status)?;
            last_step_ns = now_ns;
        }
        heartbeat.maybe_send(now_ns, last_tick, &stats, false)?;
    }
    Ok(())
}

fn main() -> ExitCode {
    efds_runtime::cli::exit_code("watchdog", run())
}
