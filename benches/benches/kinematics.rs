#![allow(clippy::expect_used)] // a bench that cannot set up has nothing to measure
//! One IK solve (strokes, stroke velocities, Jacobian, condition number) of each
//! mechanism, and one forward-kinematics solve of the rig, warm-started as at 1 kHz.
//! Run: `cargo bench -p efds-benches --bench kinematics -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use efds_config::PlatformParams;
use efds_ik::Ik;
use shared_types::{PlatformPose, Pose6, PoseRate6};

#[derive(serde::Deserialize)]
struct GeometryFile {
    platform: PlatformParams,
}

fn rig(text: &str) -> PlatformParams {
    toml::from_str::<GeometryFile>(text)
        .expect("rig file")
        .platform
}

fn pose() -> PlatformPose {
    PlatformPose {
        pose: Pose6 {
            heave_m: 0.03,
            roll_rad: 0.05,
            pitch_rad: -0.04,
            yaw_rad: 0.02,
            ..Pose6::default()
        },
        rate: PoseRate6 {
            heave_m_s: 0.05,
            roll_rad_s: 0.1,
            pitch_rad_s: -0.08,
            yaw_rad_s: 0.02,
            ..PoseRate6::default()
        },
        ..PlatformPose::default()
    }
}

fn kinematics(c: &mut Criterion) {
    let rigs = [
        ("rps3", PlatformParams::default()),
        ("psu3", rig(include_str!("../../config/rigs/psu3.toml"))),
        ("spu3", rig(include_str!("../../config/rigs/spu3.toml"))),
        ("spu4", rig(include_str!("../../config/rigs/spu4.toml"))),
        (
            "stewart6",
            rig(include_str!("../../config/rigs/stewart6.toml")),
        ),
    ];
    let p = pose();
    for (name, params) in &rigs {
        let mut ik = Ik::new(params).expect("platform params");
        c.bench_function(&format!("ik_step_{name}"), |b| {
            b.iter(|| black_box(ik.step(black_box(&p))))
        });
    }
    let mut ik = Ik::new(&PlatformParams::default()).expect("platform params");
    let strokes = ik.solve(&p.pose, &p.rate).expect("reachable pose").stroke_m;
    c.bench_function("fk_rps3", |b| {
        b.iter(|| black_box(ik.forward(black_box(&strokes[..3]))))
    });
}

criterion_group!(benches, kinematics);
criterion_main!(benches);
