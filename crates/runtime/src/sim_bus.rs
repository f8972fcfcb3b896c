//! The simulated MAGPIE served on a pseudo-terminal: any Dynamixel client (this driver,
//! the ROBOTIS SDK) opens the printed path like a USB adapter and talks Protocol 1.0 to
//! two emulated AX-12A servos whose physics is the simulator's, in real time.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use deligrasp_core::dynamixel::ax12;
use deligrasp_core::magpie::virtual_bus::{Injection, VirtualMagpie};
use deligrasp_log::messages::{EmulatedMotor, EmulatorMessage};
use serialport::{SerialPort, TTYPort};

use crate::Error;

mod follow;

pub use follow::ArmFollower;

/// How long one read of the pty waits for bytes before the physics is advanced anyway.
const POLL: Duration = Duration::from_millis(2);

/// A pseudo-terminal pair with the emulation behind its master side.
pub struct PtyServer {
    master: TTYPort,
    // Kept open so the pty does not hang up between clients.
    _slave: TTYPort,
    path: PathBuf,
    link: Option<PathBuf>,
}

impl PtyServer {
    /// Opens a pty pair; `link`, if given, is made a symlink to the slave's path. `link`
    /// must be absent or a symlink (a stale one is replaced); anything else is refused.
    pub fn open(link: Option<&Path>) -> Result<Self, Error> {
        let (mut master, slave) = TTYPort::pair().map_err(|e| {
            std::io::Error::other(format!("cannot open a pseudo-terminal pair: {e}"))
        })?;
        master
            .set_timeout(POLL)
            .map_err(|e| std::io::Error::other(e.to_string()))?;
        let path = slave
            .name()
            .map(PathBuf::from)
            .ok_or_else(|| std::io::Error::other("the pty has no name"))?;
        let link = match link {
            Some(link) => {
                make_link(link, &path)?;
                Some(link.to_path_buf())
            }
            None => None,
        };
        Ok(Self {
            master,
            _slave: slave,
            path,
            link,
        })
    }

    /// The path clients open (the symlink if one was asked for).
    pub fn path(&self) -> &Path {
        self.link.as_deref().unwrap_or(&self.path)
    }

    /// The pty slave's own path (`/dev/pts/N`).
    pub fn device(&self) -> &Path {
        &self.path
    }

    /// Serves until `stop` is set: advances the physics with wall-clock time and answers
    /// every complete instruction packet. `poll` runs at least every few milliseconds
    /// between packets (to apply commands). Returns the number of packets answered.
    pub fn serve(
        &mut self,
        magpie: &mut VirtualMagpie,
        stop: &AtomicBool,
        poll: &mut dyn FnMut(&mut VirtualMagpie),
    ) -> Result<u64, Error> {
        use deligrasp_core::Gripper;
        let start = Instant::now();
        let offset_s = magpie.sim().now_s();
        let mut input = Vec::with_capacity(256);
        let mut buf = [0u8; 256];
        let mut answered = 0u64;
        while !stop.load(Ordering::SeqCst) {
            poll(magpie);
            let n = match self.master.read(&mut buf) {
                Ok(n) => n,
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::TimedOut
                            | std::io::ErrorKind::WouldBlock
                            | std::io::ErrorKind::Interrupted
                    ) =>
                {
                    0
                }
                // EIO: no client has the slave open at the moment; keep serving.
                Err(e) if e.raw_os_error() == Some(5) => {
                    std::thread::sleep(POLL);
                    0
                }
                Err(e) => return Err(e.into()),
            };
            let due_s = offset_s + start.elapsed().as_secs_f64();
            let now_s = magpie.sim().now_s();
            magpie.sim_mut().advance(due_s - now_s);
            if n == 0 {
                continue;
            }
            input.extend_from_slice(buf.get(..n).unwrap_or_default());
            let reply = magpie.serve_stream(&mut input);
            if !reply.is_empty() {
                self.master.write_all(&reply)?;
                answered += 1;
            }
        }
        Ok(answered)
    }
}

/// What `magpie` emulates now: the object's truth and both servos' registers, as
/// `sim-bus --live` serves it.
///
/// ```
/// use deligrasp_core::magpie::{virtual_bus::VirtualMagpie, Calibration};
/// use deligrasp_core::sim::{SimConfig, SimGripper, SimObject};
/// let sim = SimGripper::new(SimObject { name: "box".to_string(), width_mm: 40.0, mass_g: 50.0, k_n_per_m: 1000.0, friction_coefficient: 0.5, ..SimObject::PLAIN }, SimConfig::default(), 0);
/// let mut magpie = VirtualMagpie::new(sim, &Calibration::default());
/// let state = deligrasp_runtime::sim_bus::emulator_state(&mut magpie);
/// assert_eq!(state.motors.map(|m| m.id), [1, 2]);
/// assert_eq!(state.contact_force_n, 0.0);
/// ```
pub fn emulator_state(magpie: &mut VirtualMagpie) -> EmulatorMessage {
    use deligrasp_core::Gripper;
    let mut motor = |finger: usize| {
        magpie
            .motor_mut(finger)
            .map_or_else(EmulatedMotor::default, |m| EmulatedMotor {
                id: m.id(),
                torque_enabled: m.get(ax12::TORQUE_ENABLE) != 0,
                goal_position_ticks: m.get(ax12::GOAL_POSITION),
                torque_limit_ticks: m.get(ax12::TORQUE_LIMIT),
                present_position_ticks: m.get(ax12::PRESENT_POSITION),
                present_load_raw: m.get(ax12::PRESENT_LOAD),
            })
    };
    let motors = [motor(0), motor(1)];
    let sim = magpie.sim();
    EmulatorMessage {
        t_s: sim.now_s(),
        aperture_mm: sim.true_aperture_mm(),
        goal_aperture_mm: sim.goal_aperture_mm(),
        contact_force_n: sim.true_contact_force_n(),
        moving: sim.is_moving(),
        motors,
    }
}

/// What a running server's commands (one a line, on `sim-bus --commands`' stdin) look
/// like, for help texts.
pub const COMMANDS: &str = "inject SPEC (or inject KIND ID [@WHEN]), clear [ID], help";

/// Runs one command line on `magpie` and returns the answer line: `ok ...` once it has
/// taken effect, `error: ...` naming what was wrong (nothing changed then).
///
/// ```
/// use deligrasp_runtime::sim_bus::answer;
/// use deligrasp_core::magpie::{virtual_bus::VirtualMagpie, Calibration};
/// use deligrasp_core::sim::{SimConfig, SimGripper, SimObject};
/// let sim = SimGripper::new(SimObject { name: "box".to_string(), width_mm: 40.0, mass_g: 50.0, k_n_per_m: 1000.0, friction_coefficient: 0.5, ..SimObject::PLAIN }, SimConfig::default(), 0);
/// let mut magpie = VirtualMagpie::new(sim, &Calibration::default());
/// assert_eq!(answer(&mut magpie, "inject overload 1 @sync_write=3"), "ok inject overload:1@sync_write=3");
/// assert_eq!(answer(&mut magpie, "clear"), "ok clear");
/// assert!(answer(&mut magpie, "inject overload:9").starts_with("error: "));
/// ```
pub fn answer(magpie: &mut VirtualMagpie, line: &str) -> String {
    match run_command(magpie, line) {
        Ok(done) => format!("ok {done}"),
        Err(problem) => format!("error: {problem}"),
    }
}

fn run_command(magpie: &mut VirtualMagpie, line: &str) -> Result<String, String> {
    let mut words = line.split_whitespace();
    match words.next() {
        Some("inject") => {
            let words: Vec<&str> = words.collect();
            let spec = match words.as_slice() {
                [] => return Err(format!("inject needs a fault (commands: {COMMANDS})")),
                [spec, ..] if spec.contains(':') => words.concat(),
                [kind, rest @ ..] => format!("{kind}:{}", rest.concat()),
            };
            let injection: Injection = spec.parse().map_err(|e| format!("{e}"))?;
            magpie.inject(injection).map_err(|e| e.to_string())?;
            Ok(format!("inject {injection}"))
        }
        Some("clear") => {
            let id = match words.next() {
                None => None,
                Some(id) => Some(
                    id.parse::<u8>()
                        .map_err(|_| format!("clear: {id:?} is not a motor ID"))?,
                ),
            };
            magpie.clear_faults(id);
            Ok(id.map_or("clear".into(), |id| format!("clear {id}")))
        }
        Some("help") => Ok(format!("commands: {COMMANDS}")),
        Some(other) => Err(format!("unknown command {other:?} (commands: {COMMANDS})")),
        None => Err(format!("an empty line (commands: {COMMANDS})")),
    }
}

impl Drop for PtyServer {
    /// Removes the link, on every way out of `serve` (a stop request or an error), unless
    /// another server has taken the path over since.
    fn drop(&mut self) {
        if let Some(link) = &self.link {
            if std::fs::read_link(link).is_ok_and(|target| target == self.path) {
                let _ = std::fs::remove_file(link);
            }
        }
    }
}

/// Makes `link` a symlink to `target`. Replaces only a symlink (a link a killed server
/// left behind): anything else at `link` is refused and left untouched.
fn make_link(link: &Path, target: &Path) -> Result<(), Error> {
    let invalid = |hint: String| Error::Invalid {
        field: "<link>",
        hint: format!("{}: {hint}", link.display()),
    };
    match link.symlink_metadata() {
        Ok(meta) if meta.file_type().is_symlink() => std::fs::remove_file(link)
            .map_err(|e| invalid(format!("cannot replace the old link: {e}")))?,
        Ok(_) => {
            return Err(invalid(
                "exists and is not a symlink; refusing to replace it (remove it or choose \
                 another path)"
                    .into(),
            ))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(invalid(e.to_string())),
    }
    // Fails rather than overwrites if something appeared at `link` meanwhile.
    std::os::unix::fs::symlink(target, link)
        .map_err(|e| invalid(format!("cannot make the link: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_regular_file_is_refused_and_kept() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("data.csv");
        std::fs::write(&file, "1,2,3").unwrap();
        let err = PtyServer::open(Some(&file)).err().unwrap().to_string();
        assert!(
            err.contains("data.csv") && err.contains("not a symlink"),
            "{err}"
        );
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "1,2,3");
    }

    #[test]
    fn the_link_goes_when_the_server_does() {
        let dir = tempfile::tempdir().unwrap();
        let link = dir.path().join("magpie");
        let server = PtyServer::open(Some(&link)).unwrap();
        assert_eq!(std::fs::read_link(&link).unwrap(), server.device());
        drop(server);
        assert!(link.symlink_metadata().is_err());
    }

    #[test]
    fn a_link_taken_over_by_another_server_is_left_alone() {
        let dir = tempfile::tempdir().unwrap();
        let link = dir.path().join("magpie");
        let first = PtyServer::open(Some(&link)).unwrap();
        let second = PtyServer::open(Some(&link)).unwrap();
        drop(first);
        assert_eq!(std::fs::read_link(&link).unwrap(), second.device());
        drop(second);
        assert!(link.symlink_metadata().is_err());
    }
}
