//! Helpers shared by the unit tests.

use rustfft::{num_complex::Complex, FftPlanner};

/// The frequency of the largest spectral peak of `signal` (sampled every `dt_s`) within
/// each of two bands, Hz: Hann window, zero padding to 2²⁰ points, parabolic refinement of
/// the peak bin (accurate to well under 0.1 % for a record of many periods).
pub fn dominant_frequencies_hz(
    signal: &[f64],
    dt_s: f64,
    band_a: (f64, f64),
    band_b: (f64, f64),
) -> [f64; 2] {
    let padded = 1usize << 20;
    let count = signal.len().min(padded);
    let mean = signal[..count].iter().sum::<f64>() / count as f64;
    let mut buffer = vec![Complex::new(0.0, 0.0); padded];
    for (i, (slot, &x)) in buffer.iter_mut().zip(signal).enumerate() {
        let w = 0.5 * (1.0 - (std::f64::consts::TAU * i as f64 / count as f64).cos());
        *slot = Complex::new((x - mean) * w, 0.0);
    }
    FftPlanner::new()
        .plan_fft_forward(padded)
        .process(&mut buffer);
    let bin_hz = 1.0 / (dt_s * padded as f64);
    let magnitude: Vec<f64> = buffer[..padded / 2].iter().map(|c| c.norm()).collect();
    let peak = |(lo, hi): (f64, f64)| {
        let first = (lo / bin_hz).ceil() as usize;
        let last = ((hi / bin_hz).floor() as usize).min(magnitude.len() - 2);
        let k = (first..=last)
            .max_by(|&a, &b| magnitude[a].total_cmp(&magnitude[b]))
            .unwrap_or(first);
        let (a, b, c) = (
            magnitude[k - 1].ln(),
            magnitude[k].ln(),
            magnitude[k + 1].ln(),
        );
        let offset = 0.5 * (a - c) / (a - 2.0 * b + c);
        (k as f64 + offset) * bin_hz
    };
    [peak(band_a), peak(band_b)]
}
