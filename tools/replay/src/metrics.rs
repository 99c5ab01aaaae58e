//! Cue quality: how well the platform's perceived motion matches the vehicle's.
//!
//! Per axis, two equally sampled signals — perceived in the vehicle `v` and perceived on
//! the platform `p` — give the RMSE, the Pearson correlation, the delay at the maximum of
//! their cross-correlation, and the false cues: runs of samples where `|p|` is above the
//! perception threshold and either has the opposite sign of `v` or `|v|` is below the
//! threshold. The functions are plain and pure; [`AxisMetrics::compute`] bundles them.

use serde::Serialize;

/// Root mean square of `v − p` over the common length; 0 for empty input.
pub fn rmse(vehicle: &[f64], platform: &[f64]) -> f64 {
    let n = vehicle.len().min(platform.len());
    if n == 0 {
        return 0.0;
    }
    let sum: f64 = vehicle
        .iter()
        .zip(platform)
        .map(|(v, p)| (v - p) * (v - p))
        .sum();
    (sum / n as f64).sqrt()
}

/// Pearson correlation of `x` and `y` over the common length; `None` when either is
/// constant (or fewer than 2 samples).
pub fn pearson(x: &[f64], y: &[f64]) -> Option<f64> {
    let n = x.len().min(y.len());
    if n < 2 {
        return None;
    }
    let nf = n as f64;
    let mean_x = x[..n].iter().sum::<f64>() / nf;
    let mean_y = y[..n].iter().sum::<f64>() / nf;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x[..n].iter().zip(&y[..n]) {
        let (dx, dy) = (a - mean_x, b - mean_y);
        sxy += dx * dy;
        sxx += dx * dx;
        syy += dy * dy;
    }
    if sxx <= 0.0 || syy <= 0.0 {
        return None;
    }
    Some(sxy / (sxx * syy).sqrt())
}

/// Correlation of `v[i]` with `p[i + lag]` over the overlap, for every `stride`-th i.
fn lagged_correlation(v: &[f64], p: &[f64], lag: isize, stride: usize) -> Option<f64> {
    let n = v.len().min(p.len()) as isize;
    let (start, end) = if lag >= 0 { (0, n - lag) } else { (-lag, n) };
    if end - start < 2 {
        return None;
    }
    let (mut sv, mut sp, mut svv, mut spp, mut svp, mut count) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let mut i = start;
    while i < end {
        let a = v[i as usize];
        let b = p[(i + lag) as usize];
        sv += a;
        sp += b;
        svv += a * a;
        spp += b * b;
        svp += a * b;
        count += 1.0;
        i += stride as isize;
    }
    let cov = svp - sv * sp / count;
    let var_v = svv - sv * sv / count;
    let var_p = spp - sp * sp / count;
    if var_v <= 0.0 || var_p <= 0.0 {
        return None;
    }
    Some(cov / (var_v * var_p).sqrt())
}

/// The delay of `platform` behind `vehicle`, s, at which their (Pearson-normalised)
/// cross-correlation is largest, searched over ±`max_lag_s`; positive when the platform
/// lags. `None` when a signal is constant. Long signals are searched coarse to fine
/// (every d-th sample first, then every lag within ±d of the coarse best).
///
/// Every correlation is [`lagged_correlation`]'s, bit for bit (its sums are added up in
/// the same order), but computed by [`correlations_over`]: the coarse pass on copies of
/// every d-th sample, several lags side by side, two of the five sums shared as prefix
/// sums. The lags are then compared in the same outward order, so the delay is the same.
pub fn delay_at_max_cross_correlation(
    vehicle: &[f64],
    platform: &[f64],
    step_s: f64,
    max_lag_s: f64,
) -> Option<f64> {
    let n = vehicle.len().min(platform.len());
    if n < 4 || step_s.is_nan() || step_s <= 0.0 {
        return None;
    }
    let (vehicle, platform) = (&vehicle[..n], &platform[..n]);
    let max_lag = ((max_lag_s / step_s).round() as usize).min(n / 2) as isize;
    let work = n as f64 * (2 * max_lag + 1) as f64;
    let d = ((work / 5e7).sqrt().ceil() as usize).max(1);
    let best_over = |lags: &mut dyn Iterator<Item = isize>,
                     correlation: &dyn Fn(isize) -> Option<f64>| {
        let mut best: Option<(isize, f64)> = None;
        for lag in lags {
            if let Some(c) = correlation(lag) {
                // Ties go to the smallest |lag| (earliest found when scanning outward).
                if best.is_none_or(|(_, b)| c > b) {
                    best = Some((lag, c));
                }
            }
        }
        best
    };
    let outward = |centre: isize, radius: isize| {
        (0..=radius).flat_map(move |r| {
            if r == 0 {
                vec![centre]
            } else {
                vec![centre - r, centre + r]
            }
        })
    };
    let coarse = if d > 1 {
        // Every d-th sample from 0: lag m·d at stride d is lag m of these (with
        // |lag| ≤ n/2 both leave far more than 2 samples, so the guards agree too).
        let vehicle_d: Vec<f64> = vehicle.iter().step_by(d).copied().collect();
        let platform_d: Vec<f64> = platform.iter().step_by(d).copied().collect();
        let m = max_lag / d as isize;
        let table = correlations_over(&vehicle_d, &platform_d, -m, m);
        best_over(&mut outward(0, m), &|k| table[(k + m) as usize])?.0 * d as isize
    } else {
        0
    };
    let radius = if d > 1 { d as isize } else { max_lag };
    let (lo, hi) = (
        (coarse - radius).max(-max_lag),
        (coarse + radius).min(max_lag),
    );
    let table = correlations_over(vehicle, platform, lo, hi);
    let mut fine = outward(coarse, radius).filter(|l| l.abs() <= max_lag);
    best_over(&mut fine, &|lag| table[(lag - lo) as usize]).map(|(lag, _)| lag as f64 * step_s)
}

/// Lags the cross-correlation kernel adds up side by side.
const LANES: usize = 4;

/// `lagged_correlation(v, p, lag, 1)` for every lag in `lo..=hi`, bit for bit: entry k is
/// lag `lo + k`.
///
/// For a lag ≥ 0 the sum runs over i in 0..n − lag of v[i] and p[i + lag], so Σv and Σv²
/// are prefix sums of v, shared by every lag; for a lag < 0, substituting k = i + lag, it
/// runs over k in 0..n + lag of p[k] and v[k − lag], so Σp and Σp² are prefix sums of p
/// (and a·b is b·a exactly). The other three sums go through [`forward_lag_sums`].
fn correlations_over(v: &[f64], p: &[f64], lo: isize, hi: isize) -> Vec<Option<f64>> {
    let n = v.len().min(p.len());
    let (v, p) = (&v[..n], &p[..n]);
    let mut out = vec![None; (hi - lo + 1).max(0) as usize];
    // lagged_correlation's guard: fewer than 2 samples overlap (and it answers so itself).
    let summed = |lag: isize| n as isize - lag.abs() >= 2;
    let longest = n as isize - 2;
    let first = lo.max(0);
    let top = hi.min(longest);
    if top >= first {
        let (prefix, prefix_sq) = prefix_sums(v);
        let mut sums = vec![[0.0; 5]; (top - first + 1) as usize];
        forward_lag_sums(v, p, &prefix, &prefix_sq, first as usize, &mut sums);
        for (lag, [sv, svv, sp, spp, svp]) in (first..=top).zip(sums) {
            let count = (n as isize - lag) as f64;
            out[(lag - lo) as usize] = correlation_of(sv, sp, svv, spp, svp, count);
        }
    }
    let last = hi.min(-1);
    let bottom = lo.max(-longest);
    if last >= bottom {
        let (prefix, prefix_sq) = prefix_sums(p);
        let (nearest, farthest) = ((-last) as usize, (-bottom) as usize);
        let mut sums = vec![[0.0; 5]; farthest - nearest + 1];
        forward_lag_sums(p, v, &prefix, &prefix_sq, nearest, &mut sums);
        for (lag, [sp, spp, sv, svv, svp]) in (nearest..=farthest).map(|l| -(l as isize)).zip(sums)
        {
            let count = (n as isize + lag) as f64;
            out[(lag - lo) as usize] = correlation_of(sv, sp, svv, spp, svp, count);
        }
    }
    for (k, slot) in out.iter_mut().enumerate() {
        let lag = lo + k as isize;
        if !summed(lag) {
            *slot = lagged_correlation(v, p, lag, 1);
        }
    }
    out
}

/// [`lagged_correlation`]'s result from its sums: the same operations in the same order.
fn correlation_of(sv: f64, sp: f64, svv: f64, spp: f64, svp: f64, count: f64) -> Option<f64> {
    let cov = svp - sv * sp / count;
    let var_v = svv - sv * sv / count;
    let var_p = spp - sp * sp / count;
    if var_v <= 0.0 || var_p <= 0.0 {
        return None;
    }
    Some(cov / (var_v * var_p).sqrt())
}

/// Running sums of x and of x² from 0.0 in increasing i: entry k holds the first k terms.
fn prefix_sums(x: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut sum = Vec::with_capacity(x.len() + 1);
    let mut sum_sq = Vec::with_capacity(x.len() + 1);
    let (mut s, mut ss) = (0.0, 0.0);
    sum.push(s);
    sum_sq.push(ss);
    for &a in x {
        s += a;
        ss += a * a;
        sum.push(s);
        sum_sq.push(ss);
    }
    (sum, sum_sq)
}

/// [Σx, Σx², Σy, Σy², Σxy] over i in 0..n − lag of x[i] and y[i + lag], for the lags
/// `lag0..lag0 + out.len()` (each ≥ 0 and at most n − 2), every sum added up from 0.0 in
/// increasing i as [`lagged_correlation`] does. Σx and Σx² are read from the prefix sums
/// of x; the other three are added up for [`LANES`] lags at once (independent sums, so
/// the processor overlaps them): over the range all of them share, then each lag alone
/// to its own end.
fn forward_lag_sums(
    x: &[f64],
    y: &[f64],
    prefix_x: &[f64],
    prefix_xx: &[f64],
    lag0: usize,
    out: &mut [[f64; 5]],
) {
    let n = x.len().min(y.len());
    let mut lag = lag0;
    for chunk in out.chunks_mut(LANES) {
        let lanes = chunk.len();
        let mut sy = [0.0; LANES];
        let mut syy = [0.0; LANES];
        let mut sxy = [0.0; LANES];
        let common_end = n - (lag + lanes - 1);
        if lanes == LANES {
            let ys = &y[lag..lag + common_end + LANES - 1];
            for (&a, b) in x[..common_end].iter().zip(ys.windows(LANES)) {
                for j in 0..LANES {
                    let b = b[j];
                    sy[j] += b;
                    syy[j] += b * b;
                    sxy[j] += a * b;
                }
            }
        } else {
            for (i, &a) in x[..common_end].iter().enumerate() {
                for j in 0..lanes {
                    let b = y[i + lag + j];
                    sy[j] += b;
                    syy[j] += b * b;
                    sxy[j] += a * b;
                }
            }
        }
        for (j, slot) in chunk.iter_mut().enumerate() {
            let end = n - (lag + j);
            for i in common_end..end {
                let (a, b) = (x[i], y[i + lag + j]);
                sy[j] += b;
                syy[j] += b * b;
                sxy[j] += a * b;
            }
            *slot = [prefix_x[end], prefix_xx[end], sy[j], syy[j], sxy[j]];
        }
        lag += lanes;
    }
}

/// False cues: the number of maximal runs of samples where `|platform| > threshold` and
/// either `|vehicle| ≤ threshold` or the signs differ, and their total duration, s.
pub fn false_cues(vehicle: &[f64], platform: &[f64], threshold: f64, step_s: f64) -> (u64, f64) {
    let mut count = 0;
    let mut samples = 0_u64;
    let mut inside = false;
    for (v, p) in vehicle.iter().zip(platform) {
        let false_cue = p.abs() > threshold && (v.abs() <= threshold || v.signum() != p.signum());
        if false_cue {
            samples += 1;
            if !inside {
                count += 1;
            }
        }
        inside = false_cue;
    }
    (count, samples as f64 * step_s)
}

/// The fraction of samples flagged, 0 for none.
pub fn fraction(flags: &[bool]) -> f64 {
    if flags.is_empty() {
        0.0
    } else {
        flags.iter().filter(|f| **f).count() as f64 / flags.len() as f64
    }
}

/// False cues of one axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FalseCues {
    /// Number of separate false cues.
    pub count: u64,
    /// Their total duration, s.
    pub duration_s: f64,
}

/// The cue quality of one axis.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AxisMetrics {
    /// What is compared (e.g. "perceived angular velocity about x").
    pub signal: &'static str,
    /// Its unit.
    pub unit: &'static str,
    /// The perception threshold used for false cues, in `unit`.
    pub threshold: f64,
    /// RMSE of vehicle − platform, in `unit`.
    pub rmse: f64,
    /// Pearson correlation; null when a signal is constant.
    pub correlation: Option<f64>,
    /// Delay of the platform at the maximum cross-correlation, s; null when undefined.
    pub delay_s: Option<f64>,
    /// The false cues.
    pub false_cues: FalseCues,
    /// Fraction of the time the axis is at a workspace (tilt/heave cap) or rate limit.
    pub limit_fraction: f64,
}

impl AxisMetrics {
    /// Every metric of one axis.
    #[allow(clippy::too_many_arguments)]
    pub fn compute(
        signal: &'static str,
        unit: &'static str,
        threshold: f64,
        vehicle: &[f64],
        platform: &[f64],
        at_limit: &[bool],
        step_s: f64,
        max_lag_s: f64,
    ) -> Self {
        let (count, duration_s) = false_cues(vehicle, platform, threshold, step_s);
        Self {
            signal,
            unit,
            threshold,
            rmse: rmse(vehicle, platform),
            correlation: pearson(vehicle, platform),
            delay_s: delay_at_max_cross_correlation(vehicle, platform, step_s, max_lag_s),
            false_cues: FalseCues { count, duration_s },
            limit_fraction: fraction(at_limit),
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    const T: f64 = 1e-3;

    fn bump(n: usize) -> Vec<f64> {
        // A smooth bump plus a slower wave: no periodicity within the lag range.
        (0..n)
            .map(|i| {
                let t = i as f64 * T;
                (-(t - 3.0).powi(2)).exp() + 0.3 * (0.7 * t).sin()
            })
            .collect()
    }

    #[test]
    fn rmse_of_hand_computed_values() {
        // differences 1, −1, 2, 0 → sqrt((1 + 1 + 4 + 0)/4) = sqrt(1.5)
        let v = [1.0, 2.0, 3.0, 4.0];
        let p = [0.0, 3.0, 1.0, 4.0];
        assert!((rmse(&v, &p) - 1.5_f64.sqrt()).abs() < 1e-15);
        assert_eq!(rmse(&v, &v), 0.0);
    }

    #[test]
    fn pearson_of_hand_computed_values() {
        // x = 1,2,3; y = 1,3,2: cov = 0.5·2/… → r = 0.5 (Σdxdy = 1, Σdx² = 2, Σdy² = 2)
        let r = pearson(&[1.0, 2.0, 3.0], &[1.0, 3.0, 2.0]).unwrap();
        assert!((r - 0.5).abs() < 1e-15, "{r}");
        let x = bump(5000);
        let scaled: Vec<f64> = x.iter().map(|v| 0.2 * v + 1.0).collect();
        assert!((pearson(&x, &scaled).unwrap() - 1.0).abs() < 1e-12);
        let flipped: Vec<f64> = x.iter().map(|v| -v).collect();
        assert!((pearson(&x, &flipped).unwrap() + 1.0).abs() < 1e-12);
        assert_eq!(pearson(&x, &vec![2.0; 5000]), None);
    }

    #[test]
    fn a_delayed_copy_gives_that_delay() {
        let x = bump(8000);
        for delay_ticks in [0_usize, 37, 250, 1200] {
            let mut delayed = vec![x[0]; delay_ticks];
            delayed.extend_from_slice(&x[..x.len() - delay_ticks]);
            let d = delay_at_max_cross_correlation(&x, &delayed, T, 2.0).unwrap();
            assert!(
                (d - delay_ticks as f64 * T).abs() < 1e-12,
                "{delay_ticks}: {d}"
            );
            // and a platform ahead of the vehicle gives a negative delay
            let d = delay_at_max_cross_correlation(&delayed, &x, T, 2.0).unwrap();
            assert!(
                (d + delay_ticks as f64 * T).abs() < 1e-12,
                "{delay_ticks}: {d}"
            );
        }
    }

    #[test]
    fn coarse_to_fine_search_finds_the_exact_delay_of_a_long_signal() {
        // 200 000 samples × 4001 lags is above the budget: the coarse pass is used.
        let n = 200_000;
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 * T;
                (0.9 * t).sin() + 0.5 * (0.13 * t).sin() + (-(t - 60.0).powi(2) / 4.0).exp()
            })
            .collect();
        let delay_ticks = 733;
        let mut delayed = vec![x[0]; delay_ticks];
        delayed.extend_from_slice(&x[..n - delay_ticks]);
        let d = delay_at_max_cross_correlation(&x, &delayed, T, 2.0).unwrap();
        assert!((d - 0.733).abs() < 1e-12, "{d}");
    }

    #[test]
    fn a_sign_flipped_copy_is_all_false_cues() {
        // v = +1 for 100 samples, 0 for 50, −1 for 100: flipped p exceeds the threshold
        // with the opposite sign in both non-zero runs → 2 false cues, 200 samples.
        let mut v = vec![1.0; 100];
        v.extend(vec![0.0; 50]);
        v.extend(vec![-1.0; 100]);
        let p: Vec<f64> = v.iter().map(|x| -x).collect();
        let (count, duration) = false_cues(&v, &p, 0.5, T);
        assert_eq!(count, 2);
        assert!((duration - 0.2).abs() < 1e-12);
        assert!((pearson(&v, &p).unwrap() + 1.0).abs() < 1e-12);
        // The same signal is never a false cue.
        assert_eq!(false_cues(&v, &v, 0.5, T), (0, 0.0));
    }

    #[test]
    fn a_cue_while_the_vehicle_is_below_threshold_is_false() {
        // vehicle quiet, platform 0.6 for samples 10..30 and −0.7 for 40..45 → 2 cues, 25 samples
        let v = vec![0.1; 60];
        let mut p = vec![0.0; 60];
        p[10..30].iter_mut().for_each(|x| *x = 0.6);
        p[40..45].iter_mut().for_each(|x| *x = -0.7);
        let (count, duration) = false_cues(&v, &p, 0.5, T);
        assert_eq!(count, 2);
        assert!((duration - 0.025).abs() < 1e-12);
        // Below threshold on the platform is never a false cue.
        assert_eq!(false_cues(&v, &vec![0.4; 60], 0.5, T), (0, 0.0));
    }

    /// The delay search as it was before [`correlations_over`]: one
    /// [`lagged_correlation`] per lag (the coarse pass at stride d on the full signals).
    /// The delay of `platform` behind `vehicle`, s, at which their (Pearson-normalised)
    /// cross-correlation is largest, searched over ±`max_lag_s`; positive when the platform
    /// lags. `None` when a signal is constant. Long signals are searched coarse to fine
    /// (every d-th sample first, then every lag within ±d of the coarse best).
    fn reference_delay(
        vehicle: &[f64],
        platform: &[f64],
        step_s: f64,
        max_lag_s: f64,
    ) -> Option<f64> {
        let n = vehicle.len().min(platform.len());
        if n < 4 || step_s.is_nan() || step_s <= 0.0 {
            return None;
        }
        let max_lag = ((max_lag_s / step_s).round() as usize).min(n / 2) as isize;
        let work = n as f64 * (2 * max_lag + 1) as f64;
        let d = ((work / 5e7).sqrt().ceil() as usize).max(1);
        let best_over = |lags: &mut dyn Iterator<Item = isize>, stride: usize| {
            let mut best: Option<(isize, f64)> = None;
            for lag in lags {
                if let Some(c) = lagged_correlation(vehicle, platform, lag, stride) {
                    // Ties go to the smallest |lag| (earliest found when scanning outward).
                    if best.is_none_or(|(_, b)| c > b) {
                        best = Some((lag, c));
                    }
                }
            }
            best
        };
        let outward = |centre: isize, radius: isize| {
            (0..=radius).flat_map(move |r| {
                if r == 0 {
                    vec![centre]
                } else {
                    vec![centre - r, centre + r]
                }
            })
        };
        let coarse = if d > 1 {
            let lags = outward(0, max_lag / d as isize).map(|l| l * d as isize);
            best_over(&mut lags.into_iter(), d)?.0
        } else {
            0
        };
        let radius = if d > 1 { d as isize } else { max_lag };
        let mut fine = outward(coarse, radius).filter(|l| l.abs() <= max_lag);
        best_over(&mut fine, 1).map(|(lag, _)| lag as f64 * step_s)
    }

    /// A deterministic test signal of `n` samples: a random walk (xorshift), a constant,
    /// the walk with one NaN, a tiny sine, or the walk rounded (many ties).
    fn test_signal(state: &mut u64, n: usize, kind: u32) -> Vec<f64> {
        let mut walk = 0.0;
        (0..n)
            .map(|i| {
                *state ^= *state << 13;
                *state ^= *state >> 7;
                *state ^= *state << 17;
                walk = 0.999 * walk + ((*state >> 11) as f64 / (1_u64 << 53) as f64 - 0.5);
                match kind {
                    0 => walk,
                    1 => 3.0,
                    2 if i == n / 3 => f64::NAN,
                    2 => walk,
                    3 => (i as f64 * 0.001).sin() * 1e-9,
                    _ => walk.round(),
                }
            })
            .collect()
    }

    fn bits(value: Option<f64>) -> Option<u64> {
        value.map(f64::to_bits)
    }

    #[test]
    fn every_lag_of_the_table_is_lagged_correlation_bit_for_bit() {
        let mut state = 0x9E37_79B9_7F4A_7C15;
        let mut compared = 0;
        for n in 0..40 {
            for kind in 0..5 {
                let v = test_signal(&mut state, n, kind);
                // Unequal lengths: the common length counts.
                let p = test_signal(&mut state, n + kind as usize, (kind + 1) % 5);
                let m = n as isize;
                for (lo, hi) in [(-m - 3, m + 3), (-2, 1), (0, 6), (-7, -1), (3, 2)] {
                    let table = correlations_over(&v, &p, lo, hi);
                    assert_eq!(table.len(), (hi - lo + 1).max(0) as usize);
                    for (k, c) in table.iter().enumerate() {
                        let lag = lo + k as isize;
                        assert_eq!(
                            bits(*c),
                            bits(lagged_correlation(&v, &p, lag, 1)),
                            "n {n} kind {kind} lag {lag}"
                        );
                        compared += 1;
                    }
                }
            }
        }
        let v = test_signal(&mut state, 3000, 0);
        let p = test_signal(&mut state, 2900, 0);
        for (k, c) in correlations_over(&v, &p, -2905, 2905).iter().enumerate() {
            let lag = k as isize - 2905;
            assert_eq!(
                bits(*c),
                bits(lagged_correlation(&v, &p, lag, 1)),
                "lag {lag}"
            );
        }
        assert!(compared > 10_000, "{compared}");
    }

    #[test]
    fn the_delay_is_the_one_of_the_scalar_search_bit_for_bit() {
        let mut state = 0x2545_F491_4F6C_DD1D;
        // Short signals (one pass over every lag) and long ones (coarse to fine, d up to 5).
        for n in [
            0_usize, 3, 4, 5, 9, 17, 100, 1000, 7100, 12_000, 40_000, 120_000,
        ] {
            for kind in 0..5 {
                for (step_s, max_lag_s) in [
                    (1e-3, 5.0),
                    (1e-3, 0.004),
                    (2e-3, 2.0),
                    (1e-3, 0.0),
                    (1e-3, -1.0),
                    (f64::NAN, 1.0),
                ] {
                    if n >= 40_000 && (kind != 0 || max_lag_s != 5.0) {
                        continue; // the long ones once: the reference takes a while
                    }
                    let v = test_signal(&mut state, n, kind);
                    let mut p = test_signal(&mut state, n + n % 3, kind % 4);
                    // The platform partly follows the vehicle, n/7 samples later.
                    let shift = n / 7;
                    if shift > 0 {
                        for i in (shift..p.len().min(n)).rev() {
                            p[i] = 0.5 * v[i - shift] + 0.1 * p[i];
                        }
                    }
                    let expected = reference_delay(&v, &p, step_s, max_lag_s);
                    let found = delay_at_max_cross_correlation(&v, &p, step_s, max_lag_s);
                    assert_eq!(
                        bits(found),
                        bits(expected),
                        "n {n} kind {kind} step {step_s} max lag {max_lag_s}: {found:?} vs {expected:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn limit_fraction_counts_flags() {
        assert_eq!(fraction(&[true, false, false, true]), 0.5);
        assert_eq!(fraction(&[]), 0.0);
    }
}
