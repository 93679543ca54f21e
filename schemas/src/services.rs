//! Service names, built from a run namespace so that two runs (or two tests) never see
//! each other's services: `hexapod/<run-id>/leg/L2/state`, ...

use std::fmt;

use crate::legs::LegId;

/// Event ids on a run's `system/ready` service and on physics' inbox: legs by index, then
/// these.
pub const READY_BODY: usize = 6;
pub const READY_SUPERVISOR: usize = 7;
/// Event ids on the supervisor's inbox: physics stepped (new messages to read), physics
/// wrote a supervision note.
pub const SUPERVISOR_WAKE_TICK: usize = 0;
pub const SUPERVISOR_WAKE_NOTE: usize = 1;

/// A run's namespace: the `<run-id>` part of every service name.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Namespace(String);

/// Error for a run id that cannot be part of a service name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid run namespace {0:?}: use 1 to 64 characters from a-z, A-Z, 0-9, '-' and '_'")]
pub struct InvalidNamespace(pub String);

impl Namespace {
    pub fn new(run_id: &str) -> Result<Namespace, InvalidNamespace> {
        let valid = !run_id.is_empty() && run_id.len() <= 64 && run_id.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if valid { Ok(Namespace(run_id.to_string())) } else { Err(InvalidNamespace(run_id.to_string())) }
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }

    fn name(&self, rest: &str) -> String {
        format!("hexapod/{}/{rest}", self.0)
    }

    /// physics -> leg: [`crate::LegSensors`].
    pub fn leg_sensors(&self, leg: LegId) -> String {
        self.name(&format!("leg/{leg}/sensors"))
    }

    /// leg -> physics: [`crate::LegCommand`].
    pub fn leg_command(&self, leg: LegId) -> String {
        self.name(&format!("leg/{leg}/command"))
    }

    /// leg -> neighbours, body, recorder: [`crate::LegState`].
    pub fn leg_state(&self, leg: LegId) -> String {
        self.name(&format!("leg/{leg}/state"))
    }

    /// body -> legs: [`crate::BodyCommand`].
    pub fn body_command(&self) -> String {
        self.name("body/command")
    }

    /// physics -> body, recorder: [`crate::BodyState`].
    pub fn body_state(&self) -> String {
        self.name("body/state")
    }

    /// legs and body -> physics: "my command of this tick is out" (event service; event id =
    /// leg index, or 6 for the body). Physics waits on this one listener in lockstep.
    pub fn physics_inbox(&self) -> String {
        self.name("physics/inbox")
    }

    /// physics -> supervisor: [`crate::SupervisionNote`] (holding for faults, agents down).
    pub fn physics_notes(&self) -> String {
        self.name("system/physics-notes")
    }

    /// supervisor -> physics: [`crate::SupervisionNote`] (faults sent, agents died).
    pub fn supervisor_notes(&self) -> String {
        self.name("system/supervisor-notes")
    }

    /// physics -> supervisor: wake-ups (event service; ids `bus::SUPERVISOR_WAKE_*`).
    pub fn supervisor_inbox(&self) -> String {
        self.name("system/supervisor-inbox")
    }

    /// supervisor -> all: [`crate::Health`].
    pub fn health(&self) -> String {
        self.name("system/health")
    }

    /// The event service of the run's start barrier: every agent announces here that its
    /// ports exist; physics starts tick 0 when all have.
    pub fn ready(&self) -> String {
        self.name("system/ready")
    }

    /// The event service of the run's end barrier: agents that ran their last tick wait here
    /// until the supervisor has read everything they sent, then exit.
    pub fn finish(&self) -> String {
        self.name("system/finish")
    }

    /// The companion event service of a pub-sub service, used for WaitSet wake-ups.
    pub fn event_of(pubsub_service: &str) -> String {
        format!("{pubsub_service}/event")
    }
}

impl fmt::Display for Namespace {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_namespaced() {
        let ns = Namespace::new("run-42").unwrap();
        assert_eq!(ns.leg_state(LegId::L2), "hexapod/run-42/leg/L2/state");
        assert_eq!(ns.body_command(), "hexapod/run-42/body/command");
        assert_eq!(Namespace::event_of(&ns.health()), "hexapod/run-42/system/health/event");
        let other = Namespace::new("run-43").unwrap();
        assert_ne!(ns.leg_sensors(LegId::R3), other.leg_sensors(LegId::R3));
    }

    #[test]
    fn bad_namespaces_are_rejected() {
        for bad in ["", "a/b", "with space", &"x".repeat(65)] {
            assert!(Namespace::new(bad).is_err(), "{bad:?}");
        }
    }
}
