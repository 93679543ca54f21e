//! CPU time (user + system) spent so far, as the kernel accounts it (`getrusage`): by the
//! calling thread, by this whole process, and by its children that have been waited for
//! (with their own waited-for descendants). The throughput benchmark compares them with
//! wall time to show what bounds a run. And the time another process on this machine has
//! been runnable but given no core ([`run_queue_wait`]): physics does not call an agent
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

/// How long process `pid`'s main thread has waited on a run queue so far: runnable, but
/// given no core (`/proc/PID/schedstat`, its second field, ns). `None` when it cannot be read
/// (the process is gone, or the kernel keeps no scheduler statistics).
pub fn run_queue_wait(pid: u32) -> Option<Duration> {
    let stats = std::fs::read_to_string(format!("/proc/{pid}/schedstat")).ok()?;
    stats.split_whitespace().nth(1)?.parse().ok().map(Duration::from_nanos)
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
    fn a_process_that_waited_for_a_core_has_its_run_queue_wait_read_and_a_gone_one_has_none() {
        let mine = run_queue_wait(std::process::id()).expect("this process's schedstat");
        // Yielding puts this thread back on the run queue; the total never goes down.
        for _ in 0..100 {
            std::thread::yield_now();
        }
        assert!(run_queue_wait(std::process::id()).unwrap() >= mine);
        assert_eq!(run_queue_wait(u32::MAX), None);
    }
}
