//! The arguments every stage process takes, and the common start-up of a stage.

use std::path::PathBuf;

use anyhow::Context;
use efds_config::Config;
use iceoryx2::node::Node;
use shared_types::StageId;

use crate::placement::{apply_placement, lock_memory, PlacementOutcome};
use crate::ports::{create_node, quiet_iceoryx2_logging, Ipc};
use crate::signals::ShutdownFlag;

/// Arguments of every stage process (`input`, `vehicle`, `mca`, `ik`, `watchdog`, `plc-udp`).
#[derive(Debug, Clone, clap::Args)]
pub struct StageArgs {
    /// The config file (TOML). Without it, the built-in defaults (= config/default.toml).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Override `[pipeline] service_prefix`, so that several pipelines never collide.
    #[arg(long, value_name = "PREFIX")]
    pub prefix: Option<String>,
    /// The supervisor that started this stage (the supervisor passes its own pid). The
    /// stage then notices the supervisor's death (parent-death signal, and its parent
    /// pid checked against the race of a parent that died before that was set up).
    #[arg(long, value_name = "PID")]
    pub supervisor_pid: Option<u32>,
}

/// Load the config named by the arguments (or the defaults) and apply the prefix override.
pub fn load_config(
    config: Option<&std::path::Path>,
    prefix: Option<&str>,
) -> anyhow::Result<Config> {
    let mut config = match config {
        Some(path) => Config::load(path)?,
        None => Config::default(),
    };
    if let Some(prefix) = prefix {
        config.pipeline.service_prefix = prefix.to_string();
        config.pipeline.validate().context("invalid --prefix")?;
    }
    Ok(config)
}

/// What a stage has once it started: its config, node, stop flag and placement.
pub struct StageContext {
    /// Which stage.
    pub stage: StageId,
    /// The whole validated config.
    pub config: Config,
    /// The iceoryx2 node of this process.
    pub node: Node<Ipc>,
    /// Set by SIGINT/SIGTERM.
    pub shutdown: ShutdownFlag,
    /// The CPU, policy and priority this process got.
    pub placement: PlacementOutcome,
    /// Set when the supervisor that started this stage died (never without
    /// `--supervisor-pid`).
    pub orphaned: ShutdownFlag,
    supervised: bool,
}

impl StageContext {
    /// The pipeline's services: its prefix, and whether it is a test rig with
    /// fault-injection publishers.
    pub fn prefix(&self) -> crate::ports::ServiceScope<'_> {
        crate::ports::ServiceScope::of(&self.config.pipeline)
    }

    /// True when a supervisor started this stage (`--supervisor-pid`).
    pub fn supervised(&self) -> bool {
        self.supervised
    }
}

/// Whether a stage parks before it leaves when its supervisor dies: the watchdog (it
/// drives its path to the middle first) and plc-udp (it carries that path to the PLC,
/// then parks the PLC when the watchdog has gone). Every other stage stops at once: it
/// moves nothing, and the watchdog parks on its silence.
pub fn outlives_supervisor(stage: StageId) -> bool {
    matches!(stage, StageId::Watchdog | StageId::PlcUdp)
}

/// Arrange to notice the death of the supervisor `supervisor_pid`: SIGUSR1 as the
/// parent-death signal, set here after `exec` (a parent-death signal set by the parent
/// before `exec` is cleared when the binary carries file capabilities or is set-id), then
/// the parent pid compared with the supervisor's, for a supervisor that died before the
/// signal was armed. `flags` are all set by that signal.
fn watch_supervisor(supervisor_pid: u32, flags: &[&ShutdownFlag]) -> anyhow::Result<()> {
    for flag in flags {
        flag.register_signal(signal_hook::consts::SIGUSR1)
            .context("cannot install the SIGUSR1 (supervisor death) handler")?;
    }
    // SAFETY: prctl with integer arguments has no memory effects.
    if unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGUSR1) } != 0 {
        return Err(std::io::Error::last_os_error()).context("cannot set the parent-death signal");
    }
    // SAFETY: getppid cannot fail and has no memory effects.
    let parent = unsafe { libc::getppid() };
    if u32::try_from(parent).ok() != Some(supervisor_pid) {
        eprintln!(
            "warning: the supervisor (pid {supervisor_pid}) is gone already (parent pid {parent})"
        );
        for flag in flags {
            flag.request();
        }
    }
    Ok(())
}

/// The common start of a stage: signals, config, memory locking, placement, node.
/// Everything that can fail fails here, before the loop.
pub fn start_stage(stage: StageId, args: &StageArgs) -> anyhow::Result<StageContext> {
    let shutdown = ShutdownFlag::install().context("cannot install SIGINT/SIGTERM handlers")?;
    let config = load_config(args.config.as_deref(), args.prefix.as_deref())?;
    quiet_iceoryx2_logging();
    let name = stage.as_str();
    if config.pipeline.lock_memory {
        lock_memory(name);
    }
    let placement_config = config
        .placement
        .for_process(name)
        .with_context(|| format!("no [placement.{name}] in the config"))?;
    let placement = apply_placement(name, placement_config);
    let node_name = format!("{}-{}", name, std::process::id());
    let node = create_node(&node_name)?;
    let orphaned = ShutdownFlag::manual();
    if let Some(pid) = args.supervisor_pid {
        if outlives_supervisor(stage) {
            watch_supervisor(pid, &[&orphaned])?;
        } else {
            watch_supervisor(pid, &[&orphaned, &shutdown])?;
        }
    }
    Ok(StageContext {
        stage,
        config,
        node,
        shutdown,
        placement,
        orphaned,
        supervised: args.supervisor_pid.is_some(),
    })
}

/// The end of every process's `main`: the error, if any, printed once with the process's
/// name and its causes, and the exit status (0 or 1).
pub fn exit_code(process: &str, result: anyhow::Result<()>) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("{process}: error: {err:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
