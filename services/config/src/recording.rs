//! `[recording]`: the run's MCAP recording (every sample of every service, by the
//! `recorder` side process) and the live view (a Foxglove WebSocket server, `efds-live`).
//! Both are side processes off the 1 ms path: they poll passive subscribers on their own
//! clock, and their failure never stops or holds up the pipeline (running, they cost it a
//! few microseconds of the median: docs/recording.md).

use crate::section::config_section;
use crate::ConfigError;

config_section! {
/// `[recording]`.
pub struct RecordingParams in "recording" |s| {
    /// Record the run to this MCAP file ("" = no recording; `supervisor --record FILE`
    /// sets it for one run).
    path: String = String::new();
    /// How often the recorder and the live view drain their subscribers, ms (each holds
    /// 256 samples per service: at 1 kHz a quarter of a second).
    poll_period_ms: u32 = 10, int(1, 100);
    /// Serve the live view during the run (`supervisor --live` sets it for one run).
    live_view: bool = false;
    /// Where the live view's Foxglove WebSocket server listens.
    live_view_address: String = "127.0.0.1:8765".to_string();
    /// Messages per second the live view sends at most per channel (decimated; the
    /// recording always keeps every sample).
    live_view_rate_hz: f64 = 100.0, above(0.0, 1000.0);
}
}

impl RecordingParams {
    /// Check every value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.check_keys()?;
        self.live_view_socket_addr()?;
        Ok(())
    }

    /// `live_view_address` as a socket address.
    pub fn live_view_socket_addr(&self) -> Result<std::net::SocketAddr, ConfigError> {
        crate::pipeline::parse_addr("recording.live_view_address", &self.live_view_address)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bad_live_view_address_is_refused_by_name() {
        let params = RecordingParams {
            live_view_address: "localhost".into(),
            ..RecordingParams::default()
        };
        let err = params.validate().unwrap_err().to_string();
        assert!(
            err.contains("recording.live_view_address") && err.contains("localhost"),
            "{err}"
        );
        let params = RecordingParams {
            poll_period_ms: 0,
            ..RecordingParams::default()
        };
        let err = params.validate().unwrap_err().to_string();
        assert!(err.contains("recording.poll_period_ms"), "{err}");
    }
}
