//! Tests of the MCA core against closed forms and the specific-force relation of
//! docs/models.md §0.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::*;

const T_S: f64 = 1e-3;
const G: f64 = GRAVITY_M_S2;
/// Against the closed forms (taken at the step's bilinear time origin, see
/// `closed_form_time_s`), what is left is Tustin's O((ωT)²) error: a few nrad here
/// (the errors without the half-tick origin are 1000 times larger, ~10 µrad).
const ANGLE_TOLERANCE_RAD: f64 = 1e-8;
/// Same for the angular rates.
const RATE_TOLERANCE_RAD_S: f64 = 1e-8;
/// Same for heave (≈ 0.2 µm found, of a 25 mm peak).
const HEAVE_TOLERANCE_M: f64 = 5e-7;

fn motion(specific_force_m_s2: [f64; 3], angular_velocity_rad_s: [f64; 3]) -> VehicleMotion {
    VehicleMotion {
        specific_force_head_m_s2: specific_force_m_s2,
        angular_velocity_rad_s,
        ..VehicleMotion::default()
    }
}

fn standing_still() -> VehicleMotion {
    motion([0.0, 0.0, G], [0.0; 3])
}

fn ticks(seconds: f64) -> usize {
    (seconds / T_S).round() as usize
}

/// The poses for `seconds` of the same input.
fn run(mca: &mut Mca, input: &VehicleMotion, seconds: f64) -> Vec<PlatformPose> {
    (0..ticks(seconds)).map(|_| mca.step(input)).collect()
}

/// Specific force felt on a platform standing still, tilted by (roll φ, pitch θ):
/// f = Rᵀ·(0, 0, g) with R = Rz·Ry·Rx (docs/models.md §0).
fn felt_on_platform(roll_rad: f64, pitch_rad: f64) -> [f64; 3] {
    [
        -G * pitch_rad.sin(),
        G * roll_rad.sin() * pitch_rad.cos(),
        G * roll_rad.cos() * pitch_rad.cos(),
    ]
}

fn mca2(params: McaParams) -> McaParams {
    McaParams {
        algorithm: McaAlgorithm::Mca2,
        ..params
    }
}

/// Largest |Δangle|/T over a run that starts from neutral.
fn max_slope(poses: &[PlatformPose], angle: impl Fn(&PlatformPose) -> f64) -> f64 {
    let mut previous = 0.0;
    let mut worst: f64 = 0.0;
    for pose in poses {
        let current = angle(pose);
        worst = worst.max((current - previous).abs() / T_S);
        previous = current;
    }
    worst
}

#[test]
fn standing_still_gives_exactly_the_neutral_pose() {
    for params in [
        McaParams::default(),
        McaParams::dissertation(),
        mca2(McaParams::default()),
        mca2(McaParams::dissertation()),
    ] {
        let mut mca = Mca::new(&params, T_S).unwrap();
        for pose in run(&mut mca, &standing_still(), 10.0) {
            assert_eq!(pose, PlatformPose::default(), "{:?}", params.algorithm);
        }
    }
}

#[test]
fn sustained_braking_pitches_nose_down_and_the_driver_is_pushed_forward() {
    let params = McaParams::default();
    let braking_m_s2 = -3.0;
    let mut mca = Mca::new(&params, T_S).unwrap();
    let poses = run(&mut mca, &motion([braking_m_s2, 0.0, G], [0.0; 3]), 60.0);
    for pose in &poses {
        let felt = felt_on_platform(pose.pose.roll_rad, pose.pose.pitch_rad);
        assert!(
            felt[0] <= 0.0,
            "the platform pushed the driver backwards: {felt:?}"
        );
        assert_eq!(pose.pose.roll_rad, 0.0);
        assert_eq!(pose.pose.heave_m, 0.0);
    }
    let last = poses.last().unwrap();
    // Closed form: θ = asin(k·(−f_x)/g) = asin(0.2·3/9.81), below the 7° cap.
    let expected_rad = (params.tilt_longitudinal_scale * -braking_m_s2 / G).asin();
    assert!(expected_rad < params.max_tilt_rad());
    assert!(
        (last.pose.pitch_rad - expected_rad).abs() < 1e-9,
        "{}",
        last.pose.pitch_rad
    );
    assert_eq!(last.tilt_coordination_rad[1], last.pose.pitch_rad);
    // Felt on the platform: the scaled vehicle specific force, −0.6 m/s².
    let felt = felt_on_platform(last.pose.roll_rad, last.pose.pitch_rad);
    assert!(
        (felt[0] - params.tilt_longitudinal_scale * braking_m_s2).abs() < 1e-8,
        "{felt:?}"
    );
    assert_eq!(last.limit_flags, 0);
}

#[test]
fn sustained_left_turn_rolls_right_side_down_and_the_driver_feels_a_leftward_force() {
    let params = McaParams::default();
    let lateral_m_s2 = 3.0;
    let mut mca = Mca::new(&params, T_S).unwrap();
    // The lateral low-pass is overdamped (ζ = 1.5, slow pole 0.24 rad/s): 150 s to settle.
    let poses = run(&mut mca, &motion([0.0, lateral_m_s2, G], [0.0; 3]), 150.0);
    for pose in &poses {
        let felt = felt_on_platform(pose.pose.roll_rad, pose.pose.pitch_rad);
        assert!(felt[1] >= 0.0, "{felt:?}");
        assert_eq!(pose.pose.pitch_rad, 0.0);
    }
    let last = poses.last().unwrap();
    let expected_rad = (params.tilt_lateral_scale * lateral_m_s2 / G).asin();
    assert!(expected_rad > 0.0 && expected_rad < params.max_tilt_rad());
    assert!(
        (last.pose.roll_rad - expected_rad).abs() < 1e-9,
        "{}",
        last.pose.roll_rad
    );
    assert_eq!(last.tilt_coordination_rad[0], last.pose.roll_rad);
    let felt = felt_on_platform(last.pose.roll_rad, last.pose.pitch_rad);
    assert!(
        (felt[1] - params.tilt_lateral_scale * lateral_m_s2).abs() < 1e-8,
        "{felt:?}"
    );
}

#[test]
fn tilt_rate_never_exceeds_the_perception_threshold_for_a_half_g_step() {
    let half_g = 0.5 * G;
    let roll_limit_rad_s = 3.0_f64.to_radians();
    let pitch_limit_rad_s = 3.6_f64.to_radians();
    let lateral_step = motion([0.0, half_g, G], [0.0; 3]);
    let braking_step = motion([-half_g, 0.0, G], [0.0; 3]);

    // The defaults' low-passes are slow enough to stay below the thresholds by themselves.
    let mut mca = Mca::new(&McaParams::default(), T_S).unwrap();
    let poses = run(&mut mca, &lateral_step, 30.0);
    assert!(max_slope(&poses, |p| p.pose.roll_rad) <= roll_limit_rad_s + 1e-12);

    // A fast low-pass makes the rate limiter work: it ramps at exactly the threshold.
    let fast = McaParams {
        tilt_lateral_scale: 0.25,
        tilt_lateral_lp_order: 1,
        tilt_lateral_lp_omega_rad_s: 10.0,
        ..McaParams::default()
    };
    let mut mca = Mca::new(&fast, T_S).unwrap();
    let poses = run(&mut mca, &lateral_step, 10.0);
    let slope = max_slope(&poses, |p| p.pose.roll_rad);
    assert!(slope <= roll_limit_rad_s + 1e-12, "{slope}");
    assert!(slope >= 0.999 * roll_limit_rad_s, "{slope}");
    assert!(poses
        .iter()
        .any(|p| p.limit_flags & mca_flags::TILT_RATE_LIMITED != 0));
    for pose in &poses {
        if pose.limit_flags & mca_flags::TILT_RATE_LIMITED != 0 {
            assert!((pose.rate.roll_rad_s - roll_limit_rad_s).abs() < 1e-9);
        }
    }
    // asin(0.25·0.5) = 7.18° > 7°: the tilt ends on the cap, flagged.
    let last = poses.last().unwrap();
    assert!((last.pose.roll_rad - 7.0_f64.to_radians()).abs() < 1e-15);
    assert!(last.limit_flags & mca_flags::TILT_CAPPED != 0);

    // The dissertation's first-order longitudinal low-pass (ω = 1/0.7 rad/s) needs the
    // limiter: its target starts at ω·asin(0.1) ≈ 8.2 °/s.
    let mut mca = Mca::new(&McaParams::dissertation(), T_S).unwrap();
    let poses = run(&mut mca, &braking_step, 10.0);
    let slope = max_slope(&poses, |p| p.pose.pitch_rad);
    assert!(slope <= pitch_limit_rad_s + 1e-12, "{slope}");
    assert!(slope >= 0.999 * pitch_limit_rad_s, "{slope}");
}

#[test]
fn asin_argument_is_capped_at_half_g() {
    // With the tilt cap out of the way (30°), a 0.8 g (scaled) lateral force tilts to
    // asin(0.5) = 30° at most.
    let params = McaParams {
        tilt_lateral_scale: 1.0,
        max_tilt_deg: 30.0,
        tilt_roll_rate_limit_deg_s: 30.0,
        ..McaParams::default()
    };
    let mut mca = Mca::new(&params, T_S).unwrap();
    let poses = run(&mut mca, &motion([0.0, 0.8 * G, G], [0.0; 3]), 150.0);
    let last = poses.last().unwrap();
    assert!((last.pose.roll_rad - std::f64::consts::FRAC_PI_6).abs() < 1e-9);
    assert!(last.limit_flags & mca_flags::ASIN_SATURATED != 0);
}

/// The bilinear transform reads a step that starts at tick 0 as a ramp over the tick
/// before it, i.e. as a continuous step at −T/2: compare with the closed form there.
fn closed_form_time_s(index: usize) -> f64 {
    (index as f64 + 0.5) * T_S
}

/// The largest |got − exact| over a run.
fn worst_error(pairs: impl Iterator<Item = (f64, f64)>) -> f64 {
    pairs.fold(0.0, |worst: f64, (got, exact)| {
        worst.max((got - exact).abs())
    })
}

#[test]
fn sustained_roll_rate_washes_out_as_the_closed_form() {
    // Step P in p through k·s²/(s + ω)² and 1/s: roll(t) = k·P·t·e^(−ωt) (ζ = 1), roll
    // rate k·P·(1 − ωt)·e^(−ωt).
    let params = McaParams::default();
    assert_eq!(params.roll_rate_hp_damping, 1.0);
    let (k, omega) = (params.roll_rate_scale, params.roll_rate_hp_omega_rad_s);
    let p_rad_s = 0.1;
    let mut mca = Mca::new(&params, T_S).unwrap();
    let poses = run(&mut mca, &motion([0.0, 0.0, G], [p_rad_s, 0.0, 0.0]), 60.0);
    let angle_error = worst_error(poses.iter().enumerate().map(|(index, pose)| {
        let t = closed_form_time_s(index);
        (pose.pose.roll_rad, k * p_rad_s * t * (-omega * t).exp())
    }));
    let rate_error = worst_error(poses.iter().enumerate().map(|(index, pose)| {
        let t = closed_form_time_s(index);
        (
            pose.rate.roll_rad_s,
            k * p_rad_s * (1.0 - omega * t) * (-omega * t).exp(),
        )
    }));
    assert!(angle_error < ANGLE_TOLERANCE_RAD, "{angle_error}");
    assert!(rate_error < RATE_TOLERANCE_RAD_S, "{rate_error}");
    assert!(poses.iter().all(|pose| pose.pose.pitch_rad == 0.0));
    // Peak k·P/(ω·e) = 12.3 mrad at t = 1/ω, then back to neutral.
    let peak = poses.iter().map(|p| p.pose.roll_rad).fold(0.0, f64::max);
    assert!((peak - k * p_rad_s / (omega * std::f64::consts::E)).abs() < 1e-8);
    assert!(poses.last().unwrap().pose.roll_rad.abs() < 1e-9);
}

#[test]
fn sustained_pitch_rate_washes_out_as_the_closed_form() {
    // ζ = 1.91: poles r1,2 = −ω(ζ ∓ √(ζ² − 1)); pitch(t) = k·Q·(e^(r1 t) − e^(r2 t))/(r1 − r2).
    let params = McaParams::default();
    let (k, omega, zeta) = (
        params.pitch_rate_scale,
        params.pitch_rate_hp_omega_rad_s,
        params.pitch_rate_hp_damping,
    );
    let root = (zeta * zeta - 1.0).sqrt();
    let (r1, r2) = (-omega * (zeta - root), -omega * (zeta + root));
    let q_rad_s = -0.05;
    let mut mca = Mca::new(&params, T_S).unwrap();
    let poses = run(&mut mca, &motion([0.0, 0.0, G], [0.0, q_rad_s, 0.0]), 60.0);
    let angle_error = worst_error(poses.iter().enumerate().map(|(index, pose)| {
        let t = closed_form_time_s(index);
        let exact_rad = k * q_rad_s * ((r1 * t).exp() - (r2 * t).exp()) / (r1 - r2);
        (pose.pose.pitch_rad, exact_rad)
    }));
    assert!(angle_error < ANGLE_TOLERANCE_RAD, "{angle_error}");
    assert!(poses.last().unwrap().pose.pitch_rad.abs() < 1e-6);
}

/// Heave for a step `a` of scaled vertical acceleration: a·h(t), h the impulse response
/// of 1/((s − r1)(s − r2)(s − r3)) = Σ e^(r_i t)/Π_{j≠i}(r_i − r_j).
fn heave_closed_form(params: &McaParams, acceleration_m_s2: f64, t: f64) -> f64 {
    let (omega, zeta) = (params.heave_hp_omega_rad_s, params.heave_hp_damping);
    let root = (zeta * zeta - 1.0).sqrt();
    let poles = [
        -omega * (zeta - root),
        -omega * (zeta + root),
        -params.heave_washout_omega_rad_s,
    ];
    let impulse: f64 = (0..3)
        .map(|i| {
            let denominator: f64 = (0..3)
                .filter(|&j| j != i)
                .map(|j| poles[i] - poles[j])
                .product();
            (poles[i] * t).exp() / denominator
        })
        .sum();
    acceleration_m_s2 * impulse
}

#[test]
fn half_g_vertical_step_heave_follows_the_closed_form_inside_the_limit() {
    let params = McaParams::default();
    let step_m_s2 = 0.5 * G;
    let mut mca = Mca::new(&params, T_S).unwrap();
    let poses = run(&mut mca, &motion([0.0, 0.0, G + step_m_s2], [0.0; 3]), 30.0);
    let heave_error = worst_error(poses.iter().enumerate().map(|(index, pose)| {
        let t = closed_form_time_s(index);
        let exact_m = heave_closed_form(&params, params.heave_scale * step_m_s2, t);
        (pose.pose.heave_m, exact_m)
    }));
    assert!(heave_error < HEAVE_TOLERANCE_M, "{heave_error}");
    for pose in &poses {
        assert_eq!(pose.limit_flags & mca_flags::HEAVE_LIMITED, 0);
        assert_eq!((pose.pose.roll_rad, pose.pose.pitch_rad), (0.0, 0.0));
    }
    let peak_m = poses
        .iter()
        .map(|p| p.pose.heave_m.abs())
        .fold(0.0, f64::max);
    assert!(peak_m < params.heave_limit_m, "{peak_m}");
    // An upward acceleration must first move the platform up.
    assert!(poses[ticks(0.2)].pose.heave_m > 0.0);
    assert!(poses.last().unwrap().pose.heave_m.abs() < 1e-9);
}

#[test]
fn heave_beyond_the_limit_is_held_at_the_limit_flagged_and_returns() {
    // The dissertation's heave high-pass (poles 2/0.3 and 1/0.7 rad/s) peaks at about
    // 46 mm for a 0.5 g step, beyond the 30 mm limit.
    let params = McaParams::dissertation();
    let mut mca = Mca::new(&params, T_S).unwrap();
    let poses = run(&mut mca, &motion([0.0, 0.0, 1.5 * G], [0.0; 3]), 30.0);
    let mut flagged = 0;
    for pose in &poses {
        assert!(pose.pose.heave_m.abs() <= params.heave_limit_m);
        if pose.limit_flags & mca_flags::HEAVE_LIMITED != 0 {
            flagged += 1;
            assert_eq!(pose.pose.heave_m.abs(), params.heave_limit_m);
            assert_eq!(pose.rate.heave_m_s, 0.0);
        }
    }
    assert!(flagged > 0);
    assert!(poses.last().unwrap().pose.heave_m.abs() < 1e-9);
}

#[test]
fn rates_are_the_derivatives_of_the_pose() {
    // Smooth inputs that hit no limit. Trapezoidal parts: Δy/T = (ẏ_k + ẏ_{k−1})/2 exactly;
    // rate-limiter parts: Δy/T = ẏ_k, off the mean by half a tick's change of slope.
    for params in [McaParams::default(), mca2(McaParams::default())] {
        let mut mca = Mca::new(&params, T_S).unwrap();
        let mut previous = PlatformPose::default();
        let mut largest_rate: f64 = 0.0;
        for index in 0..ticks(40.0) {
            let t = index as f64 * T_S;
            let input = motion(
                // 1 − cos: no kink at t = 0, where the inputs leave rest.
                [
                    1.5 * (1.0 - (0.5 * t).cos()),
                    -1.5 * (1.0 - (0.3 * t).cos()),
                    G + (1.0 - (2.0 * t).cos()),
                ],
                [0.05 * (1.1 * t).sin(), 0.04 * (0.9 * t).sin(), 0.0],
            );
            let pose = mca.step(&input);
            assert_eq!(pose.limit_flags, 0, "t {t}");
            for (angle, rate, rate_before) in [
                (
                    pose.pose.roll_rad - previous.pose.roll_rad,
                    pose.rate.roll_rad_s,
                    previous.rate.roll_rad_s,
                ),
                (
                    pose.pose.pitch_rad - previous.pose.pitch_rad,
                    pose.rate.pitch_rad_s,
                    previous.rate.pitch_rad_s,
                ),
            ] {
                assert!(
                    (angle / T_S - 0.5 * (rate + rate_before)).abs() < 1e-4,
                    "t {t}: {angle} {rate} {rate_before}"
                );
                largest_rate = largest_rate.max(rate.abs());
            }
            let heave_difference_m = pose.pose.heave_m - previous.pose.heave_m;
            let heave_mean_rate_m_s = 0.5 * (pose.rate.heave_m_s + previous.rate.heave_m_s);
            assert!(
                (heave_difference_m / T_S - heave_mean_rate_m_s).abs() < 1e-9,
                "t {t}"
            );
            assert_eq!(pose.rate.surge_m_s, 0.0);
            assert_eq!(pose.pose.yaw_rad, 0.0);
            previous = pose;
        }
        // The check is not vacuous: the rates are 100 times the tolerance.
        assert!(largest_rate > 1e-2, "{largest_rate}");
    }
}

#[test]
fn mca2_cues_braking_sooner_and_settles_to_the_same_tilt() {
    let braking = motion([-3.0, 0.0, G], [0.0; 3]);
    let mut mca1 = Mca::new(&McaParams::default(), T_S).unwrap();
    let mut mca2_core = Mca::new(&mca2(McaParams::default()), T_S).unwrap();
    assert_eq!(mca2_core.algorithm(), McaAlgorithm::Mca2);
    let first = run(&mut mca1, &braking, 60.0);
    let second = run(&mut mca2_core, &braking, 60.0);
    let early = ticks(0.2);
    assert!(second[early].pose.pitch_rad > 2.0 * first[early].pose.pitch_rad);
    // The coupled part is a nose-down onset (driver pushed forward), rate-limited to 15 °/s.
    let hf_limit_rad_s = 15.0_f64.to_radians();
    let pitch_limit_rad_s = 3.6_f64.to_radians();
    let slope = max_slope(&second, |p| p.pose.pitch_rad);
    assert!(
        slope <= hf_limit_rad_s + pitch_limit_rad_s + 1e-12,
        "{slope}"
    );
    for pose in &second {
        assert!(felt_on_platform(pose.pose.roll_rad, pose.pose.pitch_rad)[0] <= 0.0);
    }
    // s²/(s + 1)² of a step decays as (1 − t)e^(−t): nothing left after 60 s.
    let expected_rad = (0.2_f64 * 3.0 / G).asin();
    assert!((second.last().unwrap().pose.pitch_rad - expected_rad).abs() < 1e-9);
    assert!((first.last().unwrap().pose.pitch_rad - expected_rad).abs() < 1e-9);
}

#[test]
fn reset_gives_a_core_equal_to_a_fresh_one() {
    let params = mca2(McaParams::default());
    let mut used = Mca::new(&params, T_S).unwrap();
    run(
        &mut used,
        &motion([-4.0, 2.0, G + 1.0], [0.1, -0.05, 0.0]),
        5.0,
    );
    used.reset();
    let mut fresh = Mca::new(&params, T_S).unwrap();
    for index in 0..ticks(5.0) {
        let t = index as f64 * T_S;
        let input = motion(
            [2.0 * t.sin(), -t.cos(), G + 0.5 * (3.0 * t).sin()],
            [0.02, 0.01, 0.0],
        );
        assert_eq!(used.step(&input), fresh.step(&input));
    }
    used.reset();
    assert_eq!(used.step(&standing_still()), PlatformPose::default());
}

#[test]
fn non_finite_input_holds_the_pose_and_is_counted() {
    let mut mca = Mca::new(&McaParams::default(), T_S).unwrap();
    let braking = motion([-3.0, 0.0, G], [0.0; 3]);
    let before = *run(&mut mca, &braking, 2.0).last().unwrap();
    let held = mca.step(&motion([f64::NAN, 0.0, G], [0.0; 3]));
    assert_eq!(held.pose, before.pose);
    assert_eq!(held.rate, PoseRate6::default());
    assert_eq!(mca.non_finite_inputs(), 1);
    mca.step(&motion([0.0, 0.0, G], [f64::INFINITY, 0.0, 0.0]));
    assert_eq!(mca.non_finite_inputs(), 2);
    // The filters were not poisoned: the next finite sample continues the run.
    let next = mca.step(&braking);
    assert!(next.pose.pitch_rad.is_finite() && next.pose.pitch_rad >= before.pose.pitch_rad);
}

#[test]
fn bad_tick_period_and_parameters_are_refused_by_name() {
    for tick_period_s in [0.0, -1e-3, f64::NAN, 2.0] {
        assert!(matches!(
            Mca::new(&McaParams::default(), tick_period_s),
            Err(McaError::TickPeriod { .. })
        ));
    }
    let params = McaParams {
        heave_limit_m: -0.1,
        ..McaParams::default()
    };
    let err = Mca::new(&params, T_S).unwrap_err();
    assert!(matches!(err, McaError::Params(_)));
    assert!(err.to_string().contains("mca.heave_limit_m"), "{err}");
    assert_eq!(
        Mca::new(&McaParams::default(), T_S)
            .unwrap()
            .tick_period_s(),
        T_S
    );
}

#[test]
fn mca2_coupled_angle_has_a_bounded_angular_acceleration() {
    // A sampled 0.5 g braking step reaches the high-pass as a step, which it passes as a
    // step; the rate limiter turns it into a ramp whose corners are jumps of rate. After
    // the first-order smoothing (ω_s) the rate is continuous and its acceleration at most
    // ω_s·2·(hf rate limit) = 10·2·15 °/s = 5.24 rad/s²; the slow tilt path adds at most
    // A·ω² = asin(0.1)·0.54² = 0.029 rad/s². Unsmoothed (ω_s = 1000 rad/s) the first
    // corner alone is a jump of ≈ 15 °/s within a tick: > 100 rad/s².
    let braking = motion([-0.5 * G, 0.0, G], [0.0; 3]);
    let max_acceleration = |params: McaParams| {
        let mut core = Mca::new(&params, T_S).unwrap();
        let poses = run(&mut core, &braking, 20.0);
        poses
            .windows(2)
            .map(|w| ((w[1].rate.pitch_rad_s - w[0].rate.pitch_rad_s) / T_S).abs())
            .fold(0.0_f64, f64::max)
    };
    let params = mca2(McaParams::default());
    let bound = params.hf_smoothing_omega_rad_s * 2.0 * params.hf_rate_limit_deg_s.to_radians()
        + 0.1_f64.asin() * 0.54 * 0.54;
    let smoothed = max_acceleration(params.clone());
    assert!(smoothed <= bound, "{smoothed} > {bound}");
    let unsmoothed = max_acceleration(McaParams {
        hf_smoothing_omega_rad_s: 1000.0,
        ..params
    });
    assert!(unsmoothed > 100.0, "{unsmoothed}");
}
