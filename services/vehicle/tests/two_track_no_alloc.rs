//! The vehicle step allocates nothing (docs/architecture.md rule 7): a counting global allocator
//! counts every allocation while the default (two-track) model drives on a rough road.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

use efds_config::{VehicleModelKind, VehicleParams};
use efds_ride::surface::{RoadSurface, RoadTrack};
use efds_vehicle::VehicleModel;
use shared_types::DriverInput;

struct Counting;

// Only the measuring thread counts: libtest's own threads may allocate meanwhile (its
// progress and time-out messages), which is not the code under test.
thread_local! {
    static COUNTING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn counting() -> bool {
    COUNTING.try_with(std::cell::Cell::get).unwrap_or(false)
}
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if counting() {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if counting() {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

struct SineRoad;

impl RoadSurface for SineRoad {
    fn height_m(&self, track: RoadTrack, distance_m: f64) -> f64 {
        let phase = if track == RoadTrack::Left { 0.0 } else { 1.0 };
        0.01 * (distance_m * 0.5 + phase).sin() + 0.003 * (distance_m * 4.0).sin()
    }
}

#[test]
fn a_vehicle_step_allocates_nothing() {
    // One test in this binary: no other thread allocates while counting.
    for model in [VehicleModelKind::TwoTrack, VehicleModelKind::SingleTrack] {
        let params = VehicleParams {
            model,
            initial_speed_m_s: 20.0,
            ..VehicleParams::default()
        };
        let mut vehicle = VehicleModel::new(&params, 0.001).expect("valid parameters");
        vehicle.set_road(Box::new(SineRoad));
        let input = DriverInput {
            steering_wheel_angle_rad: 0.5,
            throttle_ratio: 0.3,
            gear: 1,
            ..DriverInput::default()
        };
        ALLOCATIONS.store(0, Ordering::SeqCst);
        COUNTING.with(|c| c.set(true));
        let mut speed_m_s = 0.0;
        for _ in 0..2000 {
            speed_m_s += vehicle.step(&input).speed_m_s;
        }
        COUNTING.with(|c| c.set(false));
        assert!(speed_m_s > 0.0);
        assert_eq!(ALLOCATIONS.load(Ordering::SeqCst), 0, "{model:?}");
    }
}
