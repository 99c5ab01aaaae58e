use super::*;
use crate::comfort7::ComfortModel;
use crate::road::{IsoProfileSpec, IsoRoad, RoadClass};

const DT_S: f64 = 0.001;

/// `amplitude·s(t)·sin(2πft)` on one axis, with `s` a half-cosine ramp from 0 to 1 over
/// `ramp_s` (so the motion starts at rest), and its exact first two derivatives.
fn sine_motion(axis: usize, amplitude: f64, frequency_hz: f64, ramp_s: f64, t: f64) -> BodyMotion {
    let w = 2.0 * std::f64::consts::PI * frequency_hz;
    let (s, ds, dds) = if t < ramp_s {
        let k = std::f64::consts::PI / ramp_s;
        (
            0.5 * (1.0 - (k * t).cos()),
            0.5 * k * (k * t).sin(),
            0.5 * k * k * (k * t).cos(),
        )
    } else {
        (1.0, 0.0, 0.0)
    };
    let (sin, cos) = (w * t).sin_cos();
    let mut motion = BodyMotion::default();
    motion.position[axis] = amplitude * s * sin;
    motion.velocity[axis] = amplitude * (ds * sin + s * w * cos);
    motion.acceleration[axis] = amplitude * (dds * sin + 2.0 * ds * w * cos - s * w * w * sin);
    motion
}

/// Drive the forward model with the posts the inverse model computes for `wanted(t)`
/// over `duration_s`; returns (wanted, achieved) positions per tick.
fn follow(
    duration_s: f64,
    wanted: impl Fn(f64) -> BodyMotion,
) -> (Vec<[f64; 3]>, Vec<[f64; 3]>, InverseComfort) {
    let params = ComfortParams::default();
    let mut inverse = InverseComfort::new(params).unwrap();
    let mut forward = ComfortModel::new(params);
    let mut last_posts = [0.0; 4];
    let steps = (duration_s / DT_S).round() as usize;
    let (mut wanted_out, mut achieved) = (Vec::with_capacity(steps), Vec::with_capacity(steps));
    for k in 1..=steps {
        let t = k as f64 * DT_S;
        let target = wanted(t);
        let posts = inverse.step(&target, DT_S).unwrap();
        let middle: [f64; 4] = std::array::from_fn(|i| 0.5 * (last_posts[i] + posts[i]));
        forward.step_with_road(last_posts, middle, posts, DT_S);
        last_posts = posts;
        wanted_out.push(target.position);
        achieved.push(BodyMotion::of(&forward).position);
    }
    (wanted_out, achieved, inverse)
}

fn rms(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
    (sum / n.max(1) as f64).sqrt()
}

#[test]
fn at_rest_the_posts_stay_at_zero_under_the_static_loads() {
    let params = ComfortParams::default();
    let mut inverse = InverseComfort::new(params).unwrap();
    for _ in 0..1000 {
        let posts = inverse.step(&BodyMotion::default(), DT_S).unwrap();
        for post in posts {
            assert!(post.abs() < 1e-12, "{posts:?}");
        }
    }
    let forces = inverse.suspension_force_n();
    let corner_mass = params.corner_body_mass_kg();
    for i in 0..4 {
        assert!(
            (forces[i] - corner_mass[i] * GRAVITY_M_S2).abs() < 1e-9,
            "{forces:?}"
        );
    }
    assert_eq!(inverse.lift_off_steps(), 0);
}

/// Wanted sinusoids of heave (10 mm), roll (1.5°) and pitch (1°) from 0.2 to 5 Hz, each
/// amplitude capped so that no corner force swings by more than half its static load
/// (10 mm of heave at 5 Hz is 1 g: the wheels would leave the posts, and the forward
/// model's tyres cannot pull): after a 2 s ramp the forward model on the computed posts
/// follows within 0.5 % of the amplitude (RMS over the last 3 s), and the other two axes
/// stay within 0.5 % of it too (in their own units).
#[test]
fn the_forward_model_on_the_computed_posts_follows_wanted_sinusoids_over_the_band() {
    let p = ComfortParams::default();
    let amplitudes = [0.010, 1.5_f64.to_radians(), 1.0_f64.to_radians()];
    let lightest_corner_n = p
        .corner_body_mass_kg()
        .iter()
        .copied()
        .fold(f64::MAX, f64::min)
        * GRAVITY_M_S2;
    // A corner's force swing per unit of acceleration of each axis (no warp): heave
    // m_v/4, roll θ_xx/(4·S_v/2), pitch θ_yy/(2·(l_v + l_h)).
    let swing_n_per_acceleration = [
        0.25 * p.body_mass_kg,
        p.roll_inertia_kg_m2 / (2.0 * p.track_width_m),
        p.pitch_inertia_kg_m2 / (2.0 * p.wheelbase_m()),
    ];
    for axis in 0..3 {
        for frequency_hz in [0.2, 0.5, 1.0, 2.0, 5.0] {
            let w = 2.0 * std::f64::consts::PI * frequency_hz;
            let amplitude = amplitudes[axis]
                .min(0.5 * lightest_corner_n / (swing_n_per_acceleration[axis] * w * w));
            let (wanted, achieved, inverse) =
                follow(5.0, |t| sine_motion(axis, amplitude, frequency_hz, 2.0, t));
            let tail = wanted.len() - 3000;
            for other in 0..3 {
                let error = rms(wanted[tail..]
                    .iter()
                    .zip(&achieved[tail..])
                    .map(|(w, a)| w[other] - a[other]));
                println!(
                    "axis {axis} at {frequency_hz} Hz: RMS error on axis {other} {:.3e} ({:.4} % of the amplitude)",
                    error,
                    100.0 * error / amplitude
                );
                assert!(
                    error < 0.005 * amplitude,
                    "axis {axis} at {frequency_hz} Hz: RMS error {error:e} on axis {other}, amplitude {amplitude}"
                );
            }
            assert_eq!(inverse.lift_off_steps(), 0);
        }
    }
}

/// The body motion the car has on an ISO 8608 class C road at 20 m/s, played back
/// through the posts: the forward model on the posts has the same heave, roll and pitch
/// within 1 % of their RMS (over 10 s after the first second). The posts are not the road:
/// the road also warps the car, which moves no part of a rigid body.
#[test]
fn the_body_motion_of_a_road_is_reproduced_through_the_posts() {
    let params = ComfortParams::default();
    let road = IsoRoad::new(RoadClass::C, 7, 0.0, 5.0, IsoProfileSpec::default()).unwrap();
    let mut on_road = ComfortModel::new(params);
    let speed_m_s = 20.0;
    let steps = 11_000;
    let mut road_motion = Vec::with_capacity(steps);
    for k in 0..steps {
        on_road.step(&road, speed_m_s * k as f64 * DT_S, speed_m_s, DT_S);
        road_motion.push(BodyMotion::of(&on_road));
    }
    let (wanted, achieved, inverse) = follow(steps as f64 * DT_S, |t| {
        road_motion[((t / DT_S).round() as usize)
            .saturating_sub(1)
            .min(steps - 1)]
    });
    for axis in 0..3 {
        let signal = rms(wanted[1000..].iter().map(|w| w[axis]));
        let error = rms(wanted[1000..]
            .iter()
            .zip(&achieved[1000..])
            .map(|(w, a)| w[axis] - a[axis]));
        println!(
            "road class C at 20 m/s, axis {axis}: RMS {signal:.3e}, error {error:.3e} ({:.3} %)",
            100.0 * error / signal
        );
        assert!(signal > 0.0);
        assert!(
            error < 0.01 * signal,
            "axis {axis}: {error:e} of {signal:e}"
        );
    }
    assert_eq!(inverse.lift_off_steps(), 0);
}

/// A body that should fall faster than gravity would need the tyres to pull the wheels
/// down: counted as lift-off.
#[test]
fn a_wanted_motion_faster_than_gravity_down_is_counted_as_lift_off() {
    let mut inverse = InverseComfort::new(ComfortParams::default()).unwrap();
    let falling = BodyMotion {
        acceleration: [-1.5 * GRAVITY_M_S2, 0.0, 0.0],
        ..BodyMotion::default()
    };
    inverse.step(&falling, DT_S).unwrap();
    assert_eq!(inverse.lift_off_steps(), 1);
    assert!(
        inverse.tyre_force_n().iter().all(|t| *t < 0.0),
        "{:?}",
        inverse.tyre_force_n()
    );
}

#[test]
fn a_step_that_is_not_positive_is_refused_with_its_value() {
    let mut inverse = InverseComfort::new(ComfortParams::default()).unwrap();
    for dt_s in [0.0, -0.001, f64::NAN] {
        let error = inverse.step(&BodyMotion::default(), dt_s).unwrap_err();
        assert!(error.to_string().contains(&format!("{dt_s}")), "{error}");
    }
}

#[test]
fn corners_on_a_line_are_refused() {
    let params = ComfortParams {
        track_width_m: 0.0,
        ..ComfortParams::default()
    };
    let error = InverseComfort::new(params).unwrap_err();
    assert!(error.to_string().contains("span a plane"), "{error}");
}
