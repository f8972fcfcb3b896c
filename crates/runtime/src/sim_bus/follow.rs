//! The arm the simulated gripper hangs from (`sim-bus --arm ur:HOST`): its tool's vertical
//! speed, read from the arm's RTDE stream on a thread of its own, so the simulated object
//! rises, falls and slips with the real (or virtual) lift.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use deligrasp_ur::client::{Client, ClientConfig, RtdeError};

use crate::Error;

/// The one output followed: the tool's velocity (x, y, z, then rotation), m/s.
const SPEED: &str = "actual_TCP_speed";

/// Reports older than this count as none: the arm is taken to have stopped, as a real
/// one does on its watchdog when its stream is lost.
const STALE: Duration = Duration::from_millis(50);

/// How long one read waits before the follower checks whether to stop.
const READ_TIMEOUT: Duration = Duration::from_millis(100);

/// How long the follower waits before connecting again after the stream was lost.
const RECONNECT: Duration = Duration::from_millis(100);

/// The newest report and how many came before it.
#[derive(Debug, Clone, Copy, Default)]
struct Latest {
    count: u64,
    speed_m_per_s: f64,
    at: Option<Instant>,
}

/// Follows an arm's tool speed until dropped.
pub struct ArmFollower {
    latest: Arc<Mutex<Latest>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    taken: u64,
    stopped_given: bool,
}

impl ArmFollower {
    /// Connects to the arm's RTDE interface at `rtde` and follows it, reconnecting
    /// whenever the stream is lost.
    ///
    /// # Errors
    /// [`Error::Invalid`] (`--arm`) when the first connection fails: nothing to follow.
    pub fn start(rtde: SocketAddr) -> Result<Self, Error> {
        let client = subscribe(rtde).map_err(|e| Error::Invalid {
            field: "--arm",
            hint: format!("cannot follow the arm's RTDE stream at {rtde}: {e}"),
        })?;
        let latest = Arc::new(Mutex::new(Latest::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let (writing, stopping) = (Arc::clone(&latest), Arc::clone(&stop));
        let thread = std::thread::Builder::new()
            .name("sim-bus-arm".into())
            .spawn(move || follow(rtde, client, &writing, &stopping))?;
        Ok(Self {
            latest,
            stop,
            thread: Some(thread),
            taken: 0,
            stopped_given: false,
        })
    }

    /// The tool's vertical speed (m/s, up positive) if a report came since the last
    /// call; `Some(0.0)` once when reports stop coming; otherwise `None`.
    pub fn take(&mut self) -> Option<f64> {
        let latest = *lock(&self.latest);
        if latest.count > self.taken && latest.at.is_some_and(|at| at.elapsed() < STALE) {
            self.taken = latest.count;
            self.stopped_given = false;
            return Some(latest.speed_m_per_s);
        }
        let stale = latest.at.is_none_or(|at| at.elapsed() >= STALE);
        (stale && !std::mem::replace(&mut self.stopped_given, true)).then_some(0.0)
    }
}

impl Drop for ArmFollower {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

fn lock(latest: &Mutex<Latest>) -> MutexGuard<'_, Latest> {
    latest.lock().unwrap_or_else(|e| e.into_inner())
}

/// A client streaming [`SPEED`] at the controller's highest rate.
fn subscribe(rtde: SocketAddr) -> Result<Client<std::net::TcpStream>, RtdeError> {
    let mut client = Client::connect(rtde, ClientConfig::default())?;
    let hz = client.controller_version().max_frequency_hz();
    client.setup_outputs(&[SPEED], hz)?;
    client.start()?;
    Ok(client)
}

/// Reads reports into `latest` until `stop`, connecting again after every loss.
fn follow(
    rtde: SocketAddr,
    first: Client<std::net::TcpStream>,
    latest: &Mutex<Latest>,
    stop: &AtomicBool,
) {
    let mut client = Some(first);
    while !stop.load(Ordering::SeqCst) {
        let Some(c) = client.as_mut() else {
            std::thread::sleep(RECONNECT);
            client = subscribe(rtde).ok();
            continue;
        };
        match c.receive(READ_TIMEOUT) {
            Ok(data) => {
                let Some(speed) = data.vector6d(SPEED) else {
                    continue;
                };
                let mut l = lock(latest);
                l.count += 1;
                l.speed_m_per_s = speed[2];
                l.at = Some(data.received);
            }
            Err(RtdeError::Timeout { .. }) => {}
            Err(_) => client = None,
        }
    }
}

#[cfg(test)]
mod tests {
    use deligrasp_ur::virtual_controller::{VirtualConfig, VirtualController};

    use super::*;

    #[test]
    fn follows_a_resting_arm_and_its_loss() {
        let controller = VirtualController::serve("127.0.0.1:0", VirtualConfig::default()).unwrap();
        let mut follower = ArmFollower::start(controller.rtde_addr()).unwrap();
        let deadline = Instant::now() + Duration::from_secs(2);
        let speed = loop {
            if let Some(speed) = follower.take().filter(|_| follower.taken > 0) {
                break speed;
            }
            assert!(Instant::now() < deadline, "no report from the virtual arm");
            std::thread::sleep(Duration::from_millis(1));
        };
        assert_eq!(speed, 0.0);
        drop(controller);
        // The stream gone, the arm counts as stopped, once.
        std::thread::sleep(STALE * 3);
        let mut given = Vec::new();
        while let Some(speed) = follower.take() {
            given.push(speed);
        }
        assert_eq!(given.last(), Some(&0.0));
        assert_eq!(follower.take(), None);
    }

    #[test]
    fn no_arm_is_an_error_naming_the_flag_and_address() {
        let free = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = free.local_addr().unwrap();
        drop(free);
        let err = ArmFollower::start(addr).err().unwrap().to_string();
        assert!(
            err.contains("--arm") && err.contains(&addr.to_string()),
            "{err}"
        );
    }
}
