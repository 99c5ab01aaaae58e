#![allow(clippy::expect_used)] // a bench that cannot set up has nothing to measure
//! One 1 ms tick of the 14-DOF two-track vehicle model on a rough road (target ≤ 10 µs),
//! and, for comparison, the single-track model and the two-track on a flat road.
//! Run: `cargo bench -p efds-benches --bench vehicle_two_track -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use efds_config::{Config, VehicleModelKind, VehicleParams};
use efds_ride::surface::{RoadSurface, RoadTrack};
use efds_vehicle::VehicleModel;
use shared_types::DriverInput;

/// A rough road: four sinusoids per track, 0.5–20 m wavelengths, up to 1.5 cm. Each
/// height costs four `sin`, more than a table look-up of a synthesised profile would.
struct SineRoad;

impl RoadSurface for SineRoad {
    fn height_m(&self, track: RoadTrack, distance_m: f64) -> f64 {
        let phase = match track {
            RoadTrack::Left => 0.0,
            RoadTrack::Right => 0.9,
        };
        let tau = std::f64::consts::TAU;
        0.015 * (tau * distance_m / 20.0 + phase).sin()
            + 0.006 * (tau * distance_m / 4.7 + 2.0 * phase).sin()
            + 0.003 * (tau * distance_m / 1.3 + 3.0 * phase).sin()
            + 0.001 * (tau * distance_m / 0.5 + 0.5 * phase).sin()
    }
}

/// A vehicle in a steady 60 km/h left curve with the default parameters of `model`.
fn cornering(model: VehicleModelKind, rough: bool) -> (VehicleModel, DriverInput) {
    let config = Config::default();
    let params = VehicleParams {
        model,
        initial_speed_m_s: 60.0 / 3.6,
        ..config.vehicle.clone()
    };
    let mut vehicle = VehicleModel::new(&params, config.tick_period_s()).expect("vehicle params");
    if rough {
        vehicle.set_road(Box::new(SineRoad));
    }
    let input = DriverInput {
        steering_wheel_angle_rad: 0.5,
        throttle_ratio: 0.25,
        gear: 1,
        ..DriverInput::default()
    };
    for _ in 0..3000 {
        vehicle.step(&input);
    }
    (vehicle, input)
}

fn vehicle_steps(c: &mut Criterion) {
    for (name, model, rough) in [
        (
            "two_track_step_rough_road",
            VehicleModelKind::TwoTrack,
            true,
        ),
        (
            "two_track_step_flat_road",
            VehicleModelKind::TwoTrack,
            false,
        ),
        ("single_track_step", VehicleModelKind::SingleTrack, false),
    ] {
        let (mut vehicle, input) = cornering(model, rough);
        c.bench_function(name, |b| {
            b.iter(|| black_box(vehicle.step(black_box(&input))))
        });
    }
}

criterion_group!(benches, vehicle_steps);
criterion_main!(benches);
