//! Fault schedules: `kill:L2@5.0` (SIGKILL that agent's process at simulation time 5 s),
//! `stop:R1@9.0+0.5` (SIGSTOP at 9 s, SIGCONT 0.5 s of wall time later), for any leg or the
//! body, and `lose:L2@5` (SIGKILL a leg and never restart it: physics tucks it up, the
//! others walk on). A scheduled fault acts at the boundary of the tick its time falls on.
//!
//! A sweep's [`FaultSpec`] may leave the agent and the time to each run's seed:
//! `kill:random@4..8` (a leg drawn at random, at a time drawn uniformly from [4, 8] s),
//! `stop:random@4..8+0.3`, `kill:body@4..8`, `lose:random@4..8` (two `lose:random` specs
//! of one run draw two distinct legs); a fixed spec is a [`Fault`].
//!
//! How a stop ends is decided by the hang deadline: longer than it, the agent is found hung
//! and restarted like a killed one; shorter, it is only a delay. The in-process harness
//! simulates the same rule (it has no wall clock to miss).

use std::fmt;
use std::str::FromStr;

use schemas::{AgentId, SupervisionSpec};

/// What a fault does to an agent's process.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultKind {
    /// SIGKILL.
    Kill,
    /// SIGSTOP, then SIGCONT after this many seconds of wall time.
    Stop { seconds: f64 },
    /// SIGKILL a leg, never restarted: lost for good.
    Lose,
}

impl FaultKind {
    pub fn as_str(self) -> &'static str {
        match self {
            FaultKind::Kill => "kill",
            FaultKind::Stop { .. } => "stop",
            FaultKind::Lose => "lose",
        }
    }

    /// Whether the agent misses the hang deadline: then it is down (and restarted, unless
    /// lost).
    pub fn takes_agent_down(self, supervision: &SupervisionSpec) -> bool {
        match self {
            FaultKind::Kill | FaultKind::Lose => true,
            FaultKind::Stop { seconds } => seconds > supervision.hang_deadline,
        }
    }
}

/// One scheduled fault.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    pub kind: FaultKind,
    pub target: AgentId,
    /// Simulation time (s).
    pub at: f64,
}

impl Fault {
    /// The tick at whose boundary it acts.
    pub fn tick(&self, control_period: f64) -> u64 {
        (self.at / control_period).round() as u64
    }
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.kind {
            FaultKind::Kill | FaultKind::Lose => write!(f, "{}:{}@{}", self.kind.as_str(), self.target, self.at),
            FaultKind::Stop { seconds } => write!(f, "stop:{}@{}+{}", self.target, self.at, seconds),
        }
    }
}

/// A fault spec that does not parse, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("--fault {spec:?}: {why}")]
pub struct FaultSpecError {
    pub spec: String,
    pub why: String,
}

/// A fault that does not fit the run it is scheduled in (bad input).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScheduleError {
    #[error(
        "--fault {fault}: time {} s is outside the run: allowed are times within (0, {duration}) s (after tick 0, before the last tick)",
        fault.at
    )]
    OutsideRun { fault: Fault, duration: f64 },
    #[error("--fault {first} and --fault {second}: the same agent twice at the same time")]
    SameTick { first: Fault, second: Fault },
    #[error(
        "--fault {second}: {} is still restarting after --fault {first} (supervision.restart_delay = {restart_delay} s): allowed from {allowed_from:.3} s on",
        second.target
    )]
    RestartPending { first: Fault, second: Fault, restart_delay: f64, allowed_from: f64 },
    #[error("--fault {second}: {} is lost for good at {} s by --fault {first}: allowed are faults of it before then", second.target, first.at)]
    AfterLoss { first: Fault, second: Fault },
    #[error("--fault {}: without {} no statically stable walk is left: {why}; allowed are losses that leave each side two legs", last, lost.iter().map(|l| l.as_str()).collect::<Vec<_>>().join(", "))]
    NoStableWalk { last: Fault, lost: Vec<schemas::LegId>, why: String },
}

impl FromStr for Fault {
    type Err = FaultSpecError;

    /// A fixed spec: `kill:AGENT@T` or `stop:AGENT@T+D`.
    fn from_str(spec: &str) -> Result<Self, Self::Err> {
        match spec.parse::<FaultSpec>()? {
            FaultSpec { kind, target: FaultTarget::Agent(target), time: FaultTime::At(at) } => Ok(Fault { kind, target, at }),
            _ => Err(FaultSpecError {
                spec: spec.to_string(),
                why: "a random agent or time range is drawn per seed, in hexapod sweep only: here name the agent and the time".into(),
            }),
        }
    }
}

/// Mixed into a run's seed for the draws of its fault specs.
const FAULT_STREAMS: u64 = 0xfa17_0000_0000_0000;

/// Which agent a [`FaultSpec`] hits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultTarget {
    Agent(AgentId),
    /// One of the six legs, drawn from the run's seed.
    RandomLeg,
}

/// When a [`FaultSpec`] acts (simulation time, s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultTime {
    At(f64),
    /// Uniformly in [from, to], drawn from the run's seed.
    Between {
        from: f64,
        to: f64,
    },
}

impl FaultTime {
    /// The latest time it can act at.
    pub fn latest(self) -> f64 {
        match self {
            FaultTime::At(at) => at,
            FaultTime::Between { to, .. } => to,
        }
    }
}

/// A fault whose agent and time may be drawn per run: `kill:random@4..8`,
/// `stop:random@4..8+0.3`, `kill:body@4..8`, or fixed as a [`Fault`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultSpec {
    pub kind: FaultKind,
    pub target: FaultTarget,
    pub time: FaultTime,
}

impl FaultSpec {
    /// The fault this spec gives the run with `seed`; `index` (the spec's place on the
    /// command line) keeps two random specs of one run from drawing the same values.
    pub fn draw(&self, seed: u64, index: usize) -> Fault {
        self.draw_apart_from(seed, index, &[])
    }

    /// [`FaultSpec::draw`]; a random leg to lose is one not in `lost` already whose loss
    /// leaves a statically stable walk.
    fn draw_apart_from(&self, seed: u64, index: usize, lost: &[schemas::LegId]) -> Fault {
        use rand::{Rng, SeedableRng};
        // A stream of its own per spec, apart from the one the initial pose draws from `seed`.
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed ^ FAULT_STREAMS.wrapping_add(index as u64));
        let target = match self.target {
            FaultTarget::Agent(agent) => agent,
            FaultTarget::RandomLeg => {
                let walkable_without =
                    |leg: &schemas::LegId| !lost.contains(leg) && schemas::no_stable_walk_without(&[lost, &[*leg]].concat()).is_none();
                let mut there: Vec<schemas::LegId> =
                    schemas::LegId::ALL.into_iter().filter(|leg| self.kind != FaultKind::Lose || walkable_without(leg)).collect();
                if there.is_empty() {
                    // No loss more leaves a walk: the schedule's check says so, naming the specs.
                    there = schemas::LegId::ALL.into_iter().filter(|leg| !lost.contains(leg)).collect();
                }
                AgentId::Leg(there[rng.random_range(0..there.len())])
            }
        };
        let at = match self.time {
            FaultTime::At(at) => at,
            FaultTime::Between { from, to } => rng.random_range(from..=to),
        };
        Fault { kind: self.kind, target, at }
    }
}

/// The faults `specs` give the run with `seed`, in their order: of two `lose:random` specs
/// the second draws from the legs the first left, among those whose loss leaves each side
/// two legs (a random loss that leaves no walk would measure nothing).
pub fn draw_run(specs: &[FaultSpec], seed: u64) -> Vec<Fault> {
    let mut lost = Vec::new();
    let mut faults = Vec::with_capacity(specs.len());
    for (index, spec) in specs.iter().enumerate() {
        let fault = spec.draw_apart_from(seed, index, &lost);
        if let (FaultKind::Lose, AgentId::Leg(leg)) = (fault.kind, fault.target) {
            lost.push(leg);
        }
        faults.push(fault);
    }
    faults
}

impl fmt::Display for FaultSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.kind.as_str())?;
        match self.target {
            FaultTarget::Agent(agent) => write!(f, ":{agent}")?,
            FaultTarget::RandomLeg => f.write_str(":random")?,
        }
        match self.time {
            FaultTime::At(at) => write!(f, "@{at}")?,
            FaultTime::Between { from, to } => write!(f, "@{from}..{to}")?,
        }
        match self.kind {
            FaultKind::Stop { seconds } => write!(f, "+{seconds}"),
            FaultKind::Kill | FaultKind::Lose => Ok(()),
        }
    }
}

impl FromStr for FaultSpec {
    type Err = FaultSpecError;

    fn from_str(spec: &str) -> Result<Self, Self::Err> {
        let bad = |why: String| FaultSpecError { spec: spec.to_string(), why };
        let (kind, rest) = spec.split_once(':').ok_or_else(|| {
            bad("expected kill:AGENT@T, stop:AGENT@T+D or lose:LEG@T, e.g. kill:L2@5.0, stop:R1@9.0+0.5 or lose:L2@5 (in a sweep also kill:random@4..8)".into())
        })?;
        let (target, time) = rest.split_once('@').ok_or_else(|| bad("missing @T (simulation time, s)".into()))?;
        let target = match target.trim() {
            "random" => FaultTarget::RandomLeg,
            name => FaultTarget::Agent(name.parse().map_err(|e: schemas::agents::AgentParseError| bad(e.to_string()))?),
        };
        let number = |text: &str, what: &str| {
            text.trim().parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| bad(format!("{what} {text:?} is not a finite number")))
        };
        let (kind, time) = match kind {
            "kill" => (FaultKind::Kill, time),
            "lose" => {
                if target == FaultTarget::Agent(AgentId::Body) {
                    return Err(bad(
                        "the body cannot be lost (it carries the legs): allowed are the legs L1..R3, or random in a sweep".into()
                    ));
                }
                (FaultKind::Lose, time)
            }
            "stop" => {
                let (at, seconds) =
                    time.split_once('+').ok_or_else(|| bad("a stop needs its wall-clock duration: stop:AGENT@T+D".into()))?;
                let seconds = number(seconds, "duration")?;
                if seconds <= 0.0 {
                    return Err(bad(format!("duration {seconds} s must be positive")));
                }
                (FaultKind::Stop { seconds }, at)
            }
            other => return Err(bad(format!("unknown fault {other:?}: allowed are kill, stop and lose"))),
        };
        let time = match time.split_once("..") {
            None => FaultTime::At(number(time, "time")?),
            Some((from, to)) => {
                let (from, to) = (number(from, "time")?, number(to, "time")?);
                if from > to {
                    return Err(bad(format!("time range {from}..{to} runs backwards: allowed is FROM..TO with FROM <= TO")));
                }
                FaultTime::Between { from, to }
            }
        };
        Ok(FaultSpec { kind, target, time })
    }
}

/// The faults of one run, checked against it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FaultSchedule {
    faults: Vec<Fault>,
    control_period: f64,
}

impl FaultSchedule {
    pub fn none() -> FaultSchedule {
        FaultSchedule::default()
    }

    /// Check the faults against a run of `duration` s: each inside the run, no agent twice
    /// on one tick, nor again while a restart of it is still pending.
    pub fn new(
        mut faults: Vec<Fault>,
        duration: f64,
        control_period: f64,
        supervision: &SupervisionSpec,
    ) -> Result<FaultSchedule, ScheduleError> {
        faults.sort_by(|a, b| a.at.total_cmp(&b.at));
        let last_tick = (duration / control_period).round() as u64;
        for fault in &faults {
            let tick = fault.tick(control_period);
            if fault.at <= 0.0 || tick == 0 || tick >= last_tick {
                return Err(ScheduleError::OutsideRun { fault: *fault, duration });
            }
        }
        for (i, a) in faults.iter().enumerate() {
            for b in faults[i + 1..].iter().filter(|b| b.target == a.target) {
                let (ta, tb) = (a.tick(control_period), b.tick(control_period));
                if ta == tb {
                    return Err(ScheduleError::SameTick { first: *a, second: *b });
                }
                if a.kind == FaultKind::Lose {
                    return Err(ScheduleError::AfterLoss { first: *a, second: *b });
                }
                let restart_pending = a.kind.takes_agent_down(supervision) && b.at < a.at + supervision.restart_delay + control_period;
                if restart_pending {
                    return Err(ScheduleError::RestartPending {
                        first: *a,
                        second: *b,
                        restart_delay: supervision.restart_delay,
                        allowed_from: a.at + supervision.restart_delay + control_period,
                    });
                }
            }
        }
        let mut lost = Vec::new();
        for fault in faults.iter().filter(|f| f.kind == FaultKind::Lose) {
            let AgentId::Leg(leg) = fault.target else { continue };
            lost.push(leg);
            if let Some(why) = schemas::no_stable_walk_without(&lost) {
                return Err(ScheduleError::NoStableWalk { last: *fault, lost, why });
            }
        }
        Ok(FaultSchedule { faults, control_period })
    }

    /// The faults that act at the boundary of `tick`.
    pub fn at_tick(&self, tick: u64) -> impl Iterator<Item = &Fault> {
        self.faults.iter().filter(move |f| f.tick(self.control_period) == tick)
    }

    /// The faults, in time order.
    pub fn faults(&self) -> &[Fault] {
        &self.faults
    }

    /// The ticks at which the clock must hold for faults, ascending, each once.
    pub fn hold_ticks(&self) -> Vec<u64> {
        let mut ticks: Vec<u64> = self.faults.iter().map(|f| f.tick(self.control_period)).collect();
        ticks.dedup();
        ticks
    }
}

#[cfg(test)]
mod tests {
    use schemas::LegId;

    use super::*;

    /// The schedule of these (valid) specs for a run of `duration` s.
    fn schedule(specs: &[&str], duration: f64) -> Result<FaultSchedule, ScheduleError> {
        let faults = specs.iter().map(|s| s.parse().unwrap()).collect::<Vec<Fault>>();
        FaultSchedule::new(faults, duration, 0.005, &SupervisionSpec::default())
    }

    #[test]
    fn kills_and_stops_parse() {
        let kill: Fault = "kill:L2@5.0".parse().unwrap();
        assert_eq!(kill, Fault { kind: FaultKind::Kill, target: AgentId::Leg(LegId::L2), at: 5.0 });
        assert_eq!(kill.tick(0.005), 1000);
        let stop: Fault = "stop:body@9+0.5".parse().unwrap();
        assert_eq!(stop, Fault { kind: FaultKind::Stop { seconds: 0.5 }, target: AgentId::Body, at: 9.0 });
        assert_eq!(stop.to_string().parse::<Fault>(), Ok(stop));
    }

    #[test]
    fn bad_specs_name_the_spec_and_what_is_allowed() {
        for (spec, says) in [
            ("kill:L7@5", "allowed are L1"),
            ("kill:physics@5", "clock"),
            ("kill:supervisor@5", "children die"),
            ("stop:R1@5+-0.5", "must be positive"),
            ("stop:R1@5", "wall-clock duration"),
            ("pause:R1@5", "allowed are kill, stop and lose"),
            ("lose:body@5", "the body cannot be lost"),
            ("lose:L7@5", "allowed are L1"),
            ("kill:L1@x", "not a finite number"),
            ("kill:L1", "missing @T"),
            ("kill:random@5", "in hexapod sweep only"),
            ("kill:L1@4..8", "in hexapod sweep only"),
        ] {
            let error = spec.parse::<Fault>().unwrap_err().to_string();
            assert!(error.contains(spec) && error.contains(says), "{spec}: {error}");
        }
    }

    #[test]
    fn a_sweep_spec_draws_its_leg_and_time_from_the_seed() {
        let spec: FaultSpec = "stop:random@4..8+0.3".parse().unwrap();
        assert_eq!(spec.to_string(), "stop:random@4..8+0.3");
        let drawn: Vec<Fault> = (0..200).map(|seed| spec.draw(seed, 0)).collect();
        assert!(drawn.iter().all(|f| (4.0..=8.0).contains(&f.at) && f.kind == FaultKind::Stop { seconds: 0.3 }));
        assert_eq!(spec.draw(7, 0), spec.draw(7, 0), "the same seed draws the same fault");
        assert_ne!(spec.draw(7, 0), spec.draw(7, 1), "another spec of the same run draws anew");
        for leg in schemas::LegId::ALL {
            assert!(drawn.iter().any(|f| f.target == AgentId::Leg(leg)), "{leg} is never drawn");
        }
        let body: FaultSpec = "kill:body@4..8".parse().unwrap();
        assert_eq!(body.draw(3, 0).target, AgentId::Body);
        let fixed: FaultSpec = "kill:L2@5".parse().unwrap();
        assert_eq!(fixed.draw(3, 0), "kill:L2@5".parse::<Fault>().unwrap());
        assert!("kill:random@8..4".parse::<FaultSpec>().unwrap_err().to_string().contains("runs backwards"));
    }

    #[test]
    fn schedules_are_checked_against_the_run() {
        assert!(schedule(&["kill:L2@25"], 20.0).unwrap_err().to_string().contains("outside the run"));
        assert!(schedule(&["kill:L2@0"], 20.0).unwrap_err().to_string().contains("outside the run"));
        assert!(schedule(&["kill:L2@5", "stop:L2@5+0.1"], 20.0).unwrap_err().to_string().contains("same agent twice"));
        assert!(schedule(&["kill:L2@5", "kill:L2@5.1"], 20.0).unwrap_err().to_string().contains("still restarting"));
        // 0.9 + 0.25 + 0.005 s, in milliseconds (not 1.1549999999999998).
        assert!(schedule(&["stop:L2@0.9+0.5", "kill:L2@1"], 20.0).unwrap_err().to_string().contains("allowed from 1.155 s on"));
        let ok = schedule(&["kill:L3@9", "kill:L2@5", "stop:L2@5.3+0.01", "kill:R1@5"], 20.0).unwrap();
        assert_eq!(ok.hold_ticks(), [1000, 1060, 1800]);
        assert_eq!(ok.at_tick(1000).count(), 2);
    }

    #[test]
    fn a_lost_leg_takes_no_later_fault_and_a_side_keeps_two_legs() {
        let lose: Fault = "lose:L2@5".parse().unwrap();
        assert_eq!((lose.kind, lose.to_string()), (FaultKind::Lose, "lose:L2@5".to_string()));
        assert!(schedule(&["lose:L2@5", "kill:L2@9"], 20.0).unwrap_err().to_string().contains("lost for good at 5 s"));
        assert!(schedule(&["kill:L2@3", "lose:L2@5"], 20.0).is_ok(), "a leg may fail before it is lost");
        assert!(schedule(&["lose:L2@5", "lose:R2@6"], 20.0).is_ok(), "the insects' pair: front and hind legs on each side");
        let same_side = schedule(&["lose:L1@5", "lose:L3@6"], 20.0).unwrap_err().to_string();
        assert!(same_side.contains("without L1, L3") && same_side.contains("one left leg is left"), "{same_side}");
        let whole_side = schedule(&["lose:R1@5", "lose:R2@6", "lose:R3@7"], 20.0).unwrap_err().to_string();
        assert!(whole_side.contains("one right leg is left"), "the first impossible set is named: {whole_side}");
    }

    #[test]
    fn two_random_losses_draw_two_legs_that_leave_each_side_two() {
        let specs: Vec<FaultSpec> = ["lose:random@4..8", "lose:random@4..8"].iter().map(|s| s.parse().unwrap()).collect();
        for seed in 0..200 {
            let faults = draw_run(&specs, seed);
            let legs: Vec<LegId> = faults.iter().map(|f| if let AgentId::Leg(leg) = f.target { leg } else { panic!("a leg") }).collect();
            assert_ne!(legs[0], legs[1], "seed {seed}");
            assert_eq!(schemas::no_stable_walk_without(&legs), None, "seed {seed}: {legs:?}");
        }
        // One random loss draws as any random fault did before.
        let kill: FaultSpec = "kill:random@4..8".parse().unwrap();
        assert_eq!(draw_run(&[kill], 9), [kill.draw(9, 0)]);
    }

    #[test]
    fn a_stop_longer_than_the_hang_deadline_takes_the_agent_down() {
        let spec = SupervisionSpec::default();
        assert!(FaultKind::Kill.takes_agent_down(&spec));
        assert!(FaultKind::Stop { seconds: 0.5 }.takes_agent_down(&spec));
        assert!(!FaultKind::Stop { seconds: 0.01 }.takes_agent_down(&spec));
    }
}
