#![allow(clippy::expect_used)] // a test asserts by panicking
//! `replay --trace none --no-plots`: no trace file and no PNGs, the same metrics.json
//! byte for byte and the same summary as the default run with the CSV and the plots; a
//! bad `--trace` is named. In the library, `TraceFormat::None` writes nothing and
//! records and sums up the same run.

mod common;

use efds_config::input::{InputSourceKind, Scenario};
use efds_config::Config;
use efds_replay::{run, MotionSource, ReplayOptions, TraceFormat};

/// The summary lines that do not depend on the outputs chosen: the platform and watchdog
/// line and the cue-quality line without its path.
fn stable_lines(stdout: &[u8]) -> Vec<String> {
    String::from_utf8_lossy(stdout)
        .lines()
        .filter(|l| l.starts_with("replay: max platform") || l.contains("delay pitch"))
        .map(|l| l.split(" -> ").next().unwrap_or(l).to_string())
        .collect()
}

#[test]
fn without_the_csv_and_the_plots_the_metrics_are_byte_identical() {
    let dir = common::temp_dir("trace", "cli");
    let (full, fast) = (dir.join("full"), dir.join("fast"));
    let scenario = ["--scenario", "double-lane-change", "--duration", "12"];
    let with_csv = common::replay(&scenario, &full);
    assert!(
        with_csv.status.success(),
        "{}",
        String::from_utf8_lossy(&with_csv.stderr)
    );
    let mut args = scenario.to_vec();
    args.extend(["--trace", "none", "--no-plots"]);
    let without = common::replay(&args, &fast);
    assert!(
        without.status.success(),
        "{}",
        String::from_utf8_lossy(&without.stderr)
    );

    assert!(full.join("trace.csv").exists());
    assert!(
        !fast.join("trace.csv").exists(),
        "--trace none wrote a trace"
    );
    for png in efds_replay::plots::PLOT_FILES {
        assert!(!fast.join(png).exists(), "--no-plots wrote {png}");
    }
    let a = std::fs::read(full.join("metrics.json")).expect("metrics with the csv");
    let b = std::fs::read(fast.join("metrics.json")).expect("metrics without the csv");
    assert!(!a.is_empty());
    assert!(a == b, "metrics.json differs with --trace none --no-plots");
    let (lines_a, lines_b) = (
        stable_lines(&with_csv.stdout),
        stable_lines(&without.stdout),
    );
    assert_eq!(lines_a.len(), 2, "{lines_a:?}");
    assert_eq!(lines_a, lines_b);
    let stdout = String::from_utf8_lossy(&without.stdout);
    assert!(stdout.contains("x real time"), "{stdout}");
    assert!(stdout.contains("no trace (--trace none)"), "{stdout}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_unknown_trace_format_is_named_with_the_allowed_ones() {
    let dir = common::temp_dir("trace", "bad");
    let output = common::replay(
        &["--scenario", "braking", "--duration", "1", "--trace", "bin"],
        &dir,
    );
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("\"bin\"") && stderr.contains("csv or none"),
        "{stderr}"
    );
    assert!(!dir.join("trace.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn trace_none_writes_nothing_and_records_the_same_run() {
    let mut config = Config::default();
    config.input.source = InputSourceKind::Scripted;
    config.input.scenario = Scenario::from_name("braking").expect("a scenario");
    config.validate().expect("valid config");
    let replay_with = |trace: TraceFormat| {
        let options = ReplayOptions {
            trace,
            ..ReplayOptions::default()
        };
        let mut out = Vec::new();
        let run = run(
            &config,
            MotionSource::Pipeline { csv_text: None },
            &options,
            3.0,
            &mut out,
        )
        .expect("replay runs");
        (run, out)
    };
    let (with_csv, csv) = replay_with(TraceFormat::Csv);
    let (without, nothing) = replay_with(TraceFormat::None);
    assert_eq!(csv.iter().filter(|b| **b == b'\n').count(), 3001);
    assert!(nothing.is_empty(), "{} bytes", nothing.len());
    assert_eq!(with_csv.summary.ticks, 3000);
    assert_eq!(with_csv.recording.as_ref().map(|r| r.t_s.len()), Some(3000));
    assert!(with_csv == without, "the runs differ");
}
