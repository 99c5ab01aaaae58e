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

/// docs/foxglove-layout.json names only topics and fields that exist.
#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod layout_tests {
    use efds_recording::channels::by_topic;
    use serde_json::Value;

    /// Every message path of a layout (`"value"` of every panel's paths).
    fn paths(value: &Value, out: &mut Vec<String>) {
        match value {
            Value::Object(map) => {
                if let Some(Value::String(path)) = map.get("value") {
                    out.push(path.clone());
                }
                map.values().for_each(|v| paths(v, out));
            }
            Value::Array(items) => items.iter().for_each(|v| paths(v, out)),
            _ => {}
        }
    }

    /// Follow `field.sub[2]` through a JSON schema; the leaf's schema.
    fn resolve<'a>(schema: &'a Value, path: &str) -> Option<&'a Value> {
        let mut node = schema;
        for part in path.split('.') {
            let (name, index) = match part.split_once('[') {
                Some((name, rest)) => (name, Some(rest.trim_end_matches(']').parse::<u64>().ok()?)),
                None => (part, None),
            };
            node = node.get("properties")?.get(name)?;
            if let Some(i) = index {
                if i >= node.get("maxItems")?.as_u64()? {
                    return None;
                }
                node = node.get("items")?;
            }
        }
        Some(node)
    }

    #[test]
    fn every_plotted_path_is_a_numeric_field_of_a_recorded_channel() {
        let text = std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../docs/foxglove-layout.json"),
        )
        .unwrap();
        let layout: Value = serde_json::from_str(&text).unwrap();
        let mut found = Vec::new();
        paths(&layout["configById"], &mut found);
        assert!(found.len() >= 15, "{found:?}");
        for path in found {
            let path = path.trim_end_matches(".@degrees");
            let (topic, field) = path[1..].split_once('.').unwrap();
            let channel = by_topic(topic).unwrap_or_else(|| panic!("{path}: no such topic"));
            let schema: Value = serde_json::from_str(&channel.kind.json_schema()).unwrap();
            let leaf = resolve(&schema, field).unwrap_or_else(|| panic!("{path}: no such field"));
            let kind = leaf["type"].as_str().unwrap_or("");
            assert!(kind == "number" || kind == "integer", "{path}: {leaf}");
        }
    }
}
