//! A simulated MAGPIE gripper holding one object, time-stepped at 1 kHz.
//!
//! The physics: fingers travel at the closing speed until they reach the goal or the
//! object pushes back with the force limit (the servos stall). Servos can be made
//! compliant, as an AX-12A is ([`SimConfig::compliance_slope`]): then a finger pressing
//! on an object rests short of its goal, where its torque ramp meets the object's push.
//! The object is a spring (`F_c = k * compression`, stiffening if it is given to); once
//! the arm lifts, Coulomb friction `mu F_c` holds the weight `m (g + a)` or the object
//! slides, narrowing where it is tapered (or widening, as a cup does toward its rim,
//! which squeezes it harder). The table holds it up: it never sits lower than it started, so a grip too weak for its weight
//! leaves it on the table while the fingers slide up it at the arm's speed. The object
//! is damaged when `F_c` passes its threshold. Sensing goes through the servos' load
//! register: the force curve, integer quantisation and noise. Every bus transaction
//! advances the clock by what it would cost on the wire, so simulated grasps take real
//! time. A seeded RNG makes every run reproducible.

mod arm;
mod carrier;
mod object;
pub mod timing;

use carrier::Carrier;

pub use arm::SimArm;
pub use object::SimObject;
pub use timing::BusTiming;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::error::{check_range, InputError};
use crate::gripper::{
    Gripper, GripperCommand, GripperError, GripperState, GroundTruth, LiftProfile,
};
use crate::limits::GripperLimits;
use crate::magpie::{ForceCurve, Linkage};
use crate::physics::GRAVITY_M_PER_S2;

/// Simulator settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Physics steps per second.
    pub tick_hz: f64,
    /// How fast the aperture changes while the fingers move freely, mm/s.
    pub closing_speed_mm_per_s: f64,
    /// Widest the fingers physically open, mm.
    pub mechanical_max_aperture_mm: f64,
    /// Standard deviation of the load register noise, in register units.
    pub load_noise: f64,
    /// Standard deviation of the position reading noise, mm.
    pub aperture_noise_mm: f64,
    /// Bus timing that every command and read costs.
    pub bus: BusTiming,
    /// The servos' load <-> force calibration, per finger.
    pub force_curve: ForceCurve,
    /// Compliance margin of both servos, ticks: no torque this close to the goal (the
    /// AX-12A's registers 26/27). Default 0; see `compliance_slope`.
    pub compliance_margin: f64,
    /// Compliance slope of both servos, ticks: past the margin the torque rises over
    /// this many ticks to the torque limit, so a pressing finger rests short of its
    /// goal (registers 28/29, used in the servo's power-of-two steps). Default 0: ideal
    /// servos that hold their goal exactly. The MAGPIE's own are margin 1 and slope 32
    /// (what the driver writes); with them the simulator fitted the paper's baselines
    /// worse (the README's benchmark section), so the benchmark keeps ideal servos.
    pub compliance_slope: f64,
    /// The linkage that turns the compliance's ticks into aperture.
    pub linkage: Linkage,
    /// Pace the simulation at wall-clock speed.
    pub realtime: bool,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            tick_hz: 1000.0,
            closing_speed_mm_per_s: 100.0,
            mechanical_max_aperture_mm: 106.0,
            // Quieter than the authors' gripper (8.5 units in one static hold): 8 units
            // fitted the paper's baselines worse (the README's benchmark section).
            load_noise: 1.0,
            aperture_noise_mm: 0.0,
            bus: BusTiming::default(),
            force_curve: ForceCurve::default(),
            // Ideal servos: the AX-12A's 1 and 32 fitted the baselines worse.
            compliance_margin: 0.0,
            compliance_slope: 0.0,
            linkage: Linkage::default(),
            realtime: false,
        }
    }
}

impl SimConfig {
    /// Checks the settings, naming the field at fault.
    pub fn validate(&self) -> Result<(), InputError> {
        check_range("tick_hz", self.tick_hz, 10.0, false, 1e6, " Hz")?;
        // The same curve sits under [sim] in deligrasp.toml: name it where it is.
        self.force_curve.validate().map_err(|e| e.within("sim"))?;
        self.linkage.validate().map_err(|e| e.within("sim"))?;
        // Both are one-byte registers.
        for (field, ticks) in [
            ("compliance_margin", self.compliance_margin),
            ("compliance_slope", self.compliance_slope),
        ] {
            check_range(field, ticks, 0.0, false, 255.0, " ticks")?;
        }
        check_range(
            "closing_speed_mm_per_s",
            self.closing_speed_mm_per_s,
            0.0,
            true,
            1e4,
            " mm/s",
        )?;
        check_range(
            "mechanical_max_aperture_mm",
            self.mechanical_max_aperture_mm,
            0.0,
            true,
            1e3,
            " mm",
        )?;
        check_range("load_noise", self.load_noise, 0.0, false, 100.0, " ticks")?;
        check_range(
            "aperture_noise_mm",
            self.aperture_noise_mm,
            0.0,
            false,
            10.0,
            " mm",
        )?;
        check_range(
            "baud",
            f64::from(self.bus.baud),
            1200.0,
            false,
            1e7,
            " baud",
        )?;
        check_range(
            "return_delay_us",
            self.bus.return_delay_us,
            0.0,
            false,
            1e4,
            " us",
        )?;
        check_range(
            "usb_latency_ms",
            self.bus.usb_latency_ms,
            0.0,
            false,
            1e3,
            " ms",
        )?;
        Ok(())
    }
}

/// The object's state in the simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ObjectState {
    /// How far it slid down through the fingers, mm.
    slip_mm: f64,
    /// Its downward speed relative to the fingers, m/s.
    slip_speed_m_per_s: f64,
    /// How far the fingers have risen since the lift began, mm.
    lift_mm: f64,
    /// The fingers' upward speed, m/s.
    lift_speed_m_per_s: f64,
    damaged: bool,
    /// The damage first happened after the lift began.
    damaged_in_hold: bool,
    dropped: bool,
    peak_contact_force_n: f64,
}

/// The simulated gripper. See the [module documentation](self) for the physics.
///
/// ```
/// use deligrasp_core::{Gripper, GripperCommand, sim::{SimConfig, SimGripper, SimObject}};
/// let object = SimObject { name: "box".to_string(), width_mm: 40.0, mass_g: 50.0, k_n_per_m: 1000.0, friction_coefficient: 0.5, ..SimObject::PLAIN };
/// let mut sim = SimGripper::new(object, SimConfig::default(), 1);
/// sim.command(GripperCommand { aperture_mm: 30.0, force_limit_n: 2.0 }).unwrap();
/// sim.wait(1.0);
/// let state = sim.read_state().unwrap();
/// // 1000 N/m stalls at 2 N after 2 mm of compression.
/// assert!((state.aperture_mm - 38.0).abs() < 0.05);
/// assert!((state.contact_force_n - 2.0).abs() < 0.05);
/// ```
#[derive(Debug, Clone)]
pub struct SimGripper {
    object: SimObject,
    config: SimConfig,
    rng: ChaCha8Rng,
    load_noise: Option<Normal<f64>>,
    aperture_noise: Option<Normal<f64>>,
    /// Simulated time, s.
    t_s: f64,
    /// Time not yet simulated because it is less than a tick, s.
    pending_s: f64,
    aperture_mm: f64,
    goal_mm: f64,
    force_limit_n: f64,
    moving: bool,
    /// What carries the fingers once a lift has begun.
    lift: Option<Carrier>,
    /// The simulated arm carrying the gripper, if it is mounted on one.
    arm: Option<SimArm>,
    state: ObjectState,
    wall_start: std::time::Instant,
    limits: Option<GripperLimits>,
}

impl SimGripper {
    /// A gripper fully open at the default force, the object centred between the fingers.
    /// `seed` fixes the sensor noise.
    pub fn new(object: SimObject, config: SimConfig, seed: u64) -> Self {
        let open = config.mechanical_max_aperture_mm;
        let normal = |sd: f64| (sd > 0.0).then(|| Normal::new(0.0, sd).ok()).flatten();
        Self {
            load_noise: normal(config.load_noise),
            aperture_noise: normal(config.aperture_noise_mm),
            object,
            config,
            rng: ChaCha8Rng::seed_from_u64(seed),
            t_s: 0.0,
            pending_s: 0.0,
            aperture_mm: open,
            goal_mm: open,
            force_limit_n: 4.0,
            moving: false,
            lift: None,
            arm: None,
            state: ObjectState {
                slip_mm: 0.0,
                slip_speed_m_per_s: 0.0,
                lift_mm: 0.0,
                lift_speed_m_per_s: 0.0,
                damaged: false,
                damaged_in_hold: false,
                dropped: false,
                peak_contact_force_n: 0.0,
            },
            wall_start: std::time::Instant::now(),
            limits: None,
        }
    }

    /// The same gripper keeping every command within `limits`, as the MAGPIE driver
    /// does: goals within their apertures, force limits at most their maximum.
    pub fn with_limits(mut self, limits: GripperLimits) -> Self {
        self.limits = Some(limits);
        self
    }

    /// The simulated object.
    pub fn object(&self) -> &SimObject {
        &self.object
    }

    /// The simulator's settings.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The true contact force now (no sensor effects), N.
    pub fn true_contact_force_n(&self) -> f64 {
        self.contact_force_at(self.aperture_mm)
    }

    /// The true aperture now, mm.
    pub fn true_aperture_mm(&self) -> f64 {
        self.aperture_mm
    }

    /// The aperture the fingers are moving to, mm.
    pub fn goal_aperture_mm(&self) -> f64 {
        self.goal_mm
    }

    /// Advances the simulation by `dt_s`, in whole ticks (the remainder carries over).
    pub fn advance(&mut self, dt_s: f64) {
        if dt_s.is_nan() || dt_s <= 0.0 {
            return;
        }
        self.follow_arm();
        let tick_s = 1.0 / self.config.tick_hz;
        self.pending_s += dt_s;
        // The bound keeps a huge wait from looping forever on a tiny tick.
        let ticks = (self.pending_s / tick_s).floor().min(1e9) as u64;
        for _ in 0..ticks {
            self.step(tick_s);
        }
        self.pending_s -= ticks as f64 * tick_s;
        if let Some(arm) = &self.arm {
            arm.set_now(self.t_s);
        }
        if self.config.realtime {
            let due = std::time::Duration::from_secs_f64(self.t_s.max(0.0));
            if let Some(rest) = due.checked_sub(self.wall_start.elapsed()) {
                std::thread::sleep(rest);
            }
        }
    }

    /// Width of the object where the fingers touch it, mm (narrower once it has slid).
    fn effective_width_mm(&self) -> f64 {
        if self.state.dropped {
            return 0.0;
        }
        (self.object.width_mm - self.object.taper * self.state.slip_mm).max(0.0)
    }

    fn contact_force_at(&self, aperture_mm: f64) -> f64 {
        self.object
            .force_for_compression_n(self.effective_width_mm() - aperture_mm)
    }

    /// One physics tick.
    fn step(&mut self, dt_s: f64) {
        self.t_s += dt_s;
        self.move_fingers(dt_s);
        let contact_n = self.true_contact_force_n();
        self.state.peak_contact_force_n = self.state.peak_contact_force_n.max(contact_n);
        if contact_n > self.object.damage_force_n && !self.state.damaged {
            self.state.damaged = true;
            self.state.damaged_in_hold = self.lift.is_some();
        }
        self.step_object(dt_s, contact_n);
    }

    fn move_fingers(&mut self, dt_s: f64) {
        let travel = self.config.closing_speed_mm_per_s * dt_s;
        let before = self.aperture_mm;
        let rest = self.rest_aperture_mm(before);
        // The object springs the fingers open at once when it pushes harder than the
        // servos (a lowered limit, or a cup sliding down to its wider part); otherwise
        // the servos drive them toward rest at the closing speed.
        let pushed_open = rest > before && self.contact_force_at(before) > 0.0;
        let next = if pushed_open {
            // Out of contact the servos take over again, at their speed.
            rest.min((before + travel).max(self.effective_width_mm()))
        } else if (rest - before).abs() <= travel {
            rest
        } else if rest < before {
            before - travel
        } else {
            before + travel
        };
        self.aperture_mm = next.clamp(0.0, self.config.mechanical_max_aperture_mm);
        self.moving = (self.aperture_mm - before).abs() > 1e-9;
    }

    /// Where the fingers come to rest from `aperture_mm`, mm. A compliant servo gives no
    /// torque within the margin of its goal and, past it, torque rising linearly over
    /// the slope to the force limit: pressing on an object it acts as a spring between
    /// its goal and the object, and rests where the two forces balance.
    fn rest_aperture_mm(&self, aperture_mm: f64) -> f64 {
        let slope_ticks = slope_in_use(self.config.compliance_slope);
        let margin_ticks = self.config.compliance_margin;
        // Ideal servos need no linkage geometry (and the benchmark's every tick runs here).
        let per_tick = if slope_ticks > 0.0 || margin_ticks > 0.0 {
            self.config
                .linkage
                .aperture_mm_per_tick(aperture_mm)
                .unwrap_or(0.0)
        } else {
            0.0
        };
        let margin_mm = margin_ticks * per_tick;
        let slope_mm = slope_ticks * per_tick;
        let onset_mm = self.goal_mm + margin_mm;
        let width = self.effective_width_mm();
        if width <= onset_mm {
            // Free fingers stop as they enter the margin, from whichever side.
            return if aperture_mm > onset_mm {
                onset_mm
            } else if aperture_mm < self.goal_mm - margin_mm {
                self.goal_mm - margin_mm
            } else {
                aperture_mm
            };
        }
        let depth_mm = width - onset_mm;
        let stall_mm = self.object.compression_for_force_mm(self.force_limit_n);
        // Past the slope the servos push with the whole limit: they stall where the
        // object pushes back with it.
        let compression_mm = if slope_mm <= 0.0 || stall_mm <= depth_mm - slope_mm {
            stall_mm.min(depth_mm)
        } else {
            self.object
                .compression_against_spring_mm(self.force_limit_n / slope_mm, depth_mm)
        };
        width - compression_mm
    }

    fn step_object(&mut self, dt_s: f64, contact_n: f64) {
        let Some(carrier) = self.lift else {
            return; // resting on the table: nothing to hold
        };
        if self.state.dropped {
            return;
        }
        if carrier.has_set_down(self.t_s, self.state.lift_mm - self.state.slip_mm) {
            self.lift = None; // back on the table, as it slid in the hold
            return;
        }
        let accel = carrier.accel_at(self.t_s);
        let mass_kg = self.object.mass_g / 1000.0;
        let needed_n = mass_kg * (GRAVITY_M_PER_S2 + accel);
        let friction_n = self.object.friction_coefficient * contact_n;
        let st = &mut self.state;
        st.lift_speed_m_per_s = carrier.next_speed(st.lift_speed_m_per_s, accel, dt_s);
        st.lift_mm += st.lift_speed_m_per_s * dt_s * 1000.0;
        if st.slip_speed_m_per_s <= 0.0 && !slips(friction_n, needed_n) {
            st.slip_speed_m_per_s = 0.0;
        } else {
            let rel_accel = (needed_n - friction_n) / mass_kg;
            st.slip_speed_m_per_s = (st.slip_speed_m_per_s + rel_accel * dt_s).max(0.0);
            st.slip_mm += st.slip_speed_m_per_s * dt_s * 1000.0;
        }
        // The table: an object cannot slide lower than where it rested. Resting there,
        // it moves against the fingers at their own speed.
        if st.slip_mm > st.lift_mm {
            st.slip_mm = st.lift_mm.max(0.0);
            st.slip_speed_m_per_s = st.lift_speed_m_per_s;
        }
        if contact_n <= 0.0 || st.slip_mm >= self.object.grip_length_mm {
            st.dropped = true;
        }
    }

    /// The load register magnitude one finger carrying `true_n` reads: the force curve's
    /// value plus noise, as the integer the servo reports.
    fn sense_load(&mut self, true_n: f64) -> u16 {
        let mut load = self.config.force_curve.load_for_force_n(true_n);
        if let Some(noise) = self.load_noise {
            load += noise.sample(&mut self.rng);
        }
        // The register holds an integer magnitude; its direction bit is not a force.
        load.abs().round().min(1023.0) as u16
    }

    /// Both fingers' load register magnitudes now (what a servo would report).
    pub fn sense_loads(&mut self) -> [u16; 2] {
        let normal_n = self.true_contact_force_n() / 2.0;
        let shear_n = self.object.load_coupling * self.carried_load_n() / 2.0;
        [
            self.sense_load(normal_n + shear_n),
            self.sense_load(normal_n + shear_n),
        ]
    }

    /// Whether the fingers moved during the last tick.
    pub fn is_moving(&self) -> bool {
        self.moving
    }

    /// Senses the state now, without charging bus time.
    pub fn sense(&mut self) -> GripperState {
        let curve = self.config.force_curve;
        let finger_force_n = self
            .sense_loads()
            .map(|load| curve.force_n_for_load(f64::from(load)));
        let mut aperture_mm = self.aperture_mm;
        if let Some(noise) = self.aperture_noise {
            aperture_mm += noise.sample(&mut self.rng);
        }
        GripperState {
            t_s: self.t_s,
            aperture_mm,
            finger_force_n,
            contact_force_n: finger_force_n[0] + finger_force_n[1],
            force_limit_n: self.force_limit_n,
            moving: self.moving,
        }
    }

    /// Applies a command now, without charging bus time.
    pub fn apply(&mut self, command: GripperCommand) -> Result<(), GripperError> {
        if !command.aperture_mm.is_finite() || !command.force_limit_n.is_finite() {
            return Err(GripperError::InvalidCommand(format!(
                "aperture {} mm, force limit {} N",
                command.aperture_mm, command.force_limit_n
            )));
        }
        let mechanical_mm = self.config.mechanical_max_aperture_mm;
        let peak_n = 2.0 * self.config.force_curve.peak_force_n();
        let (lo_mm, hi_mm, max_n) = match self.limits {
            None => (0.0, mechanical_mm, peak_n),
            Some(l) => (
                l.min_aperture_mm,
                l.max_aperture_mm,
                l.max_force_n.min(peak_n),
            ),
        };
        // max/min, not clamp: odd settings give an odd goal, never a panic.
        self.goal_mm = command.aperture_mm.max(lo_mm).min(hi_mm).min(mechanical_mm);
        self.force_limit_n = command.force_limit_n.max(0.0).min(max_n);
        Ok(())
    }

    /// Starts the arm's lift now.
    pub fn start_lift(&mut self, profile: &LiftProfile) {
        self.lift = Some(Carrier::Lift {
            profile: *profile,
            started_s: self.t_s,
            vertical: 1.0,
        });
    }

    /// Hangs the gripper from a simulated arm and returns it: the arm's moves carry the
    /// fingers and the object between them (mount it with
    /// [`Mounted`](crate::arm::Mounted) to lift, hold and set down through it).
    pub fn mount(&mut self) -> SimArm {
        let arm = SimArm::new(self.t_s);
        self.arm = Some(arm.clone());
        arm
    }

    /// Takes up what the simulated arm did since the last step: a move that lifts the
    /// object off the table, or any change once it is lifted.
    fn follow_arm(&mut self) {
        let Some(news) = self.arm.as_ref().and_then(SimArm::take_news) else {
            return;
        };
        if news.lifts() || self.lift.is_some() {
            self.lift = Some(news);
        }
    }

    /// Moves the fingers with an arm outside the simulation: `speed_m_per_s` is its tool's
    /// vertical speed now (up positive), as the arm reports it, and the object feels the
    /// acceleration between two reports. The lift begins with the first upward speed
    /// (until then the object rests on the table) and follows the arm down again; the
    /// simulation's own lift ([`SimGripper::start_lift`]), once begun, ignores reports.
    /// A speed that is not a number is ignored.
    pub fn carry(&mut self, speed_m_per_s: f64) {
        if !speed_m_per_s.is_finite() {
            return;
        }
        match &mut self.lift {
            Some(carrier) => carrier.report(speed_m_per_s, self.t_s),
            None => self.lift = Carrier::arm_from(speed_m_per_s, self.t_s),
        }
    }

    /// The weight the fingers carry now (what the servos feel through the lever arm), N.
    fn carried_load_n(&self) -> f64 {
        match self.lift {
            Some(carrier) if !self.state.dropped => {
                let accel = carrier.accel_at(self.t_s);
                let held = self.object.mass_g / 1000.0 * (GRAVITY_M_PER_S2 + accel);
                let friction = self.object.friction_coefficient * self.true_contact_force_n();
                held.min(friction).max(0.0)
            }
            _ => 0.0,
        }
    }
}

/// The slope the servos work with, ticks: the register's step value (0 here means an
/// ideal servo that holds its goal, which no AX-12A does).
fn slope_in_use(slope_ticks: f64) -> f64 {
    if slope_ticks <= 0.0 {
        return 0.0;
    }
    let register = slope_ticks.round().clamp(0.0, 255.0) as u8;
    f64::from(crate::dynamixel::ax12::compliance_slope_in_use(register))
}

/// The slip condition: friction cannot carry the load.
///
/// ```
/// use deligrasp_core::sim::slips;
/// assert!(slips(0.49, 0.5));
/// assert!(!slips(0.5, 0.5));
/// ```
pub fn slips(friction_capacity_n: f64, needed_n: f64) -> bool {
    friction_capacity_n < needed_n
}

impl Gripper for SimGripper {
    fn command(&mut self, command: GripperCommand) -> Result<(), GripperError> {
        self.advance(self.config.bus.command_s());
        self.apply(command)
    }

    fn read_state(&mut self) -> Result<GripperState, GripperError> {
        self.advance(self.config.bus.read_state_s());
        Ok(self.sense())
    }

    fn now_s(&self) -> f64 {
        self.t_s
    }

    fn wait(&mut self, duration_s: f64) {
        self.advance(duration_s);
    }

    fn begin_lift(&mut self, profile: &LiftProfile) -> Result<bool, GripperError> {
        self.start_lift(profile);
        Ok(true)
    }

    fn ground_truth(&self) -> Option<GroundTruth> {
        Some(GroundTruth {
            damaged: self.state.damaged,
            damaged_in_hold: self.state.damaged_in_hold,
            dropped: self.state.dropped,
            slip_mm: self.state.slip_mm,
            peak_contact_force_n: self.state.peak_contact_force_n,
        })
    }

    fn name(&self) -> String {
        "sim".to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 40 mm, 10 g object, k 2000 N/m, mu 0.5.
    fn spring_2000_n_per_m() -> SimObject {
        SimObject {
            name: "o".to_string(),
            width_mm: 40.0,
            mass_g: 10.0,
            k_n_per_m: 2000.0,
            friction_coefficient: 0.5,
            ..SimObject::PLAIN
        }
    }

    /// A 40 mm, 10 g object, k 1000 N/m, mu 0.5.
    fn spring_1000_n_per_m() -> SimObject {
        SimObject {
            name: "o".to_string(),
            width_mm: 40.0,
            mass_g: 10.0,
            k_n_per_m: 1000.0,
            friction_coefficient: 0.5,
            ..SimObject::PLAIN
        }
    }

    /// A 50 mm, 200 g object, k 1000 N/m, mu 0.5.
    fn heavy_50_mm() -> SimObject {
        SimObject {
            name: "o".to_string(),
            width_mm: 50.0,
            mass_g: 200.0,
            k_n_per_m: 1000.0,
            friction_coefficient: 0.5,
            ..SimObject::PLAIN
        }
    }

    /// A 40 mm, 10 g object, k 500 N/m, mu 0.5.
    fn spring_500_n_per_m() -> SimObject {
        SimObject {
            name: "o".to_string(),
            width_mm: 40.0,
            mass_g: 10.0,
            k_n_per_m: 500.0,
            friction_coefficient: 0.5,
            ..SimObject::PLAIN
        }
    }

    fn quiet() -> SimConfig {
        SimConfig {
            load_noise: 0.0,
            ..Default::default()
        }
    }

    /// Quiet, with the MAGPIE's own servo compliance (margin 1, slope 32).
    fn compliant() -> SimConfig {
        SimConfig {
            compliance_margin: 1.0,
            compliance_slope: 32.0,
            ..quiet()
        }
    }

    /// The In-Motion baselines' lift: 10 mm/s, reached at 1 m/s^2.
    fn slow_lift() -> LiftProfile {
        LiftProfile {
            accel_m_per_s2: 1.0,
            speed_mm_per_s: 10.0,
            height_mm: 50.0,
        }
    }

    fn settle(sim: &mut SimGripper, aperture_mm: f64, force_limit_n: f64) -> GripperState {
        sim.command(GripperCommand {
            aperture_mm,
            force_limit_n,
        })
        .unwrap();
        sim.wait(1.5);
        sim.read_state().unwrap()
    }

    #[test]
    fn fingers_move_at_the_closing_speed() {
        let mut sim = SimGripper::new(
            SimObject {
                name: "o".to_string(),
                width_mm: 20.0,
                mass_g: 10.0,
                k_n_per_m: 100.0,
                friction_coefficient: 0.5,
                ..SimObject::PLAIN
            },
            quiet(),
            0,
        );
        sim.command(GripperCommand {
            aperture_mm: 50.0,
            force_limit_n: 4.0,
        })
        .unwrap();
        let t0 = sim.now_s();
        sim.wait(0.2);
        let s = sim.read_state().unwrap();
        let elapsed = s.t_s - t0;
        assert!(s.moving);
        assert!((106.0 - sim.true_aperture_mm() - 100.0 * elapsed).abs() < 0.2);
    }

    #[test]
    fn stalls_at_the_force_limit() {
        let mut sim = SimGripper::new(spring_2000_n_per_m(), quiet(), 0);
        let s = settle(&mut sim, 10.0, 3.0);
        assert!(!s.moving);
        assert!((sim.true_contact_force_n() - 3.0).abs() < 1e-9);
        assert!((sim.true_aperture_mm() - 38.5).abs() < 1e-9);
        // Sensing goes through the quantised load register: close, not exact.
        assert!(
            (s.contact_force_n - 3.0).abs() < 0.05,
            "{}",
            s.contact_force_n
        );
        // Lowering the limit lets the object push the fingers open.
        settle(&mut sim, 10.0, 1.0);
        assert!((sim.true_contact_force_n() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn keeps_commands_within_its_limits() {
        let limits = GripperLimits {
            max_force_n: 2.0,
            default_force_n: 2.0,
            max_aperture_mm: 80.0,
            ..GripperLimits::magpie()
        };
        let object = spring_2000_n_per_m();
        let mut sim = SimGripper::new(object, quiet(), 0).with_limits(limits);
        let s = settle(&mut sim, 10.0, 16.0);
        assert_eq!(s.force_limit_n, 2.0);
        assert!((sim.true_contact_force_n() - 2.0).abs() < 1e-9);
        settle(&mut sim, 1000.0, 1.0);
        assert_eq!(sim.goal_aperture_mm(), 80.0);
    }

    #[test]
    fn reaches_the_goal_below_the_limit() {
        let mut sim = SimGripper::new(spring_1000_n_per_m(), quiet(), 0);
        settle(&mut sim, 39.0, 4.0);
        assert!((sim.true_aperture_mm() - 39.0).abs() < 1e-9);
        assert!((sim.true_contact_force_n() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn a_compliant_servo_rests_short_of_its_goal() {
        let config = compliant();
        let per_tick = config.linkage.aperture_mm_per_tick(38.0).unwrap();
        let (margin_mm, slope_mm) = (per_tick, 32.0 * per_tick);
        // Free fingers stop where the margin begins, not at the goal.
        let mut sim = SimGripper::new(
            SimObject {
                name: "o".to_string(),
                width_mm: 20.0,
                mass_g: 10.0,
                k_n_per_m: 1000.0,
                friction_coefficient: 0.5,
                ..SimObject::PLAIN
            },
            config,
            0,
        );
        settle(&mut sim, 38.0, 4.0);
        assert!((sim.true_aperture_mm() - 38.0 - margin_mm).abs() < 0.01);
        // Goal 4 mm inside a 1 N/mm box at 4 N: the servos' torque ramps over the slope
        // (about 14 mm), so they act as a 4 N / 14 mm spring in series with the box.
        let mut sim = SimGripper::new(spring_1000_n_per_m(), config, 0);
        let s = settle(&mut sim, 36.0, 4.0);
        let spring_n_per_mm = 4.0 / slope_mm;
        let depth_mm = 4.0 - margin_mm;
        let expected_n = spring_n_per_mm * depth_mm / (1.0 + spring_n_per_mm);
        let force_n = sim.true_contact_force_n();
        assert!(
            (force_n - expected_n).abs() < 0.02,
            "{force_n} vs {expected_n}"
        );
        assert!(
            force_n < 1.0,
            "less than the 4 N limit and less than 4 mm of box"
        );
        assert!(sim.true_aperture_mm() > 39.0 && !s.moving);
        // The goal far enough inside, they push with the whole limit after all.
        settle(&mut sim, 0.0, 4.0);
        assert!((sim.true_contact_force_n() - 4.0).abs() < 1e-9);
    }

    #[test]
    fn the_slope_works_in_the_servos_power_of_two_steps() {
        assert_eq!(slope_in_use(0.0), 0.0);
        assert_eq!(slope_in_use(32.0), 32.0);
        assert_eq!(slope_in_use(50.0), 32.0);
        assert_eq!(slope_in_use(1.0), 2.0);
        assert_eq!(slope_in_use(1000.0), 128.0);
    }

    /// Holds `mass_g` at exactly the force where friction equals `m (g + a)` (plus `margin`).
    fn lift_with_margin(margin_n: f64) -> GroundTruth {
        let mass_g = 100.0;
        let mu = 0.5;
        let lift = LiftProfile::default();
        let needed = mass_g / 1000.0 * (GRAVITY_M_PER_S2 + lift.accel_m_per_s2) / mu;
        let mut sim = SimGripper::new(
            SimObject {
                name: "o".to_string(),
                width_mm: 50.0,
                mass_g,
                k_n_per_m: 1000.0,
                friction_coefficient: mu,
                ..SimObject::PLAIN
            },
            quiet(),
            0,
        );
        settle(&mut sim, 0.0, needed + margin_n);
        sim.begin_lift(&lift).unwrap();
        sim.wait(1.0);
        sim.ground_truth().unwrap()
    }

    #[test]
    fn slips_exactly_when_friction_is_short_of_the_load() {
        let held = lift_with_margin(1e-6);
        assert_eq!(held.slip_mm, 0.0);
        assert!(!held.dropped);
        let slipped = lift_with_margin(-1e-3);
        assert!(slipped.slip_mm > 0.0);
        assert!(slips(0.5 * 1.0, 0.1 * (GRAVITY_M_PER_S2 + 1.0)));
    }

    /// Lifts as [`lift_with_margin`] does, but by an arm outside the simulation that
    /// reports its tool's speed every 2 ms (an RTDE stream at 500 Hz), then lowers it back.
    fn arm_lift_with_margin(margin_n: f64) -> (GroundTruth, GroundTruth) {
        let lift = LiftProfile::default();
        let needed = 0.1 * (GRAVITY_M_PER_S2 + lift.accel_m_per_s2) / 0.5;
        let mut sim = SimGripper::new(heavy_50_mm(), quiet(), 0);
        sim.object.mass_g = 100.0;
        settle(&mut sim, 0.0, needed + margin_n);
        let report_s = 0.002;
        let (mut speed, mut t_s) = (0.0, 0.0);
        let mut follow = |sim: &mut SimGripper, sign: f64| {
            for _ in 0..500 {
                speed += lift.accel_at(t_s) * report_s;
                t_s += report_s;
                sim.carry(sign * speed);
                sim.wait(report_s);
            }
            (speed, t_s) = (0.0, 0.0);
        };
        sim.carry(0.0); // at rest: no lift yet
        assert!(sim.lift.is_none());
        follow(&mut sim, 1.0);
        let up = sim.ground_truth().unwrap();
        follow(&mut sim, -1.0);
        (up, sim.ground_truth().unwrap())
    }

    #[test]
    fn an_arm_outside_lifts_the_object_as_the_own_lift_does() {
        let (held, set_down) = arm_lift_with_margin(1e-3);
        assert_eq!(held.slip_mm, 0.0);
        assert!(!held.dropped && !set_down.dropped);
        let (slipped, _) = arm_lift_with_margin(-1e-2);
        let own = lift_with_margin(-1e-2);
        assert!(slipped.slip_mm > 0.0, "{slipped:?}");
        // The same physics, sampled at the reports' rate: the same slide within 5 %.
        assert!(
            (slipped.slip_mm - own.slip_mm).abs() < 0.05 * own.slip_mm,
            "{slipped:?} vs {own:?}"
        );
    }

    #[test]
    fn the_simulated_arm_lifts_as_the_own_lift_does_and_sets_the_object_down() {
        use crate::arm::{Arm, ArmMove, Mounted};
        for margin_n in [1e-3, -1e-2] {
            let lift = LiftProfile::default();
            let needed = 0.1 * (GRAVITY_M_PER_S2 + lift.accel_m_per_s2) / 0.5;
            let mut sim = SimGripper::new(heavy_50_mm(), quiet(), 0);
            sim.object.mass_g = 100.0;
            settle(&mut sim, 0.0, needed + margin_n);
            let mut own = sim.clone();
            own.begin_lift(&lift).unwrap();
            own.wait(1.0);
            let arm = sim.mount();
            let mut mounted = Mounted::new(sim, arm);
            assert!(mounted.begin_lift(&lift).unwrap());
            mounted.wait(1.0);
            assert_eq!(mounted.ground_truth(), own.ground_truth(), "{margin_n} N");
            let top = mounted.arm().state().unwrap();
            assert!((top.position_mm[2] - 50.0).abs() < 1e-9 && !top.moving);
            // Down again and open: the object stays where it was put, as it slid.
            assert!(mounted.set_down().unwrap());
            assert!(mounted.arm().state().unwrap().position_mm[2].abs() < 1e-9);
            mounted
                .command(GripperCommand {
                    aperture_mm: 60.0,
                    force_limit_n: 1.0,
                })
                .unwrap();
            mounted.wait(1.0);
            let truth = mounted.ground_truth().unwrap();
            assert!(!truth.dropped, "{margin_n} N: {truth:?}");
            // Braking at the bottom pushes it into the fingers as starting the lift did.
            let slid_up = own.ground_truth().unwrap().slip_mm;
            assert!(truth.slip_mm >= slid_up && (slid_up == 0.0) == (truth.slip_mm == 0.0));
        }
        // A move past what a simulation can do is refused, naming the arm.
        let mut arm = SimGripper::new(heavy_50_mm(), quiet(), 0).mount();
        let bad = ArmMove {
            speed_mm_per_s: 0.0,
            ..ArmMove::up(&LiftProfile::default())
        };
        assert!(arm
            .start_move(&bad)
            .unwrap_err()
            .to_string()
            .contains("sim arm"));
    }

    #[test]
    fn far_too_little_force_drops_the_object() {
        let mut sim = SimGripper::new(heavy_50_mm(), quiet(), 0);
        settle(&mut sim, 0.0, 0.5);
        sim.begin_lift(&LiftProfile::default()).unwrap();
        sim.wait(2.0);
        assert!(sim.ground_truth().unwrap().dropped);
    }

    #[test]
    fn a_grip_too_weak_for_the_weight_leaves_the_object_on_the_table() {
        // 200 g at 0.5 N and mu 0.5: friction carries an eighth of the weight.
        let mut sim = SimGripper::new(heavy_50_mm(), quiet(), 0);
        settle(&mut sim, 0.0, 0.5);
        sim.begin_lift(&slow_lift()).unwrap();
        sim.wait(0.3);
        let truth = sim.ground_truth().unwrap();
        // The fingers rose 0.05 mm ramping up to 10 mm/s, then 10 mm/s for 0.29 s: the
        // object, resting on the table, slid exactly that far, no more.
        assert!((truth.slip_mm - 2.95).abs() < 0.05, "{truth:?}");
        assert!(!truth.dropped);
        // It was never lifted: a grip made firm now picks it up where it is.
        settle(&mut sim, 0.0, 8.0);
        let before = sim.ground_truth().unwrap().slip_mm;
        sim.wait(0.5);
        let after = sim.ground_truth().unwrap().slip_mm;
        assert!(after - before < 0.5, "slid {before} -> {after} mm");
    }

    #[test]
    fn a_cup_sliding_down_is_squeezed_harder_until_it_holds() {
        // 100 g, mu 0.5, held 3 mm into a 75 mm cup at 400 N/m (1.2 N: friction carries
        // 0.6 N of its 0.98 N). It widens 0.25 mm per mm toward the rim, so sliding down
        // through the fingers adds compression until friction carries the weight.
        let run = |taper: f64| {
            let mut cup = SimObject {
                name: "cup".to_string(),
                width_mm: 75.0,
                mass_g: 100.0,
                k_n_per_m: 400.0,
                friction_coefficient: 0.5,
                ..SimObject::PLAIN
            };
            cup.taper = taper;
            let mut sim = SimGripper::new(cup, quiet(), 0);
            settle(&mut sim, 72.0, 16.0);
            sim.begin_lift(&slow_lift()).unwrap();
            sim.wait(3.0);
            (sim.ground_truth().unwrap(), sim.true_contact_force_n())
        };
        let (cup, force_n) = run(-0.25);
        assert!(!cup.dropped, "{cup:?}");
        // Wedged where 0.5 F = m g (a little past it, from the slide's momentum).
        assert!((1.96..2.1).contains(&force_n), "{force_n} N");
        assert!((7.8..8.5).contains(&cup.slip_mm), "{cup:?}");
        // Straight-sided, the same grip leaves it on the table.
        let (straight, _) = run(0.0);
        assert!(straight.dropped, "{straight:?}");
    }

    #[test]
    fn no_contact_at_lift_leaves_the_object_behind() {
        let mut sim = SimGripper::new(
            SimObject {
                name: "o".to_string(),
                width_mm: 50.0,
                mass_g: 20.0,
                k_n_per_m: 1000.0,
                friction_coefficient: 0.5,
                ..SimObject::PLAIN
            },
            quiet(),
            0,
        );
        settle(&mut sim, 60.0, 4.0);
        sim.begin_lift(&LiftProfile::default()).unwrap();
        sim.wait(0.1);
        assert!(sim.ground_truth().unwrap().dropped);
    }

    #[test]
    fn damage_past_the_threshold_only() {
        let mut object = SimObject {
            name: "berry".to_string(),
            width_mm: 20.0,
            mass_g: 6.0,
            k_n_per_m: 60.0,
            friction_coefficient: 0.6,
            ..SimObject::PLAIN
        };
        object.damage_force_n = 0.6;
        let mut sim = SimGripper::new(object.clone(), quiet(), 0);
        settle(&mut sim, 0.0, 0.55);
        assert!(!sim.ground_truth().unwrap().damaged);
        settle(&mut sim, 0.0, 0.65);
        let truth = sim.ground_truth().unwrap();
        assert!(truth.damaged);
        assert!(
            !truth.damaged_in_hold,
            "crushed while closing, before any lift"
        );
        assert!((truth.peak_contact_force_n - 0.65).abs() < 1e-9);
        // Held safely, lifted, then squeezed past it: the damage is the hold's.
        let mut sim = SimGripper::new(object, quiet(), 0);
        settle(&mut sim, 0.0, 0.55);
        sim.begin_lift(&LiftProfile::default()).unwrap();
        sim.wait(0.1);
        assert!(!sim.ground_truth().unwrap().damaged);
        settle(&mut sim, 0.0, 0.65);
        let truth = sim.ground_truth().unwrap();
        assert!(truth.damaged && truth.damaged_in_hold, "{truth:?}");
    }

    #[test]
    fn same_seed_same_readings() {
        let object = spring_500_n_per_m();
        let run = |seed| {
            let mut sim = SimGripper::new(object.clone(), SimConfig::default(), seed);
            (0..50)
                .map(|i| {
                    sim.command(GripperCommand {
                        aperture_mm: 40.0 - i as f64 * 0.2,
                        force_limit_n: 3.0,
                    })
                    .unwrap();
                    sim.read_state().unwrap()
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
    }

    #[test]
    fn bus_time_is_charged_per_transaction() {
        let mut sim = SimGripper::new(spring_500_n_per_m(), quiet(), 0);
        let bus = sim.config().bus;
        sim.read_state().unwrap();
        sim.command(GripperCommand {
            aperture_mm: 50.0,
            force_limit_n: 1.0,
        })
        .unwrap();
        let expected = bus.read_state_s() + bus.command_s();
        // Time advances in whole ticks; the remainder carries over.
        assert!((sim.now_s() - expected).abs() <= 1e-3 + 1e-12);
    }

    #[test]
    fn bad_commands_are_refused() {
        let mut sim = SimGripper::new(spring_500_n_per_m(), quiet(), 0);
        let err = sim
            .command(GripperCommand {
                aperture_mm: f64::NAN,
                force_limit_n: 1.0,
            })
            .unwrap_err();
        assert!(matches!(err, GripperError::InvalidCommand(_)));
    }
}
