//! Supervision policy and accounting, the same for the multi-process run and the in-process
//! harness: the restart intensity (OTP-style: at most R restarts within T seconds of
//! simulation time, over all agents of the run) and the record of every fault, from the
//! signal to the new incarnation's first command, that becomes the summary's `restarts`.

use schemas::{AgentId, DownCause, DownWindow, Liveness, SupervisionSpec};
use serde::Serialize;

use crate::faults::FaultKind;
use crate::metrics::Metrics;

/// At most `max_restarts` restarts within any `window_ticks`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestartPolicy {
    pub max_restarts: u32,
    pub window_ticks: u64,
    window_s: f64,
    period: f64,
}

impl RestartPolicy {
    pub fn new(spec: &SupervisionSpec, control_period: f64) -> RestartPolicy {
        RestartPolicy {
            max_restarts: spec.max_restarts,
            window_ticks: (spec.restart_window / control_period).round() as u64,
            window_s: spec.restart_window,
            period: control_period,
        }
    }

    /// After `latest` went down: an error naming the agent and the policy if restarting it
    /// would exceed the intensity.
    pub fn check(&self, liveness: &Liveness, latest: &DownWindow) -> Result<(), String> {
        let since = latest.from.saturating_sub(self.window_ticks.saturating_sub(1));
        let recent = liveness.windows().iter().filter(|w| w.from >= since && w.from <= latest.from).count();
        if recent as u64 <= u64::from(self.max_restarts) {
            return Ok(());
        }
        Err(format!(
            "restart intensity exceeded: {} went down ({}) at {:.3} s, restart {recent} within {} s; the policy allows at most {} \
             (supervision.max_restarts = {} in supervision.restart_window = {} s of simulation time); the run was stopped",
            latest.agent,
            latest.cause.status().as_str(),
            latest.from as f64 * self.period,
            self.window_s,
            self.max_restarts,
            self.max_restarts,
            self.window_s
        ))
    }
}

/// One fault and how the system took it. Wall-clock instants are `CLOCK_MONOTONIC` ns
/// (multi-process runs only).
#[derive(Debug, Clone, PartialEq)]
pub struct FaultRecord {
    pub agent: AgentId,
    /// `kill` or `stop` (injected), `crash` (died unasked) or `hang` (missed the deadline
    /// unasked).
    pub fault: &'static str,
    /// The tick the fault acted at (a live fault: the tick the agent went down, if it did).
    pub at_tick: Option<u64>,
    pub signal_ns: Option<u64>,
    /// When the supervisor knew: the child reaped, or physics' hang note.
    pub detected_ns: Option<u64>,
    /// The new incarnation's first command.
    pub first_command_ns: Option<u64>,
    /// The down window it caused; `None`: only a delay.
    pub window: Option<DownWindow>,
}

/// Every fault of a run, in order.
#[derive(Debug, Clone, Default)]
pub struct FaultLog {
    records: Vec<FaultRecord>,
}

impl FaultLog {
    pub fn records(&self) -> &[FaultRecord] {
        &self.records
    }

    /// Faults that took an agent down as hung: each is a missed deadline.
    pub fn hangs(&self) -> u64 {
        self.records.iter().filter(|r| r.window.is_some_and(|w| w.cause == DownCause::Hung)).count() as u64
    }

    /// A fault was injected (`at_tick`: scheduled at that tick boundary; `None`: live).
    pub fn injected(&mut self, agent: AgentId, kind: FaultKind, at_tick: Option<u64>, signal_ns: Option<u64>) {
        self.records.push(FaultRecord {
            agent,
            fault: kind.as_str(),
            at_tick,
            signal_ns,
            detected_ns: None,
            first_command_ns: None,
            window: None,
        });
    }

    /// The newest record of `agent` still waiting for its down window.
    fn open(&mut self, agent: AgentId) -> Option<&mut FaultRecord> {
        self.records.iter_mut().rev().find(|r| r.agent == agent && r.window.is_none())
    }

    /// The supervisor knew of `agent`'s death or hang at `ns` (if it was not known yet).
    pub fn detected(&mut self, agent: AgentId, ns: u64) {
        if let Some(record) = self.open(agent).filter(|r| r.detected_ns.is_none()) {
            record.detected_ns = Some(ns);
        }
    }

    /// Physics took `window.agent` down: the newest injected fault of it caused that, or it
    /// failed by itself.
    pub fn went_down(&mut self, window: DownWindow, detected_ns: Option<u64>) {
        let unasked = match window.cause {
            DownCause::Dead => "crash",
            DownCause::Hung => "hang",
        };
        if self.open(window.agent).is_none() {
            self.records.push(FaultRecord {
                agent: window.agent,
                fault: unasked,
                at_tick: None,
                signal_ns: None,
                detected_ns: None,
                first_command_ns: None,
                window: None,
            });
        }
        let record = self.open(window.agent).expect("an open record exists now");
        record.at_tick.get_or_insert(window.from);
        if let Some(ns) = detected_ns {
            record.detected_ns.get_or_insert(ns);
        }
        record.window = Some(window);
    }

    /// Realtime: the open window of `agent` closed at `join`.
    pub fn joined(&mut self, agent: AgentId, join: u64) {
        if let Some(window) = self.records.iter_mut().rev().filter_map(|r| r.window.as_mut()).find(|w| w.agent == agent && w.join.is_none())
        {
            window.join = Some(join);
        }
    }

    /// `agent` sent a command at `tick`: the first of a new incarnation if it joins then.
    pub fn commanded(&mut self, agent: AgentId, tick: u64, publish_ns: u64) {
        for record in &mut self.records {
            if record.window.is_some_and(|w| w.agent == agent && w.join == Some(tick)) && record.first_command_ns.is_none() {
                record.first_command_ns = Some(publish_ns);
            }
        }
    }

    /// The summary's `restarts`: one entry per fault. Reconvergence is measured from the new
    /// incarnation's first command to the next fault's tick (or the end of the run).
    pub fn entries(&self, metrics: &Metrics, control_period: f64) -> Vec<RestartEntry> {
        let end = metrics.sim_time();
        let ms = |from: Option<u64>, to: Option<u64>| match (from, to) {
            (Some(from), Some(to)) if to >= from => Some((to - from) as f64 / 1e6),
            _ => None,
        };
        let mut fault_times: Vec<f64> = self.records.iter().filter_map(|r| r.at_tick).map(|t| t as f64 * control_period).collect();
        fault_times.sort_by(f64::total_cmp);
        self.records
            .iter()
            .map(|record| {
                let at_s = record.at_tick.map(|t| t as f64 * control_period);
                let join_s = record.window.and_then(|w| w.join).map(|j| j as f64 * control_period);
                let reconverged_after_s = join_s.and_then(|join| {
                    let until = fault_times.iter().copied().find(|&t| t > join).unwrap_or(end);
                    metrics.gait().reconvergence_time(join, until)
                });
                RestartEntry {
                    leg: record.agent.to_string(),
                    fault: record.fault,
                    outcome: match (record.window, join_s) {
                        (None, _) => "delay",
                        (Some(_), Some(_)) => "restarted",
                        (Some(_), None) => "down",
                    },
                    at_s,
                    detected_after_ms: ms(record.signal_ns, record.detected_ns),
                    restarted_after_ms: ms(record.signal_ns, record.first_command_ns),
                    down_s: match (record.window, join_s) {
                        (Some(window), Some(join)) => join - window.from as f64 * control_period,
                        (Some(window), None) => end - window.from as f64 * control_period,
                        (None, _) => 0.0,
                    },
                    reconverged_after_s,
                }
            })
            .collect()
    }
}

/// One fault, as the summary reports it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RestartEntry {
    /// The agent: `L1` ... `R3` or `body`.
    pub leg: String,
    pub fault: &'static str,
    /// `restarted` (down, then a new incarnation), `delay` (a stop shorter than the hang
    /// deadline: no restart), `down` (not back by the end of the run).
    pub outcome: &'static str,
    /// Simulation time the fault acted at (s).
    pub at_s: Option<f64>,
    /// Wall time from the signal until the supervisor knew (ms; multi-process only).
    pub detected_after_ms: Option<f64>,
    /// Wall time from the signal until the new incarnation's first command (ms).
    pub restarted_after_ms: Option<f64>,
    /// Simulation time without a command from that agent (s).
    pub down_s: f64,
    /// Simulation time from the new incarnation's first command until the gait was steady
    /// again (s), `None` if it was not before the next fault or the end.
    pub reconverged_after_s: Option<f64>,
}

#[cfg(test)]
mod tests {
    use schemas::LegId;

    use super::*;

    const L2: AgentId = AgentId::Leg(LegId::L2);

    #[test]
    fn the_restart_past_the_intensity_is_refused_naming_the_agent_and_the_policy() {
        let spec = SupervisionSpec { max_restarts: 2, restart_window: 1.0, ..SupervisionSpec::default() };
        let policy = RestartPolicy::new(&spec, 0.005);
        let mut liveness = Liveness::new();
        for from in [100, 150] {
            let window = liveness.mark_down(L2, from, Some(from + 10), DownCause::Dead);
            assert_eq!(policy.check(&liveness, &window), Ok(()));
        }
        let third = liveness.mark_down(AgentId::Body, 299, Some(309), DownCause::Hung);
        let error = policy.check(&liveness, &third).unwrap_err();
        assert!(error.contains("body") && error.contains("at most 2") && error.contains("1 s"), "{error}");
        // A window later the old restarts no longer count.
        let later = liveness.mark_down(L2, 400, Some(410), DownCause::Dead);
        assert_eq!(policy.check(&liveness, &later), Ok(()));
    }

    #[test]
    fn a_fault_is_followed_from_the_signal_to_the_new_incarnations_first_command() {
        let mut log = FaultLog::default();
        log.injected(L2, FaultKind::Kill, Some(100), Some(1_000_000));
        log.detected(L2, 1_300_000);
        let window = DownWindow { agent: L2, from: 100, join: Some(150), cause: DownCause::Dead };
        log.went_down(window, None);
        log.commanded(L2, 150, 9_000_000);
        log.injected(AgentId::Leg(LegId::R1), FaultKind::Stop { seconds: 0.01 }, Some(300), None);
        // And one nobody asked for.
        log.went_down(DownWindow { agent: AgentId::Body, from: 500, join: Some(550), cause: DownCause::Hung }, Some(5));
        let records = log.records();
        assert_eq!(records.len(), 3);
        assert_eq!(records[0].detected_ns, Some(1_300_000));
        assert_eq!(records[0].first_command_ns, Some(9_000_000));
        assert_eq!(records[1].window, None);
        assert_eq!((records[2].fault, records[2].at_tick), ("hang", Some(500)));
    }
}
