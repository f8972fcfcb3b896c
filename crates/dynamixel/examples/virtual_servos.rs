//! Talks to two emulated AX-12A servos as to real ones: ping, a goal for both in
//! one SYNC_WRITE, goal and present position read back (the emulation has no physics:
//! its present position stays where it was). With `--port /dev/ttyUSB0` (or a pty
//! from `deligrasp sim-bus --pty`) the same calls go to a real bus at 1 Mbps.
//!
//! `cargo run -p deligrasp-dynamixel --example virtual_servos [-- --port PATH]`

use std::process::ExitCode;

use deligrasp_dynamixel::{ax12, virtual_chain::VirtualChain, Bus, BusError, Transport};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let outcome = match args.as_slice() {
        [] => talk(VirtualChain::new([1, 2])),
        [flag, path] if flag == "--port" => {
            match deligrasp_dynamixel::transport::open_serial(path, 1_000_000) {
                Ok(port) => talk(port),
                Err(e) => {
                    eprintln!("error: cannot open {path}: {e}");
                    return ExitCode::FAILURE;
                }
            }
        }
        _ => {
            eprintln!("usage: virtual_servos [--port PATH]");
            return ExitCode::from(2);
        }
    };
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn talk(transport: impl Transport) -> Result<(), BusError> {
    let mut bus = Bus::new(transport);
    for id in [1, 2] {
        bus.ping(id)?;
    }
    let (left, right) = (412u16.to_le_bytes(), 612u16.to_le_bytes());
    bus.sync_write(ax12::GOAL_POSITION.address, 2, &[(1, &left), (2, &right)])?;
    for id in [1, 2] {
        // Goal (30-31) and present position (36-37) are ticks, 0.29 degrees each.
        let (mut goal, mut present) = ([0u8; 2], [0u8; 2]);
        bus.read(id, ax12::GOAL_POSITION.address, &mut goal)?;
        bus.read(id, ax12::PRESENT_POSITION.address, &mut present)?;
        println!(
            "motor {id}: goal {} ticks, present {} ticks",
            u16::from_le_bytes(goal),
            u16::from_le_bytes(present)
        );
    }
    println!(
        "{} requests, {} replies",
        bus.counters().sent,
        bus.counters().received
    );
    Ok(())
}
