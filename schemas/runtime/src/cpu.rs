//! CPU time (user + system) spent so far, as the kernel accounts it (`getrusage`): by the
//! calling thread, by this whole process, and by its children that have been waited for
//! (with their own waited-for descendants). The throughput benchmark compares them with
//! wall time to show what bounds a run. And the time another process on this machine has
//! been runnable but given no core ([`scheduling`]): physics does not call an agent
//! hung for the time a busy machine kept it waiting.

use std::time::Duration;

use nix::sys::resource::{UsageWho, getrusage};
use nix::sys::time::TimeVal;

/// CPU time of the calling thread.
pub fn this_thread() -> Duration {
    spent(UsageWho::RUSAGE_THREAD)
}

/// CPU time of every thread of this process.
pub fn this_process() -> Duration {
    spent(UsageWho::RUSAGE_SELF)
}

/// CPU time of this process's children that have exited and been reaped.
pub fn reaped_children() -> Duration {
    spent(UsageWho::RUSAGE_CHILDREN)
}

fn spent(who: UsageWho) -> Duration {
    // getrusage fails only for an invalid `who`, and these three are valid on Linux.
    let usage = getrusage(who).expect("getrusage of a valid target");
    duration(usage.user_time()) + duration(usage.system_time())
}

fn duration(time: TimeVal) -> Duration {
    Duration::new(time.tv_sec().max(0) as u64, (time.tv_usec().max(0) as u32) * 1000)
}

/// What the kernel's scheduler says of a process's main thread so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Scheduling {
    /// Time it ran on a core (`/proc/PID/schedstat`, first field).
    pub on_cpu: Duration,
    /// Time it waited on a run queue, runnable but given no core, counting the waits that
    /// have ended (the kernel adds a wait when the thread gets its core: one in progress is
    /// not in it yet; schedstat's second field).
    pub run_queue_waits: Duration,
    /// Runnable now: running, or on a run queue (state R in `/proc/PID/stat`).
    pub runnable: bool,
}

/// The scheduler's view of process `pid` (see [`Scheduling`]); `None` when it cannot be
/// read (the process is gone, or the kernel keeps no scheduler statistics).
pub fn scheduling(pid: u32) -> Option<Scheduling> {
    let schedstat = std::fs::read_to_string(format!("/proc/{pid}/schedstat")).ok()?;
    let mut fields = schedstat.split_whitespace().map(|field| field.parse().ok().map(Duration::from_nanos));
    let (on_cpu, run_queue_waits) = (fields.next()??, fields.next()??);
    Some(Scheduling { on_cpu, run_queue_waits, runnable: state(pid)? == 'R' })
}

/// Process `pid`'s state letter in `/proc/PID/stat` (`R` runnable, `S` sleeping, `T`
/// stopped, `Z` a zombie not reaped yet); `None` when it is gone.
pub fn state(pid: u32) -> Option<char> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The state follows the command name, which is in parentheses and may hold anything.
    stat.rsplit_once(')')?.1.trim_start().chars().next()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_busy_thread_spends_cpu_time_that_its_process_counts_too() {
        let (thread_before, process_before) = (this_thread(), this_process());
        let started = std::time::Instant::now();
        let mut x = 0u64;
        while started.elapsed() < Duration::from_millis(50) {
            x = std::hint::black_box(x.wrapping_mul(31).wrapping_add(7));
        }
        let spent = this_thread() - thread_before;
        assert!(spent >= Duration::from_millis(10), "spent {spent:?} in 50 ms of spinning");
        assert!(this_process() - process_before >= spent);
    }

    #[test]
    fn a_running_process_is_runnable_and_its_times_grow_and_a_gone_one_has_none() {
        // This test's own thread (a tid reads like a pid; the process's main thread waits).
        let me = nix::unistd::gettid().as_raw() as u32;
        let before = scheduling(me).expect("this thread's schedstat");
        assert!(before.runnable, "reading it, this thread runs");
        let started = std::time::Instant::now();
        while started.elapsed() < Duration::from_millis(20) {
            std::thread::yield_now();
        }
        let after = scheduling(me).unwrap();
        assert!(after.on_cpu > before.on_cpu && after.run_queue_waits >= before.run_queue_waits, "{before:?} -> {after:?}");
        assert_eq!(scheduling(u32::MAX), None);
    }

    #[test]
    fn a_sleeping_child_is_not_runnable() {
        let mut child = std::process::Command::new("sleep").arg("30").spawn().unwrap();
        // On a loaded machine the child may take a while to exec and fall asleep.
        let started = std::time::Instant::now();
        let mut seen = scheduling(child.id());
        while seen.is_some_and(|s| s.runnable) && started.elapsed() < Duration::from_secs(10) {
            std::thread::sleep(Duration::from_millis(20));
            seen = scheduling(child.id());
        }
        child.kill().unwrap();
        child.wait().unwrap();
        assert!(!seen.expect("the child's schedstat").runnable);
    }
}
