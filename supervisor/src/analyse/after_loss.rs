//! How the robot walks once a leg is lost for good: from the first tick whose health says a
//! leg is `lost` to the end, its speed, the loaded feet's static stability, the share of
//! ticks whose margin is at least [`WIDE_MARGIN`], and whether the body touched the ground
//! or fell: the figures a walk on fewer legs is judged by (`docs/faults.md`, "A leg lost
//! for good").

use body_agent::stability::StabilityRecord;
use schemas::{AgentStatus, LegId};
use serde::{Deserialize, Serialize};

use crate::tick::TickMessages;

/// The margin (m) a walk on fewer legs should keep on nearly every tick.
pub const WIDE_MARGIN: f64 = 0.01;

/// The figures after the first loss of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AfterLoss {
    /// The first tick whose health said a leg was lost (s): the tick after its loss.
    pub from_s: f64,
    /// The legs lost by the end, in leg order.
    pub lost_legs: Vec<String>,
    /// Forward speed from then to the end, along the run's start heading (m/s).
    pub speed_mps: f64,
    /// The loaded feet's margin from then on: least, share below zero, ticks with fewer than
    /// three loaded feet.
    pub min_margin_m: Option<f64>,
    pub below_zero_fraction: f64,
    pub fewer_than_three_loaded_feet_ticks: u64,
    /// Share of the ticks from then on whose loaded feet's margin was at least 1 cm.
    pub margin_at_least_1cm_fraction: f64,
    pub body_ground_contact: bool,
}

/// Accumulates [`AfterLoss`] tick by tick.
#[derive(Debug, Clone, Default)]
pub struct AfterLossRecorder {
    /// (time, forward position) at the first tick with a lost leg, and at the latest.
    from: Option<(f64, f64)>,
    latest: (f64, f64),
    lost: [bool; 6],
    loaded: StabilityRecord,
    wide_ticks: u64,
    body_ground_contact: bool,
}

impl AfterLossRecorder {
    /// One tick at `time` with the body `forward` along the start heading (m) and the loaded
    /// feet's margin `margin` (`None`: no polygon).
    pub fn record(&mut self, tick: &TickMessages, time: f64, forward: f64, margin: Option<f64>) {
        if let Some(health) = tick.health {
            for leg in LegId::ALL {
                self.lost[leg.index()] |= AgentStatus::from(health.status[leg.index()]) == AgentStatus::Lost;
            }
        }
        if !self.lost.contains(&true) {
            return;
        }
        self.from.get_or_insert((time, forward));
        self.latest = (time, forward);
        self.loaded.record(margin);
        self.wide_ticks += u64::from(margin.is_some_and(|m| m >= WIDE_MARGIN));
        self.body_ground_contact |= tick.body_state.body_ground_contact;
    }

    /// The figures, if a leg was lost.
    pub fn figures(&self) -> Option<AfterLoss> {
        let (from_s, from_forward) = self.from?;
        let (to_s, to_forward) = self.latest;
        Some(AfterLoss {
            from_s,
            lost_legs: LegId::ALL.into_iter().filter(|leg| self.lost[leg.index()]).map(|leg| leg.to_string()).collect(),
            speed_mps: if to_s > from_s { (to_forward - from_forward) / (to_s - from_s) } else { 0.0 },
            min_margin_m: self.loaded.min_margin,
            below_zero_fraction: self.loaded.below_zero_fraction(),
            fewer_than_three_loaded_feet_ticks: self.loaded.fewer_than_three_feet,
            margin_at_least_1cm_fraction: if self.loaded.ticks == 0 { 0.0 } else { self.wide_ticks as f64 / self.loaded.ticks as f64 },
            body_ground_contact: self.body_ground_contact,
        })
    }
}
