//! The `body-agent` binary refuses bad input before touching the bus.

use std::process::Command;

fn body_agent(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_body-agent")).args(args).output().expect("body-agent runs")
}

#[test]
fn bad_arguments_are_refused() {
    let missing = body_agent(&["--namespace", "x"]);
    assert_eq!(missing.status.code(), Some(2));
    let bad_namespace = body_agent(&["--namespace", "a/b", "--run-dir", "/tmp", "--velocity", "0.1,0,0", "--ticks", "1"]);
    assert_eq!(bad_namespace.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad_namespace.stderr).contains("invalid run namespace"));
    let bad_config = body_agent(&["--namespace", "ok", "--run-dir", "/nonexistent", "--velocity", "0.1,0,0", "--ticks", "1"]);
    assert!(String::from_utf8_lossy(&bad_config.stderr).contains("cannot read robot description"));
}
