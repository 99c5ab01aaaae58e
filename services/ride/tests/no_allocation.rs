//! The hot-loop calls allocate nothing: a counting global allocator watches
//! `RoadSurface::height_m` and one step of each model (the inverse four-post model too)
//! after everything is built.

use std::alloc::{GlobalAlloc, Layout, System};

use efds_ride::comfort7::{ComfortModel, ComfortParams};
use efds_ride::human::{HumanParams, SeatMotion, SeatedHuman};
use efds_ride::hydraulic::{PostActuator, PostActuatorParams};
use efds_ride::inverse4post::{BodyMotion, InverseComfort};
use efds_ride::quarter_car::{QuarterCar, QuarterCarParams};
use efds_ride::road::{IsoProfileSpec, IsoRoad, Road, RoadClass, RoadProfile, SinusoidalObstacle};
use efds_ride::surface::{RoadSurface, RoadTrack};

struct CountingAllocator;

// Per thread: libtest's own threads may allocate meanwhile (its progress and time-out
// messages), which is not the code under test.
thread_local! {
    static ALLOCATIONS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

fn count_one() {
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: forwards every call to the system allocator unchanged; it only counts.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_one();
        // SAFETY: the caller's contract is passed on as is.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_one();
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn height_and_model_steps_allocate_nothing() {
    let iso = IsoRoad::new(
        RoadClass::C,
        3,
        0.3,
        20.0,
        IsoProfileSpec {
            spacing_m: 0.05,
            samples_log2: 16,
        },
    )
    .expect("road");
    let road = Road {
        profile: RoadProfile::Iso(iso),
        obstacle: Some(SinusoidalObstacle::new(0.05, 1.0, 40.0).expect("obstacle")),
    };
    let surface: &dyn RoadSurface = &road;
    let mut quarter_car = QuarterCar::new(QuarterCarParams::default());
    let mut body = ComfortModel::new(ComfortParams::default());
    let mut human = SeatedHuman::new(HumanParams::default());
    let mut inverse = InverseComfort::new(ComfortParams::default()).expect("inverse model");
    let mut post = PostActuator::carrying(PostActuatorParams::default(), 340.0);

    let before = ALLOCATIONS.with(std::cell::Cell::get);
    let (speed_m_s, dt_s) = (20.0, 0.001);
    let mut checksum = 0.0;
    let mut seat_before = SeatMotion::default();
    for k in 0..20_000 {
        let s = speed_m_s * k as f64 * dt_s;
        checksum +=
            surface.height_m(RoadTrack::Left, s) + surface.height_m(RoadTrack::Right, s - 2.34);
        quarter_car.step(
            surface.height_m(RoadTrack::Left, s),
            surface.height_m(RoadTrack::Left, s + speed_m_s * dt_s),
            dt_s,
        );
        body.step(surface, s, speed_m_s, dt_s);
        let seat = body.seat();
        let seat_now = SeatMotion {
            displacement_m: seat.displacement_m,
            velocity_m_s: seat.velocity_m_s,
        };
        human.step(seat_before, seat_now, dt_s);
        seat_before = seat_now;
        let posts = inverse
            .step(&BodyMotion::of(&body), dt_s)
            .expect("inverse step");
        checksum += posts[0];
        post.step(posts[0], dt_s);
        checksum += post.position_m();
    }
    let after = ALLOCATIONS.with(std::cell::Cell::get);
    assert!(checksum.is_finite() && human.head_acceleration_m_s2().is_finite());
    assert!(quarter_car.body_acceleration_m_s2().is_finite());
    assert_eq!(after - before, 0, "allocations in the hot loop");
}
