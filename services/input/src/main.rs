//! `input`: the driver. Every input period (20 ms) it runs the scripted driver, the CSV
//! playback or reads the real wheel and pedals, and publishes the driver's controls; it
//! runs the lane departure warning on the newest vehicle motion and publishes each warning.
//! With `[input.haptics] enabled` a second thread, the haptics loop, puts the vehicle
//! model's steering-wheel torque and the warning's vibration on the wheel at `rate_hz`
//! (docs/wheel.md §8) and publishes every step's force.
//!
//! `input --list-devices` lists the evdev devices; `input --show-axes [--device SPEC]`
//! prints a device's axes and then every raw event live, for calibration (docs/wheel.md).

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::Context;
use clap::Parser;
use efds_config::input::InputSourceKind;
use efds_config::{HapticsOutput, HapticsParams, PipelineParams};
use efds_input::device::{describe_devices_in, ReadOutcome, WheelDevice, INPUT_DIR};
use efds_input::ff_device::EvdevForceSink;
use efds_input::haptics::{Haptics, HapticsInput, HapticsSettings, WheelForceSink};
use efds_input::{InputCore, LaneDeparture, LaneDepartureEvent};
use efds_runtime::cli::{start_stage, StageArgs};
use efds_runtime::clock::{monotonic_ns, PeriodicTimer};
use efds_runtime::heartbeat::HeartbeatSender;
use efds_runtime::ports::{create_node, SampleService, ServiceScope};
use efds_runtime::signals::ShutdownFlag;
use efds_runtime::stats::LoopStats;
use shared_types::{
    DriverInput, LaneDepartureWarning, SampleHeader, StageId, VehicleMotion, WatchdogState,
    WatchdogStatus, WheelFeedback, WheelOutput,
};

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
    /// With --show-axes or --check-force-feedback: the device (path or part of its name)
    /// instead of `[input.wheel] device`.
    #[arg(long, value_name = "SPEC")]
    device: Option<String>,
    /// Check a real wheel's force feedback without the pipeline: upload the effect, push
    /// counter-clockwise then clockwise, at the hard limit, vibrate, release (docs/wheel.md §9).
    #[arg(long)]
    check_force_feedback: bool,
    /// With --check-force-feedback: the torque of the sign steps, N·m.
    #[arg(long, value_name = "NM", default_value_t = 0.5)]
    torque_nm: f64,
}

/// How often a lost wheel is looked for again, input periods.
const REOPEN_EVERY_PERIODS: u64 = 50;

fn list_devices() {
    println!("{}", describe_devices_in(std::path::Path::new(INPUT_DIR)));
}

/// The config of `--config` (or the defaults) and the device: `--device`, else
/// `[input.wheel] device`.
fn config_and_device(args: &Args) -> anyhow::Result<(efds_config::Config, String)> {
    let config = efds_runtime::cli::load_config(args.stage.config.as_deref(), None)?;
    let spec = args
        .device
        .clone()
        .unwrap_or_else(|| config.input.wheel.device.clone());
    Ok((config, spec))
}

fn show_axes(args: &Args) -> anyhow::Result<()> {
    let (config, spec) = config_and_device(args)?;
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

/// `input --check-force-feedback`: the sequence of docs/wheel.md §9 on the wheel, each step
/// through the haptics core (gain, limit, inversion, level) with the watchdog taken as
/// active, announced before it runs.
fn check_force_feedback(args: &Args) -> anyhow::Result<()> {
    let (config, spec) = config_and_device(args)?;
    let params = &config.input.haptics;
    if !(args.torque_nm.is_finite()
        && args.torque_nm > 0.0
        && args.torque_nm <= params.max_torque_nm)
    {
        anyhow::bail!(
            "--torque-nm = {} is not allowed: expected more than 0 and at most \
             input.haptics.max_torque_nm = {}",
            args.torque_nm,
            params.max_torque_nm
        );
    }
    let device = WheelDevice::open(&spec).context("cannot open the wheel")?;
    let path = device.path().to_path_buf();
    drop(device);
    let mut sink = EvdevForceSink::open(&path).context("cannot start force feedback")?;
    println!(
        "1. effect uploaded to {} (constant force; its own centring spring off)",
        path.display()
    );
    let settings = HapticsSettings {
        fade_s: 0.0,
        torque_filter_hz: 0.0,
        gain: 1.0,
        ..HapticsSettings::from_params(params)
    };
    let mut haptics = Haptics::new(settings);
    let steps: [(&str, f64, bool, f64); 5] = [
        (
            "2. +torque: the wheel must turn COUNTER-CLOCKWISE (left); clockwise: set input.haptics.invert = true",
            args.torque_nm,
            false,
            1.5,
        ),
        ("   -torque: now clockwise (right)", -args.torque_nm, false, 1.5),
        (
            "3. the hard limit input.haptics.max_torque_nm, counter-clockwise",
            params.max_torque_nm,
            false,
            1.5,
        ),
        ("4. the lane departure warning's vibration", 0.0, true, 1.0),
        ("5. released: no force", 0.0, false, 0.5),
    ];
    let period = std::time::Duration::from_secs_f64(1.0 / params.rate_hz);
    for (what, torque_nm, warning, duration_s) in steps {
        println!("{what}");
        let n = (duration_s * params.rate_hz).round() as u64;
        let mut last = None;
        for _ in 0..n {
            let input = HapticsInput {
                torque: Some((torque_nm, 0.0)),
                warning_active: warning,
                watchdog: Some((WatchdogState::Active, 0.0)),
            };
            let force = haptics.step(period.as_secs_f64(), &input);
            sink.apply(&force)
                .with_context(|| format!("the wheel {} refused the force", path.display()))?;
            last = Some(force);
            std::thread::sleep(period);
        }
        if let Some(force) = last {
            println!("   sent {:+.2} N·m, level {}", force.torque_nm, force.level);
        }
    }
    drop(sink);
    println!("done: the effect is erased");
    Ok(())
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
    if args.check_force_feedback {
        return check_force_feedback(&args);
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
    let warning_active = Arc::new(AtomicBool::new(false));
    let mut haptics = if config.input.haptics.enabled {
        // Opened here, before the loops, so that a wheel without force feedback is an error
        // at start, never half-way.
        let wheel_path = wheel_device.as_ref().map(|d| d.path().to_path_buf());
        let sink = match (config.input.haptics.output, &wheel_path) {
            (HapticsOutput::Wheel, Some(path)) => Some(
                EvdevForceSink::open(path)
                    .context("cannot start force feedback (input.haptics)")?,
            ),
            _ => None,
        };
        let params = config.input.haptics.clone();
        let pipeline = config.pipeline.clone();
        let shutdown = context.shutdown.clone();
        let warning = Arc::clone(&warning_active);
        Some(
            std::thread::Builder::new()
                .name("haptics".into())
                .spawn(move || {
                    run_haptics(&params, &pipeline, sink, wheel_path, &shutdown, &warning)
                })
                .context("cannot start the haptics thread")?,
        )
    } else {
        None
    };
    let mut lane_departure = LaneDeparture::new(
        &config.input.lane_departure,
        core.lane_road(config.input.lane_departure.lane_width_m),
        config.vehicle.cg_to_front_axle_m,
        config.vehicle.two_track.front_track_m,
    );
    let mut warnings_out =
        SampleService::<LaneDepartureWarning>::open_or_create(&context.node, prefix)?
            .publisher()?;
    let mut last_motion_tick = 0_u64;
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
        // The lane departure warning on each new vehicle motion (none new: no warning).
        let mut active = false;
        if let Some(motion) = latest_motion.filter(|m| m.header.tick != last_motion_tick) {
            last_motion_tick = motion.header.tick;
            let step = lane_departure.step(&motion, sample.buttons);
            active = step.active;
            if let Some(event) = step.event {
                let warning = warning_sample(
                    &motion,
                    &event,
                    lane_departure.warnings(),
                    config.input.lane_departure.vibration_duration_s,
                    monotonic_ns(),
                );
                warnings_out.publish(warning)?;
            }
        }
        warning_active.store(active, Ordering::Relaxed);
        if haptics.as_ref().is_some_and(|thread| thread.is_finished()) {
            // The haptics loop ended before the run (its sink, dropped, released the wheel):
            // said once; the driver input goes on.
            if let Some(Err(err)) = haptics.take().map(join_haptics) {
                eprintln!("input: force feedback stopped: {err:#}; the driver input goes on");
            }
        }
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
    if let Some(thread) = haptics {
        join_haptics(thread)?;
    }
    Ok(())
}

/// The haptics loop's end: its own error, or that it panicked.
fn join_haptics(thread: std::thread::JoinHandle<anyhow::Result<()>>) -> anyhow::Result<()> {
    match thread.join() {
        Ok(result) => result.context("the haptics loop failed"),
        Err(_) => anyhow::bail!("the haptics thread panicked"),
    }
}

/// The recording's event of one lane departure warning.
fn warning_sample(
    motion: &VehicleMotion,
    event: &LaneDepartureEvent,
    count: u64,
    duration_s: f64,
    received_ns: u64,
) -> LaneDepartureWarning {
    LaneDepartureWarning {
        header: SampleHeader::relayed::<LaneDepartureWarning>(&motion.header, received_ns),
        t_vehicle_s: event.t_s,
        lateral_position_m: event.lateral_position_m,
        time_to_line_crossing_s: event.time_to_line_crossing_s,
        speed_m_s: event.speed_m_s,
        duration_s,
        count,
        wheel: event.wheel as u32,
        side: i32::from(event.side),
    }
}

/// How often a lost force-feedback wheel is looked for again, ns.
const FF_REOPEN_EVERY_NS: u64 = 1_000_000_000;

/// The haptics loop: every `1/rate_hz` the newest vehicle motion and watchdog status into
/// the haptics core, its force to the wheel (if any) and onto `wheel_feedback`. It runs on
/// the input process's CPU and priority. A wheel that refuses an update is reported once
/// and left alone; it is looked for again every second.
fn run_haptics(
    params: &HapticsParams,
    pipeline: &PipelineParams,
    mut sink: Option<EvdevForceSink>,
    wheel_path: Option<PathBuf>,
    shutdown: &ShutdownFlag,
    warning_active: &AtomicBool,
) -> anyhow::Result<()> {
    // iceoryx2 ports stay on the thread that made them: a node of its own.
    let node = create_node(&format!("input-haptics-{}", std::process::id()))?;
    let prefix = ServiceScope::of(pipeline);
    let motion =
        SampleService::<VehicleMotion>::open_or_create(&node, prefix)?.passive_subscriber()?;
    let status =
        SampleService::<WatchdogStatus>::open_or_create(&node, prefix)?.passive_subscriber()?;
    let mut out = SampleService::<WheelFeedback>::open_or_create(&node, prefix)?.publisher()?;
    let mut haptics = Haptics::new(HapticsSettings::from_params(params));
    let period_ns = (1e9 / params.rate_hz).round() as u64;
    let period_s = period_ns as f64 * 1e-9;
    let wants_wheel = params.output == HapticsOutput::Wheel && wheel_path.is_some();
    let mut latest_motion: Option<VehicleMotion> = None;
    let mut latest_status: Option<WatchdogStatus> = None;
    let mut device_errors: u64 = 0;
    let mut last_reopen_ns = 0_u64;
    let mut timer = PeriodicTimer::new(period_ns, monotonic_ns());
    let stop = || shutdown.requested();
    while !stop() {
        let tick = timer.wait(&stop);
        if let Some(sample) = motion.receive_latest()? {
            latest_motion = Some(sample);
        }
        if let Some(sample) = status.receive_latest()? {
            latest_status = Some(sample);
        }
        let age_s = |publish_ns: u64| tick.woke_ns.saturating_sub(publish_ns) as f64 * 1e-9;
        let input = HapticsInput {
            torque: latest_motion
                .map(|m| (m.steering_wheel_torque_nm, age_s(m.header.t_publish_ns))),
            warning_active: warning_active.load(Ordering::Relaxed),
            watchdog: latest_status.and_then(|s| {
                WatchdogState::from_code(s.state).map(|state| (state, age_s(s.header.t_publish_ns)))
            }),
        };
        let force = haptics.step(period_s, &input);
        if let (None, true, Some(path)) = (&sink, wants_wheel, &wheel_path) {
            if tick.woke_ns.saturating_sub(last_reopen_ns) >= FF_REOPEN_EVERY_NS {
                last_reopen_ns = tick.woke_ns;
                if let Ok(back) = EvdevForceSink::open(path) {
                    eprintln!("input: force feedback to {} again", path.display());
                    sink = Some(back);
                }
            }
        }
        if let Some(wheel) = sink.as_mut() {
            if let Err(err) = wheel.apply(&force) {
                device_errors += 1;
                eprintln!(
                    "input: the wheel {} refused the force ({err}): no force feedback until \
                     it is back",
                    wheel.path().display()
                );
                sink = None;
                last_reopen_ns = tick.woke_ns;
            }
        }
        let output = match (&sink, wants_wheel) {
            (Some(_), _) => WheelOutput::Wheel,
            (None, true) => WheelOutput::WheelLost,
            (None, false) => WheelOutput::Record,
        };
        let mut header = latest_motion.map_or_else(
            || SampleHeader::for_sample::<WheelFeedback>(0, tick.deadline_ns),
            |m| SampleHeader::relayed::<WheelFeedback>(&m.header, tick.woke_ns),
        );
        header.t_input_receive_ns = tick.woke_ns;
        out.publish(WheelFeedback {
            header,
            model_torque_nm: force.model_torque_nm,
            filtered_torque_nm: force.filtered_torque_nm,
            vibration_nm: force.vibration_nm,
            torque_nm: force.torque_nm,
            fade: force.fade,
            lateness_ns: tick.lateness_ns(),
            steps: tick.tick,
            device_errors,
            level: i32::from(force.level),
            warning_active: u32::from(input.warning_active),
            output: output.code(),
            watchdog_state: latest_status.map_or(u32::MAX, |s| s.state),
        })?;
    }
    // Dropping the sink sets the level to 0 and erases the effect.
    drop(sink);
    Ok(())
}

fn main() -> ExitCode {
    efds_runtime::cli::exit_code("input", run())
}
