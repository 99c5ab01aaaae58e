//! Unit tests of the filters against closed forms and printed tables.

use super::*;

const T_S: f64 = 1e-3;

fn tustin() -> Tustin {
    Tustin::new(T_S).unwrap()
}

/// `value` rounds to `printed` at the printed number of significant digits.
fn matches_printed(value: f64, printed: f64, significant_digits: i32) {
    let scale = 10f64.powi(significant_digits - 1 - printed.abs().log10().floor() as i32);
    assert_eq!(
        (value * scale).round(),
        (printed * scale).round(),
        "{value} does not print as {printed}"
    );
}

#[test]
fn eq_3_83_and_3_86_second_order_high_pass() {
    // (0.999z² − 1.998z + 0.999)/(z² − 1.998z + 0.998): s²/(s² + 2s + 1) at 1 ms.
    let filter = SecondOrder::new(Pass::HighPass, 1.0, 1.0, tustin()).unwrap();
    let [b0, b1, b2] = filter.numerator();
    let [a0, a1, a2] = filter.denominator();
    matches_printed(b0, 0.999, 3);
    matches_printed(b1, -1.998, 4);
    matches_printed(b2, 0.999, 3);
    assert_eq!(a0, 1.0);
    matches_printed(a1, -1.998, 4);
    matches_printed(a2, 0.998, 3);
}

#[test]
fn eq_3_84_first_order_low_pass_longitudinal() {
    // (0.0007138z + 0.0007138)/(z − 0.9986): ω/(s + ω), ω = 1/0.7 rad/s.
    let filter = FirstOrder::new(Pass::LowPass, 1.0 / 0.7, tustin()).unwrap();
    let [b0, b1] = filter.numerator();
    matches_printed(b0, 0.0007138, 4);
    matches_printed(b1, 0.0007138, 4);
    matches_printed(filter.denominator()[1], -0.9986, 4);
}

#[test]
fn eq_3_85_first_order_high_pass_pitch_rate() {
    // 0.9967(z − 1)/(z − 0.9934): s/(s + ω), ω = 2/0.3 rad/s.
    let filter = FirstOrder::new(Pass::HighPass, 2.0 / 0.3, tustin()).unwrap();
    let [b0, b1] = filter.numerator();
    matches_printed(b0, 0.9967, 4);
    matches_printed(b1, -0.9967, 4);
    matches_printed(filter.denominator()[1], -0.9934, 4);
}

#[test]
fn eq_3_87_first_order_low_pass_lateral() {
    // (9.999e-5z + 9.999e-5)/(z − 0.9998): ω/(s + ω), ω = 0.2 rad/s.
    let filter = FirstOrder::new(Pass::LowPass, 0.2, tustin()).unwrap();
    let [b0, b1] = filter.numerator();
    matches_printed(b0, 9.999e-5, 4);
    matches_printed(b1, 9.999e-5, 4);
    matches_printed(filter.denominator()[1], -0.9998, 4);
}

#[test]
fn worked_vector_at_100_hz() {
    // docs/models.md §6 (check): s²/(s + 2.5)² at T = 10 ms.
    let filter = SecondOrder::new(Pass::HighPass, 2.5, 1.0, Tustin::new(0.01).unwrap()).unwrap();
    let expected_b = [0.9754610578, -1.950922116, 0.9754610578];
    let expected_a = [1.0, -1.950617284, 0.9512269471];
    for (got, want) in filter.numerator().iter().zip(expected_b) {
        assert!((got - want).abs() < 1e-9, "b: {got} vs {want}");
    }
    for (got, want) in filter.denominator().iter().zip(expected_a) {
        assert!((got - want).abs() < 1e-9, "a: {got} vs {want}");
    }
}

#[test]
fn dc_and_high_frequency_gains() {
    for section in [
        Section::standard(Pass::LowPass, 1, 3.0, 1.0, tustin()).unwrap(),
        Section::standard(Pass::LowPass, 2, 3.0, 0.7, tustin()).unwrap(),
    ] {
        // 1 + a1 + a2 ≈ (ωT)² cancels: ~1e-11 of rounding.
        assert!((section.dc_gain() - 1.0).abs() < 1e-9);
        // Tustin maps s = ∞ to z = −1: a low-pass has an exact zero there.
        assert!(section.nyquist_gain().abs() < 1e-12);
        assert!(section.is_stable());
    }
    for section in [
        Section::standard(Pass::HighPass, 1, 3.0, 1.0, tustin()).unwrap(),
        Section::standard(Pass::HighPass, 2, 3.0, 0.7, tustin()).unwrap(),
    ] {
        assert!(section.dc_gain().abs() < 1e-12);
        assert!((section.nyquist_gain() - 1.0).abs() < 1e-12);
        assert!(section.is_stable());
    }
    // The same from the time domain: a long constant input settles at the DC gain.
    let mut low_pass = SecondOrder::new(Pass::LowPass, 3.0, 0.7, tustin()).unwrap();
    let mut high_pass = SecondOrder::new(Pass::HighPass, 3.0, 0.7, tustin()).unwrap();
    let (mut lp, mut hp) = (0.0, 0.0);
    for _ in 0..20_000 {
        lp = low_pass.step(2.0);
        hp = high_pass.step(2.0);
    }
    assert!((lp - 2.0).abs() < 1e-9, "{lp}");
    assert!(hp.abs() < 1e-9, "{hp}");
    // An alternating input (z = −1) passes the high-pass with gain 1 once settled.
    let mut high_pass = FirstOrder::new(Pass::HighPass, 3.0, tustin()).unwrap();
    let mut y = 0.0;
    for k in 0..20_000 {
        y = high_pass.step(if k % 2 == 0 { 1.0 } else { -1.0 });
    }
    assert!((y.abs() - 1.0).abs() < 1e-9, "{y}");
}

#[test]
fn first_order_low_pass_step_response_within_the_bilinear_error_bound() {
    // Continuous: y(t) = 1 − e^(−t/τ). Tustin treats the step as a ramp over the first
    // half sample (error ≤ ωT/2 at k = 0) and its pole (1 − x/2)/(1 + x/2), x = ωT,
    // differs from e^(−x) by at most x³/12 per step.
    let tau_s = 0.05;
    let omega = 1.0 / tau_s;
    let x = omega * T_S;
    let mut filter = FirstOrder::new(Pass::LowPass, omega, tustin()).unwrap();
    let mut worst: f64 = 0.0;
    for k in 0..2_000 {
        let t = k as f64 * T_S;
        let y = filter.step(1.0);
        let exact = 1.0 - (-t / tau_s).exp();
        let bound = x / 2.0 + k as f64 * x.powi(3) / 12.0;
        let error = (y - exact).abs();
        assert!(error <= bound, "k {k}: error {error} > bound {bound}");
        worst = worst.max(error);
    }
    // The bound is not vacuous: the first-sample error is nearly x/2.
    assert!(worst > 0.9 * x / 2.0, "{worst}");
}

#[test]
fn prewarping_matches_the_continuous_gain_at_the_prewarp_frequency() {
    // A coarse step makes the warping visible: ω = 200 rad/s at T = 10 ms (ωT = 2).
    let step_s = 0.01;
    let omega = 200.0;
    let warped = Tustin::prewarped(step_s, omega).unwrap();
    let plain = Tustin::new(step_s).unwrap();
    // First-order low-pass: |H(jω)| = 1/√2 at its corner.
    let prewarped_lp = FirstOrder::new(Pass::LowPass, omega, warped).unwrap();
    let plain_lp = FirstOrder::new(Pass::LowPass, omega, plain).unwrap();
    let half_power = std::f64::consts::FRAC_1_SQRT_2;
    assert!((prewarped_lp.gain_at(omega, step_s) - half_power).abs() < 1e-12);
    assert!((plain_lp.gain_at(omega, step_s) - half_power).abs() > 0.05);
    // Second-order high-pass: |H(jω_n)| = 1/(2ζ).
    let zeta = 0.3;
    let prewarped_hp = SecondOrder::new(Pass::HighPass, omega, zeta, warped).unwrap();
    assert!((prewarped_hp.gain_at(omega, step_s) - 1.0 / (2.0 * zeta)).abs() < 1e-12);
    assert!(matches!(
        Tustin::prewarped(step_s, 400.0),
        Err(FilterError::PrewarpAboveNyquist { .. })
    ));
}

#[test]
fn from_continuous_reproduces_the_standard_sections() {
    // A general biquad written out by hand equals the standard constructor.
    let (omega, zeta) = (4.0, 0.8);
    let general = SecondOrder::from_continuous(
        [0.0, 0.0, omega * omega],
        [1.0, 2.0 * zeta * omega, omega * omega],
        tustin(),
    )
    .unwrap();
    // docs/models.md §6 closed form: low-pass b = ω²·[1, 2, 1]/a0.
    let k = 2.0 / T_S;
    let a0 = k * k + 2.0 * zeta * omega * k + omega * omega;
    let b0 = omega * omega / a0;
    let [g0, g1, g2] = general.numerator();
    assert!((g0 - b0).abs() < 1e-15 && (g1 - 2.0 * b0).abs() < 1e-15);
    assert!((g2 - b0).abs() < 1e-15);
    let a1 = 2.0 * (omega * omega - k * k) / a0;
    let a2 = (k * k - 2.0 * zeta * omega * k + omega * omega) / a0;
    let [_, d1, d2] = general.denominator();
    assert!((d1 - a1).abs() < 1e-14 && (d2 - a2).abs() < 1e-14);
}

#[test]
fn reset_returns_to_rest() {
    let mut filter = SecondOrder::new(Pass::HighPass, 1.0, 1.0, tustin()).unwrap();
    let first = filter.step(1.0);
    filter.step(5.0);
    filter.reset();
    assert_eq!(filter.step(1.0), first);
    let mut cascade = Cascade::new(vec![
        Section::standard(Pass::HighPass, 2, 1.0, 1.0, tustin()).unwrap(),
        Section::standard(Pass::LowPass, 1, 2.0, 1.0, tustin()).unwrap(),
    ]);
    let first = cascade.step(1.0);
    cascade.step(3.0);
    cascade.reset();
    assert_eq!(cascade.step(1.0), first);
}

#[test]
fn cascade_of_two_first_order_sections_equals_their_product() {
    // ω1/(s + ω1) · ω2/(s + ω2) = ω1ω2/(s² + (ω1 + ω2)s + ω1ω2), and Tustin of a
    // product is the product of the Tustins.
    let (w1, w2) = (2.0, 7.0);
    let mut cascade = Cascade::new(vec![
        Section::standard(Pass::LowPass, 1, w1, 1.0, tustin()).unwrap(),
        Section::standard(Pass::LowPass, 1, w2, 1.0, tustin()).unwrap(),
    ]);
    let mut single =
        SecondOrder::from_continuous([0.0, 0.0, w1 * w2], [1.0, w1 + w2, w1 * w2], tustin())
            .unwrap();
    for k in 0..5_000 {
        let x = (k as f64 * 0.013).sin() + if k > 100 { 1.0 } else { 0.0 };
        let (a, b) = (cascade.step(x), single.step(x));
        // Two realisations of the same H(z) round differently: ~1e-12 found.
        assert!((a - b).abs() < 1e-10, "k {k}: {a} vs {b}");
    }
    assert!((cascade.dc_gain() - 1.0).abs() < 1e-9);
    assert!(cascade.is_stable());
}

#[test]
fn rate_limiter_ramps_at_its_limit_then_follows() {
    let rate = 0.5;
    let mut limiter = RateLimiter::new(rate, T_S).unwrap();
    // A unit step takes 1/0.5 = 2 s = 2000 steps.
    for k in 1..=2_000 {
        let y = limiter.step(1.0);
        assert!((y - k as f64 * rate * T_S).abs() < 1e-12, "k {k}: {y}");
        assert!(limiter.is_limited() || k == 2_000);
        assert!((limiter.rate_per_s() - rate).abs() < 1e-9);
    }
    assert!((limiter.output() - 1.0).abs() < 1e-12);
    let y = limiter.step(1.0 + 1e-4);
    assert!(!limiter.is_limited());
    assert!((y - (1.0 + 1e-4)).abs() < 1e-15);
    limiter.reset();
    assert_eq!(limiter.output(), 0.0);
    assert!(RateLimiter::new(0.0, T_S).is_err());
}

#[test]
fn trapezoidal_integrators_against_closed_forms() {
    // Input a·t (starting from 0, so the start is continuous): trapezoid is exact for a
    // linear input, v = a t²/2; integrating that quadratic, the trapezoid rule
    // overestimates by exactly t·T²·v''/12 = a·t·T²/12: p = a t³/6 + a t T²/12.
    let a = 3.0;
    let mut double = DoubleIntegrator::new(T_S).unwrap();
    for k in 0..=3_000 {
        let t = k as f64 * T_S;
        let p = double.step(a * t);
        let v = double.velocity();
        assert!((v - a * t * t / 2.0).abs() < 1e-12, "k {k}: v {v}");
        let exact = a * t.powi(3) / 6.0 + a * t * T_S * T_S / 12.0;
        assert!((p - exact).abs() < 1e-12, "k {k}: p {p} vs {exact}");
        assert_eq!(p, double.position());
    }
    let mut single = Integrator::new(T_S).unwrap();
    for k in 0..=1_000 {
        let t = k as f64 * T_S;
        let y = single.step((2.0 * t).sin());
        // ∫sin(2t) = (1 − cos 2t)/2; trapezoid error ≤ t·T²·max|f''|/12 = t·T²·4/12.
        let exact = (1.0 - (2.0 * t).cos()) / 2.0;
        assert!(
            (y - exact).abs() <= t * T_S * T_S / 3.0 + 1e-15,
            "k {k}: {y}"
        );
    }
    single.reset();
    assert_eq!(single.output(), 0.0);
}

#[test]
fn bad_parameters_are_refused() {
    assert!(Tustin::new(0.0).is_err());
    assert!(Tustin::new(f64::NAN).is_err());
    assert!(FirstOrder::new(Pass::LowPass, -1.0, tustin()).is_err());
    assert!(SecondOrder::new(Pass::LowPass, 1.0, 0.0, tustin()).is_err());
    assert!(Section::standard(Pass::LowPass, 3, 1.0, 1.0, tustin()).is_err());
    assert!(matches!(
        FirstOrder::from_discrete([1.0, 0.0], [0.0, 1.0]),
        Err(FilterError::DegenerateDenominator { .. })
    ));
    assert!(SecondOrder::from_discrete([1.0, 0.0, 0.0], [1.0, f64::NAN, 0.0]).is_err());
}

/// |H(jω)| of the standard continuous sections, closed forms.
fn continuous_second_order(pass: Pass, omega_n: f64, zeta: f64, omega: f64) -> f64 {
    let denominator = (omega_n * omega_n - omega * omega).hypot(2.0 * zeta * omega_n * omega);
    match pass {
        Pass::LowPass => omega_n * omega_n / denominator,
        Pass::HighPass => omega * omega / denominator,
    }
}

fn continuous_first_order(pass: Pass, omega_c: f64, omega: f64) -> f64 {
    let denominator = omega.hypot(omega_c);
    match pass {
        Pass::LowPass => omega_c / denominator,
        Pass::HighPass => omega / denominator,
    }
}

#[test]
fn frequency_responses_match_the_continuous_transfer_functions() {
    // Tustin maps ω to (2/T)·tan(ωT/2) exactly; at 1 ms the warping is below 1e-4
    // relative up to 10 rad/s, so the gains also match the unwarped closed form.
    let warped = |omega: f64| 2.0 / T_S * (omega * T_S / 2.0).tan();
    for pass in [Pass::LowPass, Pass::HighPass] {
        for (omega_n, zeta) in [(0.54, 1.0), (0.63, 1.5), (1.0, 1.91), (5.0, 1.1)] {
            let filter = SecondOrder::new(pass, omega_n, zeta, tustin()).unwrap();
            for omega in [0.1, 0.5, 1.0, 3.0, 10.0] {
                let discrete = filter.gain_at(omega, T_S);
                let exact = continuous_second_order(pass, omega_n, zeta, warped(omega));
                assert!(
                    (discrete - exact).abs() < 1e-7 * exact.max(1e-3),
                    "{pass:?} ωn {omega_n} ζ {zeta} ω {omega}: {discrete} vs {exact}"
                );
                let plain = continuous_second_order(pass, omega_n, zeta, omega);
                assert!((discrete - plain).abs() < 1e-4 * plain.max(1e-3) + 1e-9);
            }
            // At ω_n the gain is 1/(2ζ) for both passes.
            let at_corner = filter.gain_at(omega_n, T_S);
            assert!((at_corner - 1.0 / (2.0 * zeta)).abs() < 1e-5, "{at_corner}");
        }
        for omega_c in [0.2, 1.0 / 0.7, 2.0 / 0.3] {
            let filter = FirstOrder::new(pass, omega_c, tustin()).unwrap();
            for omega in [0.1, 1.0, 10.0] {
                let discrete = filter.gain_at(omega, T_S);
                let exact = continuous_first_order(pass, omega_c, warped(omega));
                assert!(
                    (discrete - exact).abs() < 1e-7 * exact,
                    "{pass:?} {omega_c} {omega}"
                );
            }
            let at_corner = filter.gain_at(omega_c, T_S);
            assert!((at_corner - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-5);
        }
    }
}

#[test]
fn second_order_step_responses_match_the_closed_forms() {
    // Critically damped ω = 2 rad/s: low-pass 1 − (1 + ωt)e^(−ωt), high-pass (1 − ωt)e^(−ωt).
    let omega = 2.0;
    let mut low = SecondOrder::new(Pass::LowPass, omega, 1.0, tustin()).unwrap();
    let mut high = SecondOrder::new(Pass::HighPass, omega, 1.0, tustin()).unwrap();
    let (mut worst_low, mut worst_high): (f64, f64) = (0.0, 0.0);
    for k in 0..10_000 {
        let t = k as f64 * T_S;
        let decay = (-omega * t).exp();
        worst_low = worst_low.max((low.step(1.0) - (1.0 - (1.0 + omega * t) * decay)).abs());
        // Sampled at t_k, the Tustin high-pass answers the first sample with b0 ≈ 1.
        worst_high = worst_high.max((high.step(1.0) - (1.0 - omega * t) * decay).abs());
    }
    // Error of the bilinear transform at ωT = 2e-3: O(ωT) at the first samples.
    assert!(worst_low < 2e-3, "{worst_low}");
    assert!(worst_high < 2e-3, "{worst_high}");
}
