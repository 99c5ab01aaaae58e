use super::*;
use crate::spectrum::welch;

/// 6.5 km of profile: enough for the spectral checks, quick to build in a debug build.
const TEST_SPEC: IsoProfileSpec = IsoProfileSpec {
    spacing_m: 0.05,
    samples_log2: 17,
};

/// Heights sampled the way the vehicle samples them: at t = k·dt, distance u·t.
fn time_series(
    road: &dyn RoadSurface,
    track: RoadTrack,
    start_m: f64,
    speed_m_s: f64,
    dt_s: f64,
    count: usize,
) -> Vec<f64> {
    (0..count)
        .map(|k| road.height_m(track, start_m + speed_m_s * k as f64 * dt_s))
        .collect()
}

/// Welch's estimate in time, converted to space (G(n) = u·G(f), n = f/u): the estimated
/// Gd(n0) (mean of G(n)·(n/n0)² over 0.05–1 cycles/m) and the log-log slope there.
fn spatial_estimate(samples: &[f64], speed_m_s: f64, dt_s: f64) -> (f64, f64) {
    let fs = 1.0 / dt_s;
    // Segments of ≥ 100 m: bins of ≤ 0.01 cycles/m.
    let segment = ((100.0 / speed_m_s) * fs).ceil() as usize;
    let spectrum = welch(samples, fs, segment).unwrap();
    let spatial = crate::spectrum::Spectrum {
        frequency: spectrum.frequency.iter().map(|f| f / speed_m_s).collect(),
        psd: spectrum.psd.iter().map(|p| p * speed_m_s).collect(),
        segments: spectrum.segments,
    };
    let n0 = REFERENCE_SPATIAL_FREQUENCY_CYC_M;
    let band: Vec<f64> = spatial
        .band(0.05, 1.0)
        .map(|(n, g)| g * (n / n0).powi(2))
        .collect();
    let gd = band.iter().sum::<f64>() / band.len() as f64;
    (gd, spatial.log_log_slope(0.05, 1.0).unwrap())
}

#[test]
fn class_values_are_those_of_iso_8608() {
    // docs/models.md §3, in 1e-6 m³.
    let expected = [
        16.0, 64.0, 256.0, 1024.0, 4096.0, 16384.0, 65536.0, 262144.0,
    ];
    for (class, gd) in RoadClass::ALL.iter().zip(expected) {
        assert!(
            (class.gd_n0_m3() / (gd * 1e-6) - 1.0).abs() < 1e-12,
            "{class:?}"
        );
        assert_eq!(RoadClass::from_letter(&format!("{class:?}")), Some(*class));
    }
    assert_eq!(RoadClass::from_letter("c"), Some(RoadClass::C));
    assert_eq!(RoadClass::from_letter("I"), None);
}

#[test]
fn welch_estimate_of_classes_a_c_e_at_two_speeds_has_the_class_level_and_slope() {
    let dt_s = 0.001;
    for (class, seed) in [(RoadClass::A, 11), (RoadClass::C, 12), (RoadClass::E, 13)] {
        let road = IsoRoad::new(class, seed, 0.0, 20.0, TEST_SPEC).unwrap();
        for speed_m_s in [10.0, 30.0] {
            // 3 km from 100 m on, past the fade-in.
            let count = (3000.0 / speed_m_s / dt_s) as usize;
            for track in [RoadTrack::Left, RoadTrack::Right] {
                let samples = time_series(&road, track, 100.0, speed_m_s, dt_s, count);
                let (gd, slope) = spatial_estimate(&samples, speed_m_s, dt_s);
                let ratio = gd / class.gd_n0_m3();
                println!("{class:?} {speed_m_s} m/s {track:?}: Gd(n0) ratio {ratio:.4}, slope {slope:.4}");
                assert!(
                    (ratio - 1.0).abs() < 0.15,
                    "{class:?} {speed_m_s} {track:?}: {ratio}"
                );
                assert!(
                    (slope + 2.0).abs() < 0.2,
                    "{class:?} {speed_m_s} {track:?}: {slope}"
                );
            }
        }
    }
}

#[test]
fn variance_matches_the_closed_form() {
    // docs/models.md §3: class C, σ² = π·Gd(n0)·n0²/(2·n00) = 3.66e-4 m² (σ ≈ 19 mm).
    let road = IsoRoad::new(RoadClass::C, 5, 0.0, 0.0, IsoProfileSpec::default()).unwrap();
    assert!((closed_form_variance_m2(RoadClass::C.gd_n0_m3()) / 3.66e-4 - 1.0).abs() < 0.002);
    for track in [RoadTrack::Left, RoadTrack::Right] {
        let samples = road.samples_m(track);
        let mean = samples.iter().map(|&z| f64::from(z)).sum::<f64>() / samples.len() as f64;
        let variance = samples
            .iter()
            .map(|&z| (f64::from(z) - mean).powi(2))
            .sum::<f64>()
            / samples.len() as f64;
        println!(
            "{track:?}: variance {variance:.6e} m², band integral {:.6e}, closed form {:.6e}",
            road.design_variance_m2(),
            3.66e-4
        );
        assert!(mean.abs() < 1e-6, "{mean}");
        // The synthesised band (1/52 km … 10 cycles/m) holds 99.7 % of the closed form.
        assert!(
            (variance / road.design_variance_m2() - 1.0).abs() < 1e-3,
            "{variance}"
        );
        assert!((variance / 3.66e-4 - 1.0).abs() < 0.01, "{variance}");
    }
}

#[test]
fn track_correlation_is_the_one_asked_for_and_keeps_the_psd() {
    let correlation = |road: &IsoRoad| {
        let (l, r) = (
            road.samples_m(RoadTrack::Left),
            road.samples_m(RoadTrack::Right),
        );
        let dot = |a: &[f32], b: &[f32]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| f64::from(*x) * f64::from(*y))
                .sum::<f64>()
        };
        dot(l, r) / (dot(l, l) * dot(r, r)).sqrt()
    };
    for (rho, tolerance) in [(0.0, 0.1), (0.5, 0.1), (0.9, 0.05), (1.0, 1e-9)] {
        let road = IsoRoad::new(RoadClass::C, 21, rho, 0.0, TEST_SPEC).unwrap();
        let measured = correlation(&road);
        println!("asked {rho}, measured {measured:.4}");
        assert!((measured - rho).abs() < tolerance, "{rho}: {measured}");
        let samples = time_series(&road, RoadTrack::Right, 0.0, 20.0, 0.001, 150_000);
        let (gd, _) = spatial_estimate(&samples, 20.0, 0.001);
        assert!(
            (gd / RoadClass::C.gd_n0_m3() - 1.0).abs() < 0.15,
            "{rho}: {gd}"
        );
    }
    assert!(IsoRoad::new(RoadClass::C, 1, 1.5, 0.0, TEST_SPEC).is_err());
    assert!(IsoRoad::new(RoadClass::C, 1, 0.0, -1.0, TEST_SPEC).is_err());
}

#[test]
fn the_same_seed_gives_the_same_road_and_another_seed_another() {
    let a = IsoRoad::new(RoadClass::B, 99, 0.0, 0.0, TEST_SPEC).unwrap();
    let b = IsoRoad::new(RoadClass::B, 99, 0.0, 0.0, TEST_SPEC).unwrap();
    let c = IsoRoad::new(RoadClass::B, 100, 0.0, 0.0, TEST_SPEC).unwrap();
    assert_eq!(a.samples_m(RoadTrack::Left), b.samples_m(RoadTrack::Left));
    assert_ne!(a.samples_m(RoadTrack::Left), c.samples_m(RoadTrack::Left));
    // Left and right are independent draws, not the same profile.
    assert_ne!(a.samples_m(RoadTrack::Left), a.samples_m(RoadTrack::Right));
}

#[test]
fn height_is_continuous_periodic_faded_in_and_defined_everywhere() {
    let road = IsoRoad::new(RoadClass::D, 4, 0.0, 20.0, TEST_SPEC).unwrap();
    let period = TEST_SPEC.period_m();
    // Level at and before the start; the full profile past the fade-in.
    assert_eq!(road.height_m(RoadTrack::Left, 0.0), 0.0);
    assert_eq!(road.height_m(RoadTrack::Left, -3.0), 0.0);
    for x in [20.0, 123.456, 5000.0] {
        let full = road.periodic_height_m(RoadTrack::Left, x);
        assert_eq!(road.height_m(RoadTrack::Left, x), full);
        // Periodic: one period on, the same height (to the rounding of x).
        let later = road.height_m(RoadTrack::Left, x + 3.0 * period);
        assert!((later - full).abs() < 1e-6, "{x}: {later} vs {full}");
    }
    // Continuous: a step of 1 µm changes the height by at most slope·1 µm.
    let samples = road.samples_m(RoadTrack::Left);
    let max_step = samples
        .windows(2)
        .map(|w| f64::from((w[1] - w[0]).abs()))
        .fold(0.0, f64::max);
    let max_slope = max_step / TEST_SPEC.spacing_m;
    for i in 0..10_000 {
        let x = 30.0 + i as f64 * 0.0137;
        let jump =
            (road.height_m(RoadTrack::Left, x + 1e-6) - road.height_m(RoadTrack::Left, x)).abs();
        assert!(jump <= max_slope * 1e-6 * 1.01 + 1e-12, "{x}: {jump}");
    }
    // At a sample the interpolation returns the sample.
    assert_eq!(
        road.height_m(RoadTrack::Right, 100.0),
        f64::from(road.samples_m(RoadTrack::Right)[2000])
    );
    // Without fade-in, negative distances wrap around the period.
    let bare = IsoRoad::new(RoadClass::D, 4, 0.0, 0.0, TEST_SPEC).unwrap();
    let wrapped = bare.height_m(RoadTrack::Left, -2.5);
    let expected = bare.height_m(RoadTrack::Left, period - 2.5);
    assert!((wrapped - expected).abs() < 1e-9, "{wrapped} vs {expected}");
    // Nothing panics on nonsense; a non-finite distance gives a non-finite height.
    assert!(road.height_m(RoadTrack::Left, f64::NAN).is_nan());
    assert!(!road.height_m(RoadTrack::Left, f64::INFINITY).is_finite());
    assert!(road.height_m(RoadTrack::Left, 1e300).is_finite());
    assert_eq!(road.height_m(RoadTrack::Left, -1e300), 0.0);
    assert!(bare.height_m(RoadTrack::Left, -1e300).is_finite());
}

#[test]
fn the_rear_axle_sees_the_front_profile_delayed_by_wheelbase_over_speed() {
    // The vehicle samples the front wheels at s and the rear at s − wheelbase.
    let road = IsoRoad::new(RoadClass::C, 8, 0.0, 20.0, TEST_SPEC).unwrap();
    let wheelbase_m = 2.34;
    let dt_s = 0.001;
    for speed_m_s in [5.0, 20.0, 35.0] {
        let count = 20_000;
        let front: Vec<f64> = (0..count)
            .map(|k| road.height_m(RoadTrack::Left, 50.0 + speed_m_s * k as f64 * dt_s))
            .collect();
        let rear: Vec<f64> = (0..count)
            .map(|k| {
                road.height_m(
                    RoadTrack::Left,
                    50.0 + speed_m_s * k as f64 * dt_s - wheelbase_m,
                )
            })
            .collect();
        // The lag that maximises the cross-correlation, searched over 0 … 2 s.
        let max_lag = 2000;
        let correlation: Vec<f64> = (0..max_lag)
            .map(|lag| (0..count - max_lag).map(|k| front[k] * rear[k + lag]).sum())
            .collect();
        let best_lag = (0..max_lag)
            .max_by(|&a, &b| correlation[a].total_cmp(&correlation[b]))
            .unwrap();
        let expected_lag_s = wheelbase_m / speed_m_s;
        let measured_lag_s = best_lag as f64 * dt_s;
        println!(
            "{speed_m_s} m/s: delay {measured_lag_s:.4} s, wheelbase/speed {expected_lag_s:.4} s"
        );
        assert!(
            (measured_lag_s - expected_lag_s).abs() <= dt_s,
            "{speed_m_s}: {measured_lag_s}"
        );
    }
}

#[test]
fn obstacle_has_the_closed_form_height_length_and_area() {
    let (h0, length, start) = (0.08, 2.0, 10.0);
    let bump = SinusoidalObstacle::new(h0, length, start).unwrap();
    assert_eq!(bump.height_m(RoadTrack::Left, start - 0.01), 0.0);
    assert_eq!(bump.height_m(RoadTrack::Left, start + length + 0.01), 0.0);
    assert!(bump.height_m(RoadTrack::Left, start).abs() < 1e-15);
    assert!((bump.height_m(RoadTrack::Right, start + length / 2.0) - h0).abs() < 1e-15);
    assert!((bump.height_m(RoadTrack::Right, start + length / 4.0) - h0 / 2.0).abs() < 1e-12);
    // The area under one period of (h0/2)(1 − cos) is h0·l/2.
    let dx = 1e-4;
    let area: f64 = (0..200_000)
        .map(|i| bump.height_m(RoadTrack::Left, 9.0 + i as f64 * dx) * dx)
        .sum();
    assert!((area / (h0 * length / 2.0) - 1.0).abs() < 1e-4, "{area}");
    // In time at speed u (eq. 3.20–3.21): h = (h0/2)(1 − cos ω_r t), ω_r = 2π u/l_r,
    // over the time l_r/u.
    let speed = 12.0;
    let omega = 2.0 * PI * speed / length;
    for i in 0..=100 {
        let t = i as f64 * (length / speed) / 100.0;
        let expected = h0 / 2.0 * (1.0 - (omega * t).cos());
        assert!((bump.height_m(RoadTrack::Left, start + speed * t) - expected).abs() < 1e-12);
    }
    let left_only = SinusoidalObstacle {
        on_right: false,
        ..bump
    };
    assert_eq!(left_only.height_m(RoadTrack::Right, start + 1.0), 0.0);
    assert!(SinusoidalObstacle::new(0.1, 0.0, 0.0).is_err());
    assert!(SinusoidalObstacle::new(f64::NAN, 1.0, 0.0).is_err());
}

#[test]
fn a_csv_profile_plays_back_what_was_written() {
    let text = "t_s,x_m,z_left_m,z_right_m\n0.0,0.0,0.0,0.01\n0.001,0.02,0.002,0.01\n0.002,0.04,0.004,-0.01\n";
    let road = TabulatedRoad::from_csv_str(text, "text").unwrap();
    assert_eq!(road.len(), 3);
    assert!((road.spacing_m() - 0.02).abs() < 1e-12);
    assert!((road.height_m(RoadTrack::Left, 0.01) - 0.001).abs() < 1e-12);
    assert!((road.height_m(RoadTrack::Right, 0.03) - 0.0).abs() < 1e-12);
    // Held before the start and past the end.
    assert_eq!(road.height_m(RoadTrack::Left, -5.0), 0.0);
    assert!((road.height_m(RoadTrack::Left, 9.0) - 0.004).abs() < 1e-12);
    assert!((road.height_m(RoadTrack::Left, 0.04) - 0.004).abs() < 1e-12);
    // Three columns without header.
    let bare =
        TabulatedRoad::from_csv_str("# x, l, r\n1.0,0.1,0.2\n1.5,0.3,0.4\n", "bare").unwrap();
    assert!((bare.height_m(RoadTrack::Right, 1.25) - 0.3).abs() < 1e-12);
    assert!(bare.height_m(RoadTrack::Right, f64::NAN).is_nan());
    // Errors name the line and what is wrong.
    let cases = [
        ("x_m,z_left_m\n0,0\n1,0\n", "z_right_m"),
        ("0,0,0\n1,0,zero\n", "line 2"),
        ("0,0,0\n", "at least 2"),
        ("0,0,0\n1,0,0\n3,0,0\n", "uniform spacing"),
        ("0,0,0,0,0\n", "5 columns"),
        ("1,0,0\n0,0,0\n", "do not rise"),
    ];
    for (text, needle) in cases {
        let err = TabulatedRoad::from_csv_str(text, "bad.csv")
            .unwrap_err()
            .to_string();
        assert!(err.contains(needle) && err.contains("bad.csv"), "{err}");
    }
    let missing = TabulatedRoad::from_csv_path(Path::new("/nonexistent/road.csv")).unwrap_err();
    assert!(missing.to_string().contains("/nonexistent/road.csv"));
}

#[test]
fn a_road_is_its_profile_plus_its_obstacle() {
    let iso = IsoRoad::new(RoadClass::A, 2, 0.0, 0.0, TEST_SPEC).unwrap();
    let bump = SinusoidalObstacle::new(0.1, 1.0, 30.0).unwrap();
    let road = Road {
        profile: RoadProfile::Iso(iso.clone()),
        obstacle: Some(bump),
    };
    for x in [10.0, 30.25, 30.5, 31.5] {
        let expected = iso.height_m(RoadTrack::Left, x) + bump.height_m(RoadTrack::Left, x);
        assert_eq!(road.height_m(RoadTrack::Left, x), expected);
    }
    assert_eq!(Road::flat().height_m(RoadTrack::Right, 12.0), 0.0);
}
