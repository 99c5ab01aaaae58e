//! # road-report
//!
//! Ride comfort on an ISO 8608 road at a constant speed. The chain:
//!
//! ```text
//! road (both tracks, rear axle one wheelbase behind) → seven-DOF body (efds_ride::comfort7)
//!   → seat point on the body = seat base → seated human (ISO 5982) → head
//! ```
//!
//! "Seat" acceleration is the vertical acceleration of the seat point on the seven-DOF
//! body (0.35 m behind and left of the centre of gravity): the seat base the driver's
//! model sits on, where a seat-pad accelerometer of ISO 2631 would sit. It includes the
//! body's heave and the pitch and roll at the seat's lever arms, which a quarter car cannot
//! give; the quarter car of Table 3.8 on the left track is reported alongside as the
//! textbook reference. "Head" is the head mass of the seated human driven by that seat.
//!
//! With a rig (`RideOptions::rig`), the same road is also played through the four-post rig
//! (docs/four-post-rig.md): the body motion the car has on the road is the wanted motion of
//! the inverse comfort model (efds_ride::inverse4post), its four post heights go to four
//! hydraulic posts (efds_ride::hydraulic, each carrying its corner's static weight, with or
//! without velocity feed-forward), and a second seven-DOF body stands on the posts'
//! achieved heights, with its own seat and seated human: seat and head on the rig against
//! seat and head on the road.
//!
//! The run: 5 s of warm-up on the road before the recorded window (so that the start from
//! rest has died out; the profile is used without fade-in), then `duration_s` at the 1 ms
//! model step. Spectra are Welch estimates with 10 s segments (0.1 Hz bins), or an eighth of
//! the run if shorter. The vibration level sums the spectrum's intensity over 0.5–80 Hz
//! (efds_ride::vibration).

pub mod bode;
pub mod plot;

use std::io::Write;
use std::path::Path;

use efds_replay::rig::RigAxis;
use efds_ride::comfort7::{ComfortModel, ComfortParams};
use efds_ride::human::{HumanParams, SeatMotion, SeatedHuman};
use efds_ride::hydraulic::PostActuatorParams;
use efds_ride::inverse4post::{BodyMotion, InverseComfort, InverseError};
use efds_ride::quarter_car::{QuarterCar, QuarterCarParams};
use efds_ride::rig4post::FourPostRig;
use efds_ride::road::{
    IsoProfileSpec, IsoRoad, RoadClass, RoadError, REFERENCE_SPATIAL_FREQUENCY_CYC_M,
};
use efds_ride::spectrum::{welch, Spectrum, SpectrumError};
use efds_ride::surface::{RoadSurface, RoadTrack};
use efds_ride::vibration::VibrationLevel;
use serde::Serialize;

/// The model step, s.
pub const STEP_S: f64 = 0.001;
/// Warm-up before the recorded window, s.
pub const WARM_UP_S: f64 = 5.0;
/// The longest Welch segment, s.
pub const SEGMENT_S: f64 = 10.0;
/// The bands of the spectrum summary, Hz.
pub const BANDS_HZ: [(f64, f64); 3] = [(0.5, 2.0), (2.0, 8.0), (8.0, 30.0)];

/// Why a report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// An option is out of range.
    #[error("{name} = {value} is not allowed: expected {allowed}")]
    Invalid {
        /// The option.
        name: &'static str,
        /// The value.
        value: String,
        /// What is allowed.
        allowed: &'static str,
    },
    /// The road could not be built.
    #[error(transparent)]
    Road(#[from] RoadError),
    /// A spectrum could not be estimated.
    #[error(transparent)]
    Spectrum(#[from] SpectrumError),
    /// The four-post rig could not be built or stepped.
    #[error("the four-post rig: {0}")]
    Rig(#[from] InverseError),
    /// The profile CSV could not be written.
    #[error("cannot write the profile CSV {path}: {source}")]
    Csv {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
}

/// Whether the road is also played through the four-post rig.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum RigMode {
    /// The road model only.
    #[default]
    Off,
    /// The rig's posts in their PI loops, as the dissertation built them.
    Posts,
    /// The posts with velocity feed-forward.
    PostsFeedforward,
}

/// What to simulate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RideOptions {
    /// The road class.
    pub class: RoadClass,
    /// Constant speed, m/s.
    pub speed_m_s: f64,
    /// Length of the recorded window, s.
    pub duration_s: f64,
    /// Seed of the profile.
    pub seed: u64,
    /// Also through the four-post rig.
    pub rig: RigMode,
}

impl RideOptions {
    /// Check the ranges.
    pub fn validate(&self) -> Result<(), ReportError> {
        if !(self.speed_m_s.is_finite() && self.speed_m_s > 0.0 && self.speed_m_s <= 70.0) {
            return Err(ReportError::Invalid {
                name: "--speed-m-s",
                value: self.speed_m_s.to_string(),
                allowed: "a speed greater than 0 and at most 70 m/s",
            });
        }
        if !(self.duration_s.is_finite() && self.duration_s >= 10.0 && self.duration_s <= 3600.0) {
            return Err(ReportError::Invalid {
                name: "--duration-s",
                value: self.duration_s.to_string(),
                allowed: "a duration from 10 to 3600 s",
            });
        }
        Ok(())
    }
}

/// The time series of one run, at the model step, over the recorded window.
#[derive(Debug, Clone, Default)]
pub struct RideRun {
    /// Time from the start of the window, s.
    pub t_s: Vec<f64>,
    /// Distance of the front axle, m.
    pub x_m: Vec<f64>,
    /// Left track height under the front axle, m.
    pub z_left_m: Vec<f64>,
    /// Right track height under the front axle, m.
    pub z_right_m: Vec<f64>,
    /// Seat-point vertical acceleration, m/s².
    pub seat_m_s2: Vec<f64>,
    /// Head vertical acceleration, m/s².
    pub head_m_s2: Vec<f64>,
    /// Quarter-car body acceleration (left track), m/s².
    pub quarter_car_m_s2: Vec<f64>,
    /// On the rig (empty without one): seat-point vertical acceleration, m/s².
    pub rig_seat_m_s2: Vec<f64>,
    /// On the rig: head vertical acceleration, m/s².
    pub rig_head_m_s2: Vec<f64>,
    /// On the rig, over the window: the largest |wanted − achieved| post height, m.
    pub rig_post_error_max_m: f64,
    /// On the rig: controller steps of any post at the ±1 V limit (warm-up included).
    pub rig_saturated_steps: u64,
    /// On the rig: steps whose wanted motion would lift a wheel off its post.
    pub rig_lift_off_steps: u64,
    /// On the rig, every [`RIG_BODY_EVERY_STEPS`] steps of the window: the road car's body
    /// (heave m, roll rad, pitch rad), wanted of the rig's car.
    pub rig_body_wanted: Vec<[f64; 3]>,
    /// The same of the rig's car, achieved.
    pub rig_body_achieved: Vec<[f64; 3]>,
}

/// The body motion on the rig is compared every this many model steps (10 ms).
pub const RIG_BODY_EVERY_STEPS: usize = 10;

/// The four-post rig under the road model's car: inverse model, then the rig (posts and
/// the car on them) with the seated human on its seat.
struct RigChain {
    inverse: InverseComfort,
    rig: FourPostRig,
    human: SeatedHuman,
    seat_before: SeatMotion,
}

impl RigChain {
    fn new(mode: RigMode) -> Result<Option<Self>, ReportError> {
        let params = ComfortParams::default();
        let post_params = PostActuatorParams {
            velocity_feedforward_gain: if mode == RigMode::PostsFeedforward {
                1.0
            } else {
                0.0
            },
            ..PostActuatorParams::default()
        };
        let inverse = match mode {
            RigMode::Off => return Ok(None),
            _ => InverseComfort::new(params)?,
        };
        Ok(Some(Self {
            inverse,
            rig: FourPostRig::new(params, post_params),
            human: SeatedHuman::new(HumanParams::default()),
            seat_before: SeatMotion::default(),
        }))
    }

    /// The rig's car.
    fn body(&self) -> &ComfortModel {
        self.rig.car()
    }

    /// One step: the road car's motion wanted of the rig car. Returns the largest
    /// |wanted − achieved| post height of the step.
    fn step(&mut self, road_car: &ComfortModel) -> Result<f64, ReportError> {
        let wanted_posts = self.inverse.step(&BodyMotion::of(road_car), STEP_S)?;
        let achieved = self.rig.step(wanted_posts, STEP_S);
        let error_m = (0..4).fold(0.0_f64, |e, i| e.max((wanted_posts[i] - achieved[i]).abs()));
        let seat = self.rig.car().seat();
        let seat_now = SeatMotion {
            displacement_m: seat.displacement_m,
            velocity_m_s: seat.velocity_m_s,
        };
        self.human.step(self.seat_before, seat_now, STEP_S);
        self.seat_before = seat_now;
        Ok(error_m)
    }

    fn saturated_steps(&self) -> u64 {
        self.rig.saturated_steps()
    }
}

/// Build the profile of `options` (no fade-in: the warm-up covers the start).
pub fn road_of(options: &RideOptions) -> Result<IsoRoad, ReportError> {
    Ok(IsoRoad::new(
        options.class,
        options.seed,
        0.0,
        0.0,
        IsoProfileSpec::default(),
    )?)
}

/// Drive the chain over `road` at the options' speed: warm-up, then the recorded window.
pub fn simulate(road: &dyn RoadSurface, options: &RideOptions) -> Result<RideRun, ReportError> {
    let speed = options.speed_m_s;
    let mut body = ComfortModel::new(ComfortParams::default());
    let mut human = SeatedHuman::new(HumanParams::default());
    let mut quarter_car = QuarterCar::new(QuarterCarParams::default());
    let warm_up_steps = (WARM_UP_S / STEP_S).round() as usize;
    let steps = (options.duration_s / STEP_S).round() as usize;
    let mut run = RideRun::default();
    for series in [
        &mut run.t_s,
        &mut run.x_m,
        &mut run.z_left_m,
        &mut run.z_right_m,
        &mut run.seat_m_s2,
        &mut run.head_m_s2,
        &mut run.quarter_car_m_s2,
    ] {
        series.reserve(steps + 1);
    }
    let mut rig = RigChain::new(options.rig)?;
    if rig.is_some() {
        run.rig_seat_m_s2.reserve(steps + 1);
        run.rig_head_m_s2.reserve(steps + 1);
    }
    let mut seat_before = SeatMotion::default();
    // Step j goes from x(j) to x(j + 1), x(j) = u·j·dt; the window starts at j = 0.
    for k in 0..warm_up_steps + steps {
        let j = k as f64 - warm_up_steps as f64;
        let x_m = speed * j * STEP_S;
        let x_next_m = speed * (j + 1.0) * STEP_S;
        body.step(road, x_m, speed, STEP_S);
        let seat = body.seat();
        let seat_now = SeatMotion {
            displacement_m: seat.displacement_m,
            velocity_m_s: seat.velocity_m_s,
        };
        human.step(seat_before, seat_now, STEP_S);
        seat_before = seat_now;
        quarter_car.step(
            road.height_m(RoadTrack::Left, x_m),
            road.height_m(RoadTrack::Left, x_next_m),
            STEP_S,
        );
        let rig_error_m = match rig.as_mut() {
            Some(rig) => Some(rig.step(&body)?),
            None => None,
        };
        if k + 1 >= warm_up_steps {
            if let (Some(rig), Some(error_m)) = (rig.as_ref(), rig_error_m) {
                run.rig_seat_m_s2.push(rig.body().seat().acceleration_m_s2);
                run.rig_head_m_s2.push(rig.human.head_acceleration_m_s2());
                run.rig_post_error_max_m = run.rig_post_error_max_m.max(error_m);
                if (k + 1 - warm_up_steps).is_multiple_of(RIG_BODY_EVERY_STEPS) {
                    let achieved = rig.body();
                    run.rig_body_wanted
                        .push([body.heave_m(), body.roll_rad(), body.pitch_rad()]);
                    run.rig_body_achieved.push([
                        achieved.heave_m(),
                        achieved.roll_rad(),
                        achieved.pitch_rad(),
                    ]);
                }
            }
            let t_s = (j + 1.0) * STEP_S;
            run.t_s.push(t_s);
            run.x_m.push(x_next_m);
            run.z_left_m.push(road.height_m(RoadTrack::Left, x_next_m));
            run.z_right_m
                .push(road.height_m(RoadTrack::Right, x_next_m));
            run.seat_m_s2.push(seat.acceleration_m_s2);
            run.head_m_s2.push(human.head_acceleration_m_s2());
            run.quarter_car_m_s2
                .push(quarter_car.body_acceleration_m_s2());
        }
    }
    if let Some(rig) = &rig {
        run.rig_saturated_steps = rig.saturated_steps();
        run.rig_lift_off_steps = rig.inverse.lift_off_steps();
    }
    Ok(run)
}

/// The rms of a band of a spectrum.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BandRms {
    /// Lower edge, Hz.
    pub from_hz: f64,
    /// Upper edge, Hz.
    pub to_hz: f64,
    /// rms in the band, m/s².
    pub rms_m_s2: f64,
}

/// The summary of one acceleration signal.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AccelerationSummary {
    /// rms of the signal (its mean removed), m/s².
    pub rms_m_s2: f64,
    /// Largest PSD in 0.5–30 Hz: its frequency, Hz.
    pub peak_frequency_hz: f64,
    /// … and its value, (m/s²)²/Hz.
    pub peak_psd_m2_s4_hz: f64,
    /// rms per band.
    pub bands: Vec<BandRms>,
    /// Vibration intensity z, cm²/s³.
    pub intensity_cm2_s3: f64,
    /// Vibration level, pal.
    pub pal: f64,
    /// Vibration level, vibrar.
    pub vibrar: f64,
    /// DIN 4150 category.
    pub din_4150: String,
}

/// The road as measured from the recorded front-axle heights.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RoadCheck {
    /// Class Gd(n0), m³.
    pub class_gd_n0_m3: f64,
    /// Welch estimate of Gd(n0) from the left track, mean of G(n)·(n/n0)² over 0.05–1 cycles/m, m³.
    pub estimated_gd_n0_m3: f64,
    /// Log-log slope of the estimate over 0.05–1 cycles/m (ISO: −2).
    pub slope: f64,
    /// rms height of the left track, m.
    pub rms_height_m: f64,
}

/// The report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// Class letter.
    pub class: String,
    /// Speed, m/s.
    pub speed_m_s: f64,
    /// Recorded window, s.
    pub duration_s: f64,
    /// Seed.
    pub seed: u64,
    /// Distance travelled in the window, m.
    pub distance_m: f64,
    /// The period of the profile, m (a longer run repeats the road).
    pub profile_period_m: f64,
    /// The road check.
    pub road: RoadCheck,
    /// Seat point on the seven-DOF body.
    pub seat: AccelerationSummary,
    /// Head of the seated human.
    pub head: AccelerationSummary,
    /// Quarter-car body (reference).
    pub quarter_car_body: AccelerationSummary,
    /// The same road through the four-post rig, when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rig: Option<RigReport>,
}

/// Seat and head on the four-post rig, against the road model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RigReport {
    /// Which rig.
    pub mode: RigMode,
    /// Seat point on the car on the posts.
    pub seat: AccelerationSummary,
    /// Head of the seated human on that seat.
    pub head: AccelerationSummary,
    /// Seat rms on the rig / on the road.
    pub seat_rms_ratio: f64,
    /// Head rms on the rig / on the road.
    pub head_rms_ratio: f64,
    /// The largest |wanted − achieved| post height over the window, m.
    pub post_error_max_m: f64,
    /// Controller steps of any post at the ±1 V limit.
    pub saturated_steps: u64,
    /// Steps whose wanted motion would lift a wheel off its post.
    pub lift_off_steps: u64,
    /// The car body on the rig against the road car's (the wanted motion): heave.
    pub body_heave: RigAxis,
    /// Roll.
    pub body_roll: RigAxis,
    /// Pitch.
    pub body_pitch: RigAxis,
}

/// Spectra of a run: seat, head, quarter car (time, Hz) and the road (space, cycles/m).
#[derive(Debug, Clone)]
pub struct RunSpectra {
    /// Seat.
    pub seat: Spectrum,
    /// Head.
    pub head: Spectrum,
    /// Quarter car body.
    pub quarter_car: Spectrum,
    /// Left track in space.
    pub road: Spectrum,
    /// Seat and head on the rig, when there is one.
    pub rig: Option<(Spectrum, Spectrum)>,
}

fn rms(values: &[f64]) -> f64 {
    let mean = values.iter().sum::<f64>() / values.len().max(1) as f64;
    (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / values.len().max(1) as f64).sqrt()
}

/// Welch spectra of a run at `speed_m_s`.
pub fn spectra(run: &RideRun, speed_m_s: f64) -> Result<RunSpectra, ReportError> {
    let fs = 1.0 / STEP_S;
    let segment = ((SEGMENT_S / STEP_S) as usize)
        .min(run.t_s.len() / 8)
        .max(8);
    let seat = welch(&run.seat_m_s2, fs, segment)?;
    let head = welch(&run.head_m_s2, fs, segment)?;
    let quarter_car = welch(&run.quarter_car_m_s2, fs, segment)?;
    let road_time = welch(&run.z_left_m, fs, segment)?;
    let road = Spectrum {
        frequency: road_time.frequency.iter().map(|f| f / speed_m_s).collect(),
        psd: road_time.psd.iter().map(|p| p * speed_m_s).collect(),
        segments: road_time.segments,
    };
    let rig = if run.rig_seat_m_s2.is_empty() {
        None
    } else {
        Some((
            welch(&run.rig_seat_m_s2, fs, segment)?,
            welch(&run.rig_head_m_s2, fs, segment)?,
        ))
    };
    Ok(RunSpectra {
        seat,
        head,
        quarter_car,
        road,
        rig,
    })
}

fn summary(values: &[f64], spectrum: &Spectrum) -> AccelerationSummary {
    let (peak_frequency_hz, peak_psd_m2_s4_hz) = spectrum.peak(0.5, 30.0).unwrap_or((0.0, 0.0));
    let level = VibrationLevel::of_acceleration_spectrum(spectrum);
    AccelerationSummary {
        rms_m_s2: rms(values),
        peak_frequency_hz,
        peak_psd_m2_s4_hz,
        bands: BANDS_HZ
            .iter()
            .map(|&(from_hz, to_hz)| BandRms {
                from_hz,
                to_hz,
                rms_m_s2: spectrum.band_power(from_hz, to_hz).sqrt(),
            })
            .collect(),
        intensity_cm2_s3: level.intensity_cm2_s3,
        pal: level.pal,
        vibrar: level.vibrar,
        din_4150: level.category.label().to_string(),
    }
}

/// The report of a run.
pub fn report(options: &RideOptions, run: &RideRun, spectra: &RunSpectra) -> Report {
    let n0 = REFERENCE_SPATIAL_FREQUENCY_CYC_M;
    let band: Vec<f64> = spectra
        .road
        .band(0.05, 1.0)
        .map(|(n, g)| g * (n / n0).powi(2))
        .collect();
    let estimated_gd_n0_m3 = band.iter().sum::<f64>() / band.len().max(1) as f64;
    Report {
        class: format!("{:?}", options.class),
        speed_m_s: options.speed_m_s,
        duration_s: options.duration_s,
        seed: options.seed,
        distance_m: options.speed_m_s * options.duration_s,
        profile_period_m: IsoProfileSpec::default().period_m(),
        road: RoadCheck {
            class_gd_n0_m3: options.class.gd_n0_m3(),
            estimated_gd_n0_m3,
            slope: spectra.road.log_log_slope(0.05, 1.0).unwrap_or(f64::NAN),
            rms_height_m: rms(&run.z_left_m),
        },
        seat: summary(&run.seat_m_s2, &spectra.seat),
        head: summary(&run.head_m_s2, &spectra.head),
        quarter_car_body: summary(&run.quarter_car_m_s2, &spectra.quarter_car),
        rig: spectra.rig.as_ref().map(|(seat, head)| {
            let seat = summary(&run.rig_seat_m_s2, seat);
            let head = summary(&run.rig_head_m_s2, head);
            RigReport {
                mode: options.rig,
                seat_rms_ratio: seat.rms_m_s2 / rms(&run.seat_m_s2).max(f64::MIN_POSITIVE),
                head_rms_ratio: head.rms_m_s2 / rms(&run.head_m_s2).max(f64::MIN_POSITIVE),
                seat,
                head,
                post_error_max_m: run.rig_post_error_max_m,
                saturated_steps: run.rig_saturated_steps,
                lift_off_steps: run.rig_lift_off_steps,
                body_heave: body_axis(run, 0, "m"),
                body_roll: body_axis(run, 1, "rad"),
                body_pitch: body_axis(run, 2, "rad"),
            }
        }),
    }
}

/// One axis of the rig's body against the road car's (the inverse model's target is the
/// wanted motion itself here: no filter).
fn body_axis(run: &RideRun, k: usize, unit: &'static str) -> RigAxis {
    let column = |v: &[[f64; 3]]| v.iter().map(|x| x[k]).collect::<Vec<f64>>();
    let wanted = column(&run.rig_body_wanted);
    RigAxis::compute(
        unit,
        &wanted,
        &wanted,
        &column(&run.rig_body_achieved),
        None,
        STEP_S * RIG_BODY_EVERY_STEPS as f64,
    )
}

/// Write `t_s, x_m, z_left_m, z_right_m` at the model step.
pub fn write_profile_csv(run: &RideRun, path: &Path) -> Result<(), ReportError> {
    let fail = |source| ReportError::Csv {
        path: path.display().to_string(),
        source,
    };
    let file = std::fs::File::create(path).map_err(fail)?;
    let mut out = std::io::BufWriter::new(file);
    writeln!(out, "t_s,x_m,z_left_m,z_right_m").map_err(fail)?;
    for i in 0..run.t_s.len() {
        writeln!(
            out,
            "{:.3},{:.6},{:.9},{:.9}",
            run.t_s[i], run.x_m[i], run.z_left_m[i], run.z_right_m[i]
        )
        .map_err(fail)?;
    }
    out.flush().map_err(fail)
}

/// The report as text.
pub fn text(report: &Report) -> String {
    let mut out = String::new();
    let road = &report.road;
    out.push_str(&format!(
        "road-report: ISO 8608 class {} (Gd(n0) = {:.3e} m³), seed {}, {:.2} m/s for {:.1} s ({:.0} m; profile period {:.0} m)\n",
        report.class, road.class_gd_n0_m3, report.seed, report.speed_m_s, report.duration_s, report.distance_m, report.profile_period_m
    ));
    out.push_str(&format!(
        "road check (left track, Welch): Gd(n0) {:.3e} m³ ({:+.1} % of the class), slope {:.2} over 0.05–1 cycles/m, rms height {:.2} mm\n",
        road.estimated_gd_n0_m3,
        100.0 * (road.estimated_gd_n0_m3 / road.class_gd_n0_m3 - 1.0),
        road.slope,
        road.rms_height_m * 1000.0
    ));
    let mut rows = vec![
        ("seat (seven-DOF body at the seat)", &report.seat),
        ("head (ISO 5982 seated human)", &report.head),
        ("quarter-car body (reference)", &report.quarter_car_body),
    ];
    if let Some(rig) = &report.rig {
        rows.push(("seat on the four-post rig", &rig.seat));
        rows.push(("head on the four-post rig", &rig.head));
    }
    for (name, s) in rows {
        out.push_str(&format!(
            "{name}: vertical acceleration rms {:.3} m/s²; PSD peak {:.3e} (m/s²)²/Hz at {:.2} Hz; band rms",
            s.rms_m_s2, s.peak_psd_m2_s4_hz, s.peak_frequency_hz
        ));
        for band in &s.bands {
            out.push_str(&format!(
                " {}–{} Hz {:.3}",
                band.from_hz, band.to_hz, band.rms_m_s2
            ));
        }
        out.push_str(&format!(
            " m/s²\n    vibration level {:.1} pal, {:.1} vibrar (z = {:.3} cm²/s³): {}\n",
            s.pal, s.vibrar, s.intensity_cm2_s3, s.din_4150
        ));
    }
    if let Some(rig) = &report.rig {
        out.push_str(&format!(
            "four-post rig ({}): seat rms {:.0} % and head rms {:.0} % of the road's; posts up to {:.1} mm from the wanted height, {} controller steps at ±1 V, {} steps that would lift a wheel\n",
            match rig.mode {
                RigMode::PostsFeedforward => "posts with velocity feed-forward",
                _ => "posts in their PI loops",
            },
            100.0 * rig.seat_rms_ratio,
            100.0 * rig.head_rms_ratio,
            rig.post_error_max_m * 1e3,
            rig.saturated_steps,
            rig.lift_off_steps
        ));
        let percent =
            |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{:.0} %", 100.0 * v));
        let seconds = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.3} s"));
        out.push_str(&format!(
            "body on the rig against the road car: heave rms error {:.2} mm ({} of the road's), amplitude {}, delay {}; roll {:.3} deg ({}), amplitude {}, delay {}; pitch {:.3} deg ({}), amplitude {}, delay {}\n",
            rig.body_heave.rmse * 1e3,
            percent(rig.body_heave.relative_rmse),
            percent(rig.body_heave.amplitude_ratio),
            seconds(rig.body_heave.delay_s),
            rig.body_roll.rmse.to_degrees(),
            percent(rig.body_roll.relative_rmse),
            percent(rig.body_roll.amplitude_ratio),
            seconds(rig.body_roll.delay_s),
            rig.body_pitch.rmse.to_degrees(),
            percent(rig.body_pitch.relative_rmse),
            percent(rig.body_pitch.amplitude_ratio),
            seconds(rig.body_pitch.delay_s),
        ));
    }
    out
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use efds_ride::road::TabulatedRoad;

    fn options(class: RoadClass) -> RideOptions {
        RideOptions {
            class,
            speed_m_s: 20.0,
            duration_s: 20.0,
            seed: 4,
            rig: RigMode::Off,
        }
    }

    /// Seat rms on the rig over seat rms on the road, and the posts' saturated steps.
    fn rig_ratio(class: RoadClass, rig: RigMode) -> RigReport {
        let options = RideOptions {
            rig,
            ..options(class)
        };
        let road = road_of(&options).unwrap();
        let run = simulate(&road, &options).unwrap();
        let spectra = spectra(&run, options.speed_m_s).unwrap();
        let report = report(&options, &run, &spectra);
        let rig_report = report.rig.clone().expect("a rig report");
        assert_eq!(run.rig_seat_m_s2.len(), run.seat_m_s2.len());
        assert_eq!(rig_report.lift_off_steps, 0);
        println!("{}", text(&report));
        rig_report
    }

    /// 20 m/s through the rig. The posts in their PI loops (≈ 1 Hz) reproduce well under
    /// half of the seat's rms on any road (they cannot follow its content above their
    /// bandwidth). With velocity feed-forward a smooth class A road comes through whole
    /// (within 10 %), while on class C the valve saturates and the rig stays as far off
    /// as without: the dissertation's "usable for slow road input", and what compensation
    /// can and cannot do. The body's heave says the same: without feed-forward the rig's
    /// car misses almost half of the road car's heave (RMS error over RMS) and lags it by
    /// more than 0.1 s; with it on class A the error falls below 15 % and the lag to a
    /// sample or two; on class C it stays where it was. Without a rig the report has none.
    #[test]
    fn the_rig_reproduces_the_seat_vibration_of_small_road_input_only_with_feed_forward() {
        let plain = rig_ratio(RoadClass::A, RigMode::Posts);
        let compensated = rig_ratio(RoadClass::A, RigMode::PostsFeedforward);
        let rough = rig_ratio(RoadClass::C, RigMode::PostsFeedforward);
        let (plain_a, saturated_plain) = (plain.seat_rms_ratio, plain.saturated_steps);
        let compensated_a = compensated.seat_rms_ratio;
        let (compensated_c, saturated_c) = (rough.seat_rms_ratio, rough.saturated_steps);
        let heave_error = |r: &RigReport| r.body_heave.relative_rmse.unwrap();
        assert!(heave_error(&plain) > 0.3, "{:?}", plain.body_heave);
        assert!(
            plain.body_heave.delay_s.unwrap() > 0.1,
            "{:?}",
            plain.body_heave
        );
        assert!(
            heave_error(&compensated) < 0.15,
            "{:?}",
            compensated.body_heave
        );
        assert!(
            compensated.body_heave.delay_s.unwrap() <= 0.02,
            "{:?}",
            compensated.body_heave
        );
        assert!(heave_error(&rough) > 0.3, "{:?}", rough.body_heave);
        assert!(plain_a < 0.6, "class A plain {plain_a}");
        assert_eq!(saturated_plain, 0);
        assert!(
            (compensated_a - 1.0).abs() < 0.1,
            "class A with feed-forward {compensated_a}"
        );
        assert!(
            compensated_c < 0.6,
            "class C with feed-forward {compensated_c}"
        );
        assert!(saturated_c > 0);
        let off = RideOptions {
            duration_s: 10.0,
            ..options(RoadClass::A)
        };
        let road = road_of(&off).unwrap();
        let run = simulate(&road, &off).unwrap();
        let spectra = spectra(&run, off.speed_m_s).unwrap();
        assert!(report(&off, &run, &spectra).rig.is_none() && run.rig_seat_m_s2.is_empty());
    }

    #[test]
    fn the_chain_is_linear_four_times_the_road_four_times_the_acceleration() {
        // Class C has 16 × the PSD of class A: with the same seed every amplitude is 4 ×
        // (same phases), so every acceleration is 4 × and the level 10·log10(16) = 12.04 pal
        // higher, as long as the tyres stay on the road (at 20 m/s on class E they lift off
        // now and then, and the ratio drops to 3.9). The body's exact rotation (sin, cos,
        // the velocity-squared terms at the seat) is the only other nonlinearity: angles of
        // a few mrad, so 0.5 % on the ratio and 0.05 pal.
        let runs: Vec<(RideRun, Report)> = [RoadClass::A, RoadClass::C]
            .into_iter()
            .map(|class| {
                let options = options(class);
                let road = road_of(&options).unwrap();
                let run = simulate(&road, &options).unwrap();
                let spectra = spectra(&run, options.speed_m_s).unwrap();
                let report = report(&options, &run, &spectra);
                (run, report)
            })
            .collect();
        let (a, c) = (&runs[0].1, &runs[1].1);
        println!("{}{}", text(a), text(c));
        for (low, high) in [(&a.seat, &c.seat), (&a.head, &c.head)] {
            assert!(
                (high.rms_m_s2 / low.rms_m_s2 / 4.0 - 1.0).abs() < 5e-3,
                "{} {}",
                low.rms_m_s2,
                high.rms_m_s2
            );
            assert!(
                (high.pal - low.pal - 12.041).abs() < 0.05,
                "{} {}",
                low.pal,
                high.pal
            );
        }
        // The recorded road is the class's, within the ±15 % of the road tests.
        for r in [a, c] {
            assert!(
                (r.road.estimated_gd_n0_m3 / r.road.class_gd_n0_m3 - 1.0).abs() < 0.15,
                "{:?}",
                r.road
            );
            assert!((r.road.slope + 2.0).abs() < 0.25, "{:?}", r.road);
        }
        // The seat sits on a body that rides at ≈ 1 Hz: its spectrum peaks below the wheel hop.
        assert!(c.seat.peak_frequency_hz < 12.0, "{:?}", c.seat);
        assert_eq!(runs[0].0.t_s.len(), 20_001);
    }

    #[test]
    fn the_profile_csv_plays_back_the_recorded_road() {
        let options = RideOptions {
            duration_s: 10.0,
            ..options(RoadClass::D)
        };
        let road = road_of(&options).unwrap();
        let run = simulate(&road, &options).unwrap();
        let dir = std::env::temp_dir().join(format!("road-report-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("profile.csv");
        write_profile_csv(&run, &path).unwrap();
        let played = TabulatedRoad::from_csv_path(&path).unwrap();
        assert_eq!(played.len(), run.t_s.len());
        assert!((played.spacing_m() - options.speed_m_s * STEP_S).abs() < 1e-9);
        for x in [3.0, 77.7, 150.01] {
            for track in [RoadTrack::Left, RoadTrack::Right] {
                let played_m = played.height_m(track, x);
                let original_m = road.height_m(track, x);
                // Linear interpolation at 0.02 m of a profile tabulated at 0.05 m: exact to
                // the 1e-9 m of the CSV and the curvature between samples.
                assert!(
                    (played_m - original_m).abs() < 2e-4,
                    "{x}: {played_m} vs {original_m}"
                );
            }
        }
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.starts_with("t_s,x_m,z_left_m,z_right_m\n0.000,0.000000,"),
            "{}",
            &text[..80]
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn out_of_range_options_are_named() {
        let bad_speed = RideOptions {
            speed_m_s: 0.0,
            ..options(RoadClass::A)
        };
        assert!(bad_speed
            .validate()
            .unwrap_err()
            .to_string()
            .contains("--speed-m-s = 0"));
        let bad_duration = RideOptions {
            duration_s: 1.0,
            ..options(RoadClass::A)
        };
        assert!(bad_duration
            .validate()
            .unwrap_err()
            .to_string()
            .contains("--duration-s = 1"));
        assert!(options(RoadClass::A).validate().is_ok());
    }
}
