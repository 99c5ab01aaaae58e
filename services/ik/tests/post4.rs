//! post4, the four-post rig, against independent numbers: the rigid placement of the wheels
//! in closed form, the warp that no pose makes, and the pipeline's IK (through the car's
//! inverse comfort model) against the car's forward model standing on the commanded posts.
#![allow(clippy::expect_used, clippy::unwrap_used)]

use efds_config::PlatformParams;
use efds_ik::{post4_car, Ik, IkError, POST4_WARP};
use efds_ride::comfort7::ComfortModel;
use shared_types::{PlatformPose, Pose6, PoseRate6};

const DEG: f64 = std::f64::consts::PI / 180.0;
const DT_S: f64 = 1e-3;

#[derive(serde::Deserialize)]
struct GeometryFile {
    platform: PlatformParams,
}

fn post4() -> PlatformParams {
    toml::from_str::<GeometryFile>(include_str!("../../../config/rigs/post4.toml"))
        .expect("rig file")
        .platform
}

fn pose(heave_m: f64, roll_rad: f64, pitch_rad: f64) -> Pose6 {
    Pose6 {
        heave_m,
        roll_rad,
        pitch_rad,
        ..Pose6::default()
    }
}

/// The height of a wheel at (x, y) of a rigid car at the pose: z − sin θ·x + sin φ cos θ·y
/// (x forward, y left, roll positive with the left up, pitch positive nose down).
fn rigid_height_m(p: &Pose6, x: f64, y: f64) -> f64 {
    p.heave_m - p.pitch_rad.sin() * x + p.roll_rad.sin() * p.pitch_rad.cos() * y
}

#[test]
fn the_static_ik_puts_each_post_under_its_rigidly_moved_wheel() {
    let params = post4();
    let mut ik = Ik::new(&params).unwrap();
    let wheels = post4_car().corner_positions_m();
    for p in [
        pose(0.0, 0.0, 0.0),
        pose(0.02, 0.0, 0.0),
        pose(0.0, 3.0 * DEG, 0.0),
        pose(0.0, 0.0, -4.0 * DEG),
        pose(-0.01, 2.0 * DEG, 3.0 * DEG),
    ] {
        let solution = ik.solve(&p, &PoseRate6::default()).unwrap();
        for (i, &(x, y)) in wheels.iter().enumerate() {
            let expected = 0.125 + rigid_height_m(&p, x, y);
            assert!(
                (solution.stroke_m[i] - expected).abs() < 1e-12,
                "{p:?} post {}: {} m, expected {expected} m",
                i + 1,
                solution.stroke_m[i]
            );
        }
        let forward = ik.forward(solution.strokes_m()).unwrap();
        assert!(forward.warp_m.abs() < 1e-12, "{}", forward.warp_m);
        assert!((forward.pose.roll_rad - p.roll_rad).abs() < 1e-10);
        assert!((forward.pose.pitch_rad - p.pitch_rad).abs() < 1e-10);
        assert!((forward.pose.heave_m - p.heave_m).abs() < 1e-10);
    }
}

#[test]
fn a_warp_moves_no_pose_and_is_reported() {
    let mut ik = Ik::new(&post4()).unwrap();
    let p = pose(0.01, 1.5 * DEG, -2.0 * DEG);
    let solution = ik.solve(&p, &PoseRate6::default()).unwrap();
    let warped: Vec<f64> = (0..4)
        .map(|i| solution.stroke_m[i] + 0.004 * POST4_WARP[i])
        .collect();
    let forward = ik.forward(&warped).unwrap();
    assert!(
        (forward.warp_m - 0.004).abs() < 1e-5,
        "warp {}",
        forward.warp_m
    );
    assert!((forward.pose.roll_rad - p.roll_rad).abs() < 1e-4 * DEG.max(p.roll_rad.abs()));
    assert!((forward.pose.pitch_rad - p.pitch_rad).abs() < 1e-4 * p.pitch_rad.abs());
    assert!((forward.pose.heave_m - p.heave_m).abs() < 1e-6);
}

#[test]
fn a_wheel_off_the_cars_is_refused_by_name() {
    let mut params = post4();
    params.platform_joints_m[1][0] = -1.3;
    params.base_joints_m[1][0] = -1.3;
    let err = Ik::new(&params).unwrap_err();
    assert!(matches!(err, IkError::Post4Wheel { index: 1, .. }), "{err}");
    let text = err.to_string();
    assert!(
        text.contains("platform.platform_joints_m[1]") && text.contains("-1.2300"),
        "{text}"
    );
}

fn wanted(p: Pose6) -> PlatformPose {
    PlatformPose {
        pose: p,
        ..PlatformPose::default()
    }
}

#[test]
fn a_held_pose_ends_at_the_rigid_placement() {
    // The suspension's static deflections do not change when the car moves as a rigid body,
    // so the dynamic IK of a held pose settles where the static one puts the posts.
    let params = post4();
    let mut stage = Ik::with_tick(&params, DT_S).unwrap();
    let mut geometry = Ik::new(&params).unwrap();
    let p = pose(0.01, 2.0 * DEG, 1.0 * DEG);
    let mut command = stage.step(&wanted(Pose6::default()));
    for _ in 0..5000 {
        command = stage.step(&wanted(p));
    }
    let rigid = geometry.solve(&p, &PoseRate6::default()).unwrap();
    for i in 0..4 {
        assert!(
            (command.stroke_m[i] - rigid.stroke_m[i]).abs() < 1e-6,
            "post {}: {} m, rigid {} m",
            i + 1,
            command.stroke_m[i],
            rigid.stroke_m[i]
        );
        assert!(command.stroke_velocity_m_s[i].abs() < 1e-6);
    }
    assert_eq!(command.reachable, 1);
    assert_eq!(command.actuator_count, 4);
}

/// One critically damped second-order section ω²/(s + ω)²; the stage filters with two in
/// series.
struct CriticalLowPass {
    omega: f64,
    x: f64,
    v: f64,
}

impl CriticalLowPass {
    fn step(&mut self, u: f64) {
        // Semi-implicit Euler as the stage; the comparison tolerance covers its O(ω·dt).
        let a = self.omega * self.omega * (u - self.x) - 2.0 * self.omega * self.v;
        self.v += DT_S * a;
        self.x += DT_S * self.v;
    }
}

#[test]
fn the_car_standing_on_the_commanded_posts_moves_as_wanted() {
    // Wanted: roll 2° and pitch 1.5° sines at 0.5 Hz, heave 10 mm at 1 Hz. The car's own
    // forward model standing on the stage's posts (strokes − mid-stroke) must follow the
    // low-passed wanted motion: the inverse comfort model cancels the suspension.
    let params = post4();
    let mut stage = Ik::with_tick(&params, DT_S).unwrap();
    let mut car = ComfortModel::new(post4_car());
    let omega = 2.0 * std::f64::consts::PI * params.post4_motion_filter_hz;
    let mut filters: Vec<[CriticalLowPass; 2]> = (0..3)
        .map(|_| {
            std::array::from_fn(|_| CriticalLowPass {
                omega,
                x: 0.0,
                v: 0.0,
            })
        })
        .collect();
    let mut before = [0.0; 4];
    let (mut error2, mut wanted2) = ([0.0; 3], [0.0; 3]);
    let two_pi = 2.0 * std::f64::consts::PI;
    for tick in 1..=8000 {
        let t = tick as f64 * DT_S;
        let ramp = (t / 2.0).min(1.0);
        let p = pose(
            ramp * 0.01 * (two_pi * t).sin(),
            ramp * 2.0 * DEG * (two_pi * 0.5 * t).sin(),
            ramp * 1.5 * DEG * (two_pi * 0.5 * t).cos(),
        );
        let command = stage.step(&wanted(p));
        assert_eq!(command.reachable, 1, "tick {tick}");
        let posts: [f64; 4] = std::array::from_fn(|i| command.stroke_m[i] - 0.125);
        let middle: [f64; 4] = std::array::from_fn(|i| 0.5 * (before[i] + posts[i]));
        car.step_with_road(before, middle, posts, DT_S);
        before = posts;
        for (f, u) in filters.iter_mut().zip([p.heave_m, p.roll_rad, p.pitch_rad]) {
            f[0].step(u);
            let first = f[0].x;
            f[1].step(first);
        }
        if t > 3.0 {
            let achieved = [car.heave_m(), car.roll_rad(), car.pitch_rad()];
            for k in 0..3 {
                error2[k] += (achieved[k] - filters[k][1].x).powi(2);
                wanted2[k] += filters[k][1].x.powi(2);
            }
        }
    }
    for (k, name) in ["heave", "roll", "pitch"].iter().enumerate() {
        let ratio = (error2[k] / wanted2[k]).sqrt();
        assert!(
            ratio < 0.01,
            "{name}: rms error {:.3} % of the wanted rms",
            100.0 * ratio
        );
    }
}

#[test]
fn a_tilt_rate_step_asks_the_posts_for_no_more_than_they_can() {
    // The MCA's tilt-rate limiter steps the wanted roll rate from 0 to 3 °/s at once; the
    // filter turns the torque impulse that asks of the car into a smooth start, and no post
    // is asked for more than the cylinders' 0.21 m/s.
    let mut stage = Ik::with_tick(&post4(), DT_S).unwrap();
    let mut fastest: f64 = 0.0;
    for tick in 0..3000 {
        let roll = 3.0 * DEG * (tick as f64 * DT_S);
        let command = stage.step(&wanted(pose(0.0, roll, 0.0)));
        for v in &command.stroke_velocity_m_s[..4] {
            fastest = fastest.max(v.abs());
        }
    }
    assert!(fastest < 0.21, "a post was asked for {fastest} m/s");
    assert!(fastest > 0.0);
}

#[test]
fn the_reported_pose_and_rate_are_what_the_commanded_posts_make() {
    // The watchdog checks every command's pose against the strokes: post4's command reports
    // the pose of the plane through the post tops (not the body's, which the suspension
    // moves from there) and the rate its stroke velocities make.
    let params = post4();
    let mut stage = Ik::with_tick(&params, DT_S).unwrap();
    let mut geometry = Ik::new(&params).unwrap();
    let two_pi = 2.0 * std::f64::consts::PI;
    let mut last: Option<shared_types::ActuatorCommand> = None;
    let mut largest_gap = 0.0_f64;
    for tick in 1..=3000 {
        let t = tick as f64 * DT_S;
        let p = pose(
            0.01 * (two_pi * t).sin(),
            3.0 * DEG * (two_pi * 0.8 * t).sin(),
            2.0 * DEG * (two_pi * 0.6 * t).sin(),
        );
        let command = stage.step(&wanted(p));
        let made = geometry.forward(&command.stroke_m[..4]).unwrap();
        for (reported, of_strokes) in [
            (command.pose.heave_m, made.pose.heave_m),
            (command.pose.roll_rad, made.pose.roll_rad),
            (command.pose.pitch_rad, made.pose.pitch_rad),
        ] {
            assert!((reported - of_strokes).abs() < 1e-9, "tick {tick}");
        }
        if let Some(last) = last {
            // The rates against the difference of the poses (second-order accurate at
            // the middle of the tick, so compare with a tolerance of the curvature).
            for (rate, now, before) in [
                (
                    command.rate.roll_rad_s,
                    command.pose.roll_rad,
                    last.pose.roll_rad,
                ),
                (
                    command.rate.pitch_rad_s,
                    command.pose.pitch_rad,
                    last.pose.pitch_rad,
                ),
                (
                    command.rate.heave_m_s,
                    command.pose.heave_m,
                    last.pose.heave_m,
                ),
            ] {
                let differenced = (now - before) / DT_S;
                largest_gap = largest_gap.max((rate - differenced).abs());
            }
        }
        last = Some(command);
    }
    // Rates of up to ≈ 0.06 rad/s change by at most a few 1e-4 per tick.
    assert!(largest_gap < 1e-3, "{largest_gap}");
    assert!(stage.post4_target().is_some());
    assert!(Ik::with_tick(&PlatformParams::default(), DT_S)
        .unwrap()
        .post4_target()
        .is_none());
}
