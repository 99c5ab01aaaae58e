#![allow(clippy::expect_used)] // a bench that cannot set up has nothing to measure
//! One step of each core, and one whole tick of the chain, as the processes run them.
//! Run: `cargo bench -p efds-benches --bench core_steps`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use efds_config::Config;
use efds_ik::Ik;
use efds_input::InputCore;
use efds_mca::Mca;
use efds_vehicle::VehicleModel;
use efds_watchdog::Watchdog;
use shared_types::{DriverInput, OperatorCommandKind, SampleHeader, VehicleMotion};

const PERIOD_NS: u64 = 1_000_000;

/// A vehicle in a steady 60 km/h left curve, so that every core works on real numbers.
fn cornering_motion(config: &Config) -> (VehicleModel, DriverInput, VehicleMotion) {
    let mut vehicle =
        VehicleModel::new(&config.vehicle, config.tick_period_s()).expect("vehicle params");
    let input = DriverInput {
        steering_wheel_angle_rad: 0.5,
        throttle_ratio: 0.3,
        gear: 1,
        ..DriverInput::default()
    };
    let mut motion = VehicleMotion::default();
    for _ in 0..5000 {
        motion = vehicle.step(&input);
    }
    (vehicle, input, motion)
}

fn core_steps(c: &mut Criterion) {
    let config = Config::default();
    let (mut vehicle, input, motion) = cornering_motion(&config);
    c.bench_function("vehicle_step", |b| {
        b.iter(|| black_box(vehicle.step(black_box(&input))))
    });

    let mut mca = Mca::new(&config.mca, config.tick_period_s()).expect("mca params");
    c.bench_function("mca_step", |b| {
        b.iter(|| black_box(mca.step(black_box(&motion))))
    });

    let pose = mca.step(&motion);
    let mut ik = Ik::with_tick(&config.platform, config.tick_period_s()).expect("platform params");
    c.bench_function("ik_step", |b| {
        b.iter(|| black_box(ik.step(black_box(&pose))))
    });

    let command = ik.step(&pose);
    let mut watchdog =
        Watchdog::new(&config.watchdog, &config.platform, config.tick_period_s()).expect("rig");
    let mut tick = 1u64;
    c.bench_function("watchdog_step", |b| {
        b.iter(|| {
            tick += 1;
            let mut fresh = command;
            fresh.header.tick = tick;
            fresh.header.t_origin_ns = tick * PERIOD_NS;
            black_box(watchdog.step(tick * PERIOD_NS, None, Some(&fresh), None))
        })
    });

    let mut driver =
        InputCore::new(&config.input, config.vehicle.steering_ratio, None).expect("input params");
    let mut t_s = 0.0;
    c.bench_function("input_step", |b| {
        b.iter(|| {
            t_s += 0.02;
            black_box(driver.step(t_s, Some(black_box(&motion))))
        })
    });

    // One tick of the whole chain in one thread (the replay tool's inner loop).
    let mut watchdog =
        Watchdog::new(&config.watchdog, &config.platform, config.tick_period_s()).expect("rig");
    watchdog.step(0, Some(OperatorCommandKind::Start), None, None);
    let mut tick = 0u64;
    c.bench_function("chain_tick", |b| {
        b.iter(|| {
            tick += 1;
            let mut m = vehicle.step(&input);
            m.header = SampleHeader::for_sample::<VehicleMotion>(tick, tick * PERIOD_NS);
            let mut p = mca.step(&m);
            p.header = m.header;
            let mut a = ik.step(&p);
            a.header = m.header;
            black_box(watchdog.step(tick * PERIOD_NS, None, Some(&a), None))
        })
    });
}

criterion_group!(benches, core_steps);
criterion_main!(benches);
