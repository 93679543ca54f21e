//! The values several subcommands accept: which gait, which start.

use clap::ValueEnum;
use leg_agent::GaitMode;
use leg_agent::gaits::PeriodicGait;
use supervisor::run::setup::InitialPose;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum GaitChoice {
    /// Free gait: the local rules coordinate the legs.
    Free,
    Tripod,
    Tetrapod,
    Pentapod,
}

impl GaitChoice {
    pub fn mode(self) -> GaitMode {
        match self {
            GaitChoice::Free => GaitMode::Free,
            GaitChoice::Tripod => GaitMode::Periodic(PeriodicGait::Tripod),
            GaitChoice::Tetrapod => GaitMode::Periodic(PeriodicGait::Tetrapod),
            GaitChoice::Pentapod => GaitMode::Periodic(PeriodicGait::Pentapod),
        }
    }

    pub fn name(self) -> String {
        format!("{self:?}").to_lowercase()
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum InitChoice {
    /// Periodic gaits: feet where the phase table puts them; free gait: mid-stride.
    Nominal,
    /// Feet at random positions between PEP and AEP (seeded).
    Random,
}

impl InitChoice {
    pub fn pose(self) -> InitialPose {
        match self {
            InitChoice::Nominal => InitialPose::Nominal,
            InitChoice::Random => InitialPose::Random,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            InitChoice::Nominal => "nominal",
            InitChoice::Random => "random",
        }
    }
}
