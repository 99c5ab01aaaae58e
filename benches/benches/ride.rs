#![allow(clippy::expect_used)] // a bench's setup may panic
//! The road and ride-comfort cores (services/ride): one `height_m` of the default ISO 8608
//! profile (class C, 2²⁰ samples per track, as `[road]` builds it), of the whole default
//! road (profile + obstacle), one 1 ms step of the quarter car, of the seven-DOF body
//! (12 road look-ups inside), of the seated human (4 RK4 substeps), and the whole
//! road-report chain per step. The distances walk along the road so the look-ups are
//! not served from one cache line.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use efds_config::RoadParams;
use efds_ride::comfort7::{ComfortModel, ComfortParams};
use efds_ride::human::{HumanParams, SeatMotion, SeatedHuman};
use efds_ride::quarter_car::{QuarterCar, QuarterCarParams};
use efds_ride::road::{IsoProfileSpec, IsoRoad, RoadClass};
use efds_ride::road_of_params;
use efds_ride::surface::{RoadSurface, RoadTrack};

const SPEED_M_S: f64 = 20.0;
const DT_S: f64 = 0.001;

fn ride(c: &mut Criterion) {
    let iso = IsoRoad::new(RoadClass::C, 1, 0.0, 20.0, IsoProfileSpec::default()).expect("road");
    let mut params = RoadParams::default();
    params.obstacle.enabled = true;
    let road = road_of_params(&params).expect("config road");

    let mut distance_m = 0.0;
    c.bench_function("road_height_m_iso", |b| {
        b.iter(|| {
            distance_m += 0.731;
            black_box(iso.height_m(RoadTrack::Left, black_box(distance_m)))
        })
    });
    let surface: &dyn RoadSurface = &road;
    let mut distance_m = 0.0;
    c.bench_function("road_height_m_config_road_dyn", |b| {
        b.iter(|| {
            distance_m += 0.731;
            black_box(surface.height_m(RoadTrack::Right, black_box(distance_m)))
        })
    });

    let mut quarter_car = QuarterCar::new(QuarterCarParams::default());
    let mut distance_m = 0.0;
    c.bench_function("quarter_car_step_1ms", |b| {
        b.iter(|| {
            let start = iso.height_m(RoadTrack::Left, distance_m);
            distance_m += SPEED_M_S * DT_S;
            let end = iso.height_m(RoadTrack::Left, distance_m);
            quarter_car.step(start, end, DT_S);
            black_box(quarter_car.body_acceleration_m_s2())
        })
    });

    let mut body = ComfortModel::new(ComfortParams::default());
    let mut distance_m = 0.0;
    c.bench_function("comfort7_step_1ms", |b| {
        b.iter(|| {
            body.step(&iso, distance_m, SPEED_M_S, DT_S);
            distance_m += SPEED_M_S * DT_S;
            black_box(body.seat())
        })
    });

    let mut human = SeatedHuman::new(HumanParams::default());
    let mut k = 0u32;
    c.bench_function("human_step_1ms", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let phase = f64::from(k % 1000) * 2.0 * std::f64::consts::PI * 1e-3;
            let seat = SeatMotion {
                displacement_m: 0.01 * phase.sin(),
                velocity_m_s: 0.01 * phase.cos(),
            };
            human.step(seat, seat, DT_S);
            black_box(human.head_acceleration_m_s2())
        })
    });

    let mut body = ComfortModel::new(ComfortParams::default());
    let mut human = SeatedHuman::new(HumanParams::default());
    let mut seat_before = SeatMotion::default();
    let mut distance_m = 0.0;
    c.bench_function("ride_chain_step_1ms", |b| {
        b.iter(|| {
            body.step(surface, distance_m, SPEED_M_S, DT_S);
            distance_m += SPEED_M_S * DT_S;
            let seat = body.seat();
            let seat_now = SeatMotion {
                displacement_m: seat.displacement_m,
                velocity_m_s: seat.velocity_m_s,
            };
            human.step(seat_before, seat_now, DT_S);
            seat_before = seat_now;
            black_box(human.head_acceleration_m_s2())
        })
    });

    c.bench_function("iso_road_build_class_c_2pow20", |b| {
        b.iter(|| {
            black_box(
                IsoRoad::new(RoadClass::C, 1, 0.0, 20.0, IsoProfileSpec::default()).expect("road"),
            )
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = ride
}
criterion_main!(benches);
