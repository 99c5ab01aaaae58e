//! The monotonic clock and the absolute-deadline periodic timer.
//!
//! Only the vehicle stage keeps time. It sleeps with `clock_nanosleep(CLOCK_MONOTONIC,
//! TIMER_ABSTIME)` to the next deadline on a fixed grid, never a relative sleep, so that
//! the period does not drift by the loop's own run time.

use core::time::Duration;

/// Nanoseconds of `CLOCK_MONOTONIC`.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe {
        libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts);
    }
    timespec_to_ns(&ts)
}

fn timespec_to_ns(ts: &libc::timespec) -> u64 {
    (ts.tv_sec as u64)
        .saturating_mul(1_000_000_000)
        .saturating_add(ts.tv_nsec as u64)
}

fn ns_to_timespec(ns: u64) -> libc::timespec {
    libc::timespec {
        tv_sec: (ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (ns % 1_000_000_000) as libc::c_long,
    }
}

/// Sleep until the monotonic clock reads `deadline_ns` (returns at once if it has passed).
/// Restarts after signal interruptions unless `stop` says to stop.
pub fn sleep_until_ns(deadline_ns: u64, stop: &dyn Fn() -> bool) {
    let ts = ns_to_timespec(deadline_ns);
    loop {
        // SAFETY: `ts` is a valid timespec; a null remainder is allowed with TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                core::ptr::null_mut(),
            )
        };
        if rc != libc::EINTR || stop() {
            return;
        }
    }
}

/// One wake-up of a [`PeriodicTimer`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tick {
    /// Tick number, 1 for the first.
    pub tick: u64,
    /// The deadline this tick belongs to, monotonic ns.
    pub deadline_ns: u64,
    /// When the sleep returned, monotonic ns.
    pub woke_ns: u64,
    /// Deadlines skipped before this tick because the loop fell behind by more than
    /// [`PeriodicTimer::MAX_CATCH_UP_PERIODS`] periods; each is a deadline miss.
    pub skipped: u64,
}

impl Tick {
    /// Wake-up minus deadline, ns (0 if early, which clock_nanosleep never is).
    pub fn lateness_ns(&self) -> u64 {
        self.woke_ns.saturating_sub(self.deadline_ns)
    }
}

/// A periodic timer on an absolute grid of deadlines.
///
/// A tick that wakes more than one period late is a deadline miss. When the loop falls
/// behind by more than [`Self::MAX_CATCH_UP_PERIODS`] periods (a stall, SIGSTOP), the grid
/// restarts from now instead of firing a burst of catch-up ticks, and the skipped
/// deadlines are reported in [`Tick::skipped`].
#[derive(Debug)]
pub struct PeriodicTimer {
    period_ns: u64,
    next_deadline_ns: u64,
    tick: u64,
    deadline_misses: u64,
}

impl PeriodicTimer {
    /// Falling behind by more than this many periods restarts the grid.
    pub const MAX_CATCH_UP_PERIODS: u64 = 10;

    /// A timer whose first deadline is one period from `start_ns`.
    pub fn new(period_ns: u64, start_ns: u64) -> Self {
        let period_ns = period_ns.max(1);
        Self {
            period_ns,
            next_deadline_ns: start_ns + period_ns,
            tick: 0,
            deadline_misses: 0,
        }
    }

    /// The period, ns.
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// The next deadline, monotonic ns.
    pub fn next_deadline_ns(&self) -> u64 {
        self.next_deadline_ns
    }

    /// Deadline misses so far (late wake-ups and skipped deadlines).
    pub fn deadline_misses(&self) -> u64 {
        self.deadline_misses
    }

    /// Sleep to the next deadline and return the tick.
    pub fn wait(&mut self, stop: &dyn Fn() -> bool) -> Tick {
        sleep_until_ns(self.next_deadline_ns, stop);
        self.advance(monotonic_ns())
    }

    /// Account for a wake-up at `woke_ns` and move the grid on (the clock-free part of
    /// [`Self::wait`], so that it can be tested with simulated time).
    pub fn advance(&mut self, woke_ns: u64) -> Tick {
        let deadline_ns = self.next_deadline_ns;
        let mut skipped = 0;
        let mut this_deadline_ns = deadline_ns;
        let behind_ns = woke_ns.saturating_sub(deadline_ns);
        if behind_ns > Self::MAX_CATCH_UP_PERIODS * self.period_ns {
            // Restart the grid at the latest deadline not after now.
            skipped = behind_ns / self.period_ns;
            this_deadline_ns = deadline_ns + skipped * self.period_ns;
        }
        if woke_ns.saturating_sub(this_deadline_ns) > self.period_ns {
            self.deadline_misses += 1;
        }
        self.deadline_misses += skipped;
        self.tick += 1 + skipped;
        self.next_deadline_ns = this_deadline_ns + self.period_ns;
        Tick {
            tick: self.tick,
            deadline_ns: this_deadline_ns,
            woke_ns,
            skipped,
        }
    }
}

/// How long an event-driven stage with a fallback clock (the watchdog, plc-udp) waits
/// for its input: until half a period after the next input is due (the last input's
/// arrival plus 1.5 periods), or one period after its own last step, whichever is later.
///
/// While upstream delivers, the stage therefore wakes only for its input: a fallback of
/// one period after the previous input fired whenever the chain's jitter exceeded the
/// stage's own step, just before the input came, and the input then waited behind a whole
/// step of its own clock (the ik → watchdog hop's p99 tail). When upstream is silent the
/// first step of its own clock comes half a period later than before, the next ones once
/// per period as before.
pub fn fallback_wait(
    now_ns: u64,
    last_input_ns: u64,
    last_own_ns: u64,
    period_ns: u64,
) -> Duration {
    let input_overdue_ns = last_input_ns.saturating_add(period_ns + period_ns / 2);
    let own_due_ns = last_own_ns.saturating_add(period_ns);
    Duration::from_nanos(input_overdue_ns.max(own_due_ns).saturating_sub(now_ns))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {

    #[test]
    fn the_fallback_waits_for_the_input_while_it_comes_and_keeps_the_period_in_silence() {
        let period = 1_000_000;
        // An input arrived at 10 ms and the step for it ended 20 us later: wait until
        // 11.5 ms, half a period after the next input is due.
        assert_eq!(
            fallback_wait(10_020_000, 10_000_000, 10_000_000, period),
            Duration::from_nanos(1_480_000)
        );
        // Upstream silent since 10 ms, own steps at 11.5 and 12.5 ms: once per period.
        assert_eq!(
            fallback_wait(11_510_000, 10_000_000, 11_500_000, period),
            Duration::from_nanos(990_000)
        );
        assert_eq!(
            fallback_wait(12_500_000, 10_000_000, 12_500_000, period),
            Duration::from_nanos(1_000_000)
        );
        // Already overdue (a stall): no wait at all.
        assert_eq!(
            fallback_wait(20_000_000, 10_000_000, 11_500_000, period),
            Duration::ZERO
        );
        // 4 kHz: half of 250 us.
        assert_eq!(
            fallback_wait(0, 0, 0, 250_000),
            Duration::from_nanos(375_000)
        );
    }
    use super::*;

    #[test]
    fn grid_does_not_drift_with_loop_time() {
        let mut timer = PeriodicTimer::new(1_000_000, 0);
        // Wake 50 µs late every time: deadlines stay on the 1 ms grid.
        for k in 1..=100u64 {
            let tick = timer.advance(k * 1_000_000 + 50_000);
            assert_eq!(tick.deadline_ns, k * 1_000_000);
            assert_eq!(tick.lateness_ns(), 50_000);
            assert_eq!(tick.tick, k);
        }
        assert_eq!(timer.deadline_misses(), 0);
    }

    #[test]
    fn a_wake_up_later_than_one_period_is_a_miss() {
        let mut timer = PeriodicTimer::new(1_000_000, 0);
        timer.advance(1_000_000);
        let late = timer.advance(2_000_000 + 1_500_000);
        assert_eq!(late.deadline_ns, 2_000_000);
        assert_eq!(timer.deadline_misses(), 1);
        // The next deadline is still on the grid: catching up, not drifting.
        assert_eq!(timer.next_deadline_ns(), 3_000_000);
    }

    #[test]
    fn a_long_stall_restarts_the_grid_and_counts_skipped_deadlines() {
        let mut timer = PeriodicTimer::new(1_000_000, 0);
        timer.advance(1_000_000);
        // Stalled for 100 ms after the deadline at 2 ms.
        let tick = timer.advance(102_300_000);
        assert_eq!(tick.skipped, 100);
        assert_eq!(tick.deadline_ns, 102_000_000);
        assert_eq!(tick.tick, 102);
        assert_eq!(timer.next_deadline_ns(), 103_000_000);
        assert_eq!(timer.deadline_misses(), 100);
    }

    #[test]
    fn real_sleep_is_absolute_and_never_early() {
        // Measured, not asserted against wall-clock limits: the only hard property is that
        // clock_nanosleep with TIMER_ABSTIME never returns before the deadline.
        let start = monotonic_ns();
        let mut timer = PeriodicTimer::new(1_000_000, start);
        for _ in 0..20 {
            let tick = timer.wait(&|| false);
            assert!(tick.woke_ns >= tick.deadline_ns);
        }
        assert!(monotonic_ns() >= start + 20 * 1_000_000);
    }

    #[test]
    fn monotonic_clock_does_not_go_back() {
        let a = monotonic_ns();
        let b = monotonic_ns();
        assert!(b >= a);
    }
}
