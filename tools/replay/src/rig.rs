//! post4: the simulated four-post rig on the watchdog's setpoints, and how well the car's
//! body on it moves as wanted.
//!
//! The same plant plc-sim runs for a `post4` platform (`efds_ride::rig4post`: four
//! hydraulic posts in their PI loops with `[plc_sim] post4_velocity_feedforward`, the
//! seven-DOF car on their achieved heights), stepped once per tick on the strokes the
//! watchdog approves. The wanted body motion is the MCA's pose (heave, roll, pitch); the
//! IK stage low-passes it ([`efds_ik::Ik::post4_target`]) before the inverse comfort model;
//! the achieved motion is the car body's. Per axis: RMSE, the amplitude ratio (RMS achieved
//! over RMS wanted), the correlation and the delay at the maximum cross-correlation
//! ([`crate::metrics`]), against the wanted and against the filtered target. Beside it a
//! second car stands on the IK's commanded posts directly (ideal posts, no hydraulics, no
//! watchdog): its error against the target is the inverse comfort model's own, the check
//! that the computed posts reproduce the wanted body motion for the MCA's output.

use efds_config::platform::Mechanism;
use efds_config::Config;
use efds_ride::comfort7::ComfortModel;
use efds_ride::hydraulic::PostActuatorParams;
use efds_ride::rig4post::{car_on_rig, FourPostRig};
use serde::Serialize;
use shared_types::Pose6;

use crate::metrics::{delay_at_max_cross_correlation, pearson, rmse};

/// The body motion is recorded every this many ticks.
pub const RIG_EVERY_TICKS: u64 = 10;
/// The delay is searched over ±this, s.
const MAX_DELAY_S: f64 = 3.0;

/// The recorded body motion, one entry per recorded tick: `[heave m, roll rad, pitch rad]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RigSeries {
    /// Time, s.
    pub t_s: Vec<f64>,
    /// The MCA's pose.
    pub wanted: Vec<[f64; 3]>,
    /// The IK stage's filtered target.
    pub target: Vec<[f64; 3]>,
    /// The car body on the rig.
    pub achieved: Vec<[f64; 3]>,
    /// The car body on the commanded posts (ideal posts).
    pub ideal: Vec<[f64; 3]>,
    /// The posts' heights from mid-stroke, m.
    pub posts_m: Vec<[f64; 4]>,
}

/// The simulated rig during a replay.
#[derive(Debug, Clone)]
pub struct RigTracker {
    rig: FourPostRig,
    /// The car on the IK's commanded posts, and those posts one tick ago.
    ideal: ComfortModel,
    ideal_before_m: [f64; 4],
    feedforward_gain: f64,
    motion_filter_hz: f64,
    middle_m: f64,
    dt_s: f64,
    steps: u64,
    series: RigSeries,
}

impl RigTracker {
    /// For a `post4` platform (`None` otherwise), with room for `ticks` ticks.
    pub fn new(config: &Config, ticks: u64) -> Option<Self> {
        if config.platform.mechanism != Mechanism::Post4 {
            return None;
        }
        let feedforward_gain = config.plc_sim.post4_velocity_feedforward;
        let post = PostActuatorParams {
            velocity_feedforward_gain: feedforward_gain,
            ..PostActuatorParams::default()
        };
        let capacity = (ticks / RIG_EVERY_TICKS + 1) as usize;
        Some(Self {
            rig: FourPostRig::new(car_on_rig(), post),
            ideal: ComfortModel::new(car_on_rig()),
            ideal_before_m: [0.0; 4],
            feedforward_gain,
            motion_filter_hz: config.platform.post4_motion_filter_hz,
            middle_m: 0.5 * (config.platform.stroke_min_m + config.platform.stroke_max_m),
            dt_s: config.tick_period_s(),
            steps: 0,
            series: RigSeries {
                t_s: Vec::with_capacity(capacity),
                wanted: Vec::with_capacity(capacity),
                target: Vec::with_capacity(capacity),
                achieved: Vec::with_capacity(capacity),
                ideal: Vec::with_capacity(capacity),
                posts_m: Vec::with_capacity(capacity),
            },
        })
    }

    /// One tick: the rig on the approved strokes `setpoint_m`, the ideal car on the IK's
    /// `commanded_m`; the wanted pose and the IK's target recorded with the bodies' motion
    /// every [`RIG_EVERY_TICKS`].
    pub fn step(
        &mut self,
        t_s: f64,
        wanted: &Pose6,
        target: Option<&Pose6>,
        commanded_m: &[f64],
        setpoint_m: &[f64],
    ) {
        let posts: [f64; 4] =
            std::array::from_fn(|i| setpoint_m.get(i).map_or(0.0, |s| s - self.middle_m));
        self.rig.step(posts, self.dt_s);
        let commanded: [f64; 4] =
            std::array::from_fn(|i| commanded_m.get(i).map_or(0.0, |s| s - self.middle_m));
        let before = self.ideal_before_m;
        let middle: [f64; 4] = std::array::from_fn(|i| 0.5 * (before[i] + commanded[i]));
        self.ideal
            .step_with_road(before, middle, commanded, self.dt_s);
        self.ideal_before_m = commanded;
        self.steps += 1;
        if !self.steps.is_multiple_of(RIG_EVERY_TICKS) {
            return;
        }
        let of = |p: &Pose6| [p.heave_m, p.roll_rad, p.pitch_rad];
        let car = self.rig.car();
        self.series.t_s.push(t_s);
        self.series.wanted.push(of(wanted));
        self.series.target.push(target.map_or(of(wanted), of));
        self.series
            .achieved
            .push([car.heave_m(), car.roll_rad(), car.pitch_rad()]);
        self.series.posts_m.push(self.rig.post_heights_m());
        let ideal = &self.ideal;
        self.series
            .ideal
            .push([ideal.heave_m(), ideal.roll_rad(), ideal.pitch_rad()]);
    }

    /// The fidelity report; `lift_off_ticks` from the IK stage.
    pub fn finish(self, lift_off_ticks: u64) -> RigReport {
        let step_s = self.dt_s * RIG_EVERY_TICKS as f64;
        let s = &self.series;
        let axis = |k: usize, unit: &'static str| {
            let column = |v: &[[f64; 3]]| v.iter().map(|x| x[k]).collect::<Vec<f64>>();
            RigAxis::compute(
                unit,
                &column(&s.wanted),
                &column(&s.target),
                &column(&s.achieved),
                Some(&column(&s.ideal)),
                step_s,
            )
        };
        RigReport {
            feedforward_gain: self.feedforward_gain,
            motion_filter_hz: self.motion_filter_hz,
            step_s,
            samples: s.t_s.len(),
            post_saturated_steps: self.rig.saturated_steps(),
            lift_off_ticks,
            heave: axis(0, "m"),
            roll: axis(1, "rad"),
            pitch: axis(2, "rad"),
            series: self.series,
        }
    }
}

/// How well one axis of the body followed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RigAxis {
    /// The unit of the values below.
    pub unit: &'static str,
    /// Largest |wanted|.
    pub wanted_peak: f64,
    /// Largest |achieved|.
    pub achieved_peak: f64,
    /// RMS of achieved over RMS of wanted (1: full amplitude); null when nothing is wanted.
    pub amplitude_ratio: Option<f64>,
    /// RMSE of wanted − achieved.
    pub rmse: f64,
    /// That RMSE over the RMS of wanted; null when nothing is wanted.
    pub relative_rmse: Option<f64>,
    /// Pearson correlation of wanted and achieved.
    pub correlation: Option<f64>,
    /// Delay of achieved behind wanted at the maximum cross-correlation, s.
    pub delay_s: Option<f64>,
    /// RMSE of the IK's filtered target − achieved: what the posts and the car add.
    pub rmse_vs_target: f64,
    /// Delay of achieved behind the filtered target, s.
    pub delay_vs_target_s: Option<f64>,
    /// The inverse model's own error: RMS of target − the body on ideal posts, over the RMS
    /// of the target (null where there is no ideal car or no target).
    pub inverse_relative_rmse: Option<f64>,
}

fn root_mean_square(v: &[f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

impl RigAxis {
    /// Every measure of one axis from equally sampled series (every `step_s`): the wanted
    /// motion, the target the posts were computed for, the achieved motion and, where there
    /// is one, the motion of a body on ideal posts.
    pub fn compute(
        unit: &'static str,
        wanted: &[f64],
        target: &[f64],
        achieved: &[f64],
        ideal: Option<&[f64]>,
        step_s: f64,
    ) -> Self {
        let target_rms = root_mean_square(target);
        let inverse_relative_rmse =
            ideal.and_then(|ideal| (target_rms > 0.0).then(|| rmse(target, ideal) / target_rms));
        let peak = |v: &[f64]| v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        let wanted_rms = root_mean_square(wanted);
        let error = rmse(wanted, achieved);
        let ratio = |x: f64| (wanted_rms > 0.0).then(|| x / wanted_rms);
        Self {
            unit,
            wanted_peak: peak(wanted),
            achieved_peak: peak(achieved),
            amplitude_ratio: ratio(root_mean_square(achieved)),
            rmse: error,
            relative_rmse: ratio(error),
            correlation: pearson(wanted, achieved),
            delay_s: delay_at_max_cross_correlation(wanted, achieved, step_s, MAX_DELAY_S),
            rmse_vs_target: rmse(target, achieved),
            delay_vs_target_s: delay_at_max_cross_correlation(
                target,
                achieved,
                step_s,
                MAX_DELAY_S,
            ),
            inverse_relative_rmse,
        }
    }
}

/// The four-post rig's fidelity over a replay, as written to `rig.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RigReport {
    /// The posts' velocity feed-forward gain (`[plc_sim] post4_velocity_feedforward`).
    pub feedforward_gain: f64,
    /// The IK stage's low-pass corner, Hz (`[platform] post4_motion_filter_hz`).
    pub motion_filter_hz: f64,
    /// Sample period of the series compared, s.
    pub step_s: f64,
    /// Samples compared.
    pub samples: usize,
    /// Controller steps of any post at its ±1 V valve limit.
    pub post_saturated_steps: u64,
    /// IK ticks whose wanted motion would have lifted a wheel off its post.
    pub lift_off_ticks: u64,
    /// Body heave.
    pub heave: RigAxis,
    /// Body roll.
    pub roll: RigAxis,
    /// Body pitch.
    pub pitch: RigAxis,
    /// The series (for `rig.csv` and the plot).
    #[serde(skip)]
    pub series: RigSeries,
}

/// The header line of `rig.csv`.
pub const RIG_CSV_HEADER: &str = "t_s,wanted_heave_m,wanted_roll_rad,wanted_pitch_rad,target_heave_m,target_roll_rad,target_pitch_rad,achieved_heave_m,achieved_roll_rad,achieved_pitch_rad,ideal_heave_m,ideal_roll_rad,ideal_pitch_rad,post1_m,post2_m,post3_m,post4_m";

/// Write `rig.csv` (one row per recorded tick) to `out`.
pub fn write_rig_csv(series: &RigSeries, out: &mut dyn std::io::Write) -> std::io::Result<()> {
    writeln!(out, "{RIG_CSV_HEADER}")?;
    for i in 0..series.t_s.len() {
        write!(out, "{}", series.t_s[i])?;
        let rows = [
            &series.wanted[i],
            &series.target[i],
            &series.achieved[i],
            &series.ideal[i],
        ];
        for value in rows.iter().flat_map(|r| r.iter()).chain(&series.posts_m[i]) {
            write!(out, ",{value}")?;
        }
        writeln!(out)?;
    }
    Ok(())
}
