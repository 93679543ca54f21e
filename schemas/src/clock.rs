//! How a run keeps time, and which sample of a history an agent acting at a tick uses.

/// How a run keeps time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Clock {
    /// Physics waits for every agent's command of a tick before stepping: deterministic.
    Lockstep,
    /// Physics steps on the wall clock; a late command is applied at the next step.
    Realtime,
}

impl Clock {
    pub fn as_str(self) -> &'static str {
        match self {
            Clock::Lockstep => "lockstep",
            Clock::Realtime => "realtime",
        }
    }

    /// From a history of samples (oldest first), the one an agent acting at `tick` uses: in
    /// lockstep exactly the previous tick's (it is always there); on the wall clock the newest
    /// from before this tick, since a late publisher may not have sent the previous one yet.
    pub fn select_previous<T: Copy>(self, history: &[T], tick: u64, tick_of: impl Fn(&T) -> u64) -> Option<T> {
        match self {
            Clock::Lockstep => {
                let previous = tick.checked_sub(1)?;
                history.iter().rev().find(|s| tick_of(s) == previous).copied()
            }
            Clock::Realtime => newest_before(history, tick, tick_of),
        }
    }
}

/// From a history of samples (oldest first), the newest from before `tick`.
pub fn newest_before<T: Copy>(history: &[T], tick: u64, tick_of: impl Fn(&T) -> u64) -> Option<T> {
    history.iter().rev().find(|s| tick_of(s) < tick).copied()
}

/// A clock name that is neither `lockstep` nor `realtime`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown clock {0:?}: allowed are lockstep, realtime")]
pub struct UnknownClock(pub String);

impl std::str::FromStr for Clock {
    type Err = UnknownClock;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text {
            "lockstep" => Ok(Clock::Lockstep),
            "realtime" => Ok(Clock::Realtime),
            other => Err(UnknownClock(other.to_string())),
        }
    }
}
