//! `--live`, `--live-wait`, `--live-linger` (on `grasp` and `replay`): a run served to
//! Foxglove ([`deligrasp_log::live`]): the flags, starting the server before anything is
//! logged, moves or plays, waiting for a viewer first, and lingering after.

use std::net::SocketAddr;
use std::time::Duration;

use clap::Args;
use deligrasp_log::live::{sleep_unless, LiveError, LiveServer};

use crate::Error;

/// Where `--live` given without a value serves: loopback only, Foxglove's usual port.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// Longest `--live-wait` and `--live-linger` accept, s (a day: anything longer is a
/// typo, and `Duration` cannot hold every f64).
const MAX_SECONDS: f64 = 86_400.0;

/// The live view's flags, the same on every command that serves one.
#[derive(Debug, Clone, Args)]
pub struct LiveArgs {
    /// Serve the run live to Foxglove (its WebSocket protocol) on ADDR, an IP:PORT
    /// [default without a value: 127.0.0.1:8765; port 0: any free port]. In Foxglove:
    /// Open connection, Foxglove WebSocket, ws://ADDR. The topics, schemas, messages
    /// and log times are the run log's, so one layout (foxglove/deligrasp.json) shows
    /// both (a grasp with --no-log serves only its loop's: commands, samples, steps,
    /// the arm). A viewer never slows the run: one that falls behind loses the oldest
    /// messages. (sim-bus serves its emulator's state instead, on /sim/state.) Serve on
    /// loopback unless the network is trusted: there is no authentication. A port in use
    /// is refused before anything moves (exit 1).
    #[arg(
        long = "live",
        id = "live",
        value_name = "ADDR",
        num_args = 0..=1,
        require_equals = false,
        default_missing_value = DEFAULT_ADDR,
        value_parser = parse_addr
    )]
    pub addr: Option<SocketAddr>,

    /// Before the run starts, wait up to S seconds (0 to 86400) for a viewer to
    /// subscribe to a topic, so one started first sees the whole run [default: do not
    /// wait]. A stop signal ends the wait and the run.
    #[arg(
        long,
        value_name = "S",
        requires = "live",
        allow_hyphen_values = true,
        value_parser = parse_seconds
    )]
    pub live_wait: Option<f64>,

    /// Keep serving S seconds (0 to 86400) after the run ends (for a grasp: the gripper
    /// already left safe and the log finished) [default: 0, the server stops when the
    /// run ends]. A stop signal ends it early.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 0.0,
        hide_default_value = true,
        requires = "live",
        allow_hyphen_values = true,
        value_parser = parse_seconds
    )]
    pub live_linger: f64,
}

/// `--live ADDR`: an IP address and a port.
fn parse_addr(text: &str) -> Result<SocketAddr, String> {
    text.parse().map_err(|_| {
        format!(
            "{text:?} is not IP:PORT (e.g. {DEFAULT_ADDR}, or [::1]:8765; port 0: any free port)"
        )
    })
}

/// `--live-wait S`, `--live-linger S`: seconds, 0 to a day.
fn parse_seconds(text: &str) -> Result<f64, String> {
    number_within(text, &(0.0..=MAX_SECONDS))
        .ok_or_else(|| format!("{text:?} is not a number of seconds from 0 to {MAX_SECONDS}"))
}

/// `text` as a number within `range` (finite `range`: NaN and infinities are outside).
pub(super) fn number_within(text: &str, range: &std::ops::RangeInclusive<f64>) -> Option<f64> {
    text.parse::<f64>().ok().filter(|x| range.contains(x))
}

impl LiveArgs {
    /// Starts the server `--live` asks for with `start` (before the log starts, so a
    /// port in use refuses the run with nothing written and nothing moved) and says
    /// where; `None` without `--live`.
    pub fn start(
        &self,
        start: impl FnOnce(SocketAddr) -> Result<LiveServer, LiveError>,
    ) -> Result<Option<LiveServer>, Error> {
        let Some(addr) = self.addr else {
            return Ok(None);
        };
        let server = start(addr).map_err(|e| Error::Invalid {
            field: "--live",
            hint: format!("{e}; give another IP:PORT (port 0: any free one)"),
        })?;
        let shown = server.local_addr();
        errln!("live    ws://{shown} (Foxglove: Open connection, Foxglove WebSocket)");
        Ok(Some(server))
    }

    /// `--live-wait`: before the run, waits for a viewer to subscribe (`stopped`, a stop
    /// signal, ends the wait, and the run then ends at once as interrupted).
    pub fn wait(&self, server: &LiveServer, stopped: &dyn Fn() -> bool) {
        let Some(seconds) = self.live_wait else {
            return;
        };
        errln!("live    waiting up to {seconds} s for a viewer to subscribe");
        let timeout = Duration::from_secs_f64(seconds);
        if !server.wait_for_subscriber(timeout, stopped) && !stopped() {
            errln!("live    no viewer subscribed within {seconds} s; starting");
        }
    }

    /// `--live-linger`: after the run, keeps serving (unless `stopped`), then stops the
    /// server.
    pub fn finish(&self, server: Option<LiveServer>, stopped: &dyn Fn() -> bool) {
        let Some(server) = server else { return };
        let dropped = server.dropped_messages();
        if dropped > 0 {
            errln!("live    {dropped} messages dropped: the live server fell behind the run");
        }
        if self.live_linger > 0.0 {
            sleep_unless(Duration::from_secs_f64(self.live_linger), stopped);
        }
        server.stop();
    }
}
