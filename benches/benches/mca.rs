#![allow(clippy::expect_used)] // a bench's setup may panic
//! One MCA step, MCA 1 and MCA 2 with the default parameters (vestibular evaluation off:
//! the MCA core never evaluates it), on a varying cornering-and-braking input so that no
//! filter sits in a trivial state; and, for comparison, one step of the Meiry vestibular
//! model (canals and otoliths, 3 axes each) as the replay evaluates it twice per tick.
//! Target: ≤ 1 µs per MCA step.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use efds_config::mca::McaAlgorithm;
use efds_config::Config;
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

criterion_group!(benches, mca_steps);
criterion_main!(benches);
