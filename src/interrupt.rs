//! SIGINT (Ctrl-C), SIGTERM and SIGHUP as one stop request: the first asks the running
//! grasp to stop (the gripper is then made safe and the log finished); a second one ends
//! the process at once with `128 + signal` (130 for a second Ctrl-C).
//!
//! The handler is installed by the first call to [`flag`]; before that the operating
//! system's default (end the process) applies, which is safe while nothing has moved.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

use deligrasp_core::stop::StopRequest;
use deligrasp_core::GripperError;

/// The signals that stop a run.
pub const STOP_SIGNALS: [i32; 3] = [
    signal_hook::consts::SIGINT,
    signal_hook::consts::SIGTERM,
    signal_hook::consts::SIGHUP,
];

/// The signal that asked the run to stop (0: none yet).
static RECEIVED: AtomicI32 = AtomicI32::new(0);

/// What the signal thread sets: a flag for loops that only poll (the sim-bus server) and
/// the stop request a grasp's gripper watches.
struct Watch {
    flag: Arc<AtomicBool>,
    stop: StopRequest,
}

static WATCH: OnceLock<Watch> = OnceLock::new();

fn watch() -> &'static Watch {
    WATCH.get_or_init(|| {
        let watch = Watch {
            flag: Arc::new(AtomicBool::new(false)),
            stop: StopRequest::new(),
        };
        if let Err(e) = install(watch.flag.clone(), watch.stop.clone()) {
            eprintln!("warning: SIGINT, SIGTERM and SIGHUP will end the process at once: {e}");
        }
        watch
    })
}

/// The process-wide stop flag, with the signal handler installed on first use.
pub fn flag() -> Arc<AtomicBool> {
    watch().flag.clone()
}

/// The process-wide stop request a grasp watches (through
/// [`deligrasp_core::stop::Stoppable`]), with the signal handler installed on first use:
/// a stop signal requests [`GripperError::Interrupted`]. Other causes (a log that can no
/// longer be written) may request a stop on it too.
pub fn stop_request() -> StopRequest {
    watch().stop.clone()
}

/// Watches the stop signals on a thread of its own (signal-hook's self-pipe), so the
/// handling may print and exit, which a signal handler itself may not.
fn install(flag: Arc<AtomicBool>, stop: StopRequest) -> std::io::Result<()> {
    let mut signals = signal_hook::iterator::Signals::new(STOP_SIGNALS)?;
    std::thread::Builder::new()
        .name("deligrasp-signals".into())
        .spawn(move || {
            for signal in signals.forever() {
                if let Some(code) = respond(&flag, &stop, signal) {
                    std::process::exit(code);
                }
                eprintln!(
                    "{}: stopping (send it again to quit at once)",
                    signal_name(signal)
                );
            }
        })?;
    Ok(())
}

/// Longest a second signal waits for a release already under way before the process ends.
const SAFE_WAIT: Duration = Duration::from_secs(1);

/// What a stop signal does: the first asks the run to stop (`None`: go on); a second,
/// any of the three, is the user insisting: the exit code to end with, once the gripper
/// the first one is making safe is safe (waited for at most [`SAFE_WAIT`]).
fn respond(flag: &AtomicBool, stop: &StopRequest, signal: i32) -> Option<i32> {
    if flag.swap(true, Ordering::SeqCst) {
        stop.wait_until_safe(SAFE_WAIT);
        remove_forced_exit_files();
        return Some(128 + signal);
    }
    RECEIVED.store(signal, Ordering::SeqCst);
    stop.request(GripperError::Interrupted);
    None
}

/// Files to remove if a second signal ends the process at once, skipping every `Drop`
/// (the `sim-bus --link` symlink).
static FORCED_EXIT_FILES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Removes `path` should a second signal end the process at once.
pub fn remove_on_forced_exit(path: PathBuf) {
    let mut files = FORCED_EXIT_FILES.lock().unwrap_or_else(|p| p.into_inner());
    files.push(path);
}

fn remove_forced_exit_files() {
    let files = FORCED_EXIT_FILES.lock().unwrap_or_else(|p| p.into_inner());
    for path in files.iter() {
        let _ = std::fs::remove_file(path);
    }
}

/// Whether a stop signal arrived, without installing the handler: `false` in a program
/// that never asked for one (a library user keeps the default signal behaviour).
pub fn pending() -> bool {
    WATCH.get().is_some_and(|w| w.flag.load(Ordering::SeqCst))
}

/// The name of the stop signal that arrived (`SIGTERM`), if one did.
pub fn received() -> Option<&'static str> {
    match RECEIVED.load(Ordering::SeqCst) {
        0 => None,
        signal => Some(signal_name(signal)),
    }
}

/// `SIGINT`, `SIGTERM`, `SIGHUP`; `signal` for any other number.
pub fn signal_name(signal: i32) -> &'static str {
    match signal {
        signal_hook::consts::SIGINT => "SIGINT",
        signal_hook::consts::SIGTERM => "SIGTERM",
        signal_hook::consts::SIGHUP => "SIGHUP",
        _ => "signal",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_signal_stops_the_run_and_a_second_ends_the_process() {
        let (flag, stop) = (AtomicBool::new(false), StopRequest::new());
        assert_eq!(respond(&flag, &stop, signal_hook::consts::SIGINT), None);
        assert_eq!(stop.check(), Err(GripperError::Interrupted));
        assert_eq!(received(), Some("SIGINT"));
        assert_eq!(
            respond(&flag, &stop, signal_hook::consts::SIGTERM),
            Some(143)
        );
        assert_eq!(
            respond(&flag, &stop, signal_hook::consts::SIGINT),
            Some(130)
        );
    }
}
