//! Supervision policy and its log, the same for the multi-process run and the in-process
//! harness: the restart intensity (OTP-style: at most R restarts within T seconds of
//! simulation time, over all agents of the run, and the body's own) and the record of every
//! fault, from the signal to the new incarnation's first command (`analyse::restarts` turns
//! it into the summary's `restarts`). A leg past its own intensity is not a stop but a loss:
//! physics' clock decides it from the same record (`SupervisionSpec::take_down`).

use schemas::{AgentId, DownCause, DownWindow, LegId, Liveness, SupervisionSpec};
use serde::{Deserialize, Serialize};

use crate::run::faults::FaultKind;

/// At most `max_restarts` restarts over all agents, and `agent_max_restarts` of the body,
/// within any `window_ticks`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestartPolicy {
    pub max_restarts: u32,
    pub agent_max_restarts: u32,
    pub window_ticks: u64,
    window_s: f64,
    period: f64,
}

/// Which intensity a restart exceeded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IntensityScope {
    /// All agents together (`supervision.max_restarts`).
    Run,
    /// The body's own (`supervision.agent_max_restarts`); a leg's own makes it lost instead.
    Body,
}

impl RestartPolicy {
    pub fn new(spec: &SupervisionSpec, control_period: f64) -> RestartPolicy {
        RestartPolicy {
            max_restarts: spec.max_restarts,
            agent_max_restarts: spec.agent_max_restarts,
            window_ticks: spec.restart_window_ticks(control_period),
            window_s: spec.restart_window,
            period: control_period,
        }
    }

    /// After `latest` went down: an error naming the agent and the policy if restarting it
    /// would exceed an intensity. A lost leg is no restart and counts for none.
    pub fn check(&self, liveness: &Liveness, latest: &DownWindow) -> Result<(), IntensityExceeded> {
        let since = latest.from.saturating_sub(self.window_ticks.saturating_sub(1));
        let restarts = liveness.windows().iter().filter(|w| !w.lost && w.from >= since && w.from <= latest.from);
        let exceeded = |scope, counted: Vec<DownWindow>| IntensityExceeded {
            window: *latest,
            at_s: latest.from as f64 * self.period,
            scope,
            counted,
            policy: *self,
        };
        if latest.lost {
            return Ok(());
        }
        let counted: Vec<DownWindow> = restarts.clone().copied().collect();
        if counted.len() as u64 > u64::from(self.max_restarts) {
            return Err(exceeded(IntensityScope::Run, counted));
        }
        let own: Vec<DownWindow> = restarts.filter(|w| w.agent == AgentId::Body && latest.agent == AgentId::Body).copied().collect();
        if own.len() as u64 > u64::from(self.agent_max_restarts) {
            return Err(exceeded(IntensityScope::Body, own));
        }
        Ok(())
    }
}

/// A restart the policy refuses: the run stops.
#[derive(Debug, Clone, PartialEq)]
pub struct IntensityExceeded {
    pub window: DownWindow,
    pub at_s: f64,
    pub scope: IntensityScope,
    /// The down windows within the policy's window that count, this one included: each a
    /// restart.
    pub counted: Vec<DownWindow>,
    pub policy: RestartPolicy,
}

impl std::fmt::Display for IntensityExceeded {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (policy, window_s) = (&self.policy, self.policy.window_s);
        let (whose, max, field) = match self.scope {
            IntensityScope::Run => ("", policy.max_restarts, "supervision.max_restarts"),
            IntensityScope::Body => (" of the body's own", policy.agent_max_restarts, "supervision.agent_max_restarts"),
        };
        write!(
            f,
            "restart intensity{whose} exceeded: {} went down ({}) at {:.3} s, restart {} within {window_s} s; the policy allows at most {max} \
             ({field} = {max} in supervision.restart_window = {window_s} s of simulation time); the run was stopped; the restarts counted: {}",
            self.window.agent,
            self.window.cause.status().as_str(),
            self.at_s,
            self.counted.len(),
            listing(&self.counted, policy.period)
        )
    }
}

impl std::error::Error for IntensityExceeded {}

/// What a run does when a leg is lost for good (`--on-leg-loss`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum LegLossPolicy {
    /// The others walk on (as long as a statically stable walk is left).
    #[default]
    WalkOn,
    /// End the run there, naming the leg (the behaviour before legs could be lost).
    Stop,
}

/// A leg's loss that ends the run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LossStop {
    #[error("{leg} was lost at {at_s:.3} s ({why}); --on-leg-loss stop ends the run there")]
    Policy { leg: LegId, at_s: f64, why: String },
    #[error(
        "{leg} was lost at {at_s:.3} s ({why}); without {} no statically stable walk is left: {reason}; the run was stopped",
        names(lost)
    )]
    NoStableWalk { leg: LegId, at_s: f64, why: String, lost: Vec<LegId>, reason: String },
}

fn names(legs: &[LegId]) -> String {
    legs.iter().map(|l| l.as_str()).collect::<Vec<_>>().join(", ")
}

/// Why a leg was lost for good.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LossReason {
    /// A `lose:` fault.
    Fault,
    /// One restart past its own restart intensity (`supervision.agent_max_restarts`).
    OwnIntensity,
}

impl LossReason {
    /// The reason of a loss that the fault `fault` opened.
    pub fn of(fault: FaultCause) -> LossReason {
        if fault == FaultCause::Lose { LossReason::Fault } else { LossReason::OwnIntensity }
    }

    /// What the summary's `lost_legs[].why` says.
    pub fn as_str(self) -> &'static str {
        match self {
            LossReason::Fault => "lose",
            LossReason::OwnIntensity => "agent_restart_intensity",
        }
    }

    /// In words, with the policy's numbers.
    pub fn describe(self, supervision: &SupervisionSpec) -> String {
        match self {
            LossReason::Fault => "--fault lose".into(),
            LossReason::OwnIntensity => format!(
                "it went down more often than supervision.agent_max_restarts = {} restarts within supervision.restart_window = {} s allow",
                supervision.agent_max_restarts, supervision.restart_window
            ),
        }
    }
}

/// After `window` opened (recorded in `log`): if it is a leg's loss, whether the run walks
/// on, by `policy` and the legs left. Both runners judge here.
pub fn judge_loss(
    policy: LegLossPolicy,
    liveness: &Liveness,
    log: &FaultLog,
    window: &DownWindow,
    supervision: &SupervisionSpec,
    period: f64,
) -> Result<(), LossStop> {
    let AgentId::Leg(leg) = window.agent else { return Ok(()) };
    if !window.lost {
        return Ok(());
    }
    let why = LossReason::of(log.cause_of(window)).describe(supervision);
    let at_s = window.from as f64 * period;
    if policy == LegLossPolicy::Stop {
        return Err(LossStop::Policy { leg, at_s, why });
    }
    let lost: Vec<LegId> = AgentId::in_mask(liveness.lost_legs(window.from))
        .filter_map(|agent| if let AgentId::Leg(leg) = agent { Some(leg) } else { None })
        .collect();
    match schemas::no_stable_walk_without(&lost) {
        Some(reason) => Err(LossStop::NoStableWalk { leg, at_s, why, lost, reason }),
        None => Ok(()),
    }
}

/// `L2 dead at 21.000 s, R2 hung at 29.640 s, ...`: which restarts used up the intensity
/// (several agents found hung at one tick point at a stalled machine, one agent hung over
/// and over at an agent that cannot keep up).
fn listing(windows: &[DownWindow], period: f64) -> String {
    let each = windows.iter().map(|w| format!("{} {} at {:.3} s", w.agent, w.cause.status().as_str(), w.from as f64 * period));
    each.collect::<Vec<_>>().join(", ")
}

/// What happened to an agent: a fault injected on purpose or one nobody asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FaultCause {
    /// SIGKILL, injected.
    Kill,
    /// SIGSTOP, injected.
    Stop,
    /// Died unasked.
    Crash,
    /// Missed the hang deadline unasked.
    Hang,
    /// Its host daemon vanished (died, or the link was cut), and the agent with it.
    #[serde(rename = "host_lost")]
    HostLost,
    /// SIGKILL, injected, never restarted (a `lose:` fault).
    Lose,
}

impl FaultCause {
    pub fn as_str(self) -> &'static str {
        match self {
            FaultCause::Kill => "kill",
            FaultCause::Stop => "stop",
            FaultCause::Crash => "crash",
            FaultCause::Hang => "hang",
            FaultCause::HostLost => "host_lost",
            FaultCause::Lose => "lose",
        }
    }

    fn injected(kind: FaultKind) -> FaultCause {
        match kind {
            FaultKind::Kill => FaultCause::Kill,
            FaultKind::Stop { .. } => FaultCause::Stop,
            FaultKind::Lose => FaultCause::Lose,
        }
    }

    fn unasked(cause: DownCause) -> FaultCause {
        match cause {
            DownCause::Dead => FaultCause::Crash,
            DownCause::Hung => FaultCause::Hang,
        }
    }
}

impl std::fmt::Display for FaultCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One fault and how the system took it. Wall-clock instants are `CLOCK_MONOTONIC` ns
/// (multi-process runs only).
#[derive(Debug, Clone, PartialEq)]
pub struct FaultRecord {
    pub agent: AgentId,
    pub fault: FaultCause,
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
            fault: FaultCause::injected(kind),
            at_tick,
            signal_ns,
            detected_ns: None,
            first_command_ns: None,
            window: None,
        });
    }

    /// The fault that opened `window` (the record it closed; a crash if none).
    pub fn cause_of(&self, window: &DownWindow) -> FaultCause {
        self.records.iter().rev().find(|r| r.window.as_ref() == Some(window)).map_or(FaultCause::Crash, |r| r.fault)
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

    /// `agent`'s host daemon vanished, known at `ns`: that is its fault, also if physics
    /// already found it hung or dead (the silence of a vanished host's agent usually passes
    /// the hang deadline before the loss of the link is seen), as long as its restart has
    /// not commanded yet.
    pub fn host_lost(&mut self, agent: AgentId, ns: u64) {
        let unasked = |r: &FaultRecord| r.agent == agent && matches!(r.fault, FaultCause::Hang | FaultCause::Crash);
        if let Some(record) = self.records.iter_mut().rev().find(|r| unasked(r) && r.first_command_ns.is_none()) {
            record.fault = FaultCause::HostLost;
            record.detected_ns.get_or_insert(ns);
            return;
        }
        self.records.push(FaultRecord {
            agent,
            fault: FaultCause::HostLost,
            at_tick: None,
            signal_ns: None,
            detected_ns: Some(ns),
            first_command_ns: None,
            window: None,
        });
    }

    /// Physics took `window.agent` down: the newest injected fault of it caused that, or it
    /// failed by itself.
    pub fn went_down(&mut self, window: DownWindow, detected_ns: Option<u64>) {
        if self.open(window.agent).is_none() {
            self.records.push(FaultRecord {
                agent: window.agent,
                fault: FaultCause::unasked(window.cause),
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
}

#[cfg(test)]
mod tests {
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
        let error = error.to_string();
        assert!(error.contains("body") && error.contains("at most 2") && error.contains("1 s"), "{error}");
        assert!(error.ends_with("the restarts counted: L2 dead at 0.500 s, L2 dead at 0.750 s, body hung at 1.495 s"), "{error}");
        // A window later the old restarts no longer count.
        let later = liveness.mark_down(L2, 400, Some(410), DownCause::Dead);
        assert_eq!(policy.check(&liveness, &later), Ok(()));
    }

    #[test]
    fn a_lost_leg_is_no_restart_and_the_body_has_an_intensity_of_its_own() {
        let spec = SupervisionSpec { max_restarts: 3, agent_max_restarts: 1, restart_window: 1.0, ..SupervisionSpec::default() };
        let policy = RestartPolicy::new(&spec, 0.005);
        let mut liveness = Liveness::new();
        let first = liveness.mark_down(L2, 100, Some(150), DownCause::Dead);
        assert_eq!(policy.check(&liveness, &first), Ok(()));
        for (leg, from) in [(LegId::L3, 160), (LegId::R1, 170), (LegId::R2, 180)] {
            let lost = liveness.mark_lost(AgentId::Leg(leg), from, DownCause::Dead);
            assert_eq!(policy.check(&liveness, &lost), Ok(()), "a loss counts against no intensity");
        }
        let body = liveness.mark_down(AgentId::Body, 190, Some(240), DownCause::Hung);
        assert_eq!(policy.check(&liveness, &body), Ok(()));
        let again = liveness.mark_down(AgentId::Body, 250, Some(300), DownCause::Hung);
        let error = policy.check(&liveness, &again).unwrap_err();
        assert_eq!(error.scope, IntensityScope::Body);
        assert!(error.to_string().contains("supervision.agent_max_restarts = 1"), "{error}");
    }

    #[test]
    fn a_loss_ends_the_run_only_by_the_policy_or_when_no_stable_walk_is_left() {
        let mut liveness = Liveness::new();
        let mut log = FaultLog::default();
        let spec = SupervisionSpec::default();
        log.injected(AgentId::Leg(LegId::L1), FaultKind::Lose, Some(100), None);
        let l1 = liveness.mark_lost(AgentId::Leg(LegId::L1), 100, DownCause::Dead);
        log.went_down(l1, None);
        assert_eq!(judge_loss(LegLossPolicy::WalkOn, &liveness, &log, &l1, &spec, 0.005), Ok(()));
        let stop = judge_loss(LegLossPolicy::Stop, &liveness, &log, &l1, &spec, 0.005).unwrap_err();
        assert_eq!(stop.to_string(), "L1 was lost at 0.500 s (--fault lose); --on-leg-loss stop ends the run there");
        let restart = liveness.mark_down(AgentId::Leg(LegId::R1), 200, Some(250), DownCause::Dead);
        assert_eq!(judge_loss(LegLossPolicy::Stop, &liveness, &log, &restart, &spec, 0.005), Ok(()), "a restart is no loss");
        let l2 = liveness.mark_lost(AgentId::Leg(LegId::L2), 300, DownCause::Hung);
        log.went_down(l2, Some(7));
        let none_left = judge_loss(LegLossPolicy::WalkOn, &liveness, &log, &l2, &spec, 0.005).unwrap_err();
        assert!(none_left.to_string().contains("agent_max_restarts = 3"), "a hang past its intensity: {none_left}");
        assert!(matches!(&none_left, LossStop::NoStableWalk { lost, .. } if lost == &[LegId::L1, LegId::L2]), "{none_left}");
    }

    #[test]
    fn a_fault_is_followed_from_the_signal_to_the_new_incarnations_first_command() {
        let mut log = FaultLog::default();
        log.injected(L2, FaultKind::Kill, Some(100), Some(1_000_000));
        log.detected(L2, 1_300_000);
        let window = DownWindow { agent: L2, from: 100, join: Some(150), cause: DownCause::Dead, lost: false };
        log.went_down(window, None);
        log.commanded(L2, 150, 9_000_000);
        log.injected(AgentId::Leg(LegId::R1), FaultKind::Stop { seconds: 0.01 }, Some(300), None);
        // And one nobody asked for.
        log.went_down(DownWindow { agent: AgentId::Body, from: 500, join: Some(550), cause: DownCause::Hung, lost: false }, Some(5));
        let records = log.records();
        assert_eq!(records.len(), 3);
        assert_eq!(records[0].detected_ns, Some(1_300_000));
        assert_eq!(records[0].first_command_ns, Some(9_000_000));
        assert_eq!(records[1].window, None);
        assert_eq!((records[2].fault, records[2].at_tick), (FaultCause::Hang, Some(500)));
    }

    #[test]
    fn a_lost_host_is_its_agents_fault_whether_it_is_seen_before_or_after_their_silence() {
        let mut log = FaultLog::default();
        // Seen first: the down window physics then opens is the host's.
        log.host_lost(L2, 7);
        log.went_down(DownWindow { agent: L2, from: 100, join: Some(150), cause: DownCause::Dead, lost: false }, None);
        // Seen after physics found R1 hung.
        let r1 = AgentId::Leg(LegId::R1);
        log.went_down(DownWindow { agent: r1, from: 98, join: Some(148), cause: DownCause::Hung, lost: false }, Some(5));
        log.host_lost(r1, 9);
        let faults: Vec<_> = log.records().iter().map(|r| (r.agent, r.fault, r.detected_ns, r.window.map(|w| w.from))).collect();
        assert_eq!(faults, [(L2, FaultCause::HostLost, Some(7), Some(100)), (r1, FaultCause::HostLost, Some(5), Some(98))]);
    }
}
