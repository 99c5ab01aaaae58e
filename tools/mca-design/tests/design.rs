#![allow(clippy::expect_used)] // a test asserts by panicking
//! The design tool produces the shipped defaults, and its choices are the edges of the
//! constraints: each chosen gain passes, the next one up on the grid fails (and the next
//! heave corner down), judged by independent closed forms where there are some.

use efds_config::mca::McaAlgorithm;
use efds_config::McaParams;
use efds_mca_design::{design, simulate, WorstCase};
use shared_types::{mca_flags, GRAVITY_M_S2};

#[test]
fn the_default_rig_and_thresholds_give_exactly_the_shipped_defaults() {
    let result = design(&McaParams::default(), &WorstCase::default()).expect("feasible");
    assert_eq!(result.params, McaParams::default());
    // And designing from the dissertation's Table 3.18 gains lands on the same values.
    let table_3_18 = McaParams {
        tilt_lateral_scale: 0.25,
        hf_longitudinal_scale: 0.2,
        hf_lateral_scale: 0.25,
        heave_hp_omega_rad_s: 0.72,
        ..McaParams::default()
    };
    let again = design(&table_3_18, &WorstCase::default()).expect("feasible");
    assert_eq!(again.params, McaParams::default());
}

#[test]
fn the_tilt_gain_is_the_largest_whose_half_g_step_stays_inside_7_degrees() {
    // Closed form: the settled tilt is asin(k·0.5); ≤ 7° ⇔ k ≤ sin 7°/0.5 = 0.2437, so on
    // the 0.05 grid k = 0.2, and 0.25 (asin 0.125 = 7.18°) must be refused.
    let bound = 7.0_f64.to_radians().sin() / 0.5;
    assert!((bound - 0.243_73).abs() < 1e-4);
    let params = McaParams::default();
    assert!(params.tilt_lateral_scale <= bound && params.tilt_lateral_scale + 0.05 > bound);
    assert!(
        params.tilt_longitudinal_scale <= bound && params.tilt_longitudinal_scale + 0.05 > bound
    );
    let worst = WorstCase::default();
    let over = McaParams {
        tilt_lateral_scale: 0.25,
        tilt_roll_rate_limit_deg_s: 30.0,
        ..McaParams::default()
    };
    let step = simulate(
        &over,
        &worst,
        [0.0, 0.5 * GRAVITY_M_S2, GRAVITY_M_S2],
        [0.0; 3],
    )
    .expect("simulates");
    assert!(step.flags & mca_flags::TILT_CAPPED != 0);
    // The low-pass alone (ζ = 1, ω = 0.54): tilt = asin(0.1·y), y = 1 − (1 + ωt)e^(−ωt),
    // whose slope 0.1·ω²t·e^(−ωt)/√(1 − (0.1·y)²) peaks near t = 1/ω at
    // 0.1·(ω/e)/√(1 − (0.1·(1 − 2/e))²) = 1.139 °/s.
    let opened = McaParams {
        tilt_pitch_rate_limit_deg_s: 30.0,
        ..McaParams::default()
    };
    let braking = simulate(
        &opened,
        &worst,
        [-0.5 * GRAVITY_M_S2, 0.0, GRAVITY_M_S2],
        [0.0; 3],
    )
    .expect("simulates");
    let e = std::f64::consts::E;
    let closed_form = 0.1 * 0.54 / e / (1.0 - (0.1 * (1.0 - 2.0 / e)).powi(2)).sqrt();
    let measured = braking.max_tilt_rate_rad_s[1];
    assert!(
        (measured - closed_form).abs() < 1e-3 * closed_form,
        "{measured} vs {closed_form}"
    );
    assert!(measured < 3.6_f64.to_radians());
}

#[test]
fn the_heave_corner_is_the_smallest_that_fits_the_margin() {
    let worst = WorstCase::default();
    let bound_m = worst.heave_margin * McaParams::default().heave_limit_m;
    let peak = |omega: f64| {
        let params = McaParams {
            heave_hp_omega_rad_s: omega,
            ..McaParams::default()
        };
        simulate(&params, &worst, [0.0, 0.0, 1.5 * GRAVITY_M_S2], [0.0; 3])
            .expect("simulates")
            .max_heave_m
    };
    let chosen = McaParams::default().heave_hp_omega_rad_s;
    assert!(peak(chosen) <= bound_m);
    assert!(
        peak(chosen - 0.5) > bound_m,
        "{} ≤ {bound_m}",
        peak(chosen - 0.5)
    );
}

#[test]
fn mca2_gains_are_the_largest_whose_weave_stays_uncapped() {
    let worst = WorstCase::default();
    let omega = 2.0 * std::f64::consts::PI * worst.weave_hz;
    let weave_peak = |params: &McaParams, axis: usize| {
        let mut mca = efds_mca::Mca::new(params, worst.tick_period_s).expect("builds");
        let mut peak: f64 = 0.0;
        for k in 1..=30_000 {
            let a = worst.weave_g * GRAVITY_M_S2 * (omega * k as f64 * 1e-3).sin();
            let f = if axis == 0 {
                [0.0, a, GRAVITY_M_S2]
            } else {
                [-a, 0.0, GRAVITY_M_S2]
            };
            let motion = shared_types::VehicleMotion {
                specific_force_head_m_s2: f,
                ..Default::default()
            };
            let pose = mca.step(&motion);
            peak = peak.max(
                if axis == 0 {
                    pose.pose.roll_rad
                } else {
                    pose.pose.pitch_rad
                }
                .abs(),
            );
        }
        peak
    };
    let mca2 = McaParams {
        algorithm: McaAlgorithm::Mca2,
        ..McaParams::default()
    };
    let cap = 7.0_f64.to_radians();
    assert!(weave_peak(&mca2, 0) < cap);
    assert!(weave_peak(&mca2, 1) < cap);
    let lateral_up = McaParams {
        hf_lateral_scale: mca2.hf_lateral_scale + 0.05,
        ..mca2.clone()
    };
    let longitudinal_up = McaParams {
        hf_longitudinal_scale: mca2.hf_longitudinal_scale + 0.05,
        ..mca2.clone()
    };
    assert!(weave_peak(&lateral_up, 0) >= cap - 1e-12);
    assert!(weave_peak(&longitudinal_up, 1) >= cap - 1e-12);
}

#[test]
fn an_impossible_worst_case_is_refused_by_name() {
    let worst = WorstCase {
        heave_margin: 1e-6,
        ..WorstCase::default()
    };
    let err = design(&McaParams::default(), &worst)
        .expect_err("infeasible")
        .to_string();
    assert!(err.contains("mca.heave_hp_omega_rad_s"), "{err}");
    let bad = WorstCase {
        horizontal_step_g: -1.0,
        ..WorstCase::default()
    };
    assert!(design(&McaParams::default(), &bad).is_err());
}
