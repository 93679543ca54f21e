//! Benchmarks of the running system (`hexapod bench ...`). Every figure is reported with the
//! machine and build it was measured on, and beside its baseline from the same invocation:
//! the machine is shared and noisy.

pub mod baseline;
mod error;
pub mod figures;
pub mod latency;
pub mod live;
pub mod machine;
pub mod realtime;
pub mod soak;
pub mod throughput;

pub use error::BenchError;
