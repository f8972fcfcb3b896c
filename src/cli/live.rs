//! `grasp --live`: the run served to Foxglove while it runs ([`deligrasp_log::live`]):
//! the flags' parsers, starting the server before anything is logged or moves, waiting
//! for a viewer before the grasp, and lingering after it.

use std::net::SocketAddr;
use std::time::Duration;

use deligrasp_core::stop::StopRequest;
use deligrasp_log::live::LiveServer;

use super::GraspArgs;
use crate::Error;

/// Where `--live` given without a value serves: loopback only, Foxglove's usual port.
pub(super) const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// Longest `--live-wait` and `--live-linger` accept, s (a day: anything longer is a
/// typo, and `Duration` cannot hold every f64).
const MAX_SECONDS: f64 = 86_400.0;

/// `--live ADDR`: an IP address and a port.
pub(super) fn parse_addr(text: &str) -> Result<SocketAddr, String> {
    text.parse().map_err(|_| {
        format!(
            "{text:?} is not IP:PORT (e.g. {DEFAULT_ADDR}, or [::1]:8765; port 0: any free port)"
        )
    })
}

/// `--live-wait S`, `--live-linger S`: seconds, finite, 0 to a day.
pub(super) fn parse_seconds(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(s) if s.is_finite() && (0.0..=MAX_SECONDS).contains(&s) => Ok(s),
        _ => Err(format!(
            "{text:?} is not a number of seconds from 0 to {MAX_SECONDS}"
        )),
    }
}

/// Starts the server `--live` asks for (before the log starts, so a port in use refuses
/// the grasp with nothing written and nothing moved); `None` without `--live`.
pub(super) fn start(args: &GraspArgs) -> Result<Option<LiveServer>, Error> {
    let Some(addr) = args.live else {
        return Ok(None);
    };
    let server = LiveServer::start(addr).map_err(|e| Error::Invalid {
        field: "--live",
        hint: format!("{e}; give another IP:PORT (port 0: any free one)"),
    })?;
    let shown = server.local_addr();
    errln!("live    ws://{shown} (Foxglove: Open connection, Foxglove WebSocket)");
    Ok(Some(server))
}

/// `--live-wait`: before the grasp, waits for a viewer to subscribe (a stop signal ends
/// the wait, and the grasp then ends at once as interrupted).
pub(super) fn wait(server: &LiveServer, args: &GraspArgs, stop: &StopRequest) {
    let Some(seconds) = args.live_wait else {
        return;
    };
    errln!("live    waiting up to {seconds} s for a viewer to subscribe");
    let timeout = Duration::from_secs_f64(seconds);
    if !server.wait_for_subscriber(timeout, &|| stop.is_requested()) && !stop.is_requested() {
        errln!("live    no viewer subscribed within {seconds} s; starting the grasp");
    }
}

/// `--live-linger`: after the grasp (the gripper already left safe and the log
/// finished), keeps serving, unless a stop signal came; then stops the server.
pub(super) fn finish(server: Option<LiveServer>, args: &GraspArgs, stop: &StopRequest) {
    let Some(server) = server else { return };
    if args.live_linger > 0.0 && !stop.is_requested() {
        // Waiting for a subscriber that never comes is a way to sleep that a stop
        // signal can cut short; one that already came returns at once, so poll.
        let deadline = std::time::Instant::now() + Duration::from_secs_f64(args.live_linger);
        while !stop.is_requested() {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            if left.is_zero() {
                break;
            }
            std::thread::sleep(left.min(Duration::from_millis(50)));
        }
    }
    server.stop();
}
