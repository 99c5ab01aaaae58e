//! The offline pipeline: input → vehicle → MCA → IK → watchdog in one thread with
//! simulated time. The same cores as the processes, no shared memory, no clock: two runs
//! with the same input give the same trace, byte for byte.

use std::io::Write;

use efds_config::Config;
use efds_ik::Ik;
use efds_input::InputCore;
use efds_mca::Mca;
use efds_vehicle::VehicleModel;
use efds_watchdog::Watchdog;
use shared_types::{DriverInput, OperatorCommandKind, SampleHeader, VehicleMotion, WatchdogState};

/// Why a replay could not run.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// A core rejected its parameters.
    #[error("cannot set up the {stage}: {message}")]
    Setup {
        /// Which core.
        stage: &'static str,
        /// Its error.
        message: String,
    },
    /// Writing the trace failed.
    #[error("cannot write the trace: {0}")]
    Write(#[from] std::io::Error),
}

/// The header line of `trace.csv`.
pub const TRACE_HEADER: &str = "t_s,f_x_m_s2,f_y_m_s2,f_z_m_s2,roll_rate_rad_s,pitch_rate_rad_s,yaw_rate_rad_s,speed_m_s,platform_roll_rad,platform_pitch_rad,platform_heave_m,stroke1_m,stroke2_m,stroke3_m,steering_wheel_angle_rad,throttle_ratio,brake_ratio,x_m,y_m,vehicle_roll_rad,vehicle_pitch_rad,approved_stroke1_m,approved_stroke2_m,approved_stroke3_m,watchdog_state";

/// What a replay ran, for the caller's summary.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReplaySummary {
    /// Ticks simulated.
    pub ticks: u64,
    /// Largest |platform roll|, rad.
    pub max_platform_roll_rad: f64,
    /// Largest |platform pitch|, rad.
    pub max_platform_pitch_rad: f64,
    /// Smallest and largest stroke over all actuators, m.
    pub stroke_range_m: (f64, f64),
    /// The watchdog's final state.
    pub final_watchdog_state: Option<WatchdogState>,
    /// Commands the watchdog refused (all limit kinds).
    pub watchdog_limit_hits: u64,
}

/// Run `duration_s` of simulated time with `config` (its `[input]` section chooses the
/// scenario or CSV; `csv_text` is the CSV's contents when the source is csv), writing one
/// trace row per tick to `out`.
pub fn run_replay(
    config: &Config,
    csv_text: Option<&str>,
    duration_s: f64,
    out: &mut dyn Write,
) -> Result<ReplaySummary, ReplayError> {
    let tick_period_s = config.tick_period_s();
    let period_ns = u64::from(config.pipeline.tick_period_us) * 1000;
    let input_every = u64::from(config.pipeline.input_period_ms) * 1_000_000 / period_ns.max(1);
    let setup = |stage: &'static str| {
        move |err: &dyn std::fmt::Display| ReplayError::Setup {
            stage,
            message: err.to_string(),
        }
    };
    let mut input = InputCore::new(&config.input, config.vehicle.steering_ratio, csv_text)
        .map_err(|e| setup("driver input")(&e))?;
    let mut vehicle = VehicleModel::new(&config.vehicle, tick_period_s)
        .map_err(|e| setup("vehicle model")(&e))?;
    let mut mca = Mca::new(&config.mca, tick_period_s).map_err(|e| setup("MCA")(&e))?;
    let mut ik = Ik::new(&config.platform).map_err(|e| setup("kinematics")(&e))?;
    let mut watchdog = Watchdog::new(&config.watchdog, &config.platform, tick_period_s);

    writeln!(out, "{TRACE_HEADER}")?;
    let ticks = (duration_s / tick_period_s).round() as u64;
    let mut held_input = DriverInput::default();
    let mut last_motion: Option<VehicleMotion> = None;
    let mut summary = ReplaySummary {
        stroke_range_m: (f64::INFINITY, f64::NEG_INFINITY),
        ..ReplaySummary::default()
    };
    let mut operator = Some(OperatorCommandKind::Start);
    for tick in 1..=ticks {
        let t_origin_ns = tick * period_ns;
        // The input runs at the start of every input period, as its process does.
        if (tick - 1) % input_every.max(1) == 0 {
            let t_input_s = (tick - 1) as f64 * tick_period_s;
            held_input = input.step(t_input_s, last_motion.as_ref());
        }
        let mut motion = vehicle.step(&held_input);
        motion.header = SampleHeader::for_sample::<VehicleMotion>(tick, t_origin_ns);
        let mut pose = mca.step(&motion);
        pose.header = motion.header;
        let mut command = ik.step(&pose);
        command.header = motion.header;
        let output = watchdog.step(t_origin_ns, operator.take(), Some(&command), None);
        last_motion = Some(motion);

        let setpoint = &output.setpoint;
        summary.max_platform_roll_rad = summary.max_platform_roll_rad.max(pose.pose.roll_rad.abs());
        summary.max_platform_pitch_rad = summary
            .max_platform_pitch_rad
            .max(pose.pose.pitch_rad.abs());
        for stroke in &command.stroke_m[..3] {
            summary.stroke_range_m.0 = summary.stroke_range_m.0.min(*stroke);
            summary.stroke_range_m.1 = summary.stroke_range_m.1.max(*stroke);
        }
        let f = motion.specific_force_head_m_s2;
        let w = motion.angular_velocity_rad_s;
        writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            tick as f64 * tick_period_s,
            f[0],
            f[1],
            f[2],
            w[0],
            w[1],
            w[2],
            motion.speed_m_s,
            pose.pose.roll_rad,
            pose.pose.pitch_rad,
            pose.pose.heave_m,
            command.stroke_m[0],
            command.stroke_m[1],
            command.stroke_m[2],
            held_input.steering_wheel_angle_rad,
            held_input.throttle_ratio,
            held_input.brake_ratio,
            motion.position_world_m[0],
            motion.position_world_m[1],
            motion.roll_rad,
            motion.pitch_rad,
            setpoint.stroke_m[0],
            setpoint.stroke_m[1],
            setpoint.stroke_m[2],
            WatchdogState::from_code(setpoint.watchdog_state).map_or("?", WatchdogState::as_str),
        )?;
        summary.ticks = tick;
        summary.final_watchdog_state = Some(watchdog.state());
        summary.watchdog_limit_hits = output.status.limit_hits.iter().sum();
    }
    Ok(summary)
}
