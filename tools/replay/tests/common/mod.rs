//! What the replay CLI tests share: a fresh temporary directory and a run of the binary.

#![allow(dead_code)] // each test file uses its own part of it

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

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
