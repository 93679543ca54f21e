//! The summary's `restarts`: every fault of a run's fault log and how the gait healed from it.
//! The log says when each agent went down and came back; the gait record says when the legs
//! stepped steadily again, measured from the new incarnation's first command (a restart) or
//! from the fault itself (a stop too short to take the agent down).

use std::collections::BTreeMap;

use body_agent::gait_analysis::{GaitRecorder, last_steady_again};
use schemas::LegId;
use serde::{Deserialize, Serialize};

use crate::run::supervision::{FaultCause, FaultLog, FaultRecord, LossReason};

/// How a fault ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    /// Down, then a new incarnation.
    Restarted,
    /// A stop shorter than the hang deadline: no restart.
    Delay,
    /// Not back by the end of the run.
    Down,
    /// Lost for good (a `lose:` fault, or its own restart intensity): never restarted.
    Lost,
}

impl Outcome {
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Restarted => "restarted",
            Outcome::Delay => "delay",
            Outcome::Down => "down",
            Outcome::Lost => "lost",
        }
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One fault, as the summary reports it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RestartEntry {
    /// The agent: `L1` ... `R3` or `body`.
    pub leg: String,
    pub fault: FaultCause,
    pub outcome: Outcome,
    /// Simulation time the fault acted at (s).
    pub at_s: Option<f64>,
    /// Wall time from the signal until the supervisor knew (ms; multi-process only).
    pub detected_after_ms: Option<f64>,
    /// Wall time from the signal until the new incarnation's first command (ms).
    pub restarted_after_ms: Option<f64>,
    /// Simulation time without a command from that agent (s).
    pub down_s: f64,
    /// From the new incarnation's first command (a delay: from the fault).
    #[serde(flatten)]
    pub healing: Healing,
}

/// One entry per fault of `log`, for a run of `end_s` seconds whose gait `gait` recorded.
/// Reconvergence is measured from the new incarnation's first command (or, for a delay, the
/// fault's tick) to the next fault's tick (or the end of the run).
pub fn restart_entries(log: &FaultLog, gait: &GaitRecorder, end_s: f64, control_period: f64) -> Vec<RestartEntry> {
    let mut fault_times: Vec<f64> = log.records().iter().filter_map(|r| r.at_tick).map(|t| t as f64 * control_period).collect();
    fault_times.sort_by(f64::total_cmp);
    log.records()
        .iter()
        .map(|record| {
            // A join at the end or after it never happened: the agent stayed down.
            let join_s = record.window.and_then(|w| w.join).map(|j| j as f64 * control_period).filter(|&join| join < end_s - 1e-9);
            let healing_from = match record.window {
                Some(_) => join_s,
                None => record.at_tick.map(|t| t as f64 * control_period),
            };
            let healing = match healing_from {
                Some(from) => Healing::after(gait, from, fault_times.iter().copied().find(|&t| t > from).unwrap_or(end_s)),
                None => Healing::never(),
            };
            entry(record, join_s, end_s, control_period, healing)
        })
        .collect()
}

/// A leg lost for good, as the summary's `lost_legs` reports it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LostLeg {
    pub leg: String,
    /// Simulation time it was lost at (s).
    pub at_s: Option<f64>,
    /// `lose` (a `lose:` fault) or `agent_restart_intensity` (it went down once more than
    /// `supervision.agent_max_restarts` allows within `supervision.restart_window`).
    pub why: String,
}

/// The lost legs among `entries`, in the order they were lost.
pub fn lost_legs(entries: &[RestartEntry]) -> Vec<LostLeg> {
    let lost = entries.iter().filter(|e| e.outcome == Outcome::Lost);
    lost.map(|e| LostLeg { leg: e.leg.clone(), at_s: e.at_s, why: LossReason::of(e.fault).as_str().into() }).collect()
}

/// How the gait healed from a disturbance: when it, and each leg, stepped steadily again.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Healing {
    /// Simulation time from the disturbance until the gait was steady again (s), `None` if
    /// it was not before the next fault or the end.
    pub reconverged_after_s: Option<f64>,
    /// The same in steady step periods (the run's median step period).
    #[serde(default)]
    pub reconverged_after_cycles: Option<f64>,
    /// Per leg, when it stepped steadily again, on the same clock (`None`: not before the
    /// next fault or the end).
    #[serde(default)]
    pub legs_steady_again_s: BTreeMap<String, Option<f64>>,
}

impl Healing {
    /// How the gait `gait` recorded healed from a disturbance at `from`, before `until` (the
    /// next disturbance or the end).
    pub fn after(gait: &GaitRecorder, from: f64, until: f64) -> Healing {
        let legs = gait.legs_steady_again(from, until);
        let reconverged_after_s = last_steady_again(&legs);
        Healing {
            reconverged_after_s,
            reconverged_after_cycles: reconverged_after_s.zip(gait.median_period()).map(|(s, period)| s / period),
            legs_steady_again_s: LegId::ALL.into_iter().map(|leg| (leg.to_string(), legs[leg.index()])).collect(),
        }
    }

    /// No healing to measure: the agent was still down at the end.
    pub fn never() -> Healing {
        Healing {
            reconverged_after_s: None,
            reconverged_after_cycles: None,
            legs_steady_again_s: LegId::ALL.into_iter().map(|leg| (leg.to_string(), None)).collect(),
        }
    }

    /// When `leg` stepped steadily again (s after the disturbance).
    pub fn leg_steady_again(&self, leg: LegId) -> Option<f64> {
        self.legs_steady_again_s.get(leg.as_str()).copied().flatten()
    }
}

fn entry(record: &FaultRecord, join_s: Option<f64>, end_s: f64, control_period: f64, healing: Healing) -> RestartEntry {
    let ms = |from: Option<u64>, to: Option<u64>| match (from, to) {
        (Some(from), Some(to)) if to >= from => Some((to - from) as f64 / 1e6),
        _ => None,
    };
    RestartEntry {
        leg: record.agent.to_string(),
        fault: record.fault,
        outcome: match (record.window, join_s) {
            (None, _) => Outcome::Delay,
            (Some(window), _) if window.lost => Outcome::Lost,
            (Some(_), Some(_)) => Outcome::Restarted,
            (Some(_), None) => Outcome::Down,
        },
        at_s: record.at_tick.map(|t| t as f64 * control_period),
        detected_after_ms: ms(record.signal_ns, record.detected_ns),
        restarted_after_ms: ms(record.signal_ns, record.first_command_ns),
        down_s: match (record.window, join_s) {
            (Some(window), Some(join)) => join - window.from as f64 * control_period,
            (Some(window), None) => end_s - window.from as f64 * control_period,
            (None, _) => 0.0,
        },
        healing,
    }
}

#[cfg(test)]
mod tests {
    use schemas::{AgentId, DownCause, DownWindow, LegId};

    use super::*;
    use crate::run::faults::FaultKind;

    const L2: AgentId = AgentId::Leg(LegId::L2);

    #[test]
    fn each_fault_becomes_an_entry_saying_how_it_ended() {
        let mut log = FaultLog::default();
        log.injected(L2, FaultKind::Kill, Some(100), Some(1_000_000));
        log.detected(L2, 1_300_000);
        log.went_down(DownWindow { agent: L2, from: 100, join: Some(150), cause: DownCause::Dead, lost: false }, None);
        log.commanded(L2, 150, 9_000_000);
        log.injected(AgentId::Leg(LegId::R1), FaultKind::Stop { seconds: 0.01 }, Some(300), None);
        log.went_down(DownWindow { agent: AgentId::Body, from: 500, join: None, cause: DownCause::Hung, lost: false }, Some(5));
        let entries = restart_entries(&log, &GaitRecorder::new(), 4.0, 0.005);
        let kill = &entries[0];
        assert_eq!((kill.fault, kill.outcome, kill.at_s), (FaultCause::Kill, Outcome::Restarted, Some(0.5)));
        assert_eq!((kill.detected_after_ms, kill.restarted_after_ms), (Some(0.3), Some(8.0)));
        assert!((kill.down_s - 0.25).abs() < 1e-12);
        assert_eq!((entries[1].fault, entries[1].outcome, entries[1].down_s), (FaultCause::Stop, Outcome::Delay, 0.0));
        assert_eq!((entries[2].fault, entries[2].outcome), (FaultCause::Hang, Outcome::Down));
        assert!((entries[2].down_s - 1.5).abs() < 1e-12, "down from 2.5 s to the end at 4 s");
        let json = serde_json::to_value(&entries[0]).unwrap();
        assert_eq!((json["fault"].as_str(), json["outcome"].as_str()), (Some("kill"), Some("restarted")));
    }
}
