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
}

impl StageContext {
    /// The service prefix.
    pub fn prefix(&self) -> &str {
        &self.config.pipeline.service_prefix
    }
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
    Ok(StageContext {
        stage,
        config,
        node,
        shutdown,
        placement,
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
