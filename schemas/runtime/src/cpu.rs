//! CPU time (user + system) spent so far, as the kernel accounts it (`getrusage`): by the
//! calling thread, by this whole process, and by its children that have been waited for
//! (with their own waited-for descendants). The throughput benchmark compares them with
//! wall time to show what bounds a run.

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
}
