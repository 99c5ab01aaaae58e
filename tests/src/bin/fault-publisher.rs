//! `fault-publisher`: a buggy upstream for fault-injection tests. It opens one of the
//! model outputs (vehicle motion, platform pose, actuator command) as an extra publisher
//! (those services admit two) and sends corrupted copies of the real stream's latest
//! sample: NaN, ±infinity, a huge step, values out of range, stale origin times, ticks
//! going backwards. With the real publisher stopped (SIGSTOP by the test) it replaces it,
//! one sample per millisecond. Prints one JSON line with what it sent.

use std::process::ExitCode;
use std::time::Duration;

use anyhow::{bail, Context};
use clap::{Parser, ValueEnum};
use efds_runtime::clock::monotonic_ns;
use efds_runtime::ports::{create_node, quiet_iceoryx2_logging, SampleService};
use serde_json::json;
use shared_types::{ActuatorCommand, Carried, PlatformPose, SampleHeader, VehicleMotion};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Target {
    VehicleMotion,
    PlatformPose,
    ActuatorCommand,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Fault {
    Nan,
    Inf,
    NegInf,
    HugeStep,
    OutOfRange,
    Stale,
    Backwards,
    /// Actuator commands only: strokes 2 and 3 move apart at 0.9 m/s each (within the
    /// speed limit, velocities to match) while the pose and rates stay those of the last
    /// real command: the foreign publisher of the safety review, ~85 °/s of roll.
    TiltApart,
    /// Actuator commands only: strokes 2 and 3 drift apart (0.1 m/s each, ~9.6 °/s of roll, a third of the rate limit) and the
    /// command reports exactly the pose and rates its strokes make (forward kinematics):
    /// a consistent-looking command that creeps past the 7° tilt limit.
    DriftTilt,
    /// Actuator commands only: a +100 mm step on one actuator whose origin time lies
    /// 50 ms in the future (a foreign or broken clock that would make it look fresh).
    FutureStep,
    /// Actuator commands only: all three strokes heave up, accelerating at 10 m/s² to
    /// 0.9 m/s and cruising toward 330 mm (inside the range, 15 mm short of the stroke
    /// margin's edge), pose and rates from forward kinematics; then the stream stops (the
    /// command goes stale at speed, close to the margin).
    Cruise,
}

/// Send corrupted samples on a model output service.
#[derive(Debug, Parser)]
#[command(name = "fault-publisher")]
struct Args {
    /// The pipeline's config file (its service prefix).
    #[arg(long, value_name = "FILE")]
    config: Option<std::path::PathBuf>,
    /// The service to publish on.
    #[arg(long, value_enum)]
    service: Target,
    /// What to corrupt.
    #[arg(long, value_enum)]
    fault: Fault,
    /// How many samples, one per millisecond.
    #[arg(long, default_value_t = 1)]
    count: u32,
    /// Replace the real publisher: SIGSTOP this process (the real upstream) right
    /// before the first sample and SIGCONT it after the last.
    #[arg(long, value_name = "PID")]
    stop_pid: Option<i32>,
}

fn send_signal(pid: i32, signal: i32) -> anyhow::Result<()> {
    // SAFETY: kill has no memory effects; the pid is the test's child process.
    if unsafe { libc::kill(pid, signal) } != 0 {
        bail!(
            "cannot signal pid {pid}: {}",
            std::io::Error::last_os_error()
        );
    }
    Ok(())
}

/// Distance and speed `k + 1` ms into a start from rest at CRUISE_ACCELERATION_M_S2 up to
/// `speed_m_s`, then steady.
fn ramp(k: u32, speed_m_s: f64) -> (f64, f64) {
    let t_s = f64::from(k + 1) * 1e-3;
    let a = CRUISE_ACCELERATION_M_S2;
    let ramp_s = speed_m_s / a;
    if t_s < ramp_s {
        (0.5 * a * t_s * t_s, a * t_s)
    } else {
        (
            0.5 * speed_m_s * ramp_s + speed_m_s * (t_s - ramp_s),
            speed_m_s,
        )
    }
}

/// Make a command consistent: the pose its strokes make (forward kinematics) and the
/// rates from the pose 1 ms ahead along its stroke velocities.
fn report_own_pose(fk: &mut efds_ik::Ik, c: &mut ActuatorCommand) {
    let n = c.actuator_count as usize;
    let mut ahead_m = c.stroke_m;
    for (stroke_m, velocity_m_s) in ahead_m[..n].iter_mut().zip(&c.stroke_velocity_m_s[..n]) {
        *stroke_m += velocity_m_s * 1e-3;
    }
    let now = fk.forward(&c.stroke_m[..n]);
    let ahead = fk.forward(&ahead_m[..n]);
    if let (Ok(now), Ok(ahead)) = (now, ahead) {
        c.pose = now.pose;
        c.rate = shared_types::PoseRate6 {
            roll_rad_s: (ahead.pose.roll_rad - now.pose.roll_rad) * 1e3,
            pitch_rad_s: (ahead.pose.pitch_rad - now.pose.pitch_rad) * 1e3,
            heave_m_s: (ahead.pose.heave_m - now.pose.heave_m) * 1e3,
            ..shared_types::PoseRate6::default()
        };
    }
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("fault-publisher: error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

/// How far back a stale sample's origin is, ns (ten times the default freshness limit).
const STALE_BY_NS: u64 = 100_000_000;
/// Stroke speed of each of the two actuators of the tilt-apart fault, m/s.
const TILT_APART_SPEED_M_S: f64 = 0.9;
/// How many ticks a backwards sample goes back.
const BACKWARDS_TICKS: u64 = 50;
/// Stroke speed of each of the two actuators of the drifting tilt, m/s.
const DRIFT_SPEED_M_S: f64 = 0.1;
/// The cruise: acceleration, speed and the stroke it heads for.
const CRUISE_ACCELERATION_M_S2: f64 = 10.0;
const CRUISE_SPEED_M_S: f64 = 0.9;
const CRUISE_TO_M: f64 = 0.33;
/// How far in the future the future-step sample's origin is, ns.
const FUTURE_BY_NS: u64 = 50_000_000;

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    if args.count == 0 || args.count > 10_000 {
        bail!("--count {}: expected 1 to 10000 samples", args.count);
    }
    let config = efds_runtime::cli::load_config(args.config.as_deref(), None)?;
    quiet_iceoryx2_logging();
    let stroke_max_m = config.platform.stroke_max_m;
    let fk = std::cell::RefCell::new(
        efds_ik::Ik::new(&config.platform).context("no kinematics for the configured rig")?,
    );
    match args.service {
        Target::ActuatorCommand => inject::<ActuatorCommand>(&config, &args, |c, fault, k| {
            match fault {
                Fault::TiltApart => {
                    let apart_m = TILT_APART_SPEED_M_S * 1e-3 * f64::from(k + 1);
                    c.stroke_m[1] += apart_m;
                    c.stroke_m[2] -= apart_m;
                    c.stroke_velocity_m_s[1] = TILT_APART_SPEED_M_S;
                    c.stroke_velocity_m_s[2] = -TILT_APART_SPEED_M_S;
                    c.rate = shared_types::PoseRate6::default();
                }
                Fault::Nan => c.stroke_m[0] = f64::NAN,
                Fault::Inf => c.stroke_velocity_m_s[1] = f64::INFINITY,
                Fault::NegInf => c.stroke_m[2] = f64::NEG_INFINITY,
                // 100 mm toward the middle's far side: inside the range, a jump.
                Fault::HugeStep => {
                    let middle = 0.5 * stroke_max_m;
                    c.stroke_m[0] += if c.stroke_m[0] > middle { -0.1 } else { 0.1 };
                }
                Fault::OutOfRange => c.stroke_m[1] = stroke_max_m + 0.01,
                Fault::DriftTilt => {
                    // From rest: 10 m/s² up to the drift speed (4 ms), then steady, so
                    // that nothing but the tilt itself is ever beyond a limit.
                    let (apart_m, speed_m_s) = ramp(k, DRIFT_SPEED_M_S);
                    c.stroke_m[1] += apart_m;
                    c.stroke_m[2] -= apart_m;
                    c.stroke_velocity_m_s[..3].copy_from_slice(&[0.0, speed_m_s, -speed_m_s]);
                    report_own_pose(&mut fk.borrow_mut(), c);
                }
                Fault::Cruise => {
                    let (moved_m, speed_m_s) = ramp(k, CRUISE_SPEED_M_S);
                    let n = c.actuator_count as usize;
                    for (stroke_m, velocity_m_s) in c.stroke_m[..n]
                        .iter_mut()
                        .zip(&mut c.stroke_velocity_m_s[..n])
                    {
                        *stroke_m = (*stroke_m + moved_m).min(CRUISE_TO_M);
                        *velocity_m_s = speed_m_s;
                    }
                    report_own_pose(&mut fk.borrow_mut(), c);
                }
                Fault::FutureStep => {
                    let middle = 0.5 * stroke_max_m;
                    c.stroke_m[0] += if c.stroke_m[0] > middle { -0.1 } else { 0.1 };
                }
                Fault::Stale | Fault::Backwards => {}
            }
        }),
        Target::PlatformPose => inject::<PlatformPose>(&config, &args, |p, fault, _| match fault {
            Fault::Nan => p.pose.roll_rad = f64::NAN,
            Fault::Inf => p.pose.heave_m = f64::INFINITY,
            Fault::NegInf => p.rate.pitch_rad_s = f64::NEG_INFINITY,
            // A 5° roll step: reachable, within the tilt limit, a jump of the strokes.
            Fault::HugeStep => p.pose.roll_rad += 5.0_f64.to_radians().copysign(-p.pose.roll_rad),
            // 20° roll: beyond the rig's ±7° and its stroke.
            Fault::OutOfRange => p.pose.roll_rad = 20.0_f64.to_radians(),
            Fault::Stale
            | Fault::Backwards
            | Fault::TiltApart
            | Fault::DriftTilt
            | Fault::Cruise
            | Fault::FutureStep => {}
        }),
        Target::VehicleMotion => {
            inject::<VehicleMotion>(&config, &args, |m, fault, _| match fault {
                Fault::Nan => m.specific_force_head_m_s2[0] = f64::NAN,
                Fault::Inf => m.angular_velocity_rad_s[0] = f64::INFINITY,
                Fault::NegInf => m.specific_force_head_m_s2[1] = f64::NEG_INFINITY,
                Fault::HugeStep => m.specific_force_head_m_s2[0] += 50.0,
                Fault::OutOfRange => m.specific_force_head_m_s2[1] = 1.0e6,
                Fault::Stale
                | Fault::Backwards
                | Fault::TiltApart
                | Fault::DriftTilt
                | Fault::Cruise
                | Fault::FutureStep => {}
            })
        }
    }
}

fn inject<S: Carried>(
    config: &efds_config::Config,
    args: &Args,
    corrupt: impl Fn(&mut S, Fault, u32),
) -> anyhow::Result<()> {
    let node = create_node(&format!("fault-publisher-{}", std::process::id()))?;
    // A test rig admits one extra publisher on the model services only with
    // `[pipeline] fault_injection_publishers = true`.
    let prefix = efds_runtime::ports::ServiceScope::of(&config.pipeline);
    let service = SampleService::<S>::open_or_create(&node, prefix)?;
    let subscriber = service.subscriber()?;
    let mut publisher = service
        .publisher()
        .context("cannot publish as an extra upstream (a test rig needs `[pipeline] fault_injection_publishers = true`)")?;
    // The real stream's latest sample is the template (history 1 gives it at once, even
    // when the real publisher is stopped).
    let mut template = None;
    for _ in 0..2000 {
        if let Some(sample) = subscriber.receive_latest()? {
            template = Some(sample);
            break;
        }
        subscriber.wait(Duration::from_millis(1))?;
    }
    let Some(mut template) = template else {
        bail!("no sample on the service within 2 s: is the pipeline running?");
    };
    let template_tick = template.header().tick;
    let first_template = template;
    let mut last_tick = template_tick;
    if let Some(pid) = args.stop_pid {
        send_signal(pid, libc::SIGSTOP)?;
    }
    let t_first_ns = monotonic_ns();
    // Our own samples come back on the subscriber: recognised by (tick, origin).
    let mut sent = [(0u64, 0u64); 8];
    for k in 0..args.count as usize {
        while let Some(sample) = subscriber.receive()? {
            let key = (sample.header().tick, sample.header().t_origin_ns);
            // The real stream still runs: follow it with pristine samples.
            if !sent.contains(&key) && sample.header().tick >= template.header().tick {
                template = sample;
                last_tick = last_tick.max(key.0);
            }
        }
        // Tilt-apart keeps the stroke template of the first sample (the real stream is
        // replaced); the other faults corrupt the newest real sample.
        let mut sample = if matches!(
            args.fault,
            Fault::TiltApart | Fault::DriftTilt | Fault::Cruise
        ) {
            first_template
        } else {
            template
        };
        corrupt(&mut sample, args.fault, k as u32);
        let now_ns = monotonic_ns();
        let tick = last_tick + 1;
        let (tick, origin_ns) = match args.fault {
            Fault::Stale => (tick, now_ns.saturating_sub(STALE_BY_NS)),
            Fault::Backwards => (template_tick.saturating_sub(BACKWARDS_TICKS), now_ns),
            Fault::FutureStep => (tick, now_ns + FUTURE_BY_NS),
            _ => (tick, now_ns),
        };
        *sample.header_mut() = SampleHeader::for_sample::<S>(tick, origin_ns);
        sent[k % sent.len()] = (tick, origin_ns);
        publisher.publish(sample)?;
        last_tick = last_tick.max(tick);
        std::thread::sleep(Duration::from_millis(1));
    }
    let t_last_ns = monotonic_ns();
    if let Some(pid) = args.stop_pid {
        send_signal(pid, libc::SIGCONT)?;
    }
    println!(
        "{}",
        json!({
            "service": S::SERVICE.name,
            "fault": format!("{:?}", args.fault),
            "sent": args.count,
            "template_tick": template_tick,
            "t_first_ns": t_first_ns,
            "t_last_ns": t_last_ns,
        })
    );
    // Linger so that the last sample is taken while this publisher exists.
    std::thread::sleep(Duration::from_millis(100));
    Ok(())
}
