//! Shared by the integration tests that run `deligrasp sim-bus`: the child-process
//! wrapper, stop signals, a hang guard, and the servos' registers read back over the pty
//! with the project's own Dynamixel bus (as a script checking a real gripper would).

#![cfg(unix)]
// Each test file uses its own part of this module.
#![allow(dead_code)]

use std::fs::File;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, ExitStatus, Output, Stdio};
use std::time::{Duration, Instant};

use deligrasp_core::dynamixel::protocol1::ErrorFlags;
use deligrasp_core::dynamixel::transport::open_serial;
use deligrasp_core::dynamixel::{ax12, Bus, BusConfig, BusError, ServoError};
use deligrasp_core::magpie::Calibration;

/// The `deligrasp` binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_deligrasp");

/// How long a child may take before the test calls it hung. Not a speed claim: only
/// there so a broken build fails instead of hanging the suite.
pub const HANG_GUARD: Duration = Duration::from_secs(30);

/// A running `deligrasp sim-bus --pty --link DIR/magpie`, killed on drop.
pub struct SimBus {
    /// The process.
    pub child: Child,
    /// The link clients open.
    pub path: String,
    /// Where its stderr goes (read it to explain a failure).
    pub stderr_path: PathBuf,
    stdout: BufReader<ChildStdout>,
    stdin: Option<ChildStdin>,
}

impl SimBus {
    /// Serves `object` with no faults.
    pub fn start(dir: &Path, object: &str) -> Self {
        Self::start_with(dir, object, &[])
    }

    /// Serves `object` with extra `sim-bus` arguments (`--inject ...`, `--commands`).
    pub fn start_with(dir: &Path, object: &str, extra: &[&str]) -> Self {
        let link = dir.join("magpie");
        let stderr_path = dir.join("sim-bus.stderr");
        let stderr = File::create(&stderr_path).expect("stderr file");
        let mut child = Command::new(BIN)
            .args(["sim-bus", "--pty", "--object", object])
            .args(extra)
            .arg("--link")
            .arg(&link)
            .current_dir(dir)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(stderr)
            .spawn()
            .expect("sim-bus starts");
        let stdin = child.stdin.take();
        let mut stdout = BufReader::new(child.stdout.take().expect("piped stdout"));
        let mut first = String::new();
        stdout
            .read_line(&mut first)
            .expect("sim-bus prints its path");
        let path = first.trim().to_string();
        let bus = Self {
            child,
            path,
            stderr_path,
            stdout,
            stdin,
        };
        assert_eq!(
            Path::new(&bus.path),
            link,
            "sim-bus prints the link it made; stderr: {}",
            bus.stderr()
        );
        bus
    }

    /// What sim-bus wrote on stderr so far.
    pub fn stderr(&self) -> String {
        std::fs::read_to_string(&self.stderr_path).unwrap_or_default()
    }

    /// Sends one command line (sim-bus started with `--commands`) and returns its answer
    /// line: once it is back, the command has taken effect.
    pub fn command(&mut self, line: &str) -> String {
        let stdin = self.stdin.as_mut().expect("sim-bus stdin");
        writeln!(stdin, "{line}").expect("sim-bus reads commands");
        stdin.flush().expect("sim-bus reads commands");
        let mut answer = String::new();
        self.stdout.read_line(&mut answer).expect("sim-bus answers");
        answer.trim_end().to_string()
    }

    /// Sends `signal` (`TERM`, `HUP`, `INT`) and waits for the exit.
    pub fn stop(mut self, signal: &str) -> ExitStatus {
        send_signal(&self.child, signal);
        wait_guarded(&mut self.child, "sim-bus")
    }
}

impl Drop for SimBus {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Runs `deligrasp grasp ARGS` in `dir` to the end.
pub fn grasp(dir: &Path, args: &[&str]) -> Output {
    Command::new(BIN)
        .arg("grasp")
        .args(args)
        .current_dir(dir)
        .output()
        .expect("grasp runs")
}

/// Sends `signal` (a name `kill -s` knows: `TERM`, `HUP`, `INT`) to `child`.
pub fn send_signal(child: &Child, signal: &str) {
    let status = Command::new("kill")
        .args(["-s", signal, &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(status.success(), "kill -s {signal} {}", child.id());
}

/// Waits for `child` to exit; kills it and fails the test after [`HANG_GUARD`].
pub fn wait_guarded(child: &mut Child, what: &str) -> ExitStatus {
    let started = Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("try_wait") {
            return status;
        }
        if started.elapsed() > HANG_GUARD {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what} hangs");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// One servo's registers that say whether the gripper is still holding.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServoRegisters {
    /// Motor ID.
    pub id: u8,
    /// Torque Enable (address 24): `false` once an alarm shut the motor down.
    pub torque_enabled: bool,
    /// Torque Limit (address 34), 0..1023.
    pub torque_limit: u16,
    /// Goal Position (address 30), ticks.
    pub goal_position_ticks: u16,
    /// The error flags its status carried (an alarm still present), empty if none.
    pub error: ErrorFlags,
}

impl ServoRegisters {
    /// Whether the motor can push at all: torque enabled and a non-zero Torque Limit
    /// (an Alarm Shutdown resets it to 0).
    pub fn has_torque(&self) -> bool {
        self.torque_enabled && self.torque_limit != 0
    }

    /// Whether the servo is as it powered up (nothing has written it): torque off, goal
    /// and torque limit at their defaults.
    pub fn is_untouched(&self) -> bool {
        !self.torque_enabled && self.goal_position_ticks == 512 && self.torque_limit == 1023
    }

    /// Whether this servo holds the default calibration's release command (`on_fault =
    /// "release"`): open to the release aperture at the smallest force, torque on.
    pub fn is_released(&self) -> bool {
        let calibration = Calibration::default();
        let curve = calibration.force_curve;
        let torque_limit = curve.load_for_force_n(curve.min_finger_force_n).round();
        let goal = calibration
            .linkage
            .ticks_for_aperture_mm(calibration.release_aperture_mm)
            .and_then(|ticks| ticks.get(usize::from(self.id).wrapping_sub(1)).copied());
        self.torque_enabled
            && f64::from(self.torque_limit) == torque_limit
            && goal.is_some_and(|goal| (f64::from(self.goal_position_ticks) - goal).abs() <= 1.0)
    }
}

/// Reads both servos (IDs 1 and 2, the default calibration's) over the pty at `path`,
/// once the grasp that used it has exited. A status carrying error flags (an injected
/// overload still present) still holds valid data: the flags are returned with it.
pub fn read_servo_registers(path: &str) -> [ServoRegisters; 2] {
    let port = open_serial(path, 1_000_000).expect("the pty opens");
    let config = BusConfig {
        reply_timeout: Duration::from_millis(200),
        retries: 5,
        ..BusConfig::default()
    };
    let mut bus = Bus::with_config(port, config);
    [1, 2].map(|id| read_one(&mut bus, id))
}

fn read_one<T: deligrasp_core::dynamixel::Transport>(bus: &mut Bus<T>, id: u8) -> ServoRegisters {
    // One READ of Torque Enable (24) through Torque Limit (34, 35).
    let start = ax12::TORQUE_ENABLE.address;
    let mut block = [0u8; 12];
    let error = match bus.read(id, start, &mut block) {
        Ok(()) => ErrorFlags::default(),
        Err(BusError::Servo {
            error: ServoError::Protocol1(flags),
            ..
        }) => flags,
        Err(e) => panic!("reading motor {id}: {e}"),
    };
    let word = |r: ax12::Register| {
        let at = usize::from(r.address - start);
        u16::from_le_bytes([block[at], block[at + 1]])
    };
    ServoRegisters {
        id,
        torque_enabled: block[0] != 0,
        torque_limit: word(ax12::TORQUE_LIMIT),
        goal_position_ticks: word(ax12::GOAL_POSITION),
        error,
    }
}

/// A running `deligrasp sim-arm --commands` on a loopback address of its own (every
/// 127.x.x.x is loopback, so concurrent tests never share ports), killed on drop.
pub struct SimArm {
    /// The process.
    pub child: Child,
    /// Its address, for `--arm ur:HOST`.
    pub host: String,
    stdout: BufReader<ChildStdout>,
    stdin: Option<ChildStdin>,
}

impl SimArm {
    /// Serves a virtual UR controller on 127.0.`n`.`m` for this process and `tag`.
    pub fn start(tag: u8) -> Self {
        let host = format!(
            "127.{}.{}.{}",
            1 + std::process::id() % 250,
            tag,
            2 + std::process::id() % 250
        );
        let mut child = Command::new(BIN)
            .args(["sim-arm", "--host", &host, "--commands"])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("sim-arm starts");
        let stdin = child.stdin.take();
        let mut stdout = BufReader::new(child.stdout.take().expect("piped stdout"));
        let mut first = String::new();
        stdout
            .read_line(&mut first)
            .expect("sim-arm prints its address");
        assert_eq!(
            first.trim(),
            format!("{host}:30004"),
            "sim-arm serves where asked"
        );
        Self {
            child,
            host,
            stdout,
            stdin,
        }
    }

    /// Sends one command line and returns its answer line.
    pub fn command(&mut self, line: &str) -> String {
        let stdin = self.stdin.as_mut().expect("sim-arm stdin");
        writeln!(stdin, "{line}").expect("sim-arm reads commands");
        stdin.flush().expect("sim-arm reads commands");
        let mut answer = String::new();
        self.stdout.read_line(&mut answer).expect("sim-arm answers");
        answer.trim_end().to_string()
    }

    /// The tool's height (m) and whether it moves, from the `state` command.
    pub fn z_m_and_moving(&mut self) -> (f64, bool) {
        let answer = self.command("state");
        let words: Vec<&str> = answer.split_whitespace().collect();
        let after = |key: &str, skip: usize| {
            let at = words
                .iter()
                .position(|w| *w == key)
                .expect("state names it");
            words[at + skip].parse::<f64>().expect("a number")
        };
        let z = after("pose_m", 3);
        let speed = [
            after("speed_m_per_s", 1),
            after("speed_m_per_s", 2),
            after("speed_m_per_s", 3),
        ];
        (z, speed.iter().any(|v| v.abs() > 1e-6))
    }

    /// The tool's height (m) once the controller reports it at rest, or `None` if it
    /// still moves after `limit`: the driver counts a tool below 0.1 mm/s as still, and
    /// the controller's own speed reaches zero some of its cycles after the last command,
    /// which a loaded machine may not have run yet when the grasp exits.
    pub fn z_m_at_rest(&mut self, limit: Duration) -> Option<f64> {
        let deadline = Instant::now() + limit;
        loop {
            let (z, moving) = self.z_m_and_moving();
            if !moving {
                return Some(z);
            }
            if Instant::now() >= deadline {
                return None;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for SimArm {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
