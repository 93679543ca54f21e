//! Where physics' steps run. Serial schedule: on the clock's own thread, after the
//! commands are in (nothing else could run meanwhile). Overlapped schedule: on a thread of
//! their own, so that a tick's step (the commands of k-1) runs while the clock's thread
//! publishes sensors(k), wakes the agents and collects their commands(k): the clock's
//! bus work, about 150 us a tick (README, Performance), is then beside the step instead of
//! before and after it. The core does the same operations in the same order either way, so
//! a run is bit for bit the same; only its wall time changes.

use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;
use std::time::Duration;

use physics_agent::PhysicsCore;

/// The physics core, on this thread or handed to the stepping thread for one step.
pub enum Stepping {
    Inline(Box<PhysicsCore>),
    Threaded(StepThread),
}

pub struct StepThread {
    /// Here between steps; `None` while the stepping thread has it.
    core: Option<Box<PhysicsCore>>,
    to_step: SyncSender<Box<PhysicsCore>>,
    stepped: Receiver<Box<PhysicsCore>>,
    thread: JoinHandle<Duration>,
}

impl Stepping {
    /// A thread of its own for `core`'s steps if its schedule is overlapped.
    pub fn new(core: PhysicsCore) -> Stepping {
        let core = Box::new(core);
        if !core.overlapped() {
            return Stepping::Inline(core);
        }
        let (to_step, step_inbox) = sync_channel::<Box<PhysicsCore>>(1);
        let (step_outbox, stepped) = sync_channel(1);
        let thread = std::thread::Builder::new()
            .name("physics-step".into())
            .spawn(move || {
                for mut core in step_inbox {
                    core.before_commands();
                    if step_outbox.send(core).is_err() {
                        break;
                    }
                }
                runtime::cpu::this_thread()
            })
            .expect("spawn the stepping thread");
        Stepping::Threaded(StepThread { core: Some(core), to_step, stepped, thread })
    }

    /// The core once no step is in flight (waits for the stepping thread's).
    pub fn core(&mut self) -> &mut PhysicsCore {
        match self {
            Stepping::Inline(core) => core,
            Stepping::Threaded(thread) => {
                if thread.core.is_none() {
                    thread.core = Some(thread.stepped.recv().expect("the stepping thread ended mid-step"));
                }
                thread.core.as_mut().expect("the core is back")
            }
        }
    }

    /// [`PhysicsCore::before_commands`]: on the stepping thread, returning at once, if
    /// there is one.
    pub fn before_commands(&mut self) {
        match self {
            Stepping::Inline(core) => core.before_commands(),
            Stepping::Threaded(thread) => {
                let core = thread.core.take().expect("no step in flight");
                thread.to_step.send(core).expect("the stepping thread is there");
            }
        }
    }

    /// CPU time of the thread that ran the steps (this one when inline).
    pub fn stepping_cpu(self) -> Duration {
        match self {
            Stepping::Inline(_) => runtime::cpu::this_thread(),
            Stepping::Threaded(StepThread { core, to_step, stepped, thread }) => {
                drop((core, to_step, stepped));
                thread.join().expect("the stepping thread did not panic")
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use physics_agent::Terrain;
    use schemas::{RobotDescription, TickSchedule};

    #[test]
    fn a_core_stepped_on_its_own_thread_ends_where_one_stepped_inline_ends() {
        let mut robot = RobotDescription::default_robot();
        robot.physics.tick_schedule = TickSchedule::Overlapped;
        let new_core = || PhysicsCore::new(&robot, &Terrain::flat(), [[0.0, 0.4, -1.2]; 6], robot.standing_body_height());
        let mut inline = new_core();
        let mut threaded = Stepping::new(new_core());
        assert!(matches!(threaded, Stepping::Threaded(_)), "overlapped steps get a thread");
        for _ in 0..5 {
            inline.before_commands();
            inline.take_commands([None; 6]);
            threaded.before_commands();
            threaded.core().take_commands([None; 6]);
        }
        assert_eq!(format!("{:?}", threaded.core().observe()), format!("{:?}", inline.observe()));
        assert!(threaded.stepping_cpu() > Duration::ZERO, "the stepping thread's CPU is the steps'");
    }

    #[test]
    fn serial_steps_stay_on_the_clocks_thread() {
        let robot = RobotDescription::default_robot();
        let core = PhysicsCore::new(&robot, &Terrain::flat(), [[0.0, 0.4, -1.2]; 6], robot.standing_body_height());
        assert!(matches!(Stepping::new(core), Stepping::Inline(_)));
    }
}
