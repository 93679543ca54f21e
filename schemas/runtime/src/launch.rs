//! How an agent process is launched: the arguments every agent binary takes, defined once
//! for the binaries (which parse them) and the supervisor (which writes them).

use std::path::PathBuf;

use schemas::{Clock, Namespace, RobotDescription};

use crate::bus::RunPaths;

/// Where the run lives, how it keeps time, and which incarnation this process is.
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct AgentLaunch {
    /// The run's namespace (service names and shared-memory prefix).
    #[arg(long)]
    pub namespace: String,
    /// The run's private directory (robot description, iceoryx2 root).
    #[arg(long)]
    pub run_dir: PathBuf,
    /// Ticks in the run; the agent exits after the last one.
    #[arg(long)]
    pub ticks: u64,
    #[arg(long, default_value = "lockstep")]
    pub clock: Clock,
    /// Incarnation of this process (1 at the start, one more on every restart).
    #[arg(long, default_value_t = 1)]
    pub incarnation: u32,
    /// The first tick this incarnation acts on; earlier inputs are only remembered (a
    /// restarted agent connects one tick before it joins, so it has its inputs' history).
    #[arg(long, default_value_t = 0)]
    pub join_tick: u64,
}

impl AgentLaunch {
    pub fn run_paths(&self) -> Result<RunPaths, schemas::services::InvalidNamespace> {
        Ok(RunPaths::new(Namespace::new(&self.namespace)?, &self.run_dir))
    }

    /// The run's robot description.
    pub fn robot(&self, run: &RunPaths) -> Result<RobotDescription, schemas::ConfigError> {
        RobotDescription::load(&run.robot_config())
    }

    /// The command-line arguments that parse back into `self`.
    pub fn to_args(&self) -> Vec<String> {
        vec![
            "--namespace".into(),
            self.namespace.clone(),
            "--run-dir".into(),
            self.run_dir.display().to_string(),
            "--ticks".into(),
            self.ticks.to_string(),
            "--clock".into(),
            self.clock.as_str().into(),
            "--incarnation".into(),
            self.incarnation.to_string(),
            "--join-tick".into(),
            self.join_tick.to_string(),
        ]
    }
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;

    #[derive(Debug, Parser)]
    struct Binary {
        #[command(flatten)]
        launch: AgentLaunch,
    }

    #[test]
    fn written_arguments_parse_back() {
        let launch = AgentLaunch {
            namespace: "r1-2".into(),
            run_dir: "/tmp/hexapod-run-x".into(),
            ticks: 400,
            clock: Clock::Realtime,
            incarnation: 3,
            join_tick: 250,
        };
        let args = std::iter::once("agent".to_string()).chain(launch.to_args());
        assert_eq!(Binary::parse_from(args).launch, launch);
    }
}
