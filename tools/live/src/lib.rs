//! The live view's core: which sample of a channel goes out. Each publisher of a channel
//! (the heartbeat service has one per stage) gets at most `rate_hz` messages a second, by
//! the samples' own publish times: a sample goes out when at least `1/rate_hz` passed since
//! the last one that went out from the same publisher. Everything else is drained and
//! dropped, so the view never holds the pipeline's shared memory.

use std::collections::HashMap;

/// The decimation of one channel.
#[derive(Debug, Clone)]
pub struct Decimator {
    period_ns: u64,
    last_sent_ns: HashMap<u128, u64>,
    /// Samples let through.
    pub sent: u64,
    /// Samples dropped by the decimation.
    pub dropped: u64,
}

impl Decimator {
    /// At most `rate_hz` per publisher (`rate_hz` > 0).
    pub fn new(rate_hz: f64) -> Self {
        let period_ns = if rate_hz.is_finite() && rate_hz > 0.0 {
            (1e9 / rate_hz) as u64
        } else {
            0
        };
        Self {
            period_ns,
            last_sent_ns: HashMap::new(),
            sent: 0,
            dropped: 0,
        }
    }

    /// Whether the sample of `publisher` published at `publish_ns` goes out.
    pub fn admit(&mut self, publisher: u128, publish_ns: u64) -> bool {
        let admit = match self.last_sent_ns.get(&publisher) {
            None => true,
            // A publish time that went back (a restarted clock) starts again.
            Some(&last) => publish_ns < last || publish_ns - last >= self.period_ns,
        };
        if admit {
            self.last_sent_ns.insert(publisher, publish_ns);
            self.sent += 1;
        } else {
            self.dropped += 1;
        }
        admit
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_1_khz_stream_at_100_hz_sends_every_tenth_sample() {
        let mut decimator = Decimator::new(100.0);
        let sent: Vec<u64> = (0..1000u64)
            .filter(|i| decimator.admit(1, 5_000_000 + i * 1_000_000))
            .collect();
        assert_eq!(sent.len(), 100);
        assert!(sent.iter().all(|i| i % 10 == 0), "{sent:?}");
        assert_eq!((decimator.sent, decimator.dropped), (100, 900));
    }

    #[test]
    fn each_publisher_is_decimated_on_its_own_and_slow_streams_pass_whole() {
        let mut decimator = Decimator::new(100.0);
        // Two stages' heartbeats at 10 Hz each, interleaved: all pass.
        let mut passed = 0;
        for i in 0..20u64 {
            passed += u64::from(decimator.admit(1, i * 100_000_000));
            passed += u64::from(decimator.admit(2, i * 100_000_000 + 3));
        }
        assert_eq!(passed, 40);
        // A jitter just under the period is held back, the next one passes.
        let mut decimator = Decimator::new(100.0);
        assert!(decimator.admit(7, 0));
        assert!(!decimator.admit(7, 9_999_999));
        assert!(decimator.admit(7, 10_000_000));
        // A publish time that goes back passes and restarts the count.
        assert!(decimator.admit(7, 5));
    }
}
