//! Every mechanism against independent numbers: closed forms of pure motions, the Lee &
//! Shah closed form of the symmetric 3-RPS, FK(IK(pose)) = pose, central differences of
//! the IK, and the dissertation's mobility counts.
#![allow(clippy::expect_used, clippy::unwrap_used)]

use efds_config::platform::Mechanism;
use efds_config::PlatformParams;
use efds_ik::mobility::{inventory, mobility};
use efds_ik::{pose_array, pose_from_array, Ik};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shared_types::{Pose6, PoseRate6};

const DEG: f64 = std::f64::consts::PI / 180.0;

#[derive(serde::Deserialize)]
struct GeometryFile {
    platform: PlatformParams,
}

fn rig(text: &str) -> PlatformParams {
    toml::from_str::<GeometryFile>(text)
        .expect("rig file")
        .platform
}

fn rigs() -> Vec<(&'static str, PlatformParams)> {
    vec![
        ("rps3", PlatformParams::default()),
        ("psu3", rig(include_str!("../../../config/rigs/psu3.toml"))),
        ("spu3", rig(include_str!("../../../config/rigs/spu3.toml"))),
        ("spu4", rig(include_str!("../../../config/rigs/spu4.toml"))),
        (
            "stewart6",
            rig(include_str!("../../../config/rigs/stewart6.toml")),
        ),
        (
            "post4",
            rig(include_str!("../../../config/rigs/post4.toml")),
        ),
    ]
}

/// A random pose of the mechanism's degrees of freedom: surge/sway ±0.05 m, heave
/// ±0.08 m, roll/pitch ±6°, yaw ±4°.
fn random_pose(rng: &mut ChaCha8Rng, dofs: &[usize]) -> Pose6 {
    let half = [0.05, 0.05, 0.08, 6.0 * DEG, 6.0 * DEG, 4.0 * DEG];
    let mut v = [0.0; 6];
    for &k in dofs {
        v[k] = rng.gen_range(-half[k]..half[k]);
    }
    pose_from_array(&v)
}

#[test]
fn every_rig_file_builds_at_mid_stroke() {
    for (name, params) in rigs() {
        assert_eq!(params.mechanism.as_str(), name);
        let ik = Ik::new(&params).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(ik.actuator_count(), params.mechanism.actuator_count());
        for stroke in ik.neutral_strokes_m() {
            assert!(
                (stroke - params.stroke_middle_m()).abs() < 1e-9,
                "{name}: {stroke}"
            );
        }
    }
}

#[test]
fn fk_of_ik_is_the_pose_for_every_mechanism() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for (name, params) in rigs() {
        let mut ik = Ik::new(&params).unwrap();
        let mut fk = Ik::new(&params).unwrap();
        let mut checked = 0;
        for _ in 0..300 {
            let wanted = random_pose(&mut rng, ik.dofs());
            let Ok(s) = ik.solve(&wanted, &PoseRate6::default()) else {
                continue;
            };
            if !s.is_reachable() {
                continue;
            }
            let back = fk
                .forward(s.strokes_m())
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            let (a, b) = (pose_array(&s.pose), pose_array(&back.pose));
            for k in 0..6 {
                assert!(
                    (a[k] - b[k]).abs() < 1e-9,
                    "{name} component {k}: {} vs {}",
                    a[k],
                    b[k]
                );
            }
            for &k in ik.dofs() {
                assert!((a[k] - pose_array(&wanted)[k]).abs() < 1e-15);
            }
            assert!(back.reachable);
            checked += 1;
        }
        assert!(checked >= 100, "{name}: only {checked} reachable poses");
    }
}

#[test]
fn jacobian_matches_central_differences_for_every_mechanism() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let h = 1e-6;
    for (name, params) in rigs() {
        let mut ik = Ik::new(&params).unwrap();
        let dofs = ik.dofs();
        for _ in 0..40 {
            let p = random_pose(&mut rng, dofs);
            // A random rate; the stroke velocities must equal J·rate.
            let mut rate = [0.0; 6];
            for &k in dofs {
                rate[k] = rng.gen_range(-0.5..0.5);
            }
            let rate6 = PoseRate6 {
                surge_m_s: rate[0],
                sway_m_s: rate[1],
                heave_m_s: rate[2],
                roll_rad_s: rate[3],
                pitch_rad_s: rate[4],
                yaw_rad_s: rate[5],
            };
            let s = ik.solve(&p, &rate6).unwrap();
            let n = s.actuator_count;
            let mut fd_velocity = vec![0.0; n];
            for (col, &k) in dofs.iter().enumerate() {
                let mut plus = pose_array(&p);
                let mut minus = plus;
                plus[k] += h;
                minus[k] -= h;
                let sp = ik
                    .solve(&pose_from_array(&plus), &PoseRate6::default())
                    .unwrap();
                let sm = ik
                    .solve(&pose_from_array(&minus), &PoseRate6::default())
                    .unwrap();
                for i in 0..n {
                    let fd = (sp.stroke_m[i] - sm.stroke_m[i]) / (2.0 * h);
                    assert!(
                        (fd - s.jacobian[(i, col)]).abs() < 1e-7,
                        "{name} leg {i} dof {k}: fd {fd} vs {}",
                        s.jacobian[(i, col)]
                    );
                    fd_velocity[i] += fd * rate[k];
                }
            }
            for i in 0..n {
                assert!(
                    (fd_velocity[i] - s.stroke_velocity_m_s[i]).abs() < 1e-7,
                    "{name} {i}"
                );
            }
            assert!(s.condition_number >= 1.0 && s.condition_number.is_finite());
        }
    }
}

#[test]
fn mobility_gives_the_dissertations_degrees_of_freedom() {
    // Eq. 3.4: 6·8 − 5·4 − 4·4 − 3·3 = 3; eq. 3.7: 6·7 − 5·6 − 3·3 = 3;
    // eq. 3.9: 6·10 − 5·5 − 4·4 − 3·5 = 4; a 6-UPS hexapod: 6.
    for (mechanism, dof) in [
        (Mechanism::Psu3, 3),
        (Mechanism::Spu3, 3),
        (Mechanism::Rps3, 3),
        (Mechanism::Spu4, 4),
        (Mechanism::Stewart6, 6),
    ] {
        assert_eq!(mobility(&inventory(mechanism)), dof, "{mechanism:?}");
        assert_eq!(efds_ik::dofs(mechanism).len() as i64, dof);
        assert_eq!(mechanism.actuator_count() as i64, dof);
    }
}

/// The symmetric 3-RPS (Lee & Shah 1988): R12 = R21 gives ψ = atan2(sφ·sθ, cφ + cθ),
/// x = (r_p/2)(R11 − R22), y = −r_p·R12.
#[test]
fn general_rps3_matches_the_symmetric_closed_form_on_random_poses() {
    let (r_p, r_b) = (0.5, 0.7);
    let angles = [0.0, 120.0 * DEG, 240.0 * DEG];
    let params = PlatformParams {
        base_joints_m: angles
            .iter()
            .map(|a| [r_b * a.cos(), r_b * a.sin(), 0.0])
            .collect(),
        platform_joints_m: angles
            .iter()
            .map(|a| [r_p * a.cos(), r_p * a.sin(), 0.0])
            .collect(),
        revolute_axes: angles.iter().map(|a| [-a.sin(), a.cos(), 0.0]).collect(),
        leg_length_at_zero_stroke_m: vec![0.4; 3],
        stroke_max_m: 1.0,
        ..PlatformParams::default()
    };
    let mut ik = Ik::new(&params).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for _ in 0..500 {
        let (heave, roll, pitch) = (
            rng.gen_range(-0.2..0.2),
            rng.gen_range(-20.0..20.0) * DEG,
            rng.gen_range(-20.0..20.0) * DEG,
        );
        let p = Pose6 {
            heave_m: heave,
            roll_rad: roll,
            pitch_rad: pitch,
            ..Pose6::default()
        };
        let s = ik.solve(&p, &PoseRate6::default()).unwrap();
        let (sf, cf) = roll.sin_cos();
        let (st, ct) = pitch.sin_cos();
        let yaw = (sf * st).atan2(cf + ct);
        let (sp, cp) = yaw.sin_cos();
        let r11 = ct * cp;
        let r12 = -cf * sp + sf * st * cp;
        let r22 = cf * cp + sf * st * sp;
        assert!(
            (s.pose.yaw_rad - yaw).abs() < 1e-9,
            "yaw {} vs {yaw}",
            s.pose.yaw_rad
        );
        assert!((s.pose.surge_m - 0.5 * r_p * (r11 - r22)).abs() < 1e-9);
        assert!((s.pose.sway_m + r_p * r12).abs() < 1e-9);
        // The revolute constraints (B_i − A_i)·u_i = 0 to 1e-12, from the docs/models.md §0 table.
        let r = [
            [r11, r12, sf * sp + cf * st * cp],
            [ct * sp, r22, -sf * cp + cf * st * sp],
            [-st, sf * ct, cf * ct],
        ];
        let origin = [
            s.pose.surge_m,
            s.pose.sway_m,
            params.neutral_height_m + heave,
        ];
        for i in 0..3 {
            let b = params.platform_joints_m[i];
            let a = params.base_joints_m[i];
            let u = params.revolute_axes[i];
            let g: f64 = (0..3)
                .map(|k| {
                    (origin[k] + r[k][0] * b[0] + r[k][1] * b[1] + r[k][2] * b[2] - a[k]) * u[k]
                })
                .sum();
            assert!(g.abs() < 1e-12, "constraint {i}: {g:e}");
        }
    }
}

#[test]
fn psu3_sliders_follow_pure_heave_one_to_one() {
    let params = rigs()[1].1.clone();
    let mut ik = Ik::new(&params).unwrap();
    for heave in [-0.1, -0.03, 0.02, 0.1] {
        let p = Pose6 {
            heave_m: heave,
            ..Pose6::default()
        };
        let s = ik.solve(&p, &PoseRate6::default()).unwrap();
        for stroke in s.strokes_m() {
            assert!((stroke - (0.1 + heave)).abs() < 1e-12, "{heave}: {stroke}");
        }
    }
}

/// Roll φ about the passive centre c = (0, 0, −0.13): B = (bx, by·cφ − 0.13·sφ,
/// h₀ − 0.13 + by·sφ + 0.13·cφ); psu3 carriage height z_B − sqrt(l² − Δx² − Δy²).
#[test]
fn passive_centre_platforms_roll_about_the_centre() {
    for (name, params) in rigs()
        .into_iter()
        .filter(|(n, _)| ["psu3", "spu3", "spu4"].contains(n))
    {
        let mut ik = Ik::new(&params).unwrap();
        let roll = 4.0 * DEG;
        let p = Pose6 {
            roll_rad: roll,
            // Ignored by the 3-DOF ones; spu4 must stay at zero yaw for the formula.
            yaw_rad: if name == "spu4" { 0.0 } else { 0.3 },
            surge_m: 0.2,
            ..Pose6::default()
        };
        let s = ik.solve(&p, &PoseRate6::default()).unwrap();
        assert_eq!((s.pose.surge_m, s.pose.sway_m), (0.0, 0.0), "{name}");
        let (sf, cf) = roll.sin_cos();
        for i in 0..s.actuator_count {
            let b = params.platform_joints_m[i];
            let a = params.base_joints_m[i];
            let joint = [
                b[0],
                b[1] * cf - 0.13 * sf,
                params.neutral_height_m - 0.13 + b[1] * sf + 0.13 * cf,
            ];
            let (dx, dy, dz) = (joint[0] - a[0], joint[1] - a[1], joint[2] - a[2]);
            let leg = if name == "psu3" {
                dz - (params.link_length_m.powi(2) - dx * dx - dy * dy).sqrt()
            } else {
                (dx * dx + dy * dy + dz * dz).sqrt()
            };
            let expected = leg - params.leg_length_at_zero_stroke_m[i];
            assert!((s.stroke_m[i] - expected).abs() < 1e-12, "{name} {i}");
        }
        assert_eq!(s.pose.yaw_rad, 0.0, "{name}: yaw 0 (held, or wanted)");
    }
}

/// The hexapod under pure yaw ψ: |B − A|² = r_p² + r_b² − 2·r_p·r_b·cos(30° ± ψ) + h₀².
#[test]
fn stewart6_pure_yaw_matches_the_circle_formula() {
    let params = rigs()[4].1.clone();
    let mut ik = Ik::new(&params).unwrap();
    let yaw = 5.0 * DEG;
    let s = ik
        .solve(
            &Pose6 {
                yaw_rad: yaw,
                ..Pose6::default()
            },
            &PoseRate6::default(),
        )
        .unwrap();
    for i in 0..6 {
        let sign = if i % 2 == 0 { -1.0 } else { 1.0 };
        let angle = 30.0 * DEG + sign * yaw;
        let leg = (0.25 + 0.64 - 0.8 * angle.cos() + 0.64_f64).sqrt();
        let expected = leg - params.leg_length_at_zero_stroke_m[i];
        assert!(
            (s.stroke_m[i] - expected).abs() < 1e-9,
            "leg {i}: {} vs {expected}",
            s.stroke_m[i]
        );
    }
}

#[test]
fn bad_geometry_names_the_actuator() {
    let mut params = rigs()[1].1.clone();
    params.link_length_m = 0.1;
    let err = Ik::new(&params).unwrap_err().to_string();
    assert!(
        err.contains("actuator 1 (index 0)") && err.contains("cannot reach"),
        "{err}"
    );
    let mut params = rigs()[3].1.clone();
    params.leg_length_at_zero_stroke_m[2] = 0.2;
    let err = Ik::new(&params).unwrap_err().to_string();
    assert!(
        err.contains("actuator 3 (index 2)") && err.contains("leg_length_at_zero_stroke_m"),
        "{err}"
    );
    let mut params = rigs()[4].1.clone();
    params.base_joints_m.pop();
    let err = Ik::new(&params).unwrap_err().to_string();
    assert!(
        err.contains("platform.base_joints_m") && err.contains("exactly 6"),
        "{err}"
    );
    // All joints on one point: the hexapod cannot resist yaw (singular neutral pose).
    let mut params = rigs()[4].1.clone();
    params.platform_joints_m = vec![[0.0, 0.0, 0.0]; 6];
    params.base_joints_m = vec![[0.0, 0.0, 0.0]; 6];
    params.leg_length_at_zero_stroke_m = vec![0.6; 6];
    let err = Ik::new(&params).unwrap_err().to_string();
    assert!(err.contains("singular"), "{err}");
}
