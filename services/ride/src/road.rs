//! Road profiles (docs/models.md §3): the ISO 8608 random road of a class A–H, the sinusoidal
//! obstacle of eq. 3.20 laid out in space, a recorded profile played back from CSV, and
//! [`Road`], their sum, which is what a vehicle model samples.
//!
//! ## The random profile and why it is built this way
//!
//! The dissertation's shaping filter (eq. 3.26) is misprinted; docs/models.md §3 asks for a
//! profile whose PSD really is the class's. [`IsoRoad`] is synthesised once, at
//! construction, by one inverse FFT per track: every spatial-frequency bin
//! `n_k = k/(N·Δx)`, k = 1 … N/2 − 1, gets the exact amplitude `sqrt(2·G(n_k)·Δn)` and a
//! random phase (ChaCha8 from the seed), with the target PSD of docs/models.md
//!
//! ```text
//! G(n) = Gd(n0)·n0² / (n² + n00²),   n0 = 0.1 cycles/m, n00 = 0.011 cycles/m,
//! ```
//!
//! which is ISO 8608's `Gd(n0)·(n/n0)^−2` above n00 and flattens below it (so that the
//! variance is finite). Because every amplitude is exact, the profile's variance is exactly
//! the band-limited integral of G from `1/(N·Δx)` to the Nyquist frequency `1/(2·Δx)`
//! ([`band_variance_m2`]), within 0.3 % of the closed form `π·Gd(n0)·n0²/(2·n00)`
//! ([`closed_form_variance_m2`]); the heights are Gaussian by the central limit theorem
//! over ~10⁵ components.
//!
//! - Spacing Δx = 0.05 m (content up to 10 cycles/m, wavelengths down to 0.1 m, about the
//!   tyre's contact length, which filters shorter ones out anyway), N = 2²⁰ samples per track:
//!   the profile is periodic with a period of 52.4 km (29 min at 30 m/s), and holds
//!   2 × 4 MiB of `f32` heights (ample precision: 1e-7 of the height). Building it takes
//!   two FFTs of 2²⁰ points, ≈ 0.13 s in a release build on this machine; do it before the loop.
//! - [`RoadSurface::height_m`] interpolates linearly between samples: O(1), no allocation,
//!   no branch that can panic; any distance is valid (also negative: the rear wheels start
//!   at −wheelbase; the index wraps by a mask on the power-of-two length). A non-finite
//!   distance gives a non-finite height, a fault the vehicle's checks see, not a panic.
//! - The profile rises from 0 to full height over `fade_in_m` (a half-cosine ramp on
//!   0 ≤ x ≤ fade_in_m, and 0 before the start) so that a vehicle starts on level ground.
//! - Left and right tracks: both have the exact PSD. With `track_correlation` ρ the phase of
//!   each right-track bin is the left one's plus a random δ_k uniform on [−Δ, Δ] with
//!   sin(Δ)/Δ = ρ, so that the expected correlation coefficient is ρ at every wavelength
//!   (ρ = 0: independent tracks, as docs/models.md; ρ = 1: identical).

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rustfft::{num_complex::Complex, FftPlanner};

use crate::surface::{RoadSurface, RoadTrack};

/// ISO 8608 reference spatial frequency n0, cycles/m.
pub const REFERENCE_SPATIAL_FREQUENCY_CYC_M: f64 = 0.1;
/// Low cut-off n00 of the target PSD (docs/models.md §3), cycles/m.
pub const LOW_CUT_OFF_CYC_M: f64 = 0.011;

/// An ISO 8608 road class.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RoadClass {
    /// Very good.
    A,
    /// Good.
    B,
    /// Average.
    C,
    /// Poor.
    D,
    /// Very poor.
    E,
    /// F.
    F,
    /// G.
    G,
    /// H.
    H,
}

impl RoadClass {
    /// Every class, A to H.
    pub const ALL: [RoadClass; 8] = [
        RoadClass::A,
        RoadClass::B,
        RoadClass::C,
        RoadClass::D,
        RoadClass::E,
        RoadClass::F,
        RoadClass::G,
        RoadClass::H,
    ];

    /// The geometric-mean displacement PSD at n0, Gd(n0), m³ (16e-6 for A, ×4 per class).
    pub fn gd_n0_m3(self) -> f64 {
        let index = RoadClass::ALL
            .iter()
            .position(|class| *class == self)
            .unwrap_or(0);
        16.0e-6 * 4f64.powi(index as i32)
    }

    /// The class of a letter "A" … "H" (either case).
    pub fn from_letter(letter: &str) -> Option<RoadClass> {
        let upper = letter.trim().to_ascii_uppercase();
        RoadClass::ALL
            .iter()
            .copied()
            .find(|class| format!("{class:?}") == upper)
    }
}

/// Why a road could not be built.
#[derive(Debug, thiserror::Error)]
pub enum RoadError {
    /// A parameter is out of range.
    #[error("road parameter `{name}` = {value} is not allowed: expected {allowed}")]
    Invalid {
        /// The parameter.
        name: &'static str,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: &'static str,
    },
    /// A profile file could not be read.
    #[error("cannot read road profile {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A profile file has a line that is not a profile sample.
    #[error("road profile {origin}, line {line}: {message}")]
    Csv {
        /// The file (or "text").
        origin: String,
        /// 1-based line number (0: the file as a whole).
        line: usize,
        /// What is wrong.
        message: String,
    },
}

fn invalid(name: &'static str, value: impl std::fmt::Display, allowed: &'static str) -> RoadError {
    RoadError::Invalid {
        name,
        value: value.to_string(),
        allowed,
    }
}

/// The target PSD of the random profile at spatial frequency `n` (cycles/m), m³.
pub fn target_psd_m3(gd_n0_m3: f64, n_cyc_m: f64) -> f64 {
    let n0 = REFERENCE_SPATIAL_FREQUENCY_CYC_M;
    gd_n0_m3 * n0 * n0 / (n_cyc_m * n_cyc_m + LOW_CUT_OFF_CYC_M * LOW_CUT_OFF_CYC_M)
}

/// Variance of the target PSD over all frequencies, `π·Gd(n0)·n0²/(2·n00)`, m² (docs/models.md §3).
pub fn closed_form_variance_m2(gd_n0_m3: f64) -> f64 {
    let n0 = REFERENCE_SPATIAL_FREQUENCY_CYC_M;
    PI * gd_n0_m3 * n0 * n0 / (2.0 * LOW_CUT_OFF_CYC_M)
}

/// Integral of the target PSD from `n_lo` to `n_hi` cycles/m,
/// `Gd(n0)·n0²/n00·(atan(n_hi/n00) − atan(n_lo/n00))`, m².
pub fn band_variance_m2(gd_n0_m3: f64, n_lo_cyc_m: f64, n_hi_cyc_m: f64) -> f64 {
    let n0 = REFERENCE_SPATIAL_FREQUENCY_CYC_M;
    let n00 = LOW_CUT_OFF_CYC_M;
    gd_n0_m3 * n0 * n0 / n00 * ((n_hi_cyc_m / n00).atan() - (n_lo_cyc_m / n00).atan())
}

/// Sampling of the synthesised profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IsoProfileSpec {
    /// Distance between samples, m.
    pub spacing_m: f64,
    /// log2 of the number of samples per track (the period is `spacing_m · 2^samples_log2`).
    pub samples_log2: u32,
}

impl Default for IsoProfileSpec {
    fn default() -> Self {
        Self {
            spacing_m: 0.05,
            samples_log2: 20,
        }
    }
}

impl IsoProfileSpec {
    /// The number of samples per track.
    pub fn samples(&self) -> usize {
        1usize << self.samples_log2
    }

    /// The period of the profile, m.
    pub fn period_m(&self) -> f64 {
        self.spacing_m * self.samples() as f64
    }

    /// The lowest spatial frequency in the profile, `1/period`, cycles/m.
    pub fn lowest_frequency_cyc_m(&self) -> f64 {
        1.0 / self.period_m()
    }

    /// The highest spatial frequency in the profile (the last bin below Nyquist), cycles/m.
    pub fn highest_frequency_cyc_m(&self) -> f64 {
        (self.samples() / 2 - 1) as f64 / self.period_m()
    }
}

/// A smooth ramp from 0 (x ≤ 0) to 1 (x ≥ length): the start of a random profile.
#[derive(Debug, Clone, Copy, PartialEq)]
struct FadeIn {
    length_m: f64,
}

impl FadeIn {
    #[inline]
    fn weight(&self, distance_m: f64) -> f64 {
        if self.length_m <= 0.0 || distance_m >= self.length_m {
            1.0
        } else if distance_m <= 0.0 {
            0.0
        } else {
            0.5 * (1.0 - (PI * distance_m / self.length_m).cos())
        }
    }
}

/// The ISO 8608 random road of one class (module docs: how and why).
#[derive(Debug, Clone)]
pub struct IsoRoad {
    class: RoadClass,
    spec: IsoProfileSpec,
    samples_per_m: f64,
    index_mask: i64,
    left_m: Vec<f32>,
    right_m: Vec<f32>,
    fade_in: FadeIn,
}

impl IsoRoad {
    /// Synthesise the two tracks of `class` from `seed`; `track_correlation` in [0, 1],
    /// `fade_in_m` ≥ 0 (0: no ramp, the profile holds everywhere).
    pub fn new(
        class: RoadClass,
        seed: u64,
        track_correlation: f64,
        fade_in_m: f64,
        spec: IsoProfileSpec,
    ) -> Result<Self, RoadError> {
        if !(track_correlation.is_finite() && (0.0..=1.0).contains(&track_correlation)) {
            return Err(invalid(
                "track_correlation",
                track_correlation,
                "a number from 0 to 1",
            ));
        }
        if !(fade_in_m.is_finite() && fade_in_m >= 0.0) {
            return Err(invalid("fade_in_m", fade_in_m, "a finite distance ≥ 0"));
        }
        if !(spec.spacing_m.is_finite() && spec.spacing_m > 0.0 && spec.spacing_m <= 1.0) {
            return Err(invalid(
                "spacing_m",
                spec.spacing_m,
                "a spacing greater than 0 and at most 1 m",
            ));
        }
        if !(8..=24).contains(&spec.samples_log2) {
            return Err(invalid(
                "samples_log2",
                spec.samples_log2,
                "an integer from 8 to 24",
            ));
        }
        let samples = spec.samples();
        let half_width_rad = phase_spread_for_correlation(track_correlation);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut left = vec![Complex::new(0.0, 0.0); samples];
        let mut right = vec![Complex::new(0.0, 0.0); samples];
        let bin_width_cyc_m = spec.lowest_frequency_cyc_m();
        let gd_n0_m3 = class.gd_n0_m3();
        for k in 1..samples / 2 {
            let n_cyc_m = k as f64 * bin_width_cyc_m;
            let amplitude_m = (2.0 * target_psd_m3(gd_n0_m3, n_cyc_m) * bin_width_cyc_m).sqrt();
            let phase_rad = rng.gen_range(0.0..2.0 * PI);
            let offset_rad = if half_width_rad > 0.0 {
                rng.gen_range(-half_width_rad..=half_width_rad)
            } else {
                0.0
            };
            left[k] = Complex::from_polar(amplitude_m, phase_rad);
            right[k] = Complex::from_polar(amplitude_m, phase_rad + offset_rad);
        }
        let fft = FftPlanner::new().plan_fft_inverse(samples);
        fft.process(&mut left);
        fft.process(&mut right);
        // Σ_k A_k·e^{i(2πkj/N + φ_k)}: its real part is Σ_k A_k·cos(2πkj/N + φ_k).
        let heights = |spectrum: Vec<Complex<f64>>| -> Vec<f32> {
            spectrum.into_iter().map(|value| value.re as f32).collect()
        };
        Ok(Self {
            class,
            spec,
            samples_per_m: 1.0 / spec.spacing_m,
            index_mask: samples as i64 - 1,
            left_m: heights(left),
            right_m: heights(right),
            fade_in: FadeIn {
                length_m: fade_in_m,
            },
        })
    }

    /// The class.
    pub fn class(&self) -> RoadClass {
        self.class
    }

    /// The sampling.
    pub fn spec(&self) -> IsoProfileSpec {
        self.spec
    }

    /// The samples of one track, m (one period, at `spec().spacing_m`, without fade-in).
    pub fn samples_m(&self, track: RoadTrack) -> &[f32] {
        match track {
            RoadTrack::Left => &self.left_m,
            RoadTrack::Right => &self.right_m,
        }
    }

    /// The variance the profile has by construction: the target PSD integrated over the
    /// synthesised band, m² (exact for the sum of the bins, which equals this integral to
    /// the bin width's rectangle rule; see the tests).
    pub fn design_variance_m2(&self) -> f64 {
        band_variance_m2(
            self.class.gd_n0_m3(),
            self.spec.lowest_frequency_cyc_m() * 0.5,
            self.spec.highest_frequency_cyc_m() + 0.5 * self.spec.lowest_frequency_cyc_m(),
        )
    }

    /// Height of the periodic profile without the fade-in, m.
    #[inline]
    fn periodic_height_m(&self, track: RoadTrack, distance_m: f64) -> f64 {
        let samples = match track {
            RoadTrack::Left => &self.left_m,
            RoadTrack::Right => &self.right_m,
        };
        let position = distance_m * self.samples_per_m;
        let floor = position.floor();
        let fraction = position - floor;
        // A saturating cast; the mask wraps negative indices too (two's complement).
        let index = (floor as i64 & self.index_mask) as usize;
        let next = (index + 1) & self.index_mask as usize;
        let (Some(&here), Some(&there)) = (samples.get(index), samples.get(next)) else {
            return f64::NAN;
        };
        let here = f64::from(here);
        here + fraction * (f64::from(there) - here)
    }
}

impl RoadSurface for IsoRoad {
    #[inline]
    fn height_m(&self, track: RoadTrack, distance_m: f64) -> f64 {
        self.fade_in.weight(distance_m) * self.periodic_height_m(track, distance_m)
    }
}

/// The half-width Δ of the uniform phase offset whose mean cosine sin(Δ)/Δ is `correlation`.
fn phase_spread_for_correlation(correlation: f64) -> f64 {
    if correlation >= 1.0 {
        return 0.0;
    }
    if correlation <= 0.0 {
        return PI;
    }
    let (mut lo, mut hi) = (0.0_f64, PI);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if mid.sin() / mid > correlation {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// One sinusoidal obstacle, eq. 3.20–3.21 in space: `h = (h0/2)(1 − cos(2π(x − x0)/l_r))`
/// on x0 ≤ x ≤ x0 + l_r, 0 elsewhere. At speed u, x = u·t gives the dissertation's
/// `(h0/2)(1 − cos ω_r t)` with `ω_r = 2π·u/l_r`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SinusoidalObstacle {
    /// Peak height h0, m (negative: a pothole).
    pub height_m: f64,
    /// Length l_r along the road, m.
    pub length_m: f64,
    /// Where it begins, m.
    pub start_distance_m: f64,
    /// Under the left track.
    pub on_left: bool,
    /// Under the right track.
    pub on_right: bool,
}

impl SinusoidalObstacle {
    /// An obstacle across both tracks; `length_m` > 0, all finite.
    pub fn new(height_m: f64, length_m: f64, start_distance_m: f64) -> Result<Self, RoadError> {
        if !height_m.is_finite() {
            return Err(invalid("obstacle height_m", height_m, "a finite height"));
        }
        if !(length_m.is_finite() && length_m > 0.0) {
            return Err(invalid(
                "obstacle length_m",
                length_m,
                "a finite length greater than 0",
            ));
        }
        if !start_distance_m.is_finite() {
            return Err(invalid(
                "obstacle start_distance_m",
                start_distance_m,
                "a finite distance",
            ));
        }
        Ok(Self {
            height_m,
            length_m,
            start_distance_m,
            on_left: true,
            on_right: true,
        })
    }
}

impl RoadSurface for SinusoidalObstacle {
    #[inline]
    fn height_m(&self, track: RoadTrack, distance_m: f64) -> f64 {
        let on_track = match track {
            RoadTrack::Left => self.on_left,
            RoadTrack::Right => self.on_right,
        };
        let along_m = distance_m - self.start_distance_m;
        if on_track && (0.0..=self.length_m).contains(&along_m) {
            0.5 * self.height_m * (1.0 - (2.0 * PI * along_m / self.length_m).cos())
        } else {
            0.0
        }
    }
}

/// A recorded profile at uniform spacing, played back with linear interpolation; before
/// its first sample it holds the first height, past its last the last one.
#[derive(Debug, Clone, PartialEq)]
pub struct TabulatedRoad {
    start_m: f64,
    spacing_m: f64,
    left_m: Vec<f64>,
    right_m: Vec<f64>,
}

impl TabulatedRoad {
    /// A profile from its samples at `start_m + i·spacing_m`.
    pub fn new(
        start_m: f64,
        spacing_m: f64,
        left_m: Vec<f64>,
        right_m: Vec<f64>,
    ) -> Result<Self, RoadError> {
        if !start_m.is_finite() {
            return Err(invalid("start_m", start_m, "a finite distance"));
        }
        if !(spacing_m.is_finite() && spacing_m > 0.0) {
            return Err(invalid("spacing_m", spacing_m, "a finite spacing > 0"));
        }
        if left_m.len() < 2 || left_m.len() != right_m.len() {
            return Err(invalid(
                "samples",
                format!("{} left, {} right", left_m.len(), right_m.len()),
                "at least 2 samples, as many left as right",
            ));
        }
        if let Some(bad) = left_m.iter().chain(&right_m).find(|z| !z.is_finite()) {
            return Err(invalid("height", bad, "finite heights"));
        }
        Ok(Self {
            start_m,
            spacing_m,
            left_m,
            right_m,
        })
    }

    /// Read a CSV file (see [`TabulatedRoad::from_csv_str`]).
    pub fn from_csv_path(path: &Path) -> Result<Self, RoadError> {
        let text = std::fs::read_to_string(path).map_err(|source| RoadError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_csv_str(&text, &path.display().to_string())
    }

    /// Parse a CSV profile: an optional header naming the columns (`x_m`, `z_left_m`,
    /// `z_right_m` must be among them, `t_s` and others are ignored), else three columns
    /// `x_m, z_left_m, z_right_m` or four `t_s, x_m, z_left_m, z_right_m`. The distances
    /// must rise at a uniform spacing (within 1 % of it); `#` starts a comment line.
    pub fn from_csv_str(text: &str, origin: &str) -> Result<Self, RoadError> {
        let csv_error = |line: usize, message: String| RoadError::Csv {
            origin: origin.to_string(),
            line,
            message,
        };
        let mut columns: Option<[usize; 3]> = None;
        let mut x_m = Vec::new();
        let mut left_m = Vec::new();
        let mut right_m = Vec::new();
        for (line_index, line) in text.lines().enumerate() {
            let line_number = line_index + 1;
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            let numbers: Result<Vec<f64>, _> = fields.iter().map(|f| f.parse::<f64>()).collect();
            let Ok(numbers) = numbers else {
                if columns.is_some() || !x_m.is_empty() {
                    return Err(csv_error(
                        line_number,
                        format!("`{line}` is not a row of numbers"),
                    ));
                }
                let find = |name: &str| {
                    fields.iter().position(|f| *f == name).ok_or_else(|| {
                        csv_error(
                            line_number,
                            format!("the header `{line}` has no column `{name}` (needs x_m, z_left_m, z_right_m)"),
                        )
                    })
                };
                columns = Some([find("x_m")?, find("z_left_m")?, find("z_right_m")?]);
                continue;
            };
            let [x_col, left_col, right_col] = match columns {
                Some(columns) => columns,
                None => match numbers.len() {
                    3 => [0, 1, 2],
                    4 => [1, 2, 3],
                    count => {
                        return Err(csv_error(
                            line_number,
                            format!("{count} columns: expected 3 (x_m, z_left_m, z_right_m) or 4 (t_s first), or a header"),
                        ))
                    }
                },
            };
            let get = |col: usize| {
                numbers.get(col).copied().ok_or_else(|| {
                    csv_error(
                        line_number,
                        format!("{} columns, fewer than the header's", numbers.len()),
                    )
                })
            };
            let (x, left, right) = (get(x_col)?, get(left_col)?, get(right_col)?);
            if !(x.is_finite() && left.is_finite() && right.is_finite()) {
                return Err(csv_error(line_number, format!("`{line}` is not finite")));
            }
            x_m.push(x);
            left_m.push(left);
            right_m.push(right);
        }
        if x_m.len() < 2 {
            return Err(csv_error(
                0,
                format!("{} samples: at least 2 are needed", x_m.len()),
            ));
        }
        let start_m = x_m[0];
        let spacing_m = (x_m[x_m.len() - 1] - start_m) / (x_m.len() - 1) as f64;
        if spacing_m.is_nan() || spacing_m <= 0.0 {
            return Err(csv_error(0, "the distances x_m do not rise".to_string()));
        }
        for (index, &x) in x_m.iter().enumerate() {
            let expected = start_m + index as f64 * spacing_m;
            if (x - expected).abs() > 0.01 * spacing_m {
                return Err(csv_error(
                    0,
                    format!(
                        "sample {} at x_m = {x} is off the uniform spacing {spacing_m} m (expected {expected})",
                        index + 1
                    ),
                ));
            }
        }
        Self::new(start_m, spacing_m, left_m, right_m)
    }

    /// The distance of the first sample, m.
    pub fn start_m(&self) -> f64 {
        self.start_m
    }

    /// The spacing, m.
    pub fn spacing_m(&self) -> f64 {
        self.spacing_m
    }

    /// The number of samples per track.
    pub fn len(&self) -> usize {
        self.left_m.len()
    }

    /// Always false: a tabulated road has at least two samples.
    pub fn is_empty(&self) -> bool {
        self.left_m.is_empty()
    }
}

impl RoadSurface for TabulatedRoad {
    #[inline]
    fn height_m(&self, track: RoadTrack, distance_m: f64) -> f64 {
        let samples = match track {
            RoadTrack::Left => &self.left_m,
            RoadTrack::Right => &self.right_m,
        };
        let last = samples.len().saturating_sub(1);
        let position = (distance_m - self.start_m) / self.spacing_m;
        if position.is_nan() {
            return f64::NAN;
        }
        let position = position.clamp(0.0, last as f64);
        let index = (position.floor() as usize).min(last.saturating_sub(1));
        let fraction = position - index as f64;
        match (samples.get(index), samples.get(index + 1)) {
            (Some(&here), Some(&there)) => here + fraction * (there - here),
            _ => f64::NAN,
        }
    }
}

/// The profile part of a [`Road`].
#[derive(Debug, Clone)]
pub enum RoadProfile {
    /// Flat.
    Flat,
    /// ISO 8608 random.
    Iso(IsoRoad),
    /// Played back from a recording.
    Tabulated(TabulatedRoad),
}

/// A road: a profile plus an optional obstacle on top.
#[derive(Debug, Clone)]
pub struct Road {
    /// The profile.
    pub profile: RoadProfile,
    /// The obstacle, if any.
    pub obstacle: Option<SinusoidalObstacle>,
}

impl Road {
    /// A flat road without obstacle.
    pub fn flat() -> Self {
        Self {
            profile: RoadProfile::Flat,
            obstacle: None,
        }
    }
}

impl RoadSurface for Road {
    #[inline]
    fn height_m(&self, track: RoadTrack, distance_m: f64) -> f64 {
        let profile_m = match &self.profile {
            RoadProfile::Flat => 0.0,
            RoadProfile::Iso(road) => road.height_m(track, distance_m),
            RoadProfile::Tabulated(road) => road.height_m(track, distance_m),
        };
        let obstacle_m = match &self.obstacle {
            Some(obstacle) => obstacle.height_m(track, distance_m),
            None => 0.0,
        };
        profile_m + obstacle_m
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests;
