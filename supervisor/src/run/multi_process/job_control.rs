//! Ctrl-Z pauses the whole run and `fg` resumes it. The agents run in process groups of their
//! own (so that a terminal's Ctrl-C reaches the supervisor alone), so a terminal's SIGTSTP
//! reaches the supervisor alone too: it stops its local children, then itself, and continues
//! them when it is continued. A run paused as a whole restarts nobody and walks as it would
//! have (`tests/tests/faults.rs`). Agents on other machines are not paused: their host's
//! lockstep waits for physics.

use std::collections::BTreeSet;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use signal_hook::consts::{SIGCONT, SIGTSTP};
use signal_hook::iterator::{Handle, Signals};

/// The local children to pause and resume with the supervisor.
pub type Paused = Arc<Mutex<BTreeSet<u32>>>;

/// The thread that carries Ctrl-Z and `fg` over to the children, for as long as it lives.
pub struct JobControl {
    children: Paused,
    handle: Handle,
    thread: Option<JoinHandle<()>>,
}

impl JobControl {
    pub fn start() -> std::io::Result<JobControl> {
        let children: Paused = Arc::default();
        let mut signals = Signals::new([SIGTSTP, SIGCONT])?;
        let handle = signals.handle();
        let pids = Arc::clone(&children);
        let thread = std::thread::spawn(move || {
            for signal in signals.forever() {
                let resume = signal == SIGCONT;
                for &pid in pids.lock().expect("no panic holds the lock").iter() {
                    let _ = kill(Pid::from_raw(pid as i32), if resume { Signal::SIGCONT } else { Signal::SIGSTOP });
                }
                if !resume {
                    // Then stop as the terminal asked (SIGTSTP's default action).
                    let _ = signal_hook::low_level::emulate_default_handler(SIGTSTP);
                }
            }
        });
        Ok(JobControl { children, handle, thread: Some(thread) })
    }

    /// The set the children's reapers take themselves out of.
    pub fn children(&self) -> Paused {
        Arc::clone(&self.children)
    }
}

impl Drop for JobControl {
    fn drop(&mut self) {
        self.handle.close();
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}
