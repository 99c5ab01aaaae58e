//! The offline pipeline: input → vehicle → MCA → IK → watchdog in one thread with
//! simulated time. The same cores as the processes, no shared memory, no clock: two runs
//! with the same input give the same trace, byte for byte.
//!
//! [`run`] also takes recorded vehicle motion ([`motion::MotionTrack`]) in place of the
//! driver and vehicle model, and can record what is needed for the cue-quality metrics
//! ([`cue_quality`], [`metrics`]) and plots ([`plots`]): the vestibular model
//! ([`efds_mca::vestibular`]) evaluated on the vehicle's motion and on the platform's
//! (the pose the MCA commands, before the watchdog).

pub mod metrics;
pub mod motion;
pub mod plots;
pub mod rig;

use std::io::Write;

use efds_config::mca::McaAlgorithm;
use efds_config::Config;
use efds_ik::Ik;
use efds_input::{InputCore, LaneDeparture, LaneRoad};
use efds_mca::vestibular::{
    platform_angular_velocity, platform_specific_force, Perceived, Vestibular, VestibularModel,
};
use efds_mca::Mca;
use efds_vehicle::{InputHold, VehicleModel};
use efds_watchdog::Watchdog;
use serde::Serialize;
use shared_types::{
    mca_flags, ActuatorCommand, DriverInput, OperatorCommandKind, PlatformPose, SampleHeader,
    VehicleMotion, WatchdogState, GRAVITY_M_S2,
};

use metrics::AxisMetrics;
use motion::MotionTrack;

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
    /// Recorded samples share no vehicle tick.
    #[error("no vehicle tick has a vehicle motion, a platform pose and strokes ({vehicle} vehicle motions, {platform} platform poses, {strokes} stroke samples): the series are aligned on header.tick")]
    NotAligned {
        /// Vehicle motions given.
        vehicle: usize,
        /// Platform poses given.
        platform: usize,
        /// Stroke samples given.
        strokes: usize,
    },
}

/// The header line of `trace.csv`.
pub const TRACE_HEADER: &str = "t_s,f_x_m_s2,f_y_m_s2,f_z_m_s2,roll_rate_rad_s,pitch_rate_rad_s,yaw_rate_rad_s,speed_m_s,platform_roll_rad,platform_pitch_rad,platform_heave_m,stroke1_m,stroke2_m,stroke3_m,steering_wheel_angle_rad,throttle_ratio,brake_ratio,x_m,y_m,vehicle_roll_rad,vehicle_pitch_rad,approved_stroke1_m,approved_stroke2_m,approved_stroke3_m,watchdog_state,steering_wheel_torque_nm,ldw_active";

/// What a replay ran, for the caller's summary.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReplaySummary {
    /// Ticks simulated.
    pub ticks: u64,
    /// Largest |platform roll|, rad.
    pub max_platform_roll_rad: f64,
    /// Largest |platform pitch|, rad.
    pub max_platform_pitch_rad: f64,
    /// Largest |platform heave|, m.
    pub max_platform_heave_m: f64,
    /// Smallest and largest stroke over all actuators, m.
    pub stroke_range_m: (f64, f64),
    /// The watchdog's final state.
    pub final_watchdog_state: Option<WatchdogState>,
    /// Commands the watchdog refused (all limit kinds).
    pub watchdog_limit_hits: u64,
    /// Lane departure warnings started (docs/wheel.md).
    pub lane_departure_warnings: u64,
    /// Ticks during which a lane departure warning vibrated the wheel.
    pub lane_departure_ticks: u64,
    /// `--mca mpc`: the plans made (both axes) and those that failed and stopped the tilt
    /// rate instead; `None` for the washout algorithms.
    pub mca_plans: Option<(u64, u64)>,
}

/// Where the vehicle motion comes from.
#[derive(Debug, Clone, Copy)]
pub enum MotionSource<'a> {
    /// The driver input of `[input]` through the vehicle model; `csv_text` is the driver
    /// CSV's contents when `[input]`'s source is csv.
    Pipeline {
        /// The driver CSV's text, if any.
        csv_text: Option<&'a str>,
    },
    /// Recorded vehicle motion, resampled to the tick (its first sample at t = 0).
    Recorded(&'a MotionTrack),
}

/// What [`run`] writes to its `out` per tick.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum TraceFormat {
    /// The [`TRACE_HEADER`] line, then one CSV row per tick.
    #[default]
    Csv,
    /// Nothing: `out` is not written to. The summary and the recording (so the metrics)
    /// are those of a run with the CSV.
    None,
}

impl TraceFormat {
    /// Every format, by name: `replay --trace NAME`.
    pub const NAMES: &'static str = "csv or none";

    /// The format of a name (`csv`, `none`).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "csv" => Some(Self::Csv),
            "none" => Some(Self::None),
            _ => None,
        }
    }
}

/// What else a replay does besides the trace.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayOptions {
    /// What is written to `out` per tick.
    pub trace: TraceFormat,
    /// Record the signals for the metrics and plots (and evaluate the vestibular model).
    pub record: bool,
    /// The vestibular model for the perceived signals.
    pub vestibular: VestibularModel,
    /// At most this many samples are recorded: longer runs record every n-th tick.
    pub max_recorded_samples: usize,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        Self {
            trace: TraceFormat::Csv,
            record: true,
            vestibular: VestibularModel::Meiry,
            max_recorded_samples: 3_600_000,
        }
    }
}

/// The signals of a replay the metrics and plots need, one entry per recorded tick.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recording {
    /// Time between recorded samples, s.
    pub step_s: f64,
    /// The MCA run.
    pub algorithm: Option<McaAlgorithm>,
    /// The vestibular model evaluated.
    pub vestibular: VestibularModel,
    /// Time, s.
    pub t_s: Vec<f64>,
    /// The vehicle's roll and pitch, rad (integrated body rates for recorded motion).
    pub vehicle_roll_pitch_rad: Vec<[f64; 2]>,
    /// The platform's (MCA output) roll, pitch, rad, and heave, m.
    pub platform_roll_pitch_heave: Vec<[f64; 3]>,
    /// Actuator strokes (IK of the MCA output), m.
    pub strokes_m: Vec<[f64; 3]>,
    /// The strokes' limits, for the plots.
    pub stroke_limits_m: Option<StrokeLimits>,
    /// Perceived in the vehicle.
    pub vehicle: Vec<Perceived>,
    /// Perceived on the platform.
    pub platform: Vec<Perceived>,
    /// Roll, pitch and heave at a workspace (tilt or heave cap) or rate limit.
    pub at_limit: Vec<[bool; 3]>,
    /// The MCA's limit flags.
    pub mca_flags: Vec<u32>,
    /// The steering feel: lateral specific force at the head, m/s², the driver's
    /// steering-wheel angle, rad, and the steering-wheel torque, N·m (empty for recorded
    /// motion, which has no driver).
    pub steering: Vec<[f64; 3]>,
}

impl Recording {
    /// Room for `samples` more entries in every series.
    fn reserve(&mut self, samples: usize) {
        self.t_s.reserve_exact(samples);
        self.vehicle_roll_pitch_rad.reserve_exact(samples);
        self.platform_roll_pitch_heave.reserve_exact(samples);
        self.strokes_m.reserve_exact(samples);
        self.vehicle.reserve_exact(samples);
        self.platform.reserve_exact(samples);
        self.at_limit.reserve_exact(samples);
        self.mca_flags.reserve_exact(samples);
        self.steering.reserve_exact(samples);
    }
}

/// The limits of the actuator strokes, m.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StrokeLimits {
    /// The mechanism's stroke range (`[platform] stroke_min_m`, `stroke_max_m`).
    pub mechanical_m: [f64; 2],
    /// The range the watchdog approves (the mechanical range less `[watchdog]
    /// stroke_margin_m` at both ends).
    pub watchdog_m: [f64; 2],
}

impl StrokeLimits {
    /// The limits of `config`.
    pub fn of(config: &Config) -> Self {
        let (low, high) = (config.platform.stroke_min_m, config.platform.stroke_max_m);
        let margin = config.watchdog.stroke_margin_m;
        Self {
            mechanical_m: [low, high],
            watchdog_m: [low + margin, high - margin],
        }
    }
}

/// A replay's summary and, when asked for, its recording.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReplayRun {
    /// The summary.
    pub summary: ReplaySummary,
    /// The recording ([`ReplayOptions::record`]).
    pub recording: Option<Recording>,
    /// post4: the simulated rig's fidelity (the wanted against the achieved body motion).
    pub rig: Option<rig::RigReport>,
}

/// Run `duration_s` of simulated time with `config` (its `[input]` section chooses the
/// scenario or CSV; `csv_text` is the CSV's contents when the source is csv), writing one
/// trace row per tick to `out`. No recording (see [`run`]).
pub fn run_replay(
    config: &Config,
    csv_text: Option<&str>,
    duration_s: f64,
    out: &mut dyn Write,
) -> Result<ReplaySummary, ReplayError> {
    let options = ReplayOptions {
        record: false,
        ..ReplayOptions::default()
    };
    run(
        config,
        MotionSource::Pipeline { csv_text },
        &options,
        duration_s,
        out,
    )
    .map(|run| run.summary)
}

// One value per replay: the size difference does not matter.
#[allow(clippy::large_enum_variant)]
enum Driver<'a> {
    Pipeline {
        input: Box<InputCore>,
        vehicle: Box<VehicleModel>,
        input_every: u64,
        /// The vehicle process's hold of the 20 ms input (stale input coasts).
        hold: InputHold,
        last_motion: Option<VehicleMotion>,
    },
    Recorded {
        track: &'a MotionTrack,
        roll_rad: f64,
        pitch_rad: f64,
        last_rates: [f64; 2],
    },
}

/// The recorder's running state: one code path for the recorded signals (and the
/// vestibular model on vehicle and platform) of a replay ([`run`]) and of a recorded run
/// ([`recording_from_samples`]).
struct Recorder {
    every: u64,
    steps: u64,
    tick_period_s: f64,
    max_tilt_rad: f64,
    tilt_rate_limits_rad_s: [f64; 2],
    heave_limit_m: f64,
    vehicle: Vestibular,
    platform: Vestibular,
    last_heave_rate_m_s: f64,
    last_tilt_rad: [f64; 2],
    recording: Recording,
}

impl Recorder {
    /// A recorder of every `every`-th of `steps` steps, with `config`'s tick, MCA limits
    /// and stroke limits. The series are allocated for all of them up front, so that a
    /// step never grows (copies) a vector.
    fn new(
        config: &Config,
        options: &ReplayOptions,
        every: u64,
        steps: u64,
    ) -> Result<Self, ReplayError> {
        let tick_period_s = config.tick_period_s();
        let vestibular = || {
            Vestibular::new(options.vestibular, tick_period_s).map_err(|e| ReplayError::Setup {
                stage: "vestibular model",
                message: e.to_string(),
            })
        };
        let every = every.max(1);
        let samples = usize::try_from(steps / every).unwrap_or(usize::MAX);
        let mut recording = Recording {
            step_s: tick_period_s * every as f64,
            algorithm: Some(config.mca.algorithm),
            vestibular: options.vestibular,
            stroke_limits_m: Some(StrokeLimits::of(config)),
            ..Recording::default()
        };
        recording.reserve(samples);
        Ok(Self {
            every,
            steps: 0,
            tick_period_s,
            max_tilt_rad: config.mca.max_tilt_rad(),
            tilt_rate_limits_rad_s: [
                config.mca.tilt_roll_rate_limit_deg_s.to_radians(),
                config.mca.tilt_pitch_rate_limit_deg_s.to_radians(),
            ],
            heave_limit_m: config.mca.heave_limit_m,
            vehicle: vestibular()?,
            platform: vestibular()?,
            last_heave_rate_m_s: 0.0,
            last_tilt_rad: [0.0; 2],
            recording,
        })
    }

    /// One tick: the vehicle's motion and angles, the platform's pose (the MCA's output),
    /// the strokes and the driver's steering-wheel angle (`None` for recorded motion);
    /// recorded at `t_s` every `every`-th call.
    fn step(
        &mut self,
        t_s: f64,
        motion: &VehicleMotion,
        vehicle_angles: [f64; 2],
        pose: &PlatformPose,
        strokes_m: [f64; 3],
        steering_wheel_angle_rad: Option<f64>,
    ) {
        let dt = self.tick_period_s;
        let p = &pose.pose;
        let heave_acceleration_m_s2 = (pose.rate.heave_m_s - self.last_heave_rate_m_s) / dt;
        self.last_heave_rate_m_s = pose.rate.heave_m_s;
        let perceived_vehicle = self.vehicle.step(
            motion.angular_velocity_rad_s,
            motion.specific_force_head_m_s2,
        );
        let perceived_platform = self.platform.step(
            platform_angular_velocity(p.roll_rad, pose.rate.roll_rad_s, pose.rate.pitch_rad_s),
            platform_specific_force(p.roll_rad, p.pitch_rad, heave_acceleration_m_s2),
        );
        let mut rate_limited = [false; 2];
        for axis in 0..2 {
            let tilt_rate_rad_s =
                (pose.tilt_coordination_rad[axis] - self.last_tilt_rad[axis]) / dt;
            rate_limited[axis] =
                tilt_rate_rad_s.abs() >= self.tilt_rate_limits_rad_s[axis] * (1.0 - 1e-6);
        }
        self.last_tilt_rad = pose.tilt_coordination_rad;
        self.steps += 1;
        if !self.steps.is_multiple_of(self.every) {
            return;
        }
        let max_tilt_rad = self.max_tilt_rad;
        let capped = |angle_rad: f64| angle_rad.abs() >= max_tilt_rad * (1.0 - 1e-9);
        let r = &mut self.recording;
        r.t_s.push(t_s);
        r.vehicle_roll_pitch_rad.push(vehicle_angles);
        r.platform_roll_pitch_heave
            .push([p.roll_rad, p.pitch_rad, p.heave_m]);
        r.strokes_m.push(strokes_m);
        r.vehicle.push(perceived_vehicle);
        r.platform.push(perceived_platform);
        r.at_limit.push([
            capped(p.roll_rad) || rate_limited[0],
            capped(p.pitch_rad) || rate_limited[1],
            p.heave_m.abs() >= self.heave_limit_m * (1.0 - 1e-9),
        ]);
        r.mca_flags.push(pose.limit_flags);
        if let Some(angle_rad) = steering_wheel_angle_rad {
            r.steering.push([
                motion.specific_force_head_m_s2[1],
                angle_rad,
                motion.steering_wheel_torque_nm,
            ]);
        }
    }
}

/// The samples of a recorded run (an MCAP recording's `vehicle_motion`, `platform_pose`
/// and `actuator_command` or `approved_setpoint` channels), in publish order.
#[derive(Debug, Clone, Copy)]
pub struct RecordedSamples<'a> {
    /// The vehicle's motion.
    pub vehicle: &'a [VehicleMotion],
    /// The platform's pose (the MCA's output).
    pub platform: &'a [PlatformPose],
    /// Strokes of actuators 1..3 with the vehicle tick (`header.tick`) they answer, m.
    pub strokes: &'a [(u64, [f64; 3])],
}

/// A [`Recording`] made from recorded samples, with how they aligned.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AlignedRecording {
    /// The recording (time = the vehicle sample's `t_s`).
    pub recording: Recording,
    /// The vehicle tick of each recorded entry.
    pub ticks: Vec<u64>,
    /// Vehicle ticks left out because no platform pose or no strokes had that tick.
    pub unmatched_ticks: usize,
    /// Vehicle samples left out because their tick was not after the previous one (a
    /// repeat, or a restarted vehicle).
    pub out_of_order_ticks: usize,
}

/// The recorded signals of a recorded run, as [`run`] records them for a replay: the
/// series are aligned on the vehicle tick (`header.tick`; a tick is kept when a vehicle
/// motion, a platform pose and strokes carry it), the vehicle's roll and pitch are the
/// recorded `roll_rad`/`pitch_rad`, and the vestibular model runs on the vehicle's motion
/// and on the recorded platform pose with [`Recorder`], the code [`run`] uses. `config`
/// gives the tick, the MCA's limits and the stroke limits (the recording's config).
pub fn recording_from_samples(
    config: &Config,
    samples: &RecordedSamples<'_>,
    options: &ReplayOptions,
) -> Result<AlignedRecording, ReplayError> {
    use std::collections::HashMap;
    let mut poses: HashMap<u64, &PlatformPose> = HashMap::with_capacity(samples.platform.len());
    for pose in samples.platform {
        poses.entry(pose.header.tick).or_insert(pose);
    }
    let mut strokes: HashMap<u64, [f64; 3]> = HashMap::with_capacity(samples.strokes.len());
    for (tick, s) in samples.strokes {
        strokes.entry(*tick).or_insert(*s);
    }
    let mut aligned = AlignedRecording::default();
    let mut matched: Vec<(&VehicleMotion, &PlatformPose, [f64; 3])> = Vec::new();
    let mut last_tick: Option<u64> = None;
    for motion in samples.vehicle {
        let tick = motion.header.tick;
        if last_tick.is_some_and(|last| tick <= last) {
            aligned.out_of_order_ticks += 1;
            continue;
        }
        last_tick = Some(tick);
        match (poses.get(&tick), strokes.get(&tick)) {
            (Some(pose), Some(s)) => matched.push((motion, pose, *s)),
            _ => aligned.unmatched_ticks += 1,
        }
    }
    if matched.is_empty() {
        return Err(ReplayError::NotAligned {
            vehicle: samples.vehicle.len(),
            platform: samples.platform.len(),
            strokes: samples.strokes.len(),
        });
    }
    let every = (matched.len() as u64).div_ceil(options.max_recorded_samples.max(1) as u64);
    let mut recorder = Recorder::new(config, options, every, matched.len() as u64)?;
    for (motion, pose, s) in matched {
        if recorder.steps % recorder.every == recorder.every - 1 {
            aligned.ticks.push(motion.header.tick);
        }
        recorder.step(
            motion.t_s,
            motion,
            [motion.roll_rad, motion.pitch_rad],
            pose,
            s,
            None,
        );
    }
    aligned.recording = recorder.recording;
    Ok(aligned)
}

/// Run `duration_s` of simulated time from `source`, writing the trace to `out` (as
/// `options.trace` says), and record the signals for the metrics if `options.record`.
pub fn run(
    config: &Config,
    source: MotionSource<'_>,
    options: &ReplayOptions,
    duration_s: f64,
    out: &mut dyn Write,
) -> Result<ReplayRun, ReplayError> {
    let tick_period_s = config.tick_period_s();
    let period_ns = u64::from(config.pipeline.tick_period_us) * 1000;
    let setup = |stage: &'static str| {
        move |err: &dyn std::fmt::Display| ReplayError::Setup {
            stage,
            message: err.to_string(),
        }
    };
    let mut driver = match source {
        MotionSource::Pipeline { csv_text } => Driver::Pipeline {
            input: Box::new(
                InputCore::new(&config.input, config.vehicle.steering_ratio, csv_text)
                    .map_err(|e| setup("driver input")(&e))?,
            ),
            vehicle: Box::new(
                VehicleModel::from_config(config).map_err(|e| setup("vehicle model")(&e))?,
            ),
            input_every: (u64::from(config.pipeline.input_period_ms) * 1_000_000
                / period_ns.max(1))
            .max(1),
            hold: InputHold::new((config.watchdog.driver_input_stale_ms * 1e6) as u64),
            last_motion: None,
        },
        MotionSource::Recorded(track) => Driver::Recorded {
            track,
            roll_rad: 0.0,
            pitch_rad: 0.0,
            last_rates: [0.0; 2],
        },
    };
    // The lane departure warning on the scripted driver's road (a straight road along the
    // start line for playback and recorded motion).
    let lane_width_m = config.input.lane_departure.lane_width_m;
    let road = match &driver {
        Driver::Pipeline { input, .. } => input.lane_road(lane_width_m),
        Driver::Recorded { .. } => LaneRoad::start_line(lane_width_m),
    };
    let mut lane_departure = LaneDeparture::new(
        &config.input.lane_departure,
        road,
        config.vehicle.cg_to_front_axle_m,
        config.vehicle.two_track.front_track_m,
    );
    let mut mca = Mca::new(&config.mca, tick_period_s).map_err(|e| setup("MCA")(&e))?;
    let mut ik =
        Ik::with_tick(&config.platform, tick_period_s).map_err(|e| setup("kinematics")(&e))?;
    let mut watchdog = Watchdog::new(&config.watchdog, &config.platform, tick_period_s)
        .map_err(|e| setup("watchdog")(&e))?;

    let csv = options.trace == TraceFormat::Csv;
    if csv {
        writeln!(out, "{TRACE_HEADER}")?;
    }
    let ticks = (duration_s / tick_period_s).round() as u64;
    let mut recorder = if options.record {
        let every = ticks.div_ceil(options.max_recorded_samples.max(1) as u64);
        Some(Recorder::new(config, options, every, ticks)?)
    } else {
        None
    };
    let mut summary = ReplaySummary {
        stroke_range_m: (f64::INFINITY, f64::NEG_INFINITY),
        ..ReplaySummary::default()
    };
    let mut rig = rig::RigTracker::new(config, ticks);
    let actuator_count = config.platform.actuator_count();
    let mut operator = Some(OperatorCommandKind::Start);
    for tick in 1..=ticks {
        let t_origin_ns = tick * period_ns;
        let t_s = tick as f64 * tick_period_s;
        let (mut motion, driver_input, vehicle_angles) = match &mut driver {
            Driver::Pipeline {
                input,
                vehicle,
                input_every,
                hold,
                last_motion,
            } => {
                // The input runs at the start of every input period, as its process does,
                // and is held (published at this tick's time) as the vehicle holds it.
                if (tick - 1) % *input_every == 0 {
                    let t_input_s = (tick - 1) as f64 * tick_period_s;
                    let mut driver_input = input.step(t_input_s, last_motion.as_ref());
                    driver_input.header.t_publish_ns = t_origin_ns;
                    hold.hold(driver_input);
                }
                let held = hold.at(t_origin_ns);
                let motion = vehicle.step(&held.input);
                *last_motion = Some(motion);
                (motion, *hold.held(), [motion.roll_rad, motion.pitch_rad])
            }
            Driver::Recorded {
                track,
                roll_rad,
                pitch_rad,
                last_rates,
            } => {
                let motion = track.motion(track.start_s() + t_s);
                let [p, q, _] = motion.angular_velocity_rad_s;
                *roll_rad += 0.5 * tick_period_s * (p + last_rates[0]);
                *pitch_rad += 0.5 * tick_period_s * (q + last_rates[1]);
                *last_rates = [p, q];
                (motion, DriverInput::default(), [*roll_rad, *pitch_rad])
            }
        };
        motion.header = SampleHeader::for_sample::<VehicleMotion>(tick, t_origin_ns);
        let ldw = lane_departure.step(&motion, driver_input.buttons);
        summary.lane_departure_ticks += u64::from(ldw.active);
        // Relayed as the processes relay them (each sample its own layout version; one
        // simulated clock, so the hops take no time).
        let mut pose = mca.step(&motion);
        pose.header = SampleHeader::relayed::<PlatformPose>(&motion.header, t_origin_ns);
        let mut command = ik.step(&pose);
        command.header = SampleHeader::relayed::<ActuatorCommand>(&pose.header, t_origin_ns);
        let output = watchdog.step(t_origin_ns, operator.take(), Some(&command), None);

        if let Some(rec) = &mut recorder {
            rec.step(
                t_s,
                &motion,
                vehicle_angles,
                &pose,
                [
                    command.stroke_m[0],
                    command.stroke_m[1],
                    command.stroke_m[2],
                ],
                match &driver {
                    Driver::Pipeline { .. } => Some(driver_input.steering_wheel_angle_rad),
                    Driver::Recorded { .. } => None,
                },
            );
        }

        let setpoint = &output.setpoint;
        if let Some(rig) = &mut rig {
            let target = ik.post4_target().map(|(pose, _)| pose);
            rig.step(
                t_s,
                &pose.pose,
                target.as_ref(),
                &command.stroke_m[..actuator_count],
                &setpoint.stroke_m[..actuator_count],
            );
        }
        summary.max_platform_roll_rad = summary.max_platform_roll_rad.max(pose.pose.roll_rad.abs());
        summary.max_platform_pitch_rad = summary
            .max_platform_pitch_rad
            .max(pose.pose.pitch_rad.abs());
        summary.max_platform_heave_m = summary.max_platform_heave_m.max(pose.pose.heave_m.abs());
        for stroke in &command.stroke_m[..actuator_count] {
            summary.stroke_range_m.0 = summary.stroke_range_m.0.min(*stroke);
            summary.stroke_range_m.1 = summary.stroke_range_m.1.max(*stroke);
        }
        summary.ticks = tick;
        summary.final_watchdog_state = Some(watchdog.state());
        summary.watchdog_limit_hits = output.status.limit_hits.iter().sum();
        summary.lane_departure_warnings = lane_departure.warnings();
        summary.mca_plans = mca.predictive_counts();
        if !csv {
            continue;
        }
        let f = motion.specific_force_head_m_s2;
        let w = motion.angular_velocity_rad_s;
        writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            t_s,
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
            driver_input.steering_wheel_angle_rad,
            driver_input.throttle_ratio,
            driver_input.brake_ratio,
            motion.position_world_m[0],
            motion.position_world_m[1],
            motion.roll_rad,
            motion.pitch_rad,
            setpoint.stroke_m[0],
            setpoint.stroke_m[1],
            setpoint.stroke_m[2],
            WatchdogState::from_code(setpoint.watchdog_state).map_or("?", WatchdogState::as_str),
            motion.steering_wheel_torque_nm,
            u8::from(ldw.active),
        )?;
    }
    Ok(ReplayRun {
        summary,
        recording: recorder.map(|r| r.recording),
        rig: rig.map(|r| r.finish(ik.lift_off_ticks())),
    })
}

/// Perception threshold of roll rate, rad/s (Table 3.17, Meiry: 3 °/s).
pub const ROLL_RATE_THRESHOLD_RAD_S: f64 = 3.0 * std::f64::consts::PI / 180.0;
/// Perception threshold of pitch rate, rad/s (Table 3.17, Meiry: 3.6 °/s).
pub const PITCH_RATE_THRESHOLD_RAD_S: f64 = 3.6 * std::f64::consts::PI / 180.0;
/// Perception threshold of specific force, m/s² (Table 3.17: heave 0.01 g; used for
/// f_x and f_y too, where the table is silent).
pub const SPECIFIC_FORCE_THRESHOLD_M_S2: f64 = 0.01 * GRAVITY_M_S2;
/// The cross-correlation delay is searched over ±this, s.
pub const MAX_DELAY_S: f64 = 5.0;

/// Fractions of the recorded time each MCA limit flag was set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlagFractions {
    /// A tilt (or MCA 2's coupled angle) was rate-limited.
    pub tilt_rate_limited: f64,
    /// Tilt or the total angle was capped.
    pub tilt_capped: f64,
    /// Heave was held at its limit.
    pub heave_limited: f64,
    /// The asin argument was clamped.
    pub asin_saturated: f64,
}

/// The cue quality of a replay, as written to `metrics.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CueQuality {
    /// The MCA.
    pub mca: &'static str,
    /// The vestibular model.
    pub vestibular: &'static str,
    /// Sample period of the signals compared, s.
    pub step_s: f64,
    /// Number of samples compared.
    pub samples: usize,
    /// Perceived angular velocity about x.
    pub roll: AxisMetrics,
    /// Perceived angular velocity about y.
    pub pitch: AxisMetrics,
    /// Perceived vertical specific force (minus g).
    pub heave: AxisMetrics,
    /// Perceived longitudinal specific force.
    pub f_x: AxisMetrics,
    /// Perceived lateral specific force.
    pub f_y: AxisMetrics,
    /// The MCA's limit flags.
    pub mca_flag_fractions: FlagFractions,
}

/// The cue-quality metrics of a recording.
pub fn cue_quality(recording: &Recording) -> CueQuality {
    let r = recording;
    let column = |perceived: &[Perceived], f: &dyn Fn(&Perceived) -> f64| -> Vec<f64> {
        perceived.iter().map(f).collect()
    };
    let limit = |axis: usize| -> Vec<bool> { r.at_limit.iter().map(|l| l[axis]).collect() };
    let axis = |signal: &'static str,
                unit: &'static str,
                threshold: f64,
                f: &dyn Fn(&Perceived) -> f64,
                at_limit: Vec<bool>| {
        AxisMetrics::compute(
            signal,
            unit,
            threshold,
            &column(&r.vehicle, f),
            &column(&r.platform, f),
            &at_limit,
            r.step_s,
            MAX_DELAY_S,
        )
    };
    let flag =
        |bit: u32| metrics::fraction(&r.mca_flags.iter().map(|f| f & bit != 0).collect::<Vec<_>>());
    CueQuality {
        mca: r.algorithm.map_or("-", McaAlgorithm::as_str),
        vestibular: r.vestibular.as_str(),
        step_s: r.step_s,
        samples: r.t_s.len(),
        roll: axis(
            "perceived angular velocity about x",
            "rad/s",
            ROLL_RATE_THRESHOLD_RAD_S,
            &|p| p.angular_velocity_rad_s[0],
            limit(0),
        ),
        pitch: axis(
            "perceived angular velocity about y",
            "rad/s",
            PITCH_RATE_THRESHOLD_RAD_S,
            &|p| p.angular_velocity_rad_s[1],
            limit(1),
        ),
        heave: axis(
            "perceived vertical specific force minus g",
            "m/s2",
            SPECIFIC_FORCE_THRESHOLD_M_S2,
            &|p| p.specific_force_m_s2[2],
            limit(2),
        ),
        f_x: axis(
            "perceived longitudinal specific force",
            "m/s2",
            SPECIFIC_FORCE_THRESHOLD_M_S2,
            &|p| p.specific_force_m_s2[0],
            limit(1),
        ),
        f_y: axis(
            "perceived lateral specific force",
            "m/s2",
            SPECIFIC_FORCE_THRESHOLD_M_S2,
            &|p| p.specific_force_m_s2[1],
            limit(0),
        ),
        mca_flag_fractions: FlagFractions {
            tilt_rate_limited: flag(mca_flags::TILT_RATE_LIMITED),
            tilt_capped: flag(mca_flags::TILT_CAPPED),
            heave_limited: flag(mca_flags::HEAVE_LIMITED),
            asin_saturated: flag(mca_flags::ASIN_SATURATED),
        },
    }
}
