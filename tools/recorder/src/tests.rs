//! A recording written by [`crate::write`] and read back by [`crate::read`], against
//! hand-counted numbers.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use shared_types::{
    LimitKind, SampleHeader, TransitionReason, VehicleMotion, WatchdogState, WatchdogStatus,
};

use crate::channels::{by_topic, RECORDED};
use crate::read::RecordingFile;
use crate::write::{Recording, RunInfo};

fn index(topic: &str) -> usize {
    RECORDED
        .iter()
        .position(|c| c.service.name == topic)
        .unwrap()
}

fn header(sequence: u32, t_publish_ns: u64) -> SampleHeader {
    SampleHeader {
        sequence,
        t_publish_ns,
        tick: u64::from(sequence),
        ..SampleHeader::default()
    }
}

fn status(
    sequence: u32,
    t_ns: u64,
    state: WatchdogState,
    reason: TransitionReason,
) -> WatchdogStatus {
    WatchdogStatus {
        header: header(sequence, t_ns),
        state: state.code(),
        reason: reason.code(),
        fault_limit: u32::MAX,
        ..WatchdogStatus::default()
    }
}

/// 100 motions at 1 ms from one publisher with samples 41..=43 missing, 10 from a second
/// publisher; four watchdog statuses with two state changes and a fault; then read back.
fn recorded() -> (tempdir::Dir, std::path::PathBuf) {
    let dir = tempdir::Dir::new("recording");
    let path = dir.path.join("run.mcap");
    let info = RunInfo {
        prefix: "efds/test".into(),
        git_version: "v-test".into(),
        config_path: "rig.toml".into(),
        config_toml: "[pipeline]\ntick_period_us = 1000\n".into(),
        realtime_minus_monotonic_ns: 1_700_000_000_000_000_000,
        t_start_monotonic_ns: 1_000_000_000,
    };
    let file = std::fs::File::create(&path).unwrap();
    let mut recording = Recording::create(std::io::BufWriter::new(file), &info).unwrap();
    let motion = index("vehicle_motion");
    for sequence in (1..=100).filter(|s| !(41..=43).contains(s)) {
        let sample = VehicleMotion {
            header: header(sequence, 1_000_000_000 + u64::from(sequence) * 1_000_000),
            t_s: f64::from(sequence) * 1e-3,
            speed_m_s: 20.0,
            specific_force_head_m_s2: [-3.0, 0.5, 9.81],
            ..VehicleMotion::default()
        };
        recording.write(motion, 7, &sample).unwrap();
    }
    for sequence in 1..=10 {
        let sample = VehicleMotion {
            header: header(sequence, 1_200_000_000 + u64::from(sequence) * 1_000_000),
            speed_m_s: f64::NAN,
            ..VehicleMotion::default()
        };
        recording.write(motion, 9, &sample).unwrap();
    }
    let watchdog = index("watchdog_status");
    let ms = 1_000_000;
    let statuses = [
        status(
            1,
            1_000_000_000 + 10 * ms,
            WatchdogState::SoftStart,
            TransitionReason::StartCommand,
        ),
        status(
            2,
            1_000_000_000 + 500 * ms,
            WatchdogState::Active,
            TransitionReason::RampDone,
        ),
        status(
            3,
            1_000_000_000 + 501 * ms,
            WatchdogState::Active,
            TransitionReason::RampDone,
        ),
        WatchdogStatus {
            fault_limit: LimitKind::Spike.code(),
            limit_hits: {
                let mut hits = [0; shared_types::LIMIT_KIND_SLOTS];
                hits[LimitKind::Spike.code() as usize] = 2;
                hits
            },
            ..status(
                4,
                1_000_000_000 + 750 * ms,
                WatchdogState::Fault,
                TransitionReason::LimitFault,
            )
        },
    ];
    for s in &statuses {
        recording.write(watchdog, 3, s).unwrap();
    }
    let counts = recording.counts();
    assert_eq!(counts[motion].messages, 107);
    assert_eq!(counts[motion].missed, 3);
    assert_eq!(counts[motion].publishers, 2);
    recording.finish(Some("{\"clean\": false}"), None).unwrap();
    (dir, path)
}

mod tempdir {
    /// A private directory, removed when dropped.
    pub struct Dir {
        pub path: std::path::PathBuf,
    }
    impl Dir {
        pub fn new(tag: &str) -> Self {
            let path = std::env::temp_dir().join(format!(
                "efds-recording-test-{tag}-{}-{:?}",
                std::process::id(),
                std::thread::current().id()
            ));
            std::fs::create_dir_all(&path).unwrap();
            Self { path }
        }
    }
    impl Drop for Dir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.path);
        }
    }
}

#[test]
fn a_recording_reads_back_with_its_counts_misses_and_state_changes() {
    let (_dir, path) = recorded();
    let file = RecordingFile::open(&path).unwrap();
    let summary = file.summary().unwrap();
    assert_eq!(summary.messages, 111);
    assert_eq!(summary.missed_total, Some(3));
    assert_eq!(summary.stopped_early, None);
    let motion = summary
        .channels
        .iter()
        .find(|c| c.topic == "/vehicle_motion")
        .unwrap();
    assert_eq!((motion.messages, motion.missed), (107, Some(3)));
    assert_eq!(motion.schema, "efds::VehicleMotion.v3");
    // Every service is a channel, also those without messages.
    assert_eq!(summary.channels.len(), RECORDED.len());
    // First message at 1.001 s (motion 1), last at 1.750 s (the fault status).
    assert!(
        (summary.duration_s - 0.749).abs() < 1e-9,
        "{}",
        summary.duration_s
    );
    assert_eq!(summary.initial_state.as_deref(), Some("soft-start"));
    let changes: Vec<(f64, &str, &str, &str, Option<&str>)> = summary
        .state_changes
        .iter()
        .map(|c| {
            (
                c.t_s,
                c.from.as_str(),
                c.to.as_str(),
                c.reason.as_str(),
                c.fault_limit.as_deref(),
            )
        })
        .collect();
    assert_eq!(changes.len(), 2, "{changes:?}");
    assert!((changes[0].0 - 0.5).abs() < 1e-9);
    assert_eq!(
        (changes[0].1, changes[0].2, changes[0].3),
        ("soft-start", "active", "ramp-done")
    );
    assert!((changes[1].0 - 0.75).abs() < 1e-9);
    assert_eq!((changes[1].2, changes[1].4), ("fault", Some("spike")));
    assert_eq!(summary.limit_hits.get("spike"), Some(&2));
    assert_eq!(
        summary.run.get("git_version").map(String::as_str),
        Some("v-test")
    );
    assert_eq!(
        file.attachment("config.toml").unwrap().unwrap(),
        b"[pipeline]\ntick_period_us = 1000\n"
    );
    assert_eq!(
        file.attachment("report.json").unwrap().unwrap(),
        b"{\"clean\": false}"
    );
}

#[test]
fn samples_decode_as_their_type_and_nan_is_counted_not_invented() {
    let (_dir, path) = recorded();
    let file = RecordingFile::open(&path).unwrap();
    let (motions, undecodable) = file.samples::<VehicleMotion>("vehicle_motion").unwrap();
    // The topic's own form finds the same samples.
    let (again, _) = file.samples::<VehicleMotion>("/vehicle_motion").unwrap();
    assert_eq!(again.len(), motions.len());
    // The second publisher's NaN speeds are JSON null: they do not decode.
    assert_eq!((motions.len(), undecodable), (97, 10));
    assert_eq!(motions[0].specific_force_head_m_s2, [-3.0, 0.5, 9.81]);
    assert_eq!(motions[96].header.sequence, 100);
    assert!(file
        .samples::<VehicleMotion>("vehicle_motion_external")
        .is_err());
    assert!(by_topic("vehicle_motion").is_some());
}

#[test]
fn log_time_is_the_publish_time_on_the_wall_clock() {
    let (_dir, path) = recorded();
    let bytes = std::fs::read(&path).unwrap();
    let first = mcap::MessageStream::new(&bytes)
        .unwrap()
        .next()
        .unwrap()
        .unwrap();
    assert_eq!(first.publish_time, 1_001_000_000);
    assert_eq!(first.log_time, 1_700_000_000_000_000_000 + 1_001_000_000);
    assert_eq!(first.sequence, 1);
}

#[test]
fn csv_export_has_one_file_per_channel_with_a_column_per_field() {
    let (dir, path) = recorded();
    let file = RecordingFile::open(&path).unwrap();
    let out = dir.path.join("csv");
    let files = file.export_csv(&out).unwrap();
    assert_eq!(files.len(), 2);
    let text = std::fs::read_to_string(out.join("vehicle_motion.csv")).unwrap();
    let mut lines = text.lines();
    let names: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(names[0], "t_s");
    let fx = names
        .iter()
        .position(|n| *n == "specific_force_head_m_s2.0")
        .unwrap();
    let speed = names.iter().position(|n| *n == "speed_m_s").unwrap();
    let first: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(first.len(), names.len());
    assert_eq!(first[0], "0.001000");
    assert_eq!(first[fx], "-3.0");
    assert_eq!(first[speed], "20.0");
    let last: Vec<&str> = text.lines().last().unwrap().split(',').collect();
    assert_eq!(last[speed], "", "NaN is an empty cell");
    assert_eq!(text.lines().count(), 1 + 107);
}

#[test]
fn a_file_that_is_not_mcap_is_refused_by_name() {
    let dir = tempdir::Dir::new("bad");
    let path = dir.path.join("not.mcap");
    std::fs::write(&path, b"hello").unwrap();
    let err = RecordingFile::open(&path).err().unwrap().to_string();
    assert!(
        err.contains("not.mcap") && err.contains("not a readable MCAP"),
        "{err}"
    );
}
