//! Vibration level in pal and vibrar (eq. 3.17–3.19) and its DIN 4150 category.
//!
//! For a sinusoid of displacement amplitude x0 (cm) and frequency f (Hz), with acceleration
//! amplitude a0 = (2πf)²·x0 (cm/s²), the vibration intensity is
//! `z = a0²/f = 16π⁴·x0²·f³` (cm²/s³); `S_vibrar = 10·log10(z/0.1)`, `S_pal = 10·log10(z/0.5)`.
//!
//! A random vibration is a sum of sinusoids: each spectral line of width df of a one-sided
//! acceleration PSD G_a carries a sinusoid of amplitude² `2·G_a·df`, so the intensities add
//! to `z = ∫ 2·G_a(f)/f df`. That integral diverges towards f = 0 with any offset or drift,
//! so it is taken over [`INTENSITY_BAND_HZ`], 0.5–80 Hz: the band of whole-body vibration
//! (ISO 2631) and of the road-induced motion of a car. This extension to a spectrum is our
//! choice: the dissertation gives eq. 3.17–3.19 for a single sinusoid only.

use crate::spectrum::Spectrum;

/// Reference intensity of the vibrar scale, z0, cm²/s³.
pub const VIBRAR_REFERENCE_CM2_S3: f64 = 0.1;
/// Reference intensity of the pal scale, z1, cm²/s³.
pub const PAL_REFERENCE_CM2_S3: f64 = 0.5;
/// The band over which a spectrum's intensity is summed, Hz.
pub const INTENSITY_BAND_HZ: (f64, f64) = (0.5, 80.0);

/// The perception category of DIN 4150 for a level in pal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DinCategory {
    /// Below 5 pal.
    HardlyPerceptible,
    /// 5–10 pal.
    WellDiscernible,
    /// 10–20 pal.
    StronglyPerceptible,
    /// 20–40 pal.
    Harmful,
    /// 40 pal and above: beyond the scale's top band, harmful.
    BeyondHarmful,
}

impl DinCategory {
    /// The category of a level in pal.
    pub fn of_pal(level_pal: f64) -> DinCategory {
        if level_pal < 5.0 {
            DinCategory::HardlyPerceptible
        } else if level_pal < 10.0 {
            DinCategory::WellDiscernible
        } else if level_pal < 20.0 {
            DinCategory::StronglyPerceptible
        } else if level_pal < 40.0 {
            DinCategory::Harmful
        } else {
            DinCategory::BeyondHarmful
        }
    }

    /// The category as DIN 4150 names it.
    pub fn label(self) -> &'static str {
        match self {
            DinCategory::HardlyPerceptible => "hardly perceptible (< 5 pal)",
            DinCategory::WellDiscernible => "well discernible (5–10 pal)",
            DinCategory::StronglyPerceptible => "strongly perceptible (10–20 pal)",
            DinCategory::Harmful => "harmful (20–40 pal)",
            DinCategory::BeyondHarmful => "beyond harmful (≥ 40 pal)",
        }
    }
}

/// A vibration level on both scales.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VibrationLevel {
    /// The intensity z, cm²/s³.
    pub intensity_cm2_s3: f64,
    /// 10·log10(z/0.1).
    pub vibrar: f64,
    /// 10·log10(z/0.5).
    pub pal: f64,
    /// The DIN 4150 category of the pal level.
    pub category: DinCategory,
}

impl VibrationLevel {
    /// The level of an intensity z in cm²/s³.
    pub fn from_intensity_cm2_s3(intensity_cm2_s3: f64) -> Self {
        let pal = 10.0 * (intensity_cm2_s3 / PAL_REFERENCE_CM2_S3).log10();
        Self {
            intensity_cm2_s3,
            vibrar: 10.0 * (intensity_cm2_s3 / VIBRAR_REFERENCE_CM2_S3).log10(),
            pal,
            category: DinCategory::of_pal(pal),
        }
    }

    /// A sinusoidal vibration of displacement amplitude `amplitude_m` at `frequency_hz`:
    /// z = 16π⁴·x0²·f³ with x0 in cm (eq. 3.17).
    pub fn of_sinusoid(amplitude_m: f64, frequency_hz: f64) -> Self {
        let amplitude_cm = amplitude_m * 100.0;
        let pi4 = std::f64::consts::PI.powi(4);
        Self::from_intensity_cm2_s3(16.0 * pi4 * amplitude_cm * amplitude_cm * frequency_hz.powi(3))
    }

    /// A random vibration from the one-sided PSD of its acceleration, (m/s²)²/Hz:
    /// z = Σ 2·G_a(f)·df / f over [`INTENSITY_BAND_HZ`] (module docs), in cm²/s³.
    pub fn of_acceleration_spectrum(spectrum: &Spectrum) -> Self {
        let width_hz = spectrum.frequency.get(1).copied().unwrap_or(0.0);
        let (lo, hi) = INTENSITY_BAND_HZ;
        let intensity_m2_s3: f64 = spectrum
            .band(lo, hi)
            .filter(|(f, _)| *f > 0.0)
            .map(|(f, g)| 2.0 * g * width_hz / f)
            .sum();
        Self::from_intensity_cm2_s3(intensity_m2_s3 * 1.0e4)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::spectrum::welch;

    #[test]
    fn a_sinusoid_has_the_hand_computed_level() {
        // x0 = 1 mm = 0.1 cm at 10 Hz: z = 16·π⁴·0.01·1000 = 15585.45 cm²/s³;
        // a0 = (2π·10)²·0.1 = 394.784 cm/s², a0²/f = 15585.45 (eq. 3.17, both forms);
        // vibrar = 10·log10(155854.5) = 51.927, pal = 10·log10(31170.9) = 44.938.
        let level = VibrationLevel::of_sinusoid(0.001, 10.0);
        assert!(
            (level.intensity_cm2_s3 - 15_585.45).abs() < 0.01,
            "{level:?}"
        );
        assert!((level.vibrar - 51.927).abs() < 0.001, "{level:?}");
        assert!((level.pal - 44.938).abs() < 0.001, "{level:?}");
        assert_eq!(level.category, DinCategory::BeyondHarmful);
        // pal = vibrar − 10·log10(5) = vibrar − 6.990.
        assert!((level.vibrar - level.pal - 6.990).abs() < 0.001);
        // x0 = 0.01 mm at 2 Hz: z = 16π⁴·1e-6·8 = 0.012468 cm²/s³ → −16.04 pal.
        let faint = VibrationLevel::of_sinusoid(1.0e-5, 2.0);
        assert!(
            (faint.intensity_cm2_s3 - 0.012468).abs() < 1e-5,
            "{faint:?}"
        );
        assert!((faint.pal + 16.03).abs() < 0.01, "{faint:?}");
        assert_eq!(faint.category, DinCategory::HardlyPerceptible);
    }

    #[test]
    fn din_4150_bands() {
        assert_eq!(DinCategory::of_pal(4.99), DinCategory::HardlyPerceptible);
        assert_eq!(DinCategory::of_pal(5.0), DinCategory::WellDiscernible);
        assert_eq!(DinCategory::of_pal(10.0), DinCategory::StronglyPerceptible);
        assert_eq!(DinCategory::of_pal(19.9), DinCategory::StronglyPerceptible);
        assert_eq!(DinCategory::of_pal(20.0), DinCategory::Harmful);
        assert_eq!(DinCategory::of_pal(40.0), DinCategory::BeyondHarmful);
    }

    #[test]
    fn the_spectral_level_of_a_sampled_sinusoid_is_the_sinusoids() {
        // 0.3 mm at 4 Hz sampled at 1 kHz: the acceleration −(2πf)²·x0·sin.
        let (amplitude_m, frequency_hz, fs) = (3.0e-4, 4.0, 1000.0);
        let omega = 2.0 * std::f64::consts::PI * frequency_hz;
        let acceleration: Vec<f64> = (0..120_000)
            .map(|i| -omega * omega * amplitude_m * (omega * i as f64 / fs).sin())
            .collect();
        let spectrum = welch(&acceleration, fs, 8192).unwrap();
        let measured = VibrationLevel::of_acceleration_spectrum(&spectrum);
        let exact = VibrationLevel::of_sinusoid(amplitude_m, frequency_hz);
        // Hann leakage spreads the line over ±2 bins of 0.12 Hz: 1/f changes by < 7 %,
        // symmetrically to first order.
        assert!(
            (measured.pal - exact.pal).abs() < 0.1,
            "{measured:?} vs {exact:?}"
        );
        // Two sinusoids: the intensities add.
        let second: Vec<f64> = acceleration
            .iter()
            .enumerate()
            .map(|(i, a)| a + 2.0 * (2.0 * std::f64::consts::PI * 20.0 * i as f64 / fs).sin())
            .collect();
        let both = VibrationLevel::of_acceleration_spectrum(&welch(&second, fs, 8192).unwrap());
        // A 2 m/s² sinusoid at 20 Hz: z = a0²/f = 40000/20 = 2000 cm²/s³.
        let expected = exact.intensity_cm2_s3 + 2000.0;
        assert!(
            (both.intensity_cm2_s3 / expected - 1.0).abs() < 0.01,
            "{both:?}"
        );
    }
}
