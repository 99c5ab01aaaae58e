use super::*;

const DT_S: f64 = 1e-3;
/// The front corner of the comfort model's car with its wheel, as the post carries it.
const CORNER_LOAD_N: f64 = 340.0 * GRAVITY_M_S2;

#[test]
fn the_post_holds_the_corner_at_mid_stroke() {
    let mut post = PostActuator::new(PostActuatorParams::default(), CORNER_LOAD_N);
    for _ in 0..3000 {
        post.step(0.0, DT_S);
    }
    assert!(post.position_m().abs() < 1e-3, "{}", post.position_m());
    assert!(post.velocity_m_s().abs() < 1e-3, "{}", post.velocity_m_s());
    let [p_a, p_b] = post.pressures_pa();
    assert!(
        p_a > 0.0 && p_a < 160e5 && p_b > 0.0 && p_b < 160e5,
        "{p_a} {p_b}"
    );
}

/// Fully open without load the piston runs at the data sheet's speeds: 0.21 m/s pushing,
/// 0.26 m/s pulling (the orifices are solved from them; this checks the whole model),
/// averaged over 100-300 ms of a saturated run from mid-stroke.
#[test]
fn the_open_valve_gives_the_data_sheet_speeds() {
    for (wanted, speed) in [(0.12, 0.21), (-0.12, -0.26)] {
        let mut post = PostActuator::new(PostActuatorParams::default(), 0.0);
        let mut positions = Vec::new();
        for _ in 0..300 {
            post.step(wanted, DT_S);
            positions.push(post.position_m());
        }
        let mean_speed = (positions[299] - positions[99]) / (200.0 * DT_S);
        println!("wanted {wanted} m: {mean_speed:.3} m/s (data sheet {speed})");
        assert!(
            (mean_speed - speed).abs() < 0.1 * speed.abs(),
            "{mean_speed} vs {speed}"
        );
        assert!(post.saturated_steps() >= 300);
    }
}

/// Small signals (5 mm): the closed loop's −3 dB point is about 1 Hz (the dissertation's
/// measured bandwidth), between 0.7 and 1.4 Hz.
#[test]
fn the_small_signal_bandwidth_is_about_one_hertz() {
    let params = PostActuatorParams::default();
    let mut minus_3_db_hz = None;
    let mut previous: Option<(f64, f64)> = None;
    for k in 0..=24 {
        let frequency_hz = 0.1 * 10f64.powf(k as f64 / 12.0);
        let (gain, phase) = sine_response(params, CORNER_LOAD_N, 0.005, frequency_hz);
        println!(
            "5 mm at {frequency_hz:.3} Hz: gain {gain:.3} ({:.1} dB), phase {:.1} deg, lag {:.3} s",
            20.0 * gain.log10(),
            phase.to_degrees(),
            -phase / (2.0 * std::f64::consts::PI * frequency_hz)
        );
        let half_power = std::f64::consts::FRAC_1_SQRT_2;
        if let Some((f0, g0)) = previous {
            if minus_3_db_hz.is_none() && g0 >= half_power && gain < half_power {
                // Interpolated on log frequency.
                let s = (g0 - half_power) / (g0 - gain);
                minus_3_db_hz = Some(f0 * (frequency_hz / f0).powf(s));
            }
        }
        previous = Some((frequency_hz, gain));
    }
    let f3 = minus_3_db_hz.expect("the gain falls below -3 dB within 0.1-10 Hz");
    println!("-3 dB at {f3:.2} Hz");
    assert!((0.7..=1.4).contains(&f3), "-3 dB at {f3} Hz");
}

/// Manoeuvre amplitudes: the valve saturates. A 100 mm sine at 1 Hz reaches less than half
/// of the wanted amplitude; a 100 mm step takes most of a second to arrive (90 % after 0.5
/// to 1.2 s): the dissertation's "under 50 %" and "lag approaching 1 s".
#[test]
fn manoeuvre_amplitudes_fall_short_and_lag() {
    let params = PostActuatorParams::default();
    for frequency_hz in [0.3, 0.5, 1.0] {
        let (gain, phase) = sine_response(params, CORNER_LOAD_N, 0.1, frequency_hz);
        let lag_s = -phase / (2.0 * std::f64::consts::PI * frequency_hz);
        println!("100 mm at {frequency_hz} Hz: gain {gain:.3}, lag {lag_s:.3} s");
        if frequency_hz == 1.0 {
            assert!(gain < 0.5, "gain {gain} at 1 Hz");
        }
    }
    let mut post = PostActuator::new(params, CORNER_LOAD_N);
    let mut arrived_s = None;
    for k in 1..=3000 {
        post.step(0.1, DT_S);
        if arrived_s.is_none() && post.position_m() >= 0.09 {
            arrived_s = Some(k as f64 * DT_S);
        }
    }
    let arrived_s = arrived_s.expect("the step arrives within 3 s");
    println!(
        "100 mm step: 90 % after {arrived_s:.3} s, final {:.4} m",
        post.position_m()
    );
    assert!((0.5..=1.2).contains(&arrived_s), "{arrived_s} s");
    assert!(
        (post.position_m() - 0.1).abs() < 2e-3,
        "{}",
        post.position_m()
    );
}

/// The frequency where the small-signal gain first falls below −3 dB (log-interpolated),
/// scanning 0.1–30 Hz.
fn minus_3_db_hz(params: PostActuatorParams) -> Option<f64> {
    let half_power = std::f64::consts::FRAC_1_SQRT_2;
    let mut previous: Option<(f64, f64)> = None;
    for k in 0..=30 {
        let frequency_hz = 0.1 * 10f64.powf(k as f64 / 12.0);
        let (gain, _) = sine_response(params, CORNER_LOAD_N, 0.005, frequency_hz);
        if let Some((f0, g0)) = previous {
            if g0 >= half_power && gain < half_power {
                let s = (g0 - half_power) / (g0 - gain);
                return Some(f0 * (frequency_hz / f0).powf(s));
            }
        }
        previous = Some((frequency_hz, gain));
    }
    None
}

/// Velocity feed-forward (the valve opening the wanted velocity needs): the small-signal
/// −3 dB point moves from about 1 Hz to beyond 3 Hz and the lag at 1 Hz falls below a
/// third; manoeuvre amplitudes stay bound by the valve's speed (100 mm at 1 Hz wants
/// 0.63 m/s, the valve gives 0.21), so they gain little.
#[test]
fn velocity_feedforward_raises_the_small_signal_bandwidth_but_not_the_speed_limit() {
    let plain = PostActuatorParams::default();
    let compensated = PostActuatorParams {
        velocity_feedforward_gain: 1.0,
        ..plain
    };
    let f_plain = minus_3_db_hz(plain).expect("plain -3 dB");
    let f_ff = minus_3_db_hz(compensated).unwrap_or(f64::INFINITY);
    let lag = |params| {
        let (_, phase) = sine_response(params, CORNER_LOAD_N, 0.005, 1.0);
        -phase / (2.0 * std::f64::consts::PI)
    };
    let (lag_plain, lag_ff) = (lag(plain), lag(compensated));
    let (big_plain, _) = sine_response(plain, CORNER_LOAD_N, 0.1, 1.0);
    let (big_ff, _) = sine_response(compensated, CORNER_LOAD_N, 0.1, 1.0);
    println!(
        "-3 dB: {f_plain:.2} Hz plain, {f_ff:.2} Hz with feed-forward; 5 mm at 1 Hz lag {lag_plain:.3} s -> {lag_ff:.3} s; 100 mm at 1 Hz gain {big_plain:.3} -> {big_ff:.3}"
    );
    assert!(f_ff > 3.0 * f_plain, "{f_plain} -> {f_ff} Hz");
    assert!(lag_ff < lag_plain / 3.0, "{lag_plain} -> {lag_ff} s");
    let speed_bound = 0.21 / (2.0 * std::f64::consts::PI * 1.0 * 0.1);
    assert!(
        big_ff < 1.5 * speed_bound,
        "{big_ff} against the speed bound {speed_bound}"
    );
}
