//! The MCAP file of a run: one channel per service (JSON messages, JSON schemas), zstd
//! chunks, the run's metadata (git version, prefix, clocks) and the config as an
//! attachment at the start; the missed-sample counts and the supervisor's report at the
//! end.
//!
//! Times: a message's `publish_time` is the sample's own `t_publish_ns` (CLOCK_MONOTONIC,
//! as every time inside a sample); its `log_time` is the same instant on the wall clock
//! (`publish_time` + the offset CLOCK_REALTIME − CLOCK_MONOTONIC measured when the
//! recording started, in the `efds` metadata), so that Foxglove shows the real date and
//! the messages are in publish order.

use std::collections::BTreeMap;
use std::io::{Seek, Write};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, Compression, WriteOptions, Writer};
use serde::Serialize;
use shared_types::Sample;

use crate::channels::RECORDED;
use crate::gaps::SequenceGaps;

/// A failure of the recording (the file, the disk): the recording stops; the pipeline
/// never depends on it.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The MCAP writer failed (an I/O error: a full disk, a removed directory).
    #[error("cannot write the recording: {0}")]
    Mcap(#[from] mcap::McapError),
    /// A sample could not be encoded (never for the shared-types samples).
    #[error("cannot encode a {topic} sample: {source}")]
    Encode {
        /// The channel.
        topic: &'static str,
        /// Why.
        source: serde_json::Error,
    },
    /// A channel index out of [`RECORDED`].
    #[error("no recorded channel {0}")]
    NoChannel(usize),
}

/// What the recording says about itself at its start.
#[derive(Debug, Clone, Default)]
pub struct RunInfo {
    /// The pipeline's service prefix.
    pub prefix: String,
    /// The EFDS version that recorded (git describe).
    pub git_version: String,
    /// The config file's path ("" for the built-in defaults).
    pub config_path: String,
    /// The config as TOML (the file's text, or the built-in defaults).
    pub config_toml: String,
    /// CLOCK_REALTIME − CLOCK_MONOTONIC when the recording started, ns.
    pub realtime_minus_monotonic_ns: i64,
    /// CLOCK_MONOTONIC when the recording started, ns.
    pub t_start_monotonic_ns: u64,
}

/// Counts of one channel at the end of a recording.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ChannelCounts {
    /// The topic.
    pub topic: &'static str,
    /// Messages written.
    pub messages: u64,
    /// Samples missed (sequence gaps: the recorder's buffer overflowed).
    pub missed: u64,
    /// Samples whose sequence did not advance (repeated or back).
    pub out_of_order: u64,
    /// Publishers seen.
    pub publishers: usize,
}

/// An MCAP recording being written.
pub struct Recording<W: Write + Seek> {
    writer: Writer<W>,
    channel_ids: Vec<u16>,
    gaps: Vec<SequenceGaps>,
    buffer: Vec<u8>,
    offset_ns: i64,
    start_ns: u64,
    last_ns: u64,
}

/// The metadata record's name for the run's description.
pub const RUN_METADATA: &str = "efds";
/// The metadata record's name for the missed-sample counts, written at the end.
pub const MISSED_METADATA: &str = "efds.missed_samples";
/// The attachment name of the config.
pub const CONFIG_ATTACHMENT: &str = "config.toml";
/// The attachment name of the supervisor's report.
pub const REPORT_ATTACHMENT: &str = "report.json";

impl<W: Write + Seek> Recording<W> {
    /// Start a recording on `out`: header, every channel and its schema, the run's
    /// metadata and the config.
    pub fn create(out: W, info: &RunInfo) -> Result<Self, RecordError> {
        let options = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .chunk_size(Some(1 << 20))
            .profile("")
            .library(format!("efds recorder {}", info.git_version));
        let mut writer = options.create(out)?;
        let mut channel_ids = Vec::with_capacity(RECORDED.len());
        for channel in RECORDED {
            let schema = channel.kind.json_schema();
            let schema_id =
                writer.add_schema(channel.kind.schema_name(), "jsonschema", schema.as_bytes())?;
            let metadata = BTreeMap::from([
                (
                    "service".to_string(),
                    channel.service.full_name(&info.prefix),
                ),
                (
                    "clock".to_string(),
                    "publish_time: CLOCK_MONOTONIC ns (t_publish_ns); log_time: the same on CLOCK_REALTIME".to_string(),
                ),
            ]);
            channel_ids.push(writer.add_channel(schema_id, channel.topic(), "json", &metadata)?);
        }
        writer.write_metadata(&Metadata {
            name: RUN_METADATA.to_string(),
            metadata: BTreeMap::from([
                ("prefix".to_string(), info.prefix.clone()),
                ("git_version".to_string(), info.git_version.clone()),
                ("config_path".to_string(), info.config_path.clone()),
                (
                    "realtime_minus_monotonic_ns".to_string(),
                    info.realtime_minus_monotonic_ns.to_string(),
                ),
                (
                    "t_start_monotonic_ns".to_string(),
                    info.t_start_monotonic_ns.to_string(),
                ),
                (
                    "units".to_string(),
                    "SI; every field name carries its unit (shared-types)".to_string(),
                ),
            ]),
        })?;
        let start_log = to_log_time(info.t_start_monotonic_ns, info.realtime_minus_monotonic_ns);
        writer.attach(&Attachment {
            log_time: start_log,
            create_time: start_log,
            name: CONFIG_ATTACHMENT.to_string(),
            media_type: "application/toml".to_string(),
            data: std::borrow::Cow::Borrowed(info.config_toml.as_bytes()),
        })?;
        Ok(Self {
            writer,
            channel_ids,
            gaps: vec![SequenceGaps::default(); RECORDED.len()],
            buffer: Vec::with_capacity(4096),
            offset_ns: info.realtime_minus_monotonic_ns,
            start_ns: info.t_start_monotonic_ns,
            last_ns: info.t_start_monotonic_ns,
        })
    }

    /// Write one sample of channel `index` (of [`RECORDED`]) from `publisher`.
    pub fn write<S: Sample + Serialize>(
        &mut self,
        index: usize,
        publisher: u128,
        sample: &S,
    ) -> Result<(), RecordError> {
        let channel_id = *self
            .channel_ids
            .get(index)
            .ok_or(RecordError::NoChannel(index))?;
        let header = sample.header();
        self.gaps[index].observe(publisher, header.sequence);
        self.buffer.clear();
        serde_json::to_writer(&mut self.buffer, sample).map_err(|source| RecordError::Encode {
            topic: RECORDED[index].topic(),
            source,
        })?;
        let publish_ns = header.t_publish_ns;
        self.last_ns = self.last_ns.max(publish_ns);
        self.writer.write_to_known_channel(
            &MessageHeader {
                channel_id,
                sequence: header.sequence,
                log_time: to_log_time(publish_ns, self.offset_ns),
                publish_time: publish_ns,
            },
            &self.buffer,
        )?;
        Ok(())
    }

    /// The counts so far, per channel.
    pub fn counts(&self) -> Vec<ChannelCounts> {
        RECORDED
            .iter()
            .zip(&self.gaps)
            .map(|(channel, gaps)| ChannelCounts {
                topic: channel.topic(),
                messages: gaps.received,
                missed: gaps.missed,
                out_of_order: gaps.out_of_order,
                publishers: gaps.publishers(),
            })
            .collect()
    }

    /// End the recording: the missed-sample counts (also `stopped_early` with its reason
    /// when the recording did not last the run), the report if there is one, the summary
    /// and the footer. Returns the counts.
    pub fn finish(
        mut self,
        report_json: Option<&str>,
        stopped_early: Option<&str>,
    ) -> Result<Vec<ChannelCounts>, RecordError> {
        let counts = self.counts();
        let mut missed: BTreeMap<String, String> = counts
            .iter()
            .map(|c| (c.topic.to_string(), c.missed.to_string()))
            .collect();
        missed.insert(
            "total".to_string(),
            counts.iter().map(|c| c.missed).sum::<u64>().to_string(),
        );
        if let Some(reason) = stopped_early {
            missed.insert("stopped_early".to_string(), reason.to_string());
        }
        self.writer.write_metadata(&Metadata {
            name: MISSED_METADATA.to_string(),
            metadata: missed,
        })?;
        if let Some(report) = report_json {
            let t = to_log_time(self.last_ns.max(self.start_ns), self.offset_ns);
            self.writer.attach(&Attachment {
                log_time: t,
                create_time: t,
                name: REPORT_ATTACHMENT.to_string(),
                media_type: "application/json".to_string(),
                data: std::borrow::Cow::Borrowed(report.as_bytes()),
            })?;
        }
        self.writer.finish()?;
        Ok(counts)
    }
}

/// A monotonic time on the wall clock.
pub fn to_log_time(monotonic_ns: u64, realtime_minus_monotonic_ns: i64) -> u64 {
    let t = i128::from(monotonic_ns) + i128::from(realtime_minus_monotonic_ns);
    u64::try_from(t.max(0)).unwrap_or(u64::MAX)
}
