//! `deligrasp sim-bus`: the simulated MAGPIE on a pseudo-terminal.

use std::path::PathBuf;

use clap::Args;
use deligrasp_core::catalog;
use deligrasp_core::magpie::virtual_bus::VirtualMagpie;
use deligrasp_core::sim::SimGripper;

use crate::config::Config;
use crate::sim_bus::PtyServer;
use crate::Error;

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
at any baud rate; their positions and loads are the simulator's, in real time.")]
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
}

/// Serves until a stop signal (exit 0; the link removed).
pub fn run(args: &SimBusArgs, config_path: Option<&std::path::Path>) -> Result<u8, Error> {
    let (config, _) = Config::discover(config_path)?;
    let object = catalog::find(&args.object).ok_or_else(|| Error::UnknownObject {
        description: args.object.clone(),
        known: catalog::known_descriptions(),
    })?;
    let calibration = super::grasp::load_calibration(args.calibration.as_deref())?;
    let sim = SimGripper::new(object.sim_object(), config.sim, args.seed);
    let mut magpie = VirtualMagpie::new(sim, &calibration);
    magpie.faults.drop_every = args.drop_every;
    magpie.faults.corrupt_every = args.corrupt_every;
    // Before the link exists: a stop signal from then on ends `serve`, and the link goes
    // with the server.
    let stop = crate::interrupt::flag();
    let mut server = PtyServer::open(args.link.as_deref())?;
    outln!("{}", server.path().display());
    eprintln!(
        "sim-bus: a simulated MAGPIE (motors {} and {}) holding {} on {} (device {}); Ctrl-C to stop",
        calibration.ids[0],
        calibration.ids[1],
        object.name,
        server.path().display(),
        server.device().display()
    );
    use std::io::Write;
    std::io::stdout().flush()?;
    let answered = server.serve(&mut magpie, &stop)?;
    eprintln!("sim-bus: stopped after {answered} replies");
    Ok(super::EXIT_OK)
}
