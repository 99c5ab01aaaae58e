//! Tests against numbers derived independently of the solver: hand-solved constraints of
//! the default rig, the Lee & Shah (1988) closed form of the symmetric 3-RPS, finite
//! differences, and the constraint equations evaluated from the docs/models.md §0 rotation.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::*;
use efds_config::platform::Mechanism;
use efds_config::PlatformParams;
use shared_types::PlatformPose;

const DEG: f64 = std::f64::consts::PI / 180.0;

/// R = Rz(ψ)·Ry(θ)·Rx(φ), typed from the docs/models.md §0 table.
fn rotation_table(roll: f64, pitch: f64, yaw: f64) -> [[f64; 3]; 3] {
    let (sf, cf) = roll.sin_cos();
    let (st, ct) = pitch.sin_cos();
    let (sp, cp) = yaw.sin_cos();
    [
        [ct * cp, -cf * sp + sf * st * cp, sf * sp + cf * st * cp],
        [ct * sp, cf * cp + sf * st * sp, -sf * cp + cf * st * sp],
        [-st, sf * ct, cf * ct],
    ]
}

fn mat_vec(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// B_i − A_i for a solved pose, computed by hand from the params.
fn legs(params: &PlatformParams, pose: &Pose6) -> [[f64; 3]; 3] {
    let rotation = rotation_table(pose.roll_rad, pose.pitch_rad, pose.yaw_rad);
    let origin = [
        pose.surge_m,
        pose.sway_m,
        params.neutral_height_m + pose.heave_m,
    ];
    [0, 1, 2].map(|i| {
        let rb = mat_vec(&rotation, params.platform_joints_m[i]);
        let a = params.base_joints_m[i];
        [0, 1, 2].map(|k| origin[k] + rb[k] - a[k])
    })
}

fn pose(heave_m: f64, roll_rad: f64, pitch_rad: f64) -> Pose6 {
    Pose6 {
        heave_m,
        roll_rad,
        pitch_rad,
        ..Pose6::default()
    }
}

fn platform_pose(pose: Pose6, rate: PoseRate6) -> PlatformPose {
    PlatformPose {
        pose,
        rate,
        ..PlatformPose::default()
    }
}

/// The symmetric 3-RPS of Lee & Shah: joints at 0°, 120°, 240° on circles of radius r_p
/// (platform) and r_b (base), R axes tangent to the base circle. The axes are given with
/// length 2 so that their normalisation is exercised too.
fn symmetric_params(r_p: f64, r_b: f64) -> PlatformParams {
    let angles = [0.0, 120.0 * DEG, 240.0 * DEG];
    PlatformParams {
        mechanism: Mechanism::Rps3,
        base_joints_m: angles
            .iter()
            .map(|a| [r_b * a.cos(), r_b * a.sin(), 0.0])
            .collect(),
        platform_joints_m: angles
            .iter()
            .map(|a| [r_p * a.cos(), r_p * a.sin(), 0.0])
            .collect(),
        revolute_axes: angles
            .iter()
            .map(|a| [-2.0 * a.sin(), 2.0 * a.cos(), 0.0])
            .collect(),
        leg_length_at_zero_stroke_m: vec![0.5; 3],
        stroke_min_m: 0.0,
        stroke_max_m: 2.0,
        neutral_height_m: 0.8,
        ..PlatformParams::default()
    }
}

/// Hand solution of the default rig's constraints: leg 1 (axis y, A1 = b1 = (−1, 0, 0))
/// gives y = R21; legs 2 and 3 (axis x, at y = ±0.6) give x + 0.5·R11 ± 0.6·R12 = 0.5,
/// hence R12 = 0, i.e. tan ψ = tan φ·sin θ, and x = 0.5·(1 − R11).
fn default_rig_parasitic(roll: f64, pitch: f64) -> (f64, f64, f64) {
    let yaw = (roll.tan() * pitch.sin()).atan();
    let x = 0.5 * (1.0 - pitch.cos() * yaw.cos());
    let y = pitch.cos() * yaw.sin();
    (x, y, yaw)
}

fn default_rig_strokes(heave: f64, roll: f64, pitch: f64) -> [f64; 3] {
    let params = PlatformParams::default();
    let (x, y, yaw) = default_rig_parasitic(roll, pitch);
    let solved = Pose6 {
        surge_m: x,
        sway_m: y,
        heave_m: heave,
        roll_rad: roll,
        pitch_rad: pitch,
        yaw_rad: yaw,
    };
    legs(&params, &solved).map(|leg| dot(leg, leg).sqrt() - 0.425)
}

#[test]
fn neutral_pose_is_mid_stroke_without_parasitic_motion() {
    let mut ik = Ik::new(&PlatformParams::default()).unwrap();
    for stroke in ik.neutral_strokes_m() {
        assert!((stroke - 0.175).abs() <= 1e-15, "{stroke}");
    }
    let solution = ik.solve(&Pose6::default(), &PoseRate6::default()).unwrap();
    assert_eq!(
        (
            solution.pose.surge_m,
            solution.pose.sway_m,
            solution.pose.yaw_rad
        ),
        (0.0, 0.0, 0.0)
    );
    assert_eq!(solution.strokes_m(), ik.neutral_strokes_m());
    assert!(solution.is_reachable());
}

#[test]
fn pure_heave_moves_every_stroke_by_the_heave() {
    let mut ik = Ik::new(&PlatformParams::default()).unwrap();
    for heave in [-0.175, -0.1, -0.01, 0.03, 0.12, 0.175] {
        let solution = ik
            .solve(&pose(heave, 0.0, 0.0), &PoseRate6::default())
            .unwrap();
        for stroke in solution.strokes_m() {
            assert!(
                (stroke - (0.175 + heave)).abs() <= 1e-15,
                "{heave}: {stroke}"
            );
        }
        assert_eq!((solution.pose.surge_m, solution.pose.sway_m), (0.0, 0.0));
        assert!(solution.is_reachable(), "{heave}: {}", solution.violations);
    }
}

#[test]
fn pure_roll_lifts_the_left_leg_and_lowers_the_right_one() {
    // θ = 0: R12 = −cos φ·sin ψ = 0 ⇒ ψ = 0, x = y = 0. B2, B3 = (0.5, ±0.6·cos φ,
    // 0.6 ± 0.6·sin φ) over A2, A3 = (0.5, ±0.6, 0): |B − A| = 0.6·sqrt(3 − 2cos φ ± 2 sin φ).
    let mut ik = Ik::new(&PlatformParams::default()).unwrap();
    for roll_deg in [-7.0, -2.0, 1.0, 5.0, 7.0] {
        let roll = roll_deg * DEG;
        let solution = ik
            .solve(&pose(0.0, roll, 0.0), &PoseRate6::default())
            .unwrap();
        let left = 0.6 * (3.0 - 2.0 * roll.cos() + 2.0 * roll.sin()).sqrt() - 0.425;
        let right = 0.6 * (3.0 - 2.0 * roll.cos() - 2.0 * roll.sin()).sqrt() - 0.425;
        assert!((solution.stroke_m[0] - 0.175).abs() < 1e-12);
        assert!((solution.stroke_m[1] - left).abs() < 1e-12, "{roll_deg}");
        assert!((solution.stroke_m[2] - right).abs() < 1e-12, "{roll_deg}");
        assert!(solution.pose.surge_m.abs() < 1e-12 && solution.pose.sway_m.abs() < 1e-12);
        assert!(solution.pose.yaw_rad.abs() < 1e-12);
        // Positive roll = right side down: left leg (2) longer by about 0.6·sin φ.
        let moved = solution.stroke_m[1] - 0.175;
        assert!((moved - 0.6 * roll.sin()).abs() < 0.05 * (0.6 * roll.sin()).abs());
        assert!(((solution.stroke_m[2] - 0.175) + 0.6 * roll.sin()).abs() < 0.05 * moved.abs());
    }
}

#[test]
fn pure_pitch_matches_the_hand_solution() {
    // φ = 0: ψ = 0, x = 0.5·(1 − cos θ). Front legs: B2 − A2 = (0, 0, 0.6 − 0.5 sin θ);
    // rear leg: B1 − A1 = (1.5·(1 − cos θ), 0, 0.6 + sin θ).
    let mut ik = Ik::new(&PlatformParams::default()).unwrap();
    for pitch_deg in [-7.0, -3.0, 4.0, 7.0] {
        let pitch = pitch_deg * DEG;
        let solution = ik
            .solve(&pose(0.0, 0.0, pitch), &PoseRate6::default())
            .unwrap();
        let rear = (2.25 * (1.0 - pitch.cos()).powi(2) + (0.6 + pitch.sin()).powi(2)).sqrt();
        let front = 0.6 - 0.5 * pitch.sin();
        assert!(
            (solution.stroke_m[0] - (rear - 0.425)).abs() < 1e-12,
            "{pitch_deg}"
        );
        assert!((solution.stroke_m[1] - (front - 0.425)).abs() < 1e-12);
        assert!((solution.stroke_m[2] - (front - 0.425)).abs() < 1e-12);
        assert!((solution.pose.surge_m - 0.5 * (1.0 - pitch.cos())).abs() < 1e-12);
    }
}

#[test]
fn combined_poses_match_the_hand_solution_of_the_default_rig() {
    let mut ik = Ik::new(&PlatformParams::default()).unwrap();
    // Sequential, so the warm start also has to follow jumps between far poses.
    for (heave, roll_deg, pitch_deg) in [
        (0.0, 7.0, 7.0),
        (0.05, -7.0, 7.0),
        (-0.08, 5.0, -6.0),
        (0.02, -3.0, -7.0),
        (0.0, 12.0, -10.0),
        (0.1, 0.5, 0.5),
    ] {
        let (roll, pitch) = (roll_deg * DEG, pitch_deg * DEG);
        let solution = ik
            .solve(&pose(heave, roll, pitch), &PoseRate6::default())
            .unwrap();
        let (x, y, yaw) = default_rig_parasitic(roll, pitch);
        assert!(
            (solution.pose.surge_m - x).abs() < 1e-12,
            "{roll_deg} {pitch_deg}"
        );
        assert!((solution.pose.sway_m - y).abs() < 1e-12);
        assert!((solution.pose.yaw_rad - yaw).abs() < 1e-12);
        let expected = default_rig_strokes(heave, roll, pitch);
        for (stroke, expected) in solution.stroke_m.iter().zip(expected) {
            assert!((stroke - expected).abs() < 1e-12, "{stroke} vs {expected}");
        }
    }
}

#[test]
fn symmetric_geometry_follows_the_lee_shah_closed_form() {
    let r_p = 0.5;
    let params = symmetric_params(r_p, 0.7);
    let mut ik = Ik::new(&params).unwrap();
    for (heave, roll_deg, pitch_deg) in [
        (0.0, 2.0, 2.0),
        (0.1, 10.0, -5.0),
        (-0.2, -15.0, 12.0),
        (0.05, 20.0, 20.0),
        (0.0, -8.0, -25.0),
    ] {
        let (roll, pitch) = (roll_deg * DEG, pitch_deg * DEG);
        let s = ik
            .solve(&pose(heave, roll, pitch), &PoseRate6::default())
            .unwrap();
        let r = rotation_table(roll, pitch, s.pose.yaw_rad);
        assert!(
            (r[0][1] - r[1][0]).abs() < 1e-9,
            "R12 = R21 at {roll_deg} {pitch_deg}"
        );
        let x = 0.5 * r_p * (r[0][0] - r[1][1]);
        let y = -r_p * r[0][1];
        assert!(
            (s.pose.surge_m - x).abs() < 1e-9,
            "x at {roll_deg} {pitch_deg}"
        );
        assert!(
            (s.pose.sway_m - y).abs() < 1e-9,
            "y at {roll_deg} {pitch_deg}"
        );
    }
    // Small angles: ψ ≈ φθ/2.
    let (roll, pitch) = (2.0 * DEG, 2.0 * DEG);
    let s = ik
        .solve(&pose(0.0, roll, pitch), &PoseRate6::default())
        .unwrap();
    let approx = 0.5 * roll * pitch;
    assert!(
        ((s.pose.yaw_rad - approx) / approx).abs() < 0.05,
        "{}",
        s.pose.yaw_rad
    );
}

#[test]
fn constraints_hold_at_the_solution() {
    let symmetric = symmetric_params(0.45, 0.6);
    for params in [PlatformParams::default(), symmetric] {
        let mut ik = Ik::new(&params).unwrap();
        for (heave, roll_deg, pitch_deg) in [
            (0.0, 7.0, -7.0),
            (0.1, -4.0, 6.5),
            (-0.12, 1.0, 3.0),
            (0.0, -7.0, -7.0),
        ] {
            let p = pose(heave, roll_deg * DEG, pitch_deg * DEG);
            let s = ik.solve(&p, &PoseRate6::default()).unwrap();
            for (i, leg) in legs(&params, &s.pose).iter().enumerate() {
                let u = params.revolute_axes[i];
                let unit = u.map(|c| c / dot(u, u).sqrt());
                let residual = dot(*leg, unit);
                assert!(residual.abs() < 1e-12, "leg {i}: {residual:e}");
                let stroke = dot(*leg, *leg).sqrt() - params.leg_length_at_zero_stroke_m[i];
                assert!((stroke - s.stroke_m[i]).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn velocities_match_central_differences() {
    let dt = 1e-6;
    let cases = [
        (
            PlatformParams::default(),
            (0.05, 4.0, -3.0),
            (0.2, 0.3, -0.25),
        ),
        (
            PlatformParams::default(),
            (-0.02, -6.0, 5.0),
            (-0.1, -0.4, 0.5),
        ),
        (
            symmetric_params(0.5, 0.7),
            (0.1, 10.0, -8.0),
            (0.3, 0.5, 0.2),
        ),
    ];
    for (params, (heave, roll_deg, pitch_deg), (heave_rate, roll_rate, pitch_rate)) in cases {
        let mut ik = Ik::new(&params).unwrap();
        let rate = PoseRate6 {
            heave_m_s: heave_rate,
            roll_rad_s: roll_rate,
            pitch_rad_s: pitch_rate,
            ..PoseRate6::default()
        };
        let at = |ik: &mut Ik, t: f64| {
            let p = pose(
                heave + heave_rate * t,
                roll_deg * DEG + roll_rate * t,
                pitch_deg * DEG + pitch_rate * t,
            );
            ik.solve(&p, &PoseRate6::default()).unwrap()
        };
        let plus = at(&mut ik, dt);
        let minus = at(&mut ik, -dt);
        let s = ik
            .solve(&pose(heave, roll_deg * DEG, pitch_deg * DEG), &rate)
            .unwrap();
        let scale = s
            .stroke_velocity_m_s
            .iter()
            .fold(0.0_f64, |m, v| m.max(v.abs()));
        assert!(scale > 0.01);
        for i in 0..3 {
            let fd = (plus.stroke_m[i] - minus.stroke_m[i]) / (2.0 * dt);
            assert!(
                (s.stroke_velocity_m_s[i] - fd).abs() <= 1e-6 * scale,
                "leg {i}: {} vs {fd}",
                s.stroke_velocity_m_s[i]
            );
        }
        let parasitic = [
            (s.rate.surge_m_s, plus.pose.surge_m - minus.pose.surge_m),
            (s.rate.sway_m_s, plus.pose.sway_m - minus.pose.sway_m),
            (s.rate.yaw_rad_s, plus.pose.yaw_rad - minus.pose.yaw_rad),
        ];
        for (analytic, difference) in parasitic {
            let fd = difference / (2.0 * dt);
            assert!((analytic - fd).abs() <= 1e-6 * scale, "{analytic} vs {fd}");
        }
        assert_eq!(
            (s.rate.heave_m_s, s.rate.roll_rad_s, s.rate.pitch_rad_s),
            (heave_rate, roll_rate, pitch_rate)
        );
    }
}

#[test]
fn seven_degrees_are_reachable_on_the_default_rig() {
    let mut ik = Ik::new(&PlatformParams::default()).unwrap();
    for roll_deg in [-7.0, 0.0, 7.0] {
        for pitch_deg in [-7.0, 0.0, 7.0] {
            let p = platform_pose(
                pose(0.0, roll_deg * DEG, pitch_deg * DEG),
                PoseRate6::default(),
            );
            let command = ik.step(&p);
            assert_eq!(command.reachable, 1, "{roll_deg} {pitch_deg}");
            let s = ik.solve(&p.pose, &p.rate).unwrap();
            assert!(s.is_reachable(), "{roll_deg} {pitch_deg}: {}", s.violations);
            assert!(s.condition_number.is_finite() && s.condition_number >= 1.0);
        }
    }
}

#[test]
fn fifteen_degrees_of_pitch_overextend_the_rear_actuator() {
    let mut ik = Ik::new(&PlatformParams::default()).unwrap();
    let pitch = 15.0 * DEG;
    let s = ik
        .solve(&pose(0.0, 0.0, pitch), &PoseRate6::default())
        .unwrap();
    // Rear leg by hand (see pure_pitch_matches_the_hand_solution): ≈ 0.4339 m stroke.
    let rear = (2.25 * (1.0 - pitch.cos()).powi(2) + (0.6 + pitch.sin()).powi(2)).sqrt() - 0.425;
    assert!(rear > 0.35);
    assert_eq!(s.violations.count(), 1, "{}", s.violations);
    let v = s.violations.for_actuator(0).unwrap();
    assert_eq!(v.limit, StrokeLimit::AboveMax);
    assert_eq!(v.actuator_index, 0);
    assert!((v.excess_m - (rear - 0.35)).abs() < 1e-12);
    assert!((v.stroke_m - rear).abs() < 1e-12);
    let text = s.violations.to_string();
    assert!(
        text.contains("actuator 1") && text.contains("above max"),
        "{text}"
    );

    // Nose up: the rear leg shortens by about sin 15°, still within the stroke; the
    // front legs lengthen by 0.5·sin 15° = 0.129 m: reachable. Minus 15° roll is, too.
    let command = ik.step(&platform_pose(pose(0.0, 0.0, pitch), PoseRate6::default()));
    assert_eq!(command.reachable, 0);
    assert!((command.stroke_m[0] - rear).abs() < 1e-12, "unclamped");
}

#[test]
fn large_roll_violates_both_front_actuators_and_names_them() {
    // 15° of roll is still inside this rig's stroke (0.6·sin 15° = 0.155 < 0.175).
    let mut ik = Ik::new(&PlatformParams::default()).unwrap();
    let s = ik
        .solve(&pose(0.0, 15.0 * DEG, 0.0), &PoseRate6::default())
        .unwrap();
    assert!(s.is_reachable(), "{}", s.violations);
    let roll = 20.0 * DEG;
    let s = ik
        .solve(&pose(0.0, roll, 0.0), &PoseRate6::default())
        .unwrap();
    let left = 0.6 * (3.0 - 2.0 * roll.cos() + 2.0 * roll.sin()).sqrt() - 0.425;
    let right = 0.6 * (3.0 - 2.0 * roll.cos() - 2.0 * roll.sin()).sqrt() - 0.425;
    assert!(s.violations.for_actuator(0).is_none());
    let v2 = s.violations.for_actuator(1).unwrap();
    assert_eq!(v2.limit, StrokeLimit::AboveMax);
    assert!((v2.excess_m - (left - 0.35)).abs() < 1e-12);
    let v3 = s.violations.for_actuator(2).unwrap();
    assert_eq!(v3.limit, StrokeLimit::BelowMin);
    assert!((v3.excess_m - (0.0 - right)).abs() < 1e-12);
    let command = ik.step(&platform_pose(pose(0.0, roll, 0.0), PoseRate6::default()));
    assert_eq!(command.reachable, 0);
    assert!(
        (command.stroke_m[2] - right).abs() < 1e-12 && right < 0.0,
        "unclamped"
    );
}

#[test]
fn nan_input_holds_the_last_good_strokes() {
    let mut ik = Ik::new(&PlatformParams::default()).unwrap();
    let rate = PoseRate6 {
        roll_rad_s: 0.2,
        ..PoseRate6::default()
    };
    let good = ik.step(&platform_pose(pose(0.03, 3.0 * DEG, -2.0 * DEG), rate));
    assert_eq!(good.reachable, 1);
    let expected = default_rig_strokes(0.03, 3.0 * DEG, -2.0 * DEG);
    assert!((good.stroke_m[1] - expected[1]).abs() < 1e-12);

    let bad = ik.step(&platform_pose(pose(0.0, f64::NAN, 0.0), rate));
    assert_eq!(bad.reachable, 0);
    assert_eq!(bad.stroke_m, good.stroke_m);
    assert_eq!(bad.stroke_velocity_m_s, [0.0; MAX_ACTUATORS]);
    assert_eq!(bad.pose, good.pose);

    let infinite_rate = PoseRate6 {
        heave_m_s: f64::INFINITY,
        ..PoseRate6::default()
    };
    let err = ik.solve(&pose(0.0, f64::NAN, 0.0), &rate).unwrap_err();
    assert!(
        matches!(
            err,
            IkError::NotFinite {
                field: "pose.roll_rad"
            }
        ),
        "{err}"
    );
    let err = ik.solve(&Pose6::default(), &infinite_rate).unwrap_err();
    assert!(
        matches!(
            err,
            IkError::NotFinite {
                field: "rate.heave_m_s"
            }
        ),
        "{err}"
    );
    // The next good pose is solved normally again.
    let again = ik.step(&platform_pose(pose(0.03, 3.0 * DEG, -2.0 * DEG), rate));
    assert_eq!(again.reachable, 1);
    assert!((again.stroke_m[1] - expected[1]).abs() < 1e-12);
}

#[test]
fn command_fills_three_slots_and_leaves_the_header() {
    let mut ik = Ik::new(&PlatformParams::default()).unwrap();
    let mut input = platform_pose(pose(0.02, 2.0 * DEG, 1.0 * DEG), PoseRate6::default());
    input.header.tick = 42;
    let command = ik.step(&input);
    assert_eq!(command.header, shared_types::SampleHeader::default());
    assert_eq!(command.actuator_count, 3);
    assert_eq!(command.reachable, 1);
    assert_eq!(&command.stroke_m[3..], &[0.0; 3]);
    assert_eq!(&command.stroke_velocity_m_s[3..], &[0.0; 3]);
    let expected = default_rig_strokes(0.02, 2.0 * DEG, 1.0 * DEG);
    for (stroke, expected) in command.stroke_m.iter().zip(expected) {
        assert!((stroke - expected).abs() < 1e-12);
    }
    let (x, _, yaw) = default_rig_parasitic(2.0 * DEG, 1.0 * DEG);
    assert!((command.pose.surge_m - x).abs() < 1e-12 && (command.pose.yaw_rad - yaw).abs() < 1e-12);
    assert_eq!(command.pose.heave_m, 0.02);
}

/// Legs 2 and 3 (axis x) with A3 moved forward by `offset_m`: the constraints demand
/// R12 = −offset/1.2, solvable only while |R12| ≤ sqrt(cos²φ + sin²φ·sin²θ).
fn offset_params(offset_m: f64) -> PlatformParams {
    let mut params = PlatformParams::default();
    params.base_joints_m[2][0] += offset_m;
    params
}

#[test]
fn unsolvable_constraints_are_reported_and_held() {
    assert!(matches!(
        Ik::new(&offset_params(3.0)),
        Err(IkError::NotConverged { .. })
    ));

    // Offset 0.6 m: R12 = −0.5, solvable at θ = 0 only while cos φ ≥ 0.5.
    // The tilted legs need more stroke than the rig has: widen it so the held command
    // is a reachable one.
    let params = PlatformParams {
        stroke_max_m: 1.0,
        ..offset_params(0.6)
    };
    let mut ik = Ik::new(&params).unwrap();
    let s = ik
        .solve(&pose(0.0, 10.0 * DEG, 0.0), &PoseRate6::default())
        .unwrap();
    let r = rotation_table(10.0 * DEG, 0.0, s.pose.yaw_rad);
    assert!((r[0][1] + 0.5).abs() < 1e-12);
    let held = ik.step(&platform_pose(
        pose(0.0, 10.0 * DEG, 0.0),
        PoseRate6::default(),
    ));
    assert_eq!(held.reachable, 1);

    let err = ik
        .solve(&pose(0.0, 70.0 * DEG, 0.0), &PoseRate6::default())
        .unwrap_err();
    assert!(matches!(err, IkError::NotConverged { .. }), "{err}");
    let command = ik.step(&platform_pose(
        pose(0.0, 70.0 * DEG, 0.0),
        PoseRate6::default(),
    ));
    assert_eq!(command.reachable, 0);
    assert_eq!(command.stroke_m, held.stroke_m);
}

#[test]
fn undetermined_parasitic_motion_is_singular() {
    // All three axes along x: nothing fixes the sway y.
    let params = PlatformParams {
        revolute_axes: vec![[1.0, 0.0, 0.0]; 3],
        ..PlatformParams::default()
    };
    assert!(matches!(Ik::new(&params), Err(IkError::ConstraintSingular)));
}

#[test]
fn invalid_or_other_mechanisms_are_refused() {
    let params = PlatformParams {
        mechanism: Mechanism::Stewart6,
        ..PlatformParams::default()
    };
    let err = Ik::new(&params).unwrap_err();
    assert!(
        err.to_string().contains("platform.base_joints_m") && err.to_string().contains("exactly 6"),
        "{err}"
    );
    let mut params = PlatformParams::default();
    params.revolute_axes.pop();
    assert!(matches!(Ik::new(&params), Err(IkError::Config(_))));
}
