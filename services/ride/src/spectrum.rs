//! Power spectral density by Welch's method: Hann-windowed segments overlapping by half,
//! each with its mean removed, periodograms averaged; one-sided, so that the PSD integrated
//! over 0 … fs/2 is the signal's variance. Frequencies are in whatever unit the sample
//! rate is (Hz for time series, cycles/m for profiles sampled in space).

use rustfft::{num_complex::Complex, FftPlanner};

/// Why a spectrum could not be estimated.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SpectrumError {
    /// The segment length is unusable for this many samples.
    #[error(
        "Welch segment of {segment} samples for {samples} samples: expected 8 ≤ segment ≤ samples"
    )]
    Segment {
        /// The segment length asked for.
        segment: usize,
        /// The number of samples.
        samples: usize,
    },
    /// The sample rate is not a finite positive number.
    #[error("sample rate {0} is not allowed: expected a finite number > 0")]
    SampleRate(f64),
    /// A sample is NaN or infinite.
    #[error("sample {index} is not finite ({value})")]
    NotFinite {
        /// Its index.
        index: usize,
        /// Its value.
        value: f64,
    },
}

/// A one-sided PSD.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrum {
    /// Bin frequencies, 0 … fs/2.
    pub frequency: Vec<f64>,
    /// PSD at each bin, unit²/(frequency unit).
    pub psd: Vec<f64>,
    /// Number of averaged segments.
    pub segments: usize,
}

/// Welch's estimate of the one-sided PSD of `samples` taken at `sample_rate`.
pub fn welch(samples: &[f64], sample_rate: f64, segment: usize) -> Result<Spectrum, SpectrumError> {
    if !(sample_rate.is_finite() && sample_rate > 0.0) {
        return Err(SpectrumError::SampleRate(sample_rate));
    }
    if segment < 8 || segment > samples.len() {
        return Err(SpectrumError::Segment {
            segment,
            samples: samples.len(),
        });
    }
    if let Some((index, &value)) = samples.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(SpectrumError::NotFinite { index, value });
    }
    let window: Vec<f64> = (0..segment)
        .map(|i| {
            let phase = 2.0 * std::f64::consts::PI * i as f64 / segment as f64;
            0.5 * (1.0 - phase.cos())
        })
        .collect();
    let window_power: f64 = window.iter().map(|w| w * w).sum();
    let fft = FftPlanner::new().plan_fft_forward(segment);
    let bins = segment / 2 + 1;
    let mut sum = vec![0.0; bins];
    let mut buffer = vec![Complex::new(0.0, 0.0); segment];
    let step = (segment / 2).max(1);
    let mut segments = 0;
    let mut start = 0;
    while start + segment <= samples.len() {
        let chunk = &samples[start..start + segment];
        let mean = chunk.iter().sum::<f64>() / segment as f64;
        for ((slot, &x), &w) in buffer.iter_mut().zip(chunk).zip(&window) {
            *slot = Complex::new((x - mean) * w, 0.0);
        }
        fft.process(&mut buffer);
        for (total, value) in sum.iter_mut().zip(&buffer) {
            *total += value.norm_sqr();
        }
        segments += 1;
        start += step;
    }
    let scale = 1.0 / (sample_rate * window_power * segments as f64);
    let psd = sum
        .iter()
        .enumerate()
        .map(|(k, total)| {
            let one_sided = if k == 0 || (2 * k == segment) {
                1.0
            } else {
                2.0
            };
            one_sided * total * scale
        })
        .collect();
    let frequency = (0..bins)
        .map(|k| k as f64 * sample_rate / segment as f64)
        .collect();
    Ok(Spectrum {
        frequency,
        psd,
        segments,
    })
}

impl Spectrum {
    /// The bins with `lo ≤ frequency ≤ hi`, as (frequency, psd) pairs.
    pub fn band(&self, lo: f64, hi: f64) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.frequency
            .iter()
            .zip(&self.psd)
            .filter(move |(f, _)| **f >= lo && **f <= hi)
            .map(|(f, p)| (*f, *p))
    }

    /// The PSD integrated over `lo … hi` (rectangle rule on the bins): the variance in
    /// that band.
    pub fn band_power(&self, lo: f64, hi: f64) -> f64 {
        let width = self.frequency.get(1).copied().unwrap_or(0.0);
        self.band(lo, hi).map(|(_, p)| p * width).sum()
    }

    /// The least-squares slope of log10(psd) over log10(frequency) within `lo … hi`
    /// (None with fewer than two positive bins).
    pub fn log_log_slope(&self, lo: f64, hi: f64) -> Option<f64> {
        let points: Vec<(f64, f64)> = self
            .band(lo, hi)
            .filter(|(f, p)| *f > 0.0 && *p > 0.0)
            .map(|(f, p)| (f.log10(), p.log10()))
            .collect();
        if points.len() < 2 {
            return None;
        }
        let count = points.len() as f64;
        let mean_x = points.iter().map(|p| p.0).sum::<f64>() / count;
        let mean_y = points.iter().map(|p| p.1).sum::<f64>() / count;
        let sxy: f64 = points
            .iter()
            .map(|(x, y)| (x - mean_x) * (y - mean_y))
            .sum();
        let sxx: f64 = points.iter().map(|(x, _)| (x - mean_x).powi(2)).sum();
        (sxx > 0.0).then(|| sxy / sxx)
    }

    /// The bin of the largest PSD within `lo … hi`, as (frequency, psd).
    pub fn peak(&self, lo: f64, hi: f64) -> Option<(f64, f64)> {
        self.band(lo, hi)
            .fold(None, |best: Option<(f64, f64)>, (f, p)| match best {
                Some((_, best_p)) if best_p >= p => best,
                _ => Some((f, p)),
            })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn white_noise_has_the_flat_psd_of_its_variance() {
        // One-sided PSD of white noise of variance σ² sampled at fs: 2σ²/fs.
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let sigma = 0.3_f64;
        let samples: Vec<f64> = (0..65_536)
            .map(|_| {
                // Sum of 12 uniforms − 6: unit variance.
                sigma * ((0..12).map(|_| rng.gen::<f64>()).sum::<f64>() - 6.0)
            })
            .collect();
        let fs = 100.0;
        let spectrum = welch(&samples, fs, 512).unwrap();
        let expected = 2.0 * sigma * sigma / fs;
        let mean = spectrum.band(1.0, 49.0).map(|(_, p)| p).sum::<f64>()
            / spectrum.band(1.0, 49.0).count() as f64;
        assert!((mean / expected - 1.0).abs() < 0.03, "{mean} vs {expected}");
        let total = spectrum.band_power(0.0, fs / 2.0);
        assert!((total / (sigma * sigma) - 1.0).abs() < 0.03, "{total}");
    }

    #[test]
    fn a_sine_puts_its_power_at_its_frequency() {
        let fs = 1000.0;
        let amplitude = 2.0_f64;
        let f0 = 12.5;
        let samples: Vec<f64> = (0..40_000)
            .map(|i| amplitude * (2.0 * std::f64::consts::PI * f0 * i as f64 / fs).sin())
            .collect();
        let spectrum = welch(&samples, fs, 4000).unwrap();
        let (peak_f, _) = spectrum.peak(1.0, 400.0).unwrap();
        assert!((peak_f - f0).abs() < 0.26, "{peak_f}");
        // The variance of a sine is A²/2; the Hann window spreads it over a few bins.
        let power = spectrum.band_power(f0 - 2.0, f0 + 2.0);
        assert!(
            (power / (amplitude * amplitude / 2.0) - 1.0).abs() < 0.01,
            "{power}"
        );
    }

    #[test]
    fn a_power_law_has_its_slope() {
        // Σ of cosines with amplitude² ∝ f^−2 on every bin: the log-log slope is −2.
        let fs = 64.0;
        let length = 16_384;
        let mut samples = vec![0.0; length];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for k in 1..length / 2 {
            let f = k as f64 * fs / length as f64;
            let amplitude = 1.0 / f;
            let phase = rng.gen_range(0.0..std::f64::consts::TAU);
            for (j, x) in samples.iter_mut().enumerate() {
                *x += amplitude
                    * (std::f64::consts::TAU * k as f64 * j as f64 / length as f64 + phase).cos();
            }
            if k > 600 {
                break;
            }
        }
        let spectrum = welch(&samples, fs, 2048).unwrap();
        let slope = spectrum.log_log_slope(0.2, 2.0).unwrap();
        assert!((slope + 2.0).abs() < 0.1, "{slope}");
    }

    #[test]
    fn bad_input_is_refused_by_name() {
        assert_eq!(
            welch(&[0.0; 10], 1.0, 20).unwrap_err(),
            SpectrumError::Segment {
                segment: 20,
                samples: 10
            }
        );
        assert!(matches!(
            welch(&[0.0; 10], f64::NAN, 8),
            Err(SpectrumError::SampleRate(_))
        ));
        let mut samples = [0.0; 16];
        samples[3] = f64::INFINITY;
        assert!(matches!(
            welch(&samples, 1.0, 8),
            Err(SpectrumError::NotFinite { index: 3, .. })
        ));
    }
}
