//! `latency-baseline --role clock|L1..R3 ...`: one process of the transport baseline that
//! `hexapod bench latency` runs beside the robot (see `supervisor::bench::baseline`). Not
//! meant to be started by hand.
//!
//! Start-up: each leg opens its link, then announces itself with a file `<role>.ready` in
//! the run directory; the clock starts tick 0 once all six have. At the end each process
//! writes its latency histograms into the run directory.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::Parser;
use runtime::bus::{self, RunPaths};
use schemas::{LegId, Namespace};
use supervisor::bench::baseline::link::{IceoryxLink, Link, Role, Transport, UdsLink, Wait};
use supervisor::bench::baseline::{node, role_name};

#[derive(Debug, Parser)]
#[command(name = "latency-baseline", about = "One process of hexapod's transport baseline (started by `hexapod bench latency`)")]
struct Args {
    /// `clock` or a leg (L1..R3).
    #[arg(long)]
    role: String,
    #[arg(long, value_enum)]
    transport: Transport,
    /// `block` or `spin-block`.
    #[arg(long)]
    wait: String,
    /// Spin budget of `spin-block` (us).
    #[arg(long, default_value_t = 0)]
    spin_us: u64,
    #[arg(long)]
    ticks: u64,
    #[arg(long)]
    rate_hz: f64,
    #[arg(long)]
    namespace: String,
    #[arg(long)]
    run_dir: PathBuf,
}

fn main() -> ExitCode {
    let args = Args::parse();
    bus::run_agent(&format!("latency-baseline {}", args.role), || run(&args))
}

fn run(args: &Args) -> Result<(), Box<dyn std::error::Error>> {
    let role = match args.role.as_str() {
        "clock" => Role::Clock,
        leg => Role::Leg(leg.parse::<LegId>().map_err(|e| e.to_string())?),
    };
    let wait = match args.wait.as_str() {
        "block" => Wait::Block,
        "spin-block" => Wait::SpinThenBlock { spin: Duration::from_micros(args.spin_us) },
        other => return Err(format!("--wait {other:?}: expected block or spin-block").into()),
    };
    let namespace = Namespace::new(&args.namespace)?;
    let run = RunPaths::new(namespace, &args.run_dir);
    let mut link: Box<dyn Link> = match args.transport {
        Transport::Iceoryx2 => Box::new(IceoryxLink::open(&run, role)?),
        Transport::Uds => Box::new(UdsLink::open(&run.dir, role)?),
    };
    let latency = match role {
        Role::Leg(leg) => {
            let ready = run.dir.join(format!("{}.ready", role_name(role)));
            std::fs::write(&ready, "").map_err(|e| format!("cannot write {}: {e}", ready.display()))?;
            node::run_leg(link.as_mut(), leg, wait, args.ticks)?
        }
        Role::Clock => {
            await_legs(&run)?;
            node::run_clock(link.as_mut(), wait, args.ticks, args.rate_hz)?
        }
    };
    Ok(run.save_latency(&format!("baseline-{}", role_name(role)), 0, &latency)?)
}

/// Wait until all six legs have announced themselves.
fn await_legs(run: &RunPaths) -> Result<(), Box<dyn std::error::Error>> {
    let started = Instant::now();
    while !LegId::ALL.iter().all(|leg| run.dir.join(format!("{leg}.ready")).exists()) {
        if started.elapsed() > Duration::from_secs(20) {
            return Err("the legs did not start within 20 s".into());
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}
