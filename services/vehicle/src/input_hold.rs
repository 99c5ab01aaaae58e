//! The zero-order hold of the 20 ms driver input, and what happens when it goes stale.
//!
//! The vehicle steps every 1 ms on the newest driver input. An input older than
//! `watchdog.driver_input_stale_ms` (its publish time to the tick; an unplugged wheel, a
//! stopped input process) keeps its steering, brake, clutch and gear but has its throttle
//! released, so the car coasts instead of running away. Before the first input (publish
//! time 0) nothing is held that could run away: not stale. The vehicle process, `replay`
//! and the benches all run the model through this hold.

use shared_types::DriverInput;

/// The held driver input and its staleness.
#[derive(Debug, Clone, Default)]
pub struct InputHold {
    held: DriverInput,
    stale_after_ns: u64,
    stale: bool,
    stale_ticks: u64,
}

/// The input of one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickInput {
    /// What the model steps on (throttle released when stale).
    pub input: DriverInput,
    /// True when the held input is older than the limit.
    pub stale: bool,
    /// True when `stale` differs from the previous tick's (for a log line).
    pub changed: bool,
}

impl InputHold {
    /// A hold that calls an input stale after `stale_after_ns`.
    pub fn new(stale_after_ns: u64) -> Self {
        Self {
            stale_after_ns,
            ..Self::default()
        }
    }

    /// A newer driver input arrived.
    pub fn hold(&mut self, input: DriverInput) {
        self.held = input;
    }

    /// The input for the tick at `now_ns` (monotonic, the same clock as the input's
    /// publish time).
    pub fn at(&mut self, now_ns: u64) -> TickInput {
        let published_ns = self.held.header.t_publish_ns;
        let stale = published_ns != 0 && now_ns.saturating_sub(published_ns) > self.stale_after_ns;
        let mut input = self.held;
        if stale {
            input.throttle_ratio = 0.0;
            self.stale_ticks += 1;
        }
        let changed = stale != self.stale;
        self.stale = stale;
        TickInput {
            input,
            stale,
            changed,
        }
    }

    /// The input as it arrived (throttle untouched).
    pub fn held(&self) -> &DriverInput {
        &self.held
    }

    /// Ticks that ran on a stale input so far.
    pub fn stale_ticks(&self) -> u64 {
        self.stale_ticks
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn input(published_ns: u64) -> DriverInput {
        let mut input = DriverInput {
            throttle_ratio: 0.6,
            brake_ratio: 0.1,
            steering_wheel_angle_rad: 0.2,
            ..DriverInput::default()
        };
        input.header.t_publish_ns = published_ns;
        input
    }

    /// Table: a 20 ms input stream that stops. Fresh up to the limit (50 ms), then the
    /// throttle is released while steering and brake are kept; one change each way.
    #[test]
    fn a_stale_input_releases_the_throttle_and_keeps_the_rest() {
        let mut hold = InputHold::new(50 * MS);
        // Nothing held yet: not stale, nothing to release.
        let first = hold.at(5 * MS);
        assert!(!first.stale && !first.changed);
        hold.hold(input(20 * MS));
        let table = [
            (21, false, false, 0.6),
            (70, false, false, 0.6),
            (71, true, true, 0.0),
            (90, true, false, 0.0),
        ];
        for (t_ms, stale, changed, throttle) in table {
            let tick = hold.at(t_ms * MS);
            assert_eq!((tick.stale, tick.changed), (stale, changed), "{t_ms} ms");
            assert_eq!(tick.input.throttle_ratio, throttle, "{t_ms} ms");
            assert_eq!(tick.input.steering_wheel_angle_rad, 0.2);
            assert_eq!(tick.input.brake_ratio, 0.1);
        }
        assert_eq!(hold.stale_ticks(), 2);
        assert_eq!(
            hold.held().throttle_ratio,
            0.6,
            "the held input is untouched"
        );
        // A fresh input again: fresh, one change back.
        hold.hold(input(95 * MS));
        let back = hold.at(96 * MS);
        assert!(!back.stale && back.changed);
        assert_eq!(back.input.throttle_ratio, 0.6);
    }

    /// The boundary: exactly the limit is fresh and passes unchanged; 1 ns more releases
    /// the throttle and keeps steering, brake, clutch and gear.
    #[test]
    fn the_limit_itself_is_fresh() {
        let mut held = DriverInput {
            steering_wheel_angle_rad: 0.3,
            throttle_ratio: 0.8,
            brake_ratio: 0.1,
            clutch_ratio: 0.2,
            gear: 3,
            ..DriverInput::default()
        };
        held.header.t_publish_ns = 1_000_000_000;
        let mut hold = InputHold::new(200_000_000);
        hold.hold(held);
        let fresh = hold.at(1_200_000_000);
        assert!(!fresh.stale);
        assert_eq!(fresh.input, held);
        let stale = hold.at(1_200_000_001);
        assert!(stale.stale);
        assert_eq!(stale.input.throttle_ratio, 0.0);
        let kept = (
            stale.input.steering_wheel_angle_rad,
            stale.input.brake_ratio,
            stale.input.clutch_ratio,
            stale.input.gear,
        );
        assert_eq!(kept, (0.3, 0.1, 0.2, 3));
    }
}
