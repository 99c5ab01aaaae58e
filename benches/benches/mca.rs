#![allow(clippy::expect_used)] // a bench's setup may panic
//! One MCA step, MCA 1 and MCA 2 with the default parameters (vestibular evaluation off:
//! the MCA core never evaluates it), on a varying cornering-and-braking input so that no
//! filter sits in a trivial state; and, for comparison, one step of the Meiry vestibular
//! model (canals and otoliths, 3 axes each) as the replay evaluates it twice per tick.
//! Target: ≤ 1 µs per MCA step. And one plan of the model-predictive tilt (`mpc_plan_N`,
//! services/mca/src/mpc.rs, the roll axis, default weights) for horizons of 25, 50 and 100
//! steps of 20 ms, from a state mid-manoeuvre, on the set-up solver (as the stage runs it).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use efds_config::mca::McaAlgorithm;
use efds_config::Config;
use efds_mca::mpc::{MpcSettings, TiltAxis, TiltMpc, STATES};
use efds_mca::vestibular::{Vestibular, VestibularModel};
use efds_mca::Mca;
use shared_types::{VehicleMotion, GRAVITY_M_S2};

/// 1000 samples of a 1 Hz weave with braking, cycled.
fn inputs() -> Vec<VehicleMotion> {
    (0..1000)
        .map(|k| {
            let t = f64::from(k) * 1e-3;
            let phase = 2.0 * std::f64::consts::PI * t;
            VehicleMotion {
                specific_force_head_m_s2: [-3.0 * phase.cos(), 4.0 * phase.sin(), GRAVITY_M_S2],
                angular_velocity_rad_s: [0.05 * phase.cos(), -0.02 * phase.sin(), 0.2],
                ..VehicleMotion::default()
            }
        })
        .collect()
}

fn mca_steps(c: &mut Criterion) {
    let config = Config::default();
    let motions = inputs();
    for algorithm in [McaAlgorithm::Mca1, McaAlgorithm::Mca2] {
        let mut params = config.mca.clone();
        params.algorithm = algorithm;
        let mut mca = Mca::new(&params, config.tick_period_s()).expect("mca params");
        let mut i = 0;
        c.bench_function(&format!("mca_step_{}", algorithm.as_str()), |b| {
            b.iter(|| {
                i = (i + 1) % motions.len();
                black_box(mca.step(black_box(&motions[i])))
            })
        });
    }
    let mut vestibular =
        Vestibular::new(VestibularModel::Meiry, config.tick_period_s()).expect("vestibular");
    let mut i = 0;
    c.bench_function("vestibular_step_meiry", |b| {
        b.iter(|| {
            i = (i + 1) % motions.len();
            let m = &motions[i];
            black_box(vestibular.step(
                black_box(m.angular_velocity_rad_s),
                black_box(m.specific_force_head_m_s2),
            ))
        })
    });
}

fn mpc_plans(c: &mut Criterion) {
    let config = Config::default();
    let m = &config.mca.mpc;
    let mut group = c.benchmark_group("mpc");
    group.sample_size(30);
    for horizon in [25_usize, 50, 100] {
        let settings = MpcSettings {
            step_s: f64::from(m.step_ms) * 1e-3,
            horizon,
            weight_specific_force: m.weight_lateral_specific_force,
            weight_angular_velocity: m.weight_angular_velocity,
            weight_tilt: m.weight_tilt,
            weight_tilt_rate: m.weight_tilt_rate,
            weight_acceleration: m.weight_tilt_acceleration,
            max_tilt_rad: (config.mca.max_tilt_deg - m.tilt_margin_deg).to_radians(),
            max_tilt_rate_rad_s: config.mca.tilt_roll_rate_limit_deg_s.to_radians(),
            max_tilt_acceleration_rad_s2: m.max_tilt_acceleration_deg_s2.to_radians(),
        };
        let mut mpc = TiltMpc::new(TiltAxis::Roll, settings).expect("mpc settings");
        // Mid-manoeuvre: tilted, rotating, the vestibular states away from rest.
        let x0: [f64; STATES] = [0.05, 0.02, 0.4, 0.01, 0.002, -0.001];
        let references: Vec<Vec<[f64; 2]>> = (0..8)
            .map(|k| vec![[1.0 + 0.5 * f64::from(k), 0.01]; horizon + 1])
            .collect();
        mpc.plan(&x0, &references[0]).expect("first plan");
        let mut i = 0;
        group.bench_function(format!("mpc_plan_{horizon}"), |b| {
            b.iter(|| {
                i = (i + 1) % references.len();
                black_box(mpc.plan(black_box(&x0), &references[i]).expect("plan"))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, mca_steps, mpc_plans);
criterion_main!(benches);
