//! Starting, watching, stopping and reaping the child processes.

use std::ffi::OsString;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use shared_types::StageId;

/// A process to start.
#[derive(Debug, Clone)]
pub struct ChildSpec {
    name: String,
    path: PathBuf,
    args: Vec<OsString>,
    report_path: Option<PathBuf>,
    quiet_stdout: bool,
}

fn binary(bin_dir: &Path, name: &str) -> anyhow::Result<PathBuf> {
    let path = bin_dir.join(name);
    if !path.is_file() {
        bail!(
            "missing binary `{name}`: expected it at {} (build the workspace with `cargo build --release`, or pass --bin-dir)",
            path.display()
        );
    }
    Ok(path)
}

impl ChildSpec {
    /// A stage process.
    pub fn stage(
        bin_dir: &Path,
        stage: StageId,
        config: Option<&Path>,
        prefix: &str,
    ) -> anyhow::Result<Self> {
        let name = stage.as_str();
        let mut args: Vec<OsString> = Vec::new();
        if let Some(config) = config {
            args.push("--config".into());
            args.push(config.as_os_str().to_owned());
        }
        args.push("--prefix".into());
        args.push(prefix.into());
        // The stage arms its own parent-death signal with this pid (after exec, so that
        // it holds with file capabilities too) and parks before it leaves.
        args.push("--supervisor-pid".into());
        args.push(std::process::id().to_string().into());
        Ok(Self {
            name: name.to_string(),
            path: binary(bin_dir, name)?,
            args,
            report_path: None,
            quiet_stdout: false,
        })
    }

    /// The PLC simulator, with its report written to a private temporary file.
    pub fn plc_sim(bin_dir: &Path, config: Option<&Path>) -> anyhow::Result<Self> {
        let report_path =
            std::env::temp_dir().join(format!("efds-plc-sim-{}.json", std::process::id()));
        let mut args: Vec<OsString> = Vec::new();
        if let Some(config) = config {
            args.push("--config".into());
            args.push(config.as_os_str().to_owned());
        }
        args.push("--report".into());
        args.push(report_path.as_os_str().to_owned());
        Ok(Self {
            name: "plc-sim".into(),
            path: binary(bin_dir, "plc-sim")?,
            args,
            report_path: Some(report_path),
            quiet_stdout: true,
        })
    }

    /// The recorder: records every service to `out` (MCAP); its summary goes to a
    /// private temporary file, and at the end it attaches `report_from` (the report the
    /// supervisor writes just before it stops the recorder).
    pub fn recorder(
        bin_dir: &Path,
        config: Option<&Path>,
        prefix: &str,
        out: &Path,
        report_from: &Path,
    ) -> anyhow::Result<Self> {
        let summary =
            std::env::temp_dir().join(format!("efds-recorder-{}.json", std::process::id()));
        let mut args: Vec<OsString> = Vec::new();
        if let Some(config) = config {
            args.push("--config".into());
            args.push(config.as_os_str().to_owned());
        }
        for (flag, value) in [
            ("--prefix", prefix.as_ref()),
            ("--out", out.as_os_str()),
            ("--summary", summary.as_os_str()),
            ("--report-from", report_from.as_os_str()),
        ] {
            args.push(flag.into());
            args.push(value.to_owned());
        }
        Ok(Self {
            name: "recorder".into(),
            path: binary(bin_dir, "recorder")?,
            args,
            report_path: Some(summary),
            quiet_stdout: true,
        })
    }

    /// The live view (a Foxglove WebSocket server on `[recording] live_view_address`).
    pub fn live_view(bin_dir: &Path, config: Option<&Path>, prefix: &str) -> anyhow::Result<Self> {
        let mut args: Vec<OsString> = Vec::new();
        if let Some(config) = config {
            args.push("--config".into());
            args.push(config.as_os_str().to_owned());
        }
        args.push("--prefix".into());
        args.push(prefix.into());
        Ok(Self {
            name: "efds-live".into(),
            path: binary(bin_dir, "efds-live")?,
            args,
            report_path: None,
            quiet_stdout: true,
        })
    }

    /// Start it: in its own process group (a Ctrl-C at the terminal reaches only the
    /// supervisor, which parks before it stops the children), and with SIGTERM as its
    /// parent-death signal (if the supervisor is killed, plc-udp still sends park).
    pub fn spawn(&self) -> anyhow::Result<Child> {
        let mut command = Command::new(&self.path);
        command
            .args(&self.args)
            .stdin(Stdio::null())
            .process_group(0);
        if self.quiet_stdout {
            command.stdout(Stdio::null());
        }
        // SAFETY: the closure runs in the child between fork and exec and only calls
        // prctl, which is async-signal-safe.
        unsafe {
            command.pre_exec(|| {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
        let process = command
            .spawn()
            .with_context(|| format!("cannot start {}", self.path.display()))?;
        Ok(Child {
            name: self.name.clone(),
            pid: process.id(),
            process,
            exit: None,
            report_path: self.report_path.clone(),
            terminated_by_us: false,
            spec: self.clone(),
        })
    }
}

/// A started process.
#[derive(Debug)]
pub struct Child {
    /// Its binary name.
    pub name: String,
    /// Its process id.
    pub pid: u32,
    process: std::process::Child,
    exit: Option<ExitStatus>,
    report_path: Option<PathBuf>,
    terminated_by_us: bool,
    /// How it was started, to start it again.
    spec: ChildSpec,
}

impl Child {
    /// If the process has exited, a description of how; `None` while it runs.
    pub fn check_exit(&mut self) -> Option<String> {
        if self.exit.is_none() {
            if let Ok(Some(status)) = self.process.try_wait() {
                self.exit = Some(status);
            }
        }
        self.exit.map(|status| {
            format!(
                "process {} (pid {}) exited: {}",
                self.name,
                self.pid,
                describe(status)
            )
        })
    }

    /// Start the same process again (after it exited and was reaped).
    pub fn respawn(&self) -> anyhow::Result<Child> {
        self.spec.spawn()
    }

    /// SIGTERM, wait up to `grace`, then SIGKILL; always reaps.
    pub fn terminate(&mut self, grace: Duration) {
        if self.check_exit().is_some() {
            return;
        }
        self.terminated_by_us = true;
        if let Ok(pid) = i32::try_from(self.pid) {
            // SAFETY: kill with a pid we spawned and have not reaped yet.
            unsafe {
                libc::kill(pid, libc::SIGTERM);
            }
        }
        let deadline = Instant::now() + grace;
        while Instant::now() < deadline {
            if self.check_exit().is_some() {
                return;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        eprintln!(
            "supervisor: {} did not stop on SIGTERM within {:?}: killing it",
            self.name, grace
        );
        let _ = self.process.kill();
        if let Ok(status) = self.process.wait() {
            self.exit = Some(status);
        }
    }

    /// How it ended, for the report: "ok", "exit code N", "signal N", or "running".
    pub fn exit_text(&self) -> String {
        match self.exit {
            None => "running".into(),
            Some(status) if status.success() => "ok".into(),
            Some(status) => describe(status),
        }
    }

    /// True when it ended with exit code 0.
    pub fn exited_ok(&self) -> bool {
        self.exit.is_some_and(|s| s.success())
    }

    /// The JSON report it wrote, if any.
    pub fn read_report(&self) -> Option<String> {
        let path = self.report_path.as_ref()?;
        let text = std::fs::read_to_string(path).ok()?;
        let _ = std::fs::remove_file(path);
        Some(text)
    }
}

fn describe(status: ExitStatus) -> String {
    match (status.code(), status.signal()) {
        (Some(0), _) => "ok".into(),
        (Some(code), _) => format!("exit code {code}"),
        (None, Some(signal)) => format!("signal {signal}"),
        _ => "unknown".into(),
    }
}
