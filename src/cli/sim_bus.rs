//! `deligrasp sim-bus`: the simulated MAGPIE on a pseudo-terminal.

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::sync::mpsc::{self, Receiver};
use std::time::{Duration, Instant};

use clap::Args;
use deligrasp_core::catalog;
use deligrasp_core::magpie::virtual_bus::{Injection, VirtualMagpie};
use deligrasp_core::sim::{SimGripper, SimObject};
use deligrasp_log::live::LiveServer;

use super::live::LiveArgs;
use crate::config::Config;
use crate::sim_bus::{self, PtyServer};
use crate::Error;
use deligrasp_runtime::arm::ArmTarget;

/// How often `--live` serves the emulator's state (50 a second: smooth plots, a few KB/s).
const LIVE_PERIOD: Duration = Duration::from_millis(20);

/// Arguments of `deligrasp sim-bus`.
#[derive(Debug, Args)]
#[command(after_help = "\
Prints the pty's path on the first line of stdout, then serves until Ctrl-C, SIGTERM or
SIGHUP, a normal end (exit 0) that also removes the --link symlink. --link replaces only a
symlink (a stale one from a killed run): a file at PATH is refused (exit 1) and kept.
Point any Dynamixel client at it, e.g. in another terminal:

  deligrasp sim-bus --pty --link /tmp/magpie --object raspberry
  deligrasp grasp raspberry --gripper magpie --port /tmp/magpie

The two AX-12A servos (IDs from the calibration, 1 and 2 by default) answer Protocol 1.0
at any baud rate; their positions and loads are the simulator's, in real time.

Faults (--inject, repeatable): KIND:ID[xN][@packet=N|@sync_write=N]
  KIND   a servo error condition: input_voltage, angle_limit, overheating, range,
         checksum, overload, instruction (several joined with +); its bit rides on every
         status the motor sends while it lasts, and one enabled in the servo's Alarm
         Shutdown register (overheating and overload by default) resets its Torque Limit
         to 0, as an AX-12A does (the motor goes limp) until, the condition gone, a
         client writes a non-zero Torque Limit (while it lasts, that trips it again at
         once). Or drop (the motor's replies are lost) or corrupt (they arrive with a
         bad checksum).
  ID     the motor (a servo ID of the calibration).
  xN     only the motor's next N replies (then the fault ends); default: until cleared.
  @WHEN  from the N-th instruction packet on (start-up included), or from the N-th
         SYNC_WRITE on (one per grasp command, none at start-up, so @sync_write=3 is the
         grasp's third command); default: at once.
  e.g. --inject overload:1@sync_write=3 fails a grasp mid-closing on motor 1.

With --arm, the object hangs from that arm's tool: it rises and falls as the arm's RTDE
stream reports (without the arm, it stays on the table), and slides out of a grip too weak
for the lift. --mass-g and --mu change the object's truth, not what a grasp plans with:

  deligrasp sim-arm --host 127.0.0.1
  deligrasp sim-bus --pty --link /tmp/magpie --object noodles --mu 0.2 --arm ur:127.0.0.1
  deligrasp grasp noodles --port /tmp/magpie --arm ur:127.0.0.1 --mass-g 191 --mu 0.4 \\
      --k 16000 --dx-mm 2

(planned for mu 0.4, the noodles slip as they rise; each answer adds 3.2 N, and holds).

With --live, sim-bus also serves what it emulates to Foxglove, 50 times a second, on
/sim/state (deligrasp.EmulatorState: the true aperture, goal and contact force, and both
servos' Torque Enable, Goal Position, Torque Limit, Present Position and Present Load
registers). --live-wait waits for a viewer before the pty's path is printed (so a
grasp started after that line is watched whole; a stop signal then ends sim-bus before it
serves). The server stops with sim-bus: a stop signal also cuts --live-linger short, so
it only keeps a view up after serving ends on an error. Beside a grasp's own --live view
(another port):

  deligrasp sim-bus --pty --link /tmp/magpie --live 127.0.0.1:8766

With --commands, sim-bus reads commands from stdin, one a line, and answers each with
one line on stdout, `ok ...` once it has taken effect or `error: ...`:
  inject SPEC        as --inject (also `inject overload 1 @sync_write=3`)
  clear [ID]         end every fault (--drop-every and --corrupt-every too), or motor
                     ID's; a motor shut down stays torque-off until a client enables it
  help               list the commands")]
pub struct SimBusArgs {
    /// Serve on a pseudo-terminal (the only transport so far).
    #[arg(long, required = true)]
    pub pty: bool,

    /// Also make this path a symlink to the pty (it must be absent or a symlink).
    #[arg(long, value_name = "PATH")]
    pub link: Option<PathBuf>,

    /// Which catalog object sits between the fingers.
    #[arg(long, value_name = "NAME", default_value = "raspberry")]
    pub object: String,

    /// Calibration file (TOML) for the servo IDs and linkage.
    #[arg(long, value_name = "FILE")]
    pub calibration: Option<PathBuf>,

    /// Seed of the simulator's sensor noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,

    /// Fault injection: drop every N-th reply (0: never).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub drop_every: u32,

    /// Fault injection: corrupt the checksum of every N-th reply (0: never).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub corrupt_every: u32,

    /// Fault injection on one motor from a given packet on (see below), repeatable.
    #[arg(long, value_name = "SPEC", value_parser = parse_injection)]
    pub inject: Vec<Injection>,

    /// Read commands (inject, clear) from stdin while serving (see below).
    #[arg(long)]
    pub commands: bool,

    /// The arm the gripper hangs from: the object rises and falls with its tool, read
    /// from its RTDE stream (`deligrasp sim-arm` on loopback), and slips if the grip is
    /// too weak for the lift [default: no arm; the object stays on the table].
    #[arg(long, value_name = "ur:HOST")]
    pub arm: Option<ArmTarget>,

    /// The simulated object's true mass, g [default: the catalog object's], e.g. heavier
    /// than a grasp's estimate, to make it slip.
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    pub mass_g: Option<f64>,

    /// The simulated object's true friction coefficient [default: the catalog object's],
    /// e.g. below a grasp's estimate, to make it slip.
    #[arg(
        long = "friction-coefficient",
        visible_alias = "mu",
        value_name = "MU",
        allow_hyphen_values = true
    )]
    pub mu: Option<f64>,

    #[command(flatten)]
    pub live: LiveArgs,
}

/// The catalog object `args` names, with the truths they override.
fn sim_object(args: &SimBusArgs) -> Result<(SimObject, &'static str), Error> {
    let object = catalog::find(&args.object).ok_or_else(|| Error::UnknownObject {
        description: args.object.clone(),
        known: catalog::known_descriptions(),
    })?;
    let mut truth = object.sim_object();
    truth.mass_g = args.mass_g.unwrap_or(truth.mass_g);
    truth.friction_coefficient = args.mu.unwrap_or(truth.friction_coefficient);
    truth.validate()?;
    Ok((truth, &object.name))
}

fn parse_injection(spec: &str) -> Result<Injection, String> {
    spec.parse().map_err(|e| format!("{e}"))
}

/// Serves until a stop signal (exit 0; the link removed).
pub fn run(args: &SimBusArgs, config_path: Option<&std::path::Path>) -> Result<u8, Error> {
    let model = crate::gripper_model::GripperModel::load(args.calibration.as_deref())?;
    let calibration = &model.calibration;
    // The config is checked against the served gripper's limits, as `grasp` does.
    let (config, _) = Config::discover_for(config_path, &model)?;
    let (truth, name) = sim_object(args)?;
    let (mass_g, mu) = (truth.mass_g, truth.friction_coefficient);
    let sim = SimGripper::new(truth, config.sim, args.seed);
    let mut magpie = VirtualMagpie::new(sim, calibration);
    magpie.faults.drop_every = args.drop_every;
    magpie.faults.corrupt_every = args.corrupt_every;
    for injection in &args.inject {
        magpie.inject(*injection).map_err(|e| Error::Invalid {
            field: "--inject",
            hint: e.to_string(),
        })?;
    }
    // Before the link exists: a stop signal from then on ends `serve`, and the link goes
    // with the server.
    let stop = crate::interrupt::flag();
    let stopped = || stop.load(Ordering::SeqCst);
    // Before the pty exists: a port in use refuses the run with nothing made.
    let live = args.live.start(LiveServer::for_emulator)?;
    if let Some(live) = &live {
        args.live.wait(live, &stopped);
    }
    if stopped() {
        // Ended while waiting for a viewer: no pty, no link, no path printed.
        args.live.finish(live, &stopped);
        errln!("sim-bus: stopped before serving");
        return Ok(super::EXIT_OK);
    }
    let mut server = PtyServer::open(args.link.as_deref())?;
    if let Some(link) = &args.link {
        // A second signal ends the process at once, past every Drop: the link goes too.
        crate::interrupt::remove_on_forced_exit(link.clone());
    }
    outln!("{}", server.path().display());
    errln!(
        "sim-bus: a simulated MAGPIE (motors {} and {}) holding {} on {} (device {}); Ctrl-C to stop",
        calibration.ids[0],
        calibration.ids[1],
        name,
        server.path().display(),
        server.device().display()
    );
    errln!("sim-bus: the object's truth: {mass_g} g, mu {mu}");
    let mut arm = match args.arm {
        Some(ArmTarget::Ur(host)) => {
            let rtde = std::net::SocketAddr::new(host, deligrasp_ur::rtde::PORT);
            let follower = sim_bus::ArmFollower::start(rtde)?;
            errln!("sim-bus: hanging from the arm at {rtde}");
            Some(follower)
        }
        Some(ArmTarget::Sim) => {
            return Err(Error::Invalid {
                field: "--arm",
                hint: "sim-bus follows an arm's RTDE stream: give ur:HOST (`deligrasp sim-arm` \
                       serves one on loopback)"
                    .into(),
            })
        }
        None => None,
    };
    for injection in &args.inject {
        errln!("sim-bus: fault {injection}");
    }
    let commands = args.commands.then(read_commands);
    let mut served_at: Option<Instant> = None;
    let mut poll = |magpie: &mut VirtualMagpie| {
        if let Some(live) = &live {
            if served_at.is_none_or(|at| at.elapsed() >= LIVE_PERIOD) {
                served_at = Some(Instant::now());
                let now_ns = deligrasp_log::recorder::unix_now_ns();
                live.emulator(&sim_bus::emulator_state(magpie), now_ns);
            }
        }
        for line in commands.iter().flat_map(Receiver::try_iter) {
            outln!("{}", sim_bus::answer(magpie, &line));
        }
        if let Some(speed_m_per_s) = arm.as_mut().and_then(sim_bus::ArmFollower::take) {
            magpie.sim_mut().carry(speed_m_per_s);
        }
    };
    let answered = server.serve(&mut magpie, &stop, &mut poll);
    args.live.finish(live, &stopped);
    let answered = answered?;
    errln!("sim-bus: stopped after {answered} replies");
    Ok(super::EXIT_OK)
}

/// Stdin's lines, read on a thread of their own so serving never waits for them (here
/// and in `sim-arm`).
pub(super) fn read_commands() -> Receiver<String> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::stdin().lines() {
            let Ok(line) = line else { break };
            if !line.trim().is_empty() && tx.send(line).is_err() {
                break;
            }
        }
    });
    rx
}
