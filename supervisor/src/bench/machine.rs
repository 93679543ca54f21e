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
