//! `input`: the driver. Every input period (20 ms) it runs the scripted driver, the CSV
//! playback or reads the real wheel and pedals, and publishes the driver's controls.
//!
//! `input --list-devices` lists the evdev devices; `input --show-axes [--device SPEC]`
//! prints a device's axes and then every raw event live, for calibration (docs/wheel.md).

use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use efds_config::input::InputSourceKind;
use efds_input::device::{describe_devices_in, ReadOutcome, WheelDevice, INPUT_DIR};
use efds_input::InputCore;
use efds_runtime::cli::{start_stage, StageArgs};
use efds_runtime::clock::{monotonic_ns, PeriodicTimer};
use efds_runtime::heartbeat::HeartbeatSender;
use efds_runtime::ports::SampleService;
use efds_runtime::stats::LoopStats;
use shared_types::{DriverInput, StageId, VehicleMotion};

/// The EFDS driver-input stage (started by the supervisor).
#[derive(Debug, Parser)]
#[command(name = "input", version)]
struct Args {
    #[command(flatten)]
    stage: StageArgs,
    /// List the input devices (/dev/input/event*) with their names and exit.
    #[arg(long)]
    list_devices: bool,
    /// Print the axes of the wheel device, then every raw axis and key event live (for
    /// calibration), until interrupted.
    #[arg(long)]
    show_axes: bool,
    /// With --show-axes: the device (path or part of its name) instead of
    /// `[input.wheel] device`.
    #[arg(long, value_name = "SPEC")]
    device: Option<String>,
}

/// How often a lost wheel is looked for again, input periods.
const REOPEN_EVERY_PERIODS: u64 = 50;

fn list_devices() {
    println!("{}", describe_devices_in(std::path::Path::new(INPUT_DIR)));
}

fn show_axes(args: &Args) -> anyhow::Result<()> {
    let config = efds_runtime::cli::load_config(args.stage.config.as_deref(), None)?;
    let spec = args
        .device
        .clone()
        .unwrap_or_else(|| config.input.wheel.device.clone());
    let mut device = WheelDevice::open(&spec)?;
    println!("{}: {:?}", device.path().display(), device.name());
    for axis in device.axes() {
        println!(
            "  {:<12} code {:>3}  value {:>7}  declared range {} … {}",
            efds_config::input::abs_axis_name(axis.code).unwrap_or("(other)"),
            axis.code,
            axis.value,
            axis.minimum,
            axis.maximum
        );
    }
    println!("move every axis to both ends and press the buttons (Ctrl-C to stop):");
    let mut wheel = efds_input::WheelInput::new(&config.input.wheel)?;
    loop {
        let outcome = device.read(&mut wheel, |kind, code, value| {
            if kind == evdev::EventType::ABSOLUTE {
                let name = efds_config::input::abs_axis_name(code).unwrap_or("(other)");
                println!("axis {name} (code {code}) = {value}");
            } else if kind == evdev::EventType::KEY && value != 2 {
                println!("key code {code} = {value}");
            }
        });
        if outcome == ReadOutcome::Lost {
            anyhow::bail!("the device {} is gone", device.path().display());
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    if args.list_devices {
        list_devices();
        return Ok(());
    }
    if args.show_axes {
        return show_axes(&args);
    }
    let context = start_stage(StageId::Input, &args.stage)?;
    let config = &context.config;
    let csv_text = match config.input.source {
        InputSourceKind::Csv => Some(
            std::fs::read_to_string(&config.input.csv_path).with_context(|| {
                format!("cannot read input.csv_path = {:?}", config.input.csv_path)
            })?,
        ),
        _ => None,
    };
    let mut core = InputCore::new(
        &config.input,
        config.vehicle.steering_ratio,
        csv_text.as_deref(),
    )
    .context("cannot set up the driver input")?;
    let wheel_spec = config.input.wheel.device.clone();
    let mut wheel_device = match config.input.source {
        InputSourceKind::Wheel => {
            let device = WheelDevice::open(&wheel_spec).context("cannot open the wheel")?;
            if let Some(wheel) = core.wheel_mut() {
                device.load_state(wheel);
            }
            eprintln!(
                "input: reading the wheel {} ({:?})",
                device.path().display(),
                device.name()
            );
            Some(device)
        }
        _ => None,
    };
    let mut wheel_lost = false;
    let mut stale_periods: u64 = 0;
    let prefix = context.prefix();
    // Passive: the input runs on its own 20 ms clock; the vehicle's 1 ms publish must not
    // wake it.
    let motion = SampleService::<VehicleMotion>::open_or_create(&context.node, prefix)?
        .passive_subscriber()?;
    let mut input_out =
        SampleService::<DriverInput>::open_or_create(&context.node, prefix)?.publisher()?;
    let mut heartbeat = HeartbeatSender::new(&context)?;
    let mut stats = LoopStats::new()?;
    let period_ns = u64::from(config.pipeline.input_period_ms) * 1_000_000;
    let period_s = period_ns as f64 * 1e-9;
    let mut latest_motion: Option<VehicleMotion> = None;
    let mut timer = PeriodicTimer::new(period_ns, monotonic_ns());
    heartbeat.maybe_send(monotonic_ns(), 0, &stats, true)?;
    let stop = || context.shutdown.requested();
    while !stop() {
        let tick = timer.wait(&stop);
        stats.lateness.record_ns(tick.lateness_ns());
        if let Some(sample) = motion.receive_latest()? {
            latest_motion = Some(sample);
        }
        // Scenario time counts input periods from the start of this process.
        let t_s = (tick.tick - 1) as f64 * period_s;
        if wheel_lost && tick.tick.is_multiple_of(REOPEN_EVERY_PERIODS) {
            // Rare and off the normal path: look for the wheel again.
            if let Ok(device) = WheelDevice::open(&wheel_spec) {
                if let Some(wheel) = core.wheel_mut() {
                    device.load_state(wheel);
                }
                eprintln!(
                    "input: the wheel is back at {} after {stale_periods} periods without \
                     input; publishing again (a watchdog fault stays latched until reset)",
                    device.path().display()
                );
                wheel_device = Some(device);
                wheel_lost = false;
            }
        }
        if let (Some(device), Some(wheel)) = (wheel_device.as_mut(), core.wheel_mut()) {
            if device.read(wheel, |_, _, _| {}) == ReadOutcome::Lost {
                eprintln!(
                    "input: the wheel {} is gone (unplugged?): no driver input is published \
                     until it is back; the watchdog parks the platform when the input goes stale",
                    device.path().display()
                );
                wheel_lost = true;
                wheel_device = None;
            }
        }
        let sample = core.step(t_s, latest_motion.as_ref());
        if wheel_lost {
            // No fresh sample: the input goes stale downstream, which is the point.
            stale_periods += 1;
            stats.deadline_misses = timer.deadline_misses();
            heartbeat.maybe_send(monotonic_ns(), sample.header.tick, &stats, false)?;
            continue;
        }
        let published_ns = input_out.publish(sample)?;
        stats.record_loop(published_ns.saturating_sub(tick.woke_ns));
        stats.deadline_misses = timer.deadline_misses();
        heartbeat.maybe_send(published_ns, sample.header.tick, &stats, false)?;
    }
    Ok(())
}

fn main() -> ExitCode {
    efds_runtime::cli::exit_code("input", run())
}
