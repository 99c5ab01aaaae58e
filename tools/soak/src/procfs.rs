//! The supervisor's children and their resident memory, from `/proc`.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

/// One process's memory, kB (as `/proc/PID/status` gives it).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Memory {
    /// The process id.
    pub pid: u32,
    /// Resident set size now (`VmRSS`), kB.
    pub rss_kb: u64,
    /// Peak resident set size (`VmHWM`), kB.
    pub peak_kb: u64,
}

/// The parent pid in the text of `/proc/PID/stat` (the field after the state, after the
/// command in parentheses, which may itself contain spaces and parentheses).
pub fn parent_pid(stat: &str) -> Option<u32> {
    let after_command = &stat[stat.rfind(')')? + 1..];
    after_command.split_whitespace().nth(1)?.parse().ok()
}

/// A `kB` value of `/proc/PID/status`, e.g. `VmRSS:\t  1234 kB`.
pub fn status_kb(status: &str, key: &str) -> Option<u64> {
    status
        .lines()
        .find_map(|line| line.strip_prefix(key)?.strip_prefix(':'))
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|value| value.parse().ok())
}

/// The memory of process `pid`, if it exists.
pub fn memory(pid: u32) -> Option<Memory> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    Some(Memory {
        pid,
        rss_kb: status_kb(&status, "VmRSS")?,
        peak_kb: status_kb(&status, "VmHWM").unwrap_or(0),
    })
}

/// The children of `parent` by command name (`/proc/PID/comm`).
pub fn children(parent: u32) -> BTreeMap<String, u32> {
    let mut found = BTreeMap::new();
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return found;
    };
    for entry in entries.flatten() {
        let Some(pid) = entry
            .file_name()
            .to_str()
            .and_then(|n| n.parse::<u32>().ok())
        else {
            continue;
        };
        let dir = Path::new("/proc").join(pid.to_string());
        let is_child = std::fs::read_to_string(dir.join("stat"))
            .ok()
            .and_then(|stat| parent_pid(&stat))
            == Some(parent);
        if !is_child {
            continue;
        }
        if let Ok(comm) = std::fs::read_to_string(dir.join("comm")) {
            found.insert(comm.trim().to_string(), pid);
        }
    }
    found
}

/// The memory of `supervisor` and of each of its children.
pub fn pipeline_memory(supervisor: u32) -> BTreeMap<String, Memory> {
    let mut all: BTreeMap<String, Memory> = children(supervisor)
        .into_iter()
        .filter_map(|(name, pid)| Some((name, memory(pid)?)))
        .collect();
    if let Some(own) = memory(supervisor) {
        all.insert("supervisor".into(), own);
    }
    all
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn stat_and_status_fields() {
        assert_eq!(parent_pid("42 (plc-sim) S 17 42 42 0 -1"), Some(17));
        assert_eq!(parent_pid("42 (a) b) (c) R 9 1"), Some(9));
        assert_eq!(parent_pid("garbage"), None);
        let status = "Name:\tvehicle\nVmHWM:\t   2048 kB\nVmRSS:\t   1024 kB\n";
        assert_eq!(status_kb(status, "VmRSS"), Some(1024));
        assert_eq!(status_kb(status, "VmHWM"), Some(2048));
        assert_eq!(status_kb(status, "VmSwap"), None);
    }

    #[test]
    fn this_process_and_its_child_are_found() {
        let own = memory(std::process::id()).unwrap();
        assert!(own.rss_kb > 0);
        let mut child = std::process::Command::new("sleep")
            .arg("5")
            .spawn()
            .unwrap();
        let mut found = None;
        for _ in 0..50 {
            found = children(std::process::id()).get("sleep").copied();
            if found.is_some() {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        assert_eq!(found, Some(child.id()));
        assert!(pipeline_memory(std::process::id()).contains_key("sleep"));
        child.kill().unwrap();
        child.wait().unwrap();
    }
}
