//! What the replay CLI tests share: a fresh temporary directory and a run of the binary.

#![allow(dead_code)] // each test file uses its own part of it

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use efds_config::input::{InputSourceKind, Scenario};
use efds_config::Config;
use efds_replay::{run, MotionSource, ReplayOptions, ReplayRun};

/// The default config driving the scripted `scenario`, changed by `adjust`.
pub fn scripted_config(scenario: &str, adjust: impl FnOnce(&mut Config)) -> Config {
    let mut config = Config::default();
    config.input.source = InputSourceKind::Scripted;
    config.input.scenario = Scenario::from_name(scenario).expect("a scenario name");
    adjust(&mut config);
    config.validate().expect("valid config");
    config
}

/// The offline pipeline (input → vehicle → MCA → IK → watchdog) of `config` for
/// `duration_s`, in this process; the run and its trace CSV.
pub fn run_pipeline(config: &Config, duration_s: f64) -> (ReplayRun, String) {
    let mut trace = Vec::new();
    let run = run(
        config,
        MotionSource::Pipeline { csv_text: None },
        &ReplayOptions::default(),
        duration_s,
        &mut trace,
    )
    .expect("replay runs");
    (run, String::from_utf8(trace).expect("UTF-8 trace"))
}

/// An empty directory `efds-replay-{group}-{tag}-{pid}` under the system's temp dir.
pub fn temp_dir(group: &str, tag: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("efds-replay-{group}-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// `replay ARGS --out OUT`.
pub fn replay(args: &[&str], out: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_replay"))
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .expect("replay runs")
}
