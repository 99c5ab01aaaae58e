//! A recording read back: its summary (duration, channels, counts, missed samples,
//! faults, the watchdog's state changes with their times), its messages as JSON, a
//! channel's samples as their shared-types type, and CSV export.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::Value;
use shared_types::{LimitKind, TransitionReason, WatchdogState};

use crate::channels::service_name_of;
use crate::write::{MISSED_METADATA, RUN_METADATA};

/// Why a recording cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file cannot be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// It is no MCAP file, or a damaged one.
    #[error("{path} is not a readable MCAP file: {source}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// Why.
        source: mcap::McapError,
    },
    /// A message is no JSON.
    #[error("{path}: a message on {topic} is not JSON: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The channel.
        topic: String,
        /// Why.
        source: serde_json::Error,
    },
    /// The recording has no such channel or no message on it.
    #[error("{path} has no messages on {topic}")]
    NoMessages {
        /// The file.
        path: PathBuf,
        /// The channel.
        topic: String,
    },
    /// Writing an export failed.
    #[error("cannot write {path}: {source}")]
    Export {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// One message: its channel, its publish time (CLOCK_MONOTONIC, ns) and its fields.
#[derive(Debug, Clone, PartialEq)]
pub struct JsonMessage {
    /// The topic.
    pub topic: String,
    /// The sample's `t_publish_ns`.
    pub publish_ns: u64,
    /// The sample as JSON.
    pub value: Value,
}

/// A channel of the summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelSummary {
    /// The topic.
    pub topic: String,
    /// The schema name.
    pub schema: String,
    /// Messages in the file.
    pub messages: u64,
    /// Samples the recorder missed, from the file's metadata (None: not written: the
    /// recording did not end cleanly).
    pub missed: Option<u64>,
    /// Messages per second over the recording.
    pub rate_hz: f64,
}

/// A change of the watchdog's state, from its status samples.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StateChange {
    /// Time since the recording started, s (publish time of the first status in the
    /// new state).
    pub t_s: f64,
    /// The state before.
    pub from: String,
    /// The new state.
    pub to: String,
    /// The reason of the transition.
    pub reason: String,
    /// The limit of a latched fault.
    pub fault_limit: Option<String>,
}

/// What `efds-inspect` prints.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecordingSummary {
    /// The file.
    pub path: String,
    /// First to last message, s.
    pub duration_s: f64,
    /// Messages in the file.
    pub messages: u64,
    /// Every channel.
    pub channels: Vec<ChannelSummary>,
    /// Samples missed over all channels (None when the counts were not written).
    pub missed_total: Option<u64>,
    /// Why the recording stopped before the run ended, if it did.
    pub stopped_early: Option<String>,
    /// The `efds` metadata (prefix, git version, config path, clocks).
    pub run: BTreeMap<String, String>,
    /// The watchdog's state in its first recorded status.
    pub initial_state: Option<String>,
    /// The watchdog's state changes.
    pub state_changes: Vec<StateChange>,
    /// Limit hits of the watchdog by kind at the end (non-zero only).
    pub limit_hits: BTreeMap<String, u64>,
    /// Attachments by name with their size, bytes.
    pub attachments: BTreeMap<String, usize>,
}

/// A recording in memory.
pub struct RecordingFile {
    path: PathBuf,
    bytes: Vec<u8>,
}

fn code_name<T>(code: u64, from: fn(u32) -> Option<T>, name: fn(T) -> &'static str) -> String {
    u32::try_from(code)
        .ok()
        .and_then(from)
        .map_or_else(|| format!("?({code})"), |v| name(v).to_string())
}

impl RecordingFile {
    /// Read the file.
    pub fn open(path: &Path) -> Result<Self, ReadError> {
        let bytes = std::fs::read(path).map_err(|source| ReadError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let file = Self {
            path: path.to_path_buf(),
            bytes,
        };
        // Fail early on a file that is not MCAP.
        mcap::read::footer(&file.bytes).map_err(|source| file.mcap_error(source))?;
        Ok(file)
    }

    fn mcap_error(&self, source: mcap::McapError) -> ReadError {
        ReadError::Mcap {
            path: self.path.clone(),
            source,
        }
    }

    /// Every message in file order, decoded as JSON.
    pub fn messages(&self) -> Result<Vec<JsonMessage>, ReadError> {
        let stream = mcap::MessageStream::new(&self.bytes).map_err(|e| self.mcap_error(e))?;
        let mut out = Vec::new();
        for message in stream {
            let message = message.map_err(|e| self.mcap_error(e))?;
            let value =
                serde_json::from_slice(&message.data).map_err(|source| ReadError::Json {
                    path: self.path.clone(),
                    topic: message.channel.topic.clone(),
                    source,
                })?;
            out.push(JsonMessage {
                topic: message.channel.topic.clone(),
                publish_ns: message.publish_time,
                value,
            });
        }
        Ok(out)
    }

    /// The samples of one topic (with or without its leading `/`) as their shared-types type, in publish order, and the
    /// number of messages that did not decode (a NaN or an infinity is recorded as JSON
    /// `null`, which no `f64` field takes).
    pub fn samples<S: DeserializeOwned>(&self, topic: &str) -> Result<(Vec<S>, usize), ReadError> {
        let stream = mcap::MessageStream::new(&self.bytes).map_err(|e| self.mcap_error(e))?;
        let mut samples = Vec::new();
        let mut undecodable = 0;
        for message in stream {
            let message = message.map_err(|e| self.mcap_error(e))?;
            if service_name_of(&message.channel.topic) != service_name_of(topic) {
                continue;
            }
            match serde_json::from_slice::<S>(&message.data) {
                Ok(sample) => samples.push(sample),
                Err(_) => undecodable += 1,
            }
        }
        if samples.is_empty() {
            return Err(ReadError::NoMessages {
                path: self.path.clone(),
                topic: topic.to_string(),
            });
        }
        Ok((samples, undecodable))
    }

    /// A metadata record by name.
    pub fn metadata(&self, name: &str) -> Result<Option<BTreeMap<String, String>>, ReadError> {
        let Some(summary) = mcap::Summary::read(&self.bytes).map_err(|e| self.mcap_error(e))?
        else {
            return Ok(None);
        };
        for index in &summary.metadata_indexes {
            if index.name == name {
                let record =
                    mcap::read::metadata(&self.bytes, index).map_err(|e| self.mcap_error(e))?;
                return Ok(Some(record.metadata));
            }
        }
        Ok(None)
    }

    /// An attachment by name.
    pub fn attachment(&self, name: &str) -> Result<Option<Vec<u8>>, ReadError> {
        let Some(summary) = mcap::Summary::read(&self.bytes).map_err(|e| self.mcap_error(e))?
        else {
            return Ok(None);
        };
        for index in &summary.attachment_indexes {
            if index.name == name {
                let attachment =
                    mcap::read::attachment(&self.bytes, index).map_err(|e| self.mcap_error(e))?;
                return Ok(Some(attachment.data.into_owned()));
            }
        }
        Ok(None)
    }

    /// The recording's start (CLOCK_MONOTONIC, ns): the recorder's, or the first message's.
    fn start_ns(&self, messages: &[JsonMessage]) -> Result<u64, ReadError> {
        let from_metadata = self
            .metadata(RUN_METADATA)?
            .and_then(|m| m.get("t_start_monotonic_ns").and_then(|t| t.parse().ok()));
        Ok(from_metadata
            .or_else(|| messages.iter().map(|m| m.publish_ns).min())
            .unwrap_or(0))
    }

    /// The summary.
    pub fn summary(&self) -> Result<RecordingSummary, ReadError> {
        let messages = self.messages()?;
        let start_ns = self.start_ns(&messages)?;
        let missed = self.metadata(MISSED_METADATA)?;
        let run = self.metadata(RUN_METADATA)?.unwrap_or_default();
        let summary = mcap::Summary::read(&self.bytes).map_err(|e| self.mcap_error(e))?;
        let first = messages.iter().map(|m| m.publish_ns).min().unwrap_or(0);
        let last = messages.iter().map(|m| m.publish_ns).max().unwrap_or(0);
        let duration_s = last.saturating_sub(first) as f64 * 1e-9;
        let mut counts: BTreeMap<&str, u64> = BTreeMap::new();
        for message in &messages {
            *counts.entry(message.topic.as_str()).or_default() += 1;
        }
        let mut channels = Vec::new();
        let mut attachments = BTreeMap::new();
        if let Some(summary) = &summary {
            let mut listed: Vec<_> = summary.channels.values().collect();
            listed.sort_by_key(|c| c.id);
            for channel in listed {
                let n = counts.get(channel.topic.as_str()).copied().unwrap_or(0);
                channels.push(ChannelSummary {
                    topic: channel.topic.clone(),
                    schema: channel
                        .schema
                        .as_ref()
                        .map_or_else(String::new, |s| s.name.clone()),
                    messages: n,
                    missed: missed
                        .as_ref()
                        .and_then(|m| m.get(&channel.topic))
                        .and_then(|v| v.parse().ok()),
                    rate_hz: if duration_s > 0.0 {
                        n as f64 / duration_s
                    } else {
                        0.0
                    },
                });
            }
            for index in &summary.attachment_indexes {
                if let Ok(attachment) = mcap::read::attachment(&self.bytes, index) {
                    attachments.insert(index.name.clone(), attachment.data.len());
                }
            }
        }
        let mut state_changes = Vec::new();
        let mut initial_state = None;
        let mut previous: Option<u64> = None;
        let mut last_status: Option<&Value> = None;
        for message in messages
            .iter()
            .filter(|m| service_name_of(&m.topic) == "watchdog_status")
        {
            let state = message.value["state"].as_u64().unwrap_or(u64::MAX);
            if previous.is_some_and(|p| p != state) {
                let fault = message.value["fault_limit"].as_u64().unwrap_or(u64::MAX);
                state_changes.push(StateChange {
                    t_s: message.publish_ns.saturating_sub(start_ns) as f64 * 1e-9,
                    from: code_name(
                        previous.unwrap_or(u64::MAX),
                        WatchdogState::from_code,
                        WatchdogState::as_str,
                    ),
                    to: code_name(state, WatchdogState::from_code, WatchdogState::as_str),
                    reason: code_name(
                        message.value["reason"].as_u64().unwrap_or(u64::MAX),
                        TransitionReason::from_code,
                        TransitionReason::as_str,
                    ),
                    fault_limit: u32::try_from(fault)
                        .ok()
                        .and_then(LimitKind::from_code)
                        .map(|k| k.as_str().to_string()),
                });
            }
            if previous.is_none() {
                initial_state = Some(code_name(
                    state,
                    WatchdogState::from_code,
                    WatchdogState::as_str,
                ));
            }
            previous = Some(state);
            last_status = Some(&message.value);
        }
        let mut limit_hits = BTreeMap::new();
        if let Some(status) = last_status {
            for kind in LimitKind::ALL {
                let hits = status["limit_hits"][kind.code() as usize]
                    .as_u64()
                    .unwrap_or(0);
                if hits > 0 {
                    limit_hits.insert(kind.as_str().to_string(), hits);
                }
            }
        }
        Ok(RecordingSummary {
            path: self.path.display().to_string(),
            duration_s,
            messages: messages.len() as u64,
            missed_total: missed
                .as_ref()
                .and_then(|m| m.get("total"))
                .and_then(|v| v.parse().ok()),
            stopped_early: missed
                .as_ref()
                .and_then(|m| m.get("stopped_early").cloned()),
            channels,
            run,
            initial_state,
            state_changes,
            limit_hits,
            attachments,
        })
    }

    /// Write every channel with messages to `DIR/<service>.csv` (`vehicle_motion.csv`): a column `t_s` (publish
    /// time since the recording started) and one per field, nested fields joined with
    /// `.` and array elements numbered (`stroke_m.0`); NaN (recorded as `null`) is an
    /// empty cell. Returns the files written.
    pub fn export_csv(&self, dir: &Path) -> Result<Vec<PathBuf>, ReadError> {
        let messages = self.messages()?;
        let start_ns = self.start_ns(&messages)?;
        std::fs::create_dir_all(dir).map_err(|source| ReadError::Export {
            path: dir.to_path_buf(),
            source,
        })?;
        let mut files: BTreeMap<String, (PathBuf, std::io::BufWriter<std::fs::File>, usize)> =
            BTreeMap::new();
        let mut row = Vec::new();
        for message in &messages {
            row.clear();
            flatten("", &message.value, &mut row);
            if !files.contains_key(&message.topic) {
                let path = dir.join(format!("{}.csv", service_name_of(&message.topic)));
                let file = std::fs::File::create(&path).map_err(|source| ReadError::Export {
                    path: path.clone(),
                    source,
                })?;
                let mut writer = std::io::BufWriter::new(file);
                let names: Vec<&str> = row.iter().map(|(n, _)| n.as_str()).collect();
                writeln!(writer, "t_s,{}", names.join(",")).map_err(|source| {
                    ReadError::Export {
                        path: path.clone(),
                        source,
                    }
                })?;
                files.insert(message.topic.clone(), (path, writer, row.len()));
            }
            if let Some((path, writer, columns)) = files.get_mut(&message.topic) {
                let t_s = message.publish_ns.saturating_sub(start_ns) as f64 * 1e-9;
                let mut line = format!("{t_s:.6}");
                for (_, value) in row.iter().take(*columns) {
                    line.push(',');
                    line.push_str(value);
                }
                writeln!(writer, "{line}").map_err(|source| ReadError::Export {
                    path: path.clone(),
                    source,
                })?;
            }
        }
        let mut written = Vec::new();
        for (_, (path, mut writer, _)) in files {
            writer.flush().map_err(|source| ReadError::Export {
                path: path.clone(),
                source,
            })?;
            written.push(path);
        }
        Ok(written)
    }
}

/// The leaves of a JSON value as (dotted name, CSV text).
pub fn flatten(prefix: &str, value: &Value, out: &mut Vec<(String, String)>) {
    let join = |name: &str| {
        if prefix.is_empty() {
            name.to_string()
        } else {
            format!("{prefix}.{name}")
        }
    };
    match value {
        Value::Object(map) => {
            for (key, value) in map {
                flatten(&join(key), value, out);
            }
        }
        Value::Array(items) => {
            for (i, value) in items.iter().enumerate() {
                flatten(&join(&i.to_string()), value, out);
            }
        }
        Value::Null => out.push((prefix.to_string(), String::new())),
        Value::String(text) => out.push((prefix.to_string(), text.replace(',', ";"))),
        other => out.push((prefix.to_string(), other.to_string())),
    }
}
