//! The runtime helpers on top of the contract (`schemas`): what the binaries and the
//! supervisor use to move messages, never the agents' pure libraries.
//!
//! - [`bus`]: a run's directory and iceoryx2 node and services, with the same limits
//!   everywhere; sending, draining, waking;
//! - [`cpu`]: CPU time spent by a thread, a process, its reaped children;
//! - [`launch`]: the arguments every agent binary takes;
//! - [`latency`]: in-band latency histograms, recorded by receivers, merged per run;
//! - [`wire`]: the messages as protobuf outside shared memory (schemas named `hexapod.*`,
//!   decoding).

pub mod bus;
pub mod cpu;
pub mod latency;
pub mod launch;
pub mod wire;
