#![allow(clippy::expect_used)] // a test asserts by panicking
//! The lane departure warning over whole scripted drives (input → vehicle → LDW): the
//! double lane change crosses the line between its two lanes on the way out and on the way
//! back, each a warning; braking on a straight road and the steady-state circle on its own
//! track stay in their lanes and warn nothing. The trace's `ldw_active` column is on exactly
//! while a warning lasts.

mod common;

use efds_config::Config;
use efds_replay::ReplaySummary;

fn replay(scenario: &str, duration_s: f64) -> (ReplaySummary, String) {
    let config = common::scripted_config(scenario, |_| {});
    let (run, trace) = common::run_pipeline(&config, duration_s);
    (run.summary, trace)
}

/// The ticks with `ldw_active` = 1 in a trace.
fn active_ticks(trace: &str) -> u64 {
    let mut lines = trace.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let column = header
        .iter()
        .position(|name| *name == "ldw_active")
        .expect("an ldw_active column");
    lines
        .map(|line| line.split(',').nth(column).expect("a full row"))
        .filter(|value| *value == "1")
        .count() as u64
}

#[test]
fn the_double_lane_change_warns_on_leaving_each_lane() {
    let config = Config::default();
    let (summary, trace) = replay("double-lane-change", 40.0);
    // 40 s at the lane-change speed covers at least one whole course after the run-up.
    assert!(summary.lane_departure_warnings >= 2, "{summary:?}");
    // Each warning vibrates for its duration (a new departure during one extends it).
    let per_warning =
        (config.input.lane_departure.vibration_duration_s / config.tick_period_s()).round() as u64;
    assert_eq!(active_ticks(&trace), summary.lane_departure_ticks);
    assert!(
        summary.lane_departure_ticks <= summary.lane_departure_warnings * per_warning,
        "{summary:?}"
    );
    assert!(summary.lane_departure_ticks >= per_warning, "{summary:?}");
}

#[test]
fn straight_braking_and_the_steady_state_circle_warn_nothing() {
    for (scenario, duration_s) in [("braking", 30.0), ("steady-state-circle", 40.0)] {
        let (summary, trace) = replay(scenario, duration_s);
        assert_eq!(
            summary.lane_departure_warnings, 0,
            "{scenario}: {summary:?}"
        );
        assert_eq!(active_ticks(&trace), 0, "{scenario}");
    }
}
