//! `[vehicle] source = "external"`: the relay of a vehicle motion another process computes.
//!
//! An external process (a vehicle model in Python, python/examples/vehicle_model.py, or
//! anything else that speaks iceoryx2) publishes [`VehicleMotion`] on
//! [`shared_types::VEHICLE_MOTION_EXTERNAL`]. The vehicle stage keeps the pipeline's 1 ms
//! clock: every tick it offers the samples that arrived to [`ExternalRelay::offer`] and
//! asks [`ExternalRelay::tick`] what to publish on `vehicle_motion`:
//!
//! - the newest accepted sample, unchanged but for its header, which the vehicle stamps
//!   as its own (the tick, the tick's deadline as origin, the timer's wake-up; sequence
//!   and publish time by the publisher): a zero-order hold at the external rate, so a
//!   1 kHz source that runs beside the clock, or a slower one, still gives one sample per
//!   tick;
//! - nothing, when the newest accepted sample is older than the stale limit (or none came
//!   yet). The chain downstream then goes silent exactly as if the vehicle process had
//!   died: the watchdog's `park_after_stale_ms` later it faults (`stale`) and parks.
//!
//! A sample's age is counted from its `header.t_publish_ns` when the external process
//! stamped it (`CLOCK_MONOTONIC` of this machine, as every EFDS process; Python's
//! `time.monotonic_ns()`), else from the tick that took it off the subscriber. Refused, and
//! counted, never relayed: a sample with a non-finite number in it, one stamped in the
//! future (more than one tick ahead of the clock that took it), one older than the sample
//! already held. Nothing here panics or allocates.

use shared_types::{SampleHeader, VehicleMotion};

/// Why an offered sample was not taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// A number in it is NaN or infinite.
    NotFinite,
    /// Its publish time lies more than the tolerance after the time it was received.
    FutureStamp,
    /// It is older than the sample already held (another publisher, a history sample).
    Older,
}

/// What the relay does in one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelayTick {
    /// The motion to publish, its header stamped for this tick; `None`: publish nothing.
    pub motion: Option<VehicleMotion>,
    /// True when the relay has a sample but it is older than the stale limit (false
    /// before the first sample: waiting, not stale).
    pub stale: bool,
    /// True when `motion.is_some()` differs from the previous tick's (for a log line).
    pub changed: bool,
    /// Age of the held sample at this tick, ns (0 when none is held).
    pub age_ns: u64,
}

/// The counters of a relay, for the log and the tests.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RelayCounters {
    /// Samples offered.
    pub offered: u64,
    /// Samples taken (newest held).
    pub accepted: u64,
    /// Samples refused for a non-finite number.
    pub not_finite: u64,
    /// Samples refused for a publish time in the future.
    pub future_stamp: u64,
    /// Samples refused as older than the one held.
    pub older: u64,
    /// Ticks that published a motion.
    pub relayed_ticks: u64,
    /// Ticks that published nothing because the held sample was stale.
    pub stale_ticks: u64,
    /// Ticks that published nothing because no sample had come yet.
    pub waiting_ticks: u64,
}

#[derive(Debug, Clone, Copy)]
struct Held {
    motion: VehicleMotion,
    /// The time its age counts from, monotonic ns.
    stamp_ns: u64,
}

/// The relay core; see the module documentation.
#[derive(Debug, Clone)]
pub struct ExternalRelay {
    stale_after_ns: u64,
    future_tolerance_ns: u64,
    held: Option<Held>,
    relaying: bool,
    counters: RelayCounters,
}

impl ExternalRelay {
    /// A relay that stops relaying a sample older than `stale_after_ns` and refuses a
    /// publish time more than `future_tolerance_ns` after the receive time (one tick).
    pub fn new(stale_after_ns: u64, future_tolerance_ns: u64) -> Self {
        Self {
            stale_after_ns,
            future_tolerance_ns,
            held: None,
            relaying: false,
            counters: RelayCounters::default(),
        }
    }

    /// The stale limit, ns.
    pub fn stale_after_ns(&self) -> u64 {
        self.stale_after_ns
    }

    /// A sample arrived; it was taken off the subscriber at `received_ns`. Returns why it
    /// was refused, if it was.
    pub fn offer(&mut self, sample: &VehicleMotion, received_ns: u64) -> Result<(), Refusal> {
        self.counters.offered += 1;
        let refusal = self.judge(sample, received_ns);
        match refusal {
            Err(Refusal::NotFinite) => self.counters.not_finite += 1,
            Err(Refusal::FutureStamp) => self.counters.future_stamp += 1,
            Err(Refusal::Older) => self.counters.older += 1,
            Ok(stamp_ns) => {
                self.counters.accepted += 1;
                self.held = Some(Held {
                    motion: *sample,
                    stamp_ns,
                });
            }
        }
        refusal.map(|_| ())
    }

    fn judge(&self, sample: &VehicleMotion, received_ns: u64) -> Result<u64, Refusal> {
        if !motion_is_finite(sample) {
            return Err(Refusal::NotFinite);
        }
        let published_ns = sample.header.t_publish_ns;
        if published_ns > received_ns.saturating_add(self.future_tolerance_ns) {
            return Err(Refusal::FutureStamp);
        }
        let stamp_ns = if published_ns == 0 {
            received_ns
        } else {
            published_ns
        };
        if self.held.is_some_and(|held| stamp_ns < held.stamp_ns) {
            return Err(Refusal::Older);
        }
        Ok(stamp_ns)
    }

    /// The tick `tick` of the clock, whose deadline is `deadline_ns` and whose timer woke
    /// at `woke_ns` (the time the age is judged at).
    pub fn tick(&mut self, tick: u64, deadline_ns: u64, woke_ns: u64) -> RelayTick {
        let (motion, stale, age_ns) = match self.held {
            None => {
                self.counters.waiting_ticks += 1;
                (None, false, 0)
            }
            Some(held) => {
                let age_ns = woke_ns.saturating_sub(held.stamp_ns);
                if age_ns > self.stale_after_ns {
                    self.counters.stale_ticks += 1;
                    (None, true, age_ns)
                } else {
                    self.counters.relayed_ticks += 1;
                    let mut motion = held.motion;
                    motion.header = SampleHeader::for_sample::<VehicleMotion>(tick, deadline_ns);
                    // As in the model: the vehicle's input is its timer.
                    motion.header.t_input_receive_ns = woke_ns;
                    (Some(motion), false, age_ns)
                }
            }
        };
        let relaying = motion.is_some();
        let changed = relaying != self.relaying;
        self.relaying = relaying;
        RelayTick {
            motion,
            stale,
            changed,
            age_ns,
        }
    }

    /// The counters so far.
    pub fn counters(&self) -> RelayCounters {
        self.counters
    }
}

/// True when every number of `motion` is finite (the header's integers always are).
pub fn motion_is_finite(motion: &VehicleMotion) -> bool {
    let scalars = [
        motion.t_s,
        motion.roll_rad,
        motion.pitch_rad,
        motion.yaw_rad,
        motion.speed_m_s,
        motion.sideslip_rad,
        motion.road_vertical_acceleration_m_s2,
        motion.front_steer_angle_rad,
        motion.steering_wheel_torque_nm,
    ];
    scalars
        .iter()
        .chain(&motion.specific_force_head_m_s2)
        .chain(&motion.angular_velocity_rad_s)
        .chain(&motion.angular_acceleration_rad_s2)
        .chain(&motion.position_world_m)
        .all(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn relay() -> ExternalRelay {
        ExternalRelay::new(20 * MS, MS)
    }

    fn motion(published_ns: u64, speed_m_s: f64) -> VehicleMotion {
        let mut motion = VehicleMotion {
            speed_m_s,
            specific_force_head_m_s2: [-3.0, 0.5, 9.81],
            angular_velocity_rad_s: [0.0, 0.01, 0.2],
            standstill: 0,
            ..VehicleMotion::default()
        };
        motion.header.tick = 777;
        motion.header.t_origin_ns = 1;
        motion.header.sequence = 99;
        motion.header.t_publish_ns = published_ns;
        motion
    }

    /// Every tick republishes the newest sample with the vehicle's own header; the body is
    /// passed unchanged.
    #[test]
    fn the_newest_sample_is_relayed_with_the_vehicles_header() {
        let mut relay = relay();
        let first = relay.tick(1, MS, MS + 30_000);
        assert_eq!(first.motion, None);
        assert!(!first.stale && !first.changed, "waiting is not stale");
        relay.offer(&motion(1_500_000, 1.0), 2 * MS).unwrap();
        relay.offer(&motion(1_900_000, 2.0), 2 * MS).unwrap();
        let out = relay.tick(2, 2 * MS, 2 * MS + 40_000);
        assert!(out.changed && !out.stale);
        let relayed = out.motion.unwrap();
        assert_eq!(relayed.speed_m_s, 2.0, "the newest");
        assert_eq!(relayed.specific_force_head_m_s2, [-3.0, 0.5, 9.81]);
        assert_eq!(relayed.angular_velocity_rad_s, [0.0, 0.01, 0.2]);
        let header = relayed.header;
        assert_eq!((header.tick, header.t_origin_ns), (2, 2 * MS));
        assert_eq!(header.t_input_receive_ns, 2 * MS + 40_000);
        assert_eq!(header.t_input_publish_ns, 0);
        assert_eq!(
            (header.sequence, header.t_publish_ns),
            (0, 0),
            "the publisher stamps these"
        );
        assert_eq!(header.layout_version, 3);
        assert_eq!(out.age_ns, 2 * MS + 40_000 - 1_900_000);
        // Held over ticks without a new sample.
        let held = relay.tick(3, 3 * MS, 3 * MS).motion.unwrap();
        assert_eq!((held.speed_m_s, held.header.tick), (2.0, 3));
        let counters = relay.counters();
        assert_eq!(
            (counters.offered, counters.accepted, counters.relayed_ticks),
            (2, 2, 2)
        );
        assert_eq!(counters.waiting_ticks, 1);
    }

    /// Table: a source that stops. Relayed up to the stale limit (20 ms from its publish
    /// time, the limit itself included), then nothing, one change each way; a fresh
    /// sample brings it back.
    #[test]
    fn a_silent_source_stops_the_relay_at_the_stale_limit() {
        let mut relay = relay();
        relay.offer(&motion(10 * MS, 5.0), 10 * MS + 100).unwrap();
        let table = [
            (11 * MS, true, false, true),
            (30 * MS, true, false, false),
            (30 * MS + 1, false, true, true),
            (45 * MS, false, true, false),
        ];
        for (i, (woke_ns, relayed, stale, changed)) in table.into_iter().enumerate() {
            let out = relay.tick(i as u64 + 1, woke_ns, woke_ns);
            assert_eq!(out.motion.is_some(), relayed, "{woke_ns}");
            assert_eq!((out.stale, out.changed), (stale, changed), "{woke_ns}");
        }
        assert_eq!(relay.counters().stale_ticks, 2);
        relay.offer(&motion(46 * MS, 6.0), 46 * MS).unwrap();
        let back = relay.tick(9, 46 * MS, 46 * MS + 10);
        assert!(back.changed && !back.stale);
        assert_eq!(back.motion.map(|m| m.speed_m_s), Some(6.0));
    }

    /// A sample the external process did not stamp ages from the tick that received it.
    #[test]
    fn an_unstamped_sample_ages_from_its_arrival() {
        let mut relay = relay();
        relay.offer(&motion(0, 1.0), 100 * MS).unwrap();
        assert!(relay.tick(1, 120 * MS, 120 * MS).motion.is_some());
        assert!(relay.tick(2, 121 * MS, 121 * MS).motion.is_none());
    }

    /// Every f64 field, NaN and ±∞ each: refused and counted, the held sample kept (and
    /// ageing as if the bad one had not come), never a panic.
    #[test]
    fn non_finite_numbers_are_never_relayed() {
        type Poke = fn(&mut VehicleMotion, f64);
        let pokes: [(&str, Poke); 20] = [
            ("t_s", |m, v| m.t_s = v),
            ("f_x", |m, v| m.specific_force_head_m_s2[0] = v),
            ("f_y", |m, v| m.specific_force_head_m_s2[1] = v),
            ("f_z", |m, v| m.specific_force_head_m_s2[2] = v),
            ("p", |m, v| m.angular_velocity_rad_s[0] = v),
            ("q", |m, v| m.angular_velocity_rad_s[1] = v),
            ("r", |m, v| m.angular_velocity_rad_s[2] = v),
            ("p_dot", |m, v| m.angular_acceleration_rad_s2[0] = v),
            ("q_dot", |m, v| m.angular_acceleration_rad_s2[1] = v),
            ("r_dot", |m, v| m.angular_acceleration_rad_s2[2] = v),
            ("roll", |m, v| m.roll_rad = v),
            ("pitch", |m, v| m.pitch_rad = v),
            ("yaw", |m, v| m.yaw_rad = v),
            ("speed", |m, v| m.speed_m_s = v),
            ("x", |m, v| m.position_world_m[0] = v),
            ("y", |m, v| m.position_world_m[1] = v),
            ("sideslip", |m, v| m.sideslip_rad = v),
            ("road", |m, v| m.road_vertical_acceleration_m_s2 = v),
            ("steer", |m, v| m.front_steer_angle_rad = v),
            ("torque", |m, v| m.steering_wheel_torque_nm = v),
        ];
        let mut relay = relay();
        relay.offer(&motion(MS, 1.0), MS).unwrap();
        let mut refused = 0;
        for (name, poke) in pokes {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut sample = motion(2 * MS, 9.0);
                poke(&mut sample, bad);
                assert!(!motion_is_finite(&sample), "{name} = {bad}");
                assert_eq!(
                    relay.offer(&sample, 2 * MS),
                    Err(Refusal::NotFinite),
                    "{name}"
                );
                refused += 1;
                let out = relay.tick(2, 2 * MS, 2 * MS).motion.unwrap();
                assert_eq!(out.speed_m_s, 1.0, "{name}: the good sample is kept");
            }
        }
        assert_eq!(relay.counters().not_finite, refused);
        assert_eq!(refused, 20 * 3);
        // Only good samples ever came out, and the bad ones did not refresh the hold.
        assert!(relay.tick(3, 21 * MS + 1, 21 * MS + 1).motion.is_none());
    }

    /// A publish time more than the tolerance ahead of the receiving clock is refused; a
    /// sample older than the held one (a second publisher, a history sample) too.
    #[test]
    fn future_and_older_stamps_are_refused() {
        let mut relay = relay();
        assert_eq!(
            relay.offer(&motion(10 * MS + 1, 1.0), 9 * MS),
            Err(Refusal::FutureStamp)
        );
        relay.offer(&motion(10 * MS, 1.0), 9 * MS).unwrap();
        assert_eq!(
            relay.offer(&motion(8 * MS, 2.0), 10 * MS),
            Err(Refusal::Older)
        );
        let out = relay.tick(1, 10 * MS, 10 * MS).motion.unwrap();
        assert_eq!(out.speed_m_s, 1.0);
        let counters = relay.counters();
        assert_eq!((counters.future_stamp, counters.older), (1, 1));
        assert_eq!((counters.offered, counters.accepted), (3, 1));
    }

    /// Extreme clocks never panic: a stamp of u64::MAX is refused as future, a tick at
    /// time 0 with a held sample from later is age 0.
    #[test]
    fn extreme_times_do_not_panic() {
        let mut relay = ExternalRelay::new(u64::MAX, u64::MAX);
        relay.offer(&motion(u64::MAX, 1.0), u64::MAX).unwrap();
        let out = relay.tick(u64::MAX, u64::MAX, 0);
        assert_eq!(out.age_ns, 0);
        assert!(out.motion.is_some());
        let mut relay = ExternalRelay::new(0, 0);
        assert_eq!(
            relay.offer(&motion(u64::MAX, 1.0), 0),
            Err(Refusal::FutureStamp)
        );
    }
}
