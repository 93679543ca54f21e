//! What a benchmark ran on.

use serde::Serialize;

#[derive(Debug, Clone, Serialize)]
pub struct Machine {
    pub cores: usize,
    pub kernel: String,
    pub cpu_model: String,
    /// `release` or `debug`: a debug build is many times slower and its figures say little.
    pub build: &'static str,
}

impl Machine {
    pub fn this() -> Machine {
        let read = |path: &str| std::fs::read_to_string(path).unwrap_or_default();
        let cpu_model = read("/proc/cpuinfo")
            .lines()
            .find_map(|line| line.strip_prefix("model name").and_then(|rest| rest.split_once(':')).map(|(_, m)| m.trim().to_string()))
            .unwrap_or_else(|| "unknown".into());
        Machine {
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
            kernel: format!("Linux {}", read("/proc/sys/kernel/osrelease").trim()),
            cpu_model,
            build: if cfg!(debug_assertions) { "debug" } else { "release" },
        }
    }

    /// One line for a report.
    pub fn describe(&self) -> String {
        format!("{} cores, {}, {}, {} build", self.cores, self.kernel, self.cpu_model, self.build)
    }
}

/// Time the hypervisor ran something else while this VM's vCPUs wanted to run (the `steal`
/// column of `/proc/stat`, all CPUs), in milliseconds since boot; `None` where it is not
/// reported. A stall of the whole VM shows here, not in any of our processes.
pub fn steal_ms() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    let steal_ticks: f64 = stat.lines().next()?.split_whitespace().nth(8)?.parse().ok()?;
    // /proc/stat counts in USER_HZ, which Linux fixes at 100 for user space.
    Some(steal_ticks * 10.0)
}
