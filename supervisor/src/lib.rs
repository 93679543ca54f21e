//! The supervisor's library: how runs are set up, executed, observed, analysed, swept and
//! benchmarked. The `hexapod` binary (`main.rs`, `cli/`) is its command-line front end: its
//! subcommands parse, call one of these and print.
//!
//! The layers, each using only those below it (none imports one above):
//!
//! - `sweep`, `bench`: many runs and their figures; the benchmarks of the running system.
//! - `analyse`: what a run's messages show (digest, metrics, restarts, summary), from a live
//!   run or its recording (report).
//! - `observe`: the channels a run shows and their sinks (MCAP recording, live view).
//! - `run`: setting a run up, checking it, executing it in one process or as nine, faults
//!   and supervision. Both runners hand each tick to the caller's observer.
//! - `tick`: one control tick's messages, the unit all of them share; `plot`: drawing
//!   helpers shared by every figure.
//!
//! Below them all is the contract (`schemas`) and the agents' pure cores (`leg-agent`,
//! `body-agent`, `physics-agent`).

pub mod analyse;
pub mod bench;
pub mod observe;
pub mod plot;
pub mod run;
pub mod sweep;
pub mod tick;
