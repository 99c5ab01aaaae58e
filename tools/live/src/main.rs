//! `efds-live`: the live view of a running pipeline. Serves every service as a channel of
//! a Foxglove WebSocket server (the Foxglove app: "Open connection", `ws://ADDRESS`; any
//! client of the protocol `foxglove.websocket.v1`): JSON messages with the recording's
//! JSON schemas, at most `[recording] live_view_rate_hz` per publisher, log time = publish
//! time on the wall clock. Off the 1 ms path: passive subscribers drained every
//! `[recording] poll_period_ms` on the supervisor's CPU at normal priority; a message is
//! encoded only when a client subscribed to its channel. Ends on SIGTERM/SIGINT.

use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context as _;
use clap::Parser;
use efds_live::Decimator;
use efds_recording::channels::RECORDED;
use efds_recording::taps::{open_taps, realtime_minus_monotonic_ns, SampleSink};
use efds_recording::write::to_log_time;
use efds_runtime::ports::{create_node, quiet_iceoryx2_logging, PortError};
use efds_runtime::signals::ShutdownFlag;
use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};
use serde::Serialize;
use shared_types::Sample;

/// Serve a running EFDS pipeline to Foxglove, live.
#[derive(Debug, Parser)]
#[command(name = "efds-live", version, about)]
struct Args {
    /// The pipeline's config file; default: built-in defaults.
    #[arg(long, value_name = "FILE")]
    config: Option<std::path::PathBuf>,
    /// Override `[pipeline] service_prefix`.
    #[arg(long, value_name = "PREFIX")]
    prefix: Option<String>,
    /// Override `[recording] live_view_address` ("IP:PORT").
    #[arg(long, value_name = "IP:PORT")]
    address: Option<String>,
    /// Override `[recording] live_view_rate_hz`.
    #[arg(long, value_name = "HZ")]
    rate_hz: Option<f64>,
    /// How long to wait for the pipeline's services, s.
    #[arg(long, default_value_t = 10.0)]
    wait_s: f64,
}

/// The channels and their decimation as the taps' sink.
struct Live {
    channels: Vec<Arc<RawChannel>>,
    decimators: Vec<Decimator>,
    offset_ns: i64,
    buffer: Vec<u8>,
}

impl SampleSink for Live {
    type Error = PortError;
    fn put<S: Sample + Serialize>(
        &mut self,
        index: usize,
        publisher: u128,
        sample: &S,
    ) -> Result<(), PortError> {
        let (Some(channel), Some(decimator)) =
            (self.channels.get(index), self.decimators.get_mut(index))
        else {
            return Ok(());
        };
        let publish_ns = sample.header().t_publish_ns;
        if !decimator.admit(publisher, publish_ns) || !channel.has_sinks() {
            return Ok(());
        }
        self.buffer.clear();
        // A shared-types sample always serialises (NaN becomes null).
        if serde_json::to_writer(&mut self.buffer, sample).is_ok() {
            channel.log_with_meta(
                &self.buffer,
                PartialMetadata {
                    log_time: Some(to_log_time(publish_ns, self.offset_ns)),
                },
            );
        }
        Ok(())
    }
}

fn run() -> anyhow::Result<()> {
    let args = Args::parse();
    if !(args.wait_s.is_finite() && args.wait_s > 0.0 && args.wait_s <= 600.0) {
        anyhow::bail!("--wait-s {}: expected seconds in (0, 600]", args.wait_s);
    }
    let mut config =
        efds_runtime::cli::load_config(args.config.as_deref(), args.prefix.as_deref())?;
    if let Some(address) = &args.address {
        config.recording.live_view_address = address.clone();
    }
    if let Some(rate_hz) = args.rate_hz {
        config.recording.live_view_rate_hz = rate_hz;
    }
    config
        .recording
        .validate()
        .context("invalid --address or --rate-hz")?;
    let address = config.recording.live_view_socket_addr()?;
    let shutdown = ShutdownFlag::install().context("cannot install SIGINT/SIGTERM handlers")?;
    // Pinned before the server's threads start, so that they inherit the CPU.
    efds_runtime::apply_placement("efds-live", &config.placement.supervisor);
    quiet_iceoryx2_logging();
    let prefix = config.pipeline.service_prefix.clone();
    let node = create_node(&format!("efds-live-{}", std::process::id()))?;
    let mut taps = open_taps::<Live>(&node, &prefix, Duration::from_secs_f64(args.wait_s))
        .context("cannot open the pipeline's services")?;
    let context = Context::new();
    let mut channels = Vec::with_capacity(RECORDED.len());
    for channel in RECORDED {
        let schema = Schema::new(
            channel.kind.schema_name(),
            "jsonschema",
            channel.kind.json_schema().into_bytes(),
        );
        channels.push(
            ChannelBuilder::new(channel.topic())
                .schema(schema)
                .message_encoding("json")
                .add_metadata("service", &channel.service.full_name(&prefix))
                .context(&context)
                .build_raw()
                .with_context(|| format!("cannot create the live channel {}", channel.topic()))?,
        );
    }
    let server = WebSocketServer::new()
        .name(format!("EFDS {prefix}"))
        .bind(address.ip().to_string(), address.port())
        .context(&context)
        .start_blocking()
        .with_context(|| format!("cannot serve the live view on {address}"))?;
    eprintln!(
        "efds-live: serving {} channels of {prefix} on ws://{}:{} (Foxglove: Open connection), at most {} Hz each",
        channels.len(),
        address.ip(),
        server.port(),
        config.recording.live_view_rate_hz
    );
    let mut live = Live {
        decimators: vec![Decimator::new(config.recording.live_view_rate_hz); channels.len()],
        channels,
        offset_ns: realtime_minus_monotonic_ns(),
        buffer: Vec::with_capacity(4096),
    };
    let period = Duration::from_millis(u64::from(config.recording.poll_period_ms));
    while !shutdown.requested() {
        for (index, tap) in taps.iter_mut().enumerate() {
            tap.drain(index, &mut live)?;
        }
        std::thread::sleep(period);
    }
    let sent: u64 = live.decimators.iter().map(|d| d.sent).sum();
    eprintln!("efds-live: stopping ({sent} samples passed the decimation)");
    drop(server.stop());
    Ok(())
}

fn main() -> ExitCode {
    efds_runtime::cli::exit_code("efds-live", run())
}
