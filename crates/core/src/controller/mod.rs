//! The adaptive grasp controller of the DeliGrasp paper (Algorithm 1), made to terminate.
//!
//! Open to `w + 2 dx` with the force limit at the target, then repeat `x -= dx`,
//! `F_out += dF` until the sensed contact force exceeds the target. Guards end the
//! closing with a named reason: minimum aperture, maximum force, maximum steps, time
//! limit. A complete grasp then lifts and holds, answering slip by closing `dx` more and
//! adding `dF` (a bounded number of times); an incomplete grasp (a check) opens again.
//! Stiffness is measured on the way: the slope of contact force against compression.

mod session;
pub mod stiffness;

pub(crate) use session::{Closing, ClosingEnd, Session, SlipResponse};
pub use session::{NoObserver, Observer, Phase, StepRecord};

use serde::{Deserialize, Serialize};

use crate::error::{check_range, InputError};
use crate::gripper::{Gripper, GripperError, GroundTruth, LiftProfile};
use crate::params::GraspParams;
use stiffness::Stiffness;

/// Guards, timing and slip handling of the controller.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// Most closing steps before the grasp is aborted.
    pub max_steps: u32,
    /// Longest a grasp may take from first command to the end of closing, s.
    pub time_limit_s: f64,
    /// Longest to wait for the fingers to stop after one command, s.
    pub settle_timeout_s: f64,
    /// Shortest wait after a command before still fingers count as settled, s.
    pub min_settle_s: f64,
    /// Shortest time between two sensor polls while settling, s.
    pub poll_period_s: f64,
    /// Contact force that counts as touching the object, N.
    pub contact_threshold_n: f64,
    /// How long to hold the object after the lift, s.
    pub hold_s: f64,
    /// How the arm lifts a complete grasp.
    pub lift: LiftProfile,
    /// Sensor polling rate while holding, Hz.
    pub sample_hz: f64,
    /// Smallest drop of contact force that counts as slip, N.
    pub slip_drop_n: f64,
    /// Drop of contact force, as a share of the force at the start of the hold, that
    /// counts as slip (the larger of this and `slip_drop_n` applies).
    pub slip_drop_fraction: f64,
    /// Answer slip by closing `dx` more and adding `dF`.
    pub respond_to_slip: bool,
    /// Most slip responses in one hold.
    pub max_slip_responses: u32,
    /// Slide (in simulation) beyond which a held object counts as slipped, mm.
    pub slip_tolerance_mm: f64,
    /// Refuse plans whose required force exceeds the gripper's maximum before anything
    /// moves. Off, the controller tries anyway at the maximum force, as the paper did
    /// (the benchmark's ablation). The CLI and Python refuse on real hardware either way.
    pub refuse_infeasible: bool,
    /// Once two samples after contact are in, derive the force step from the measured
    /// stiffness instead of the estimated one (`dF = max(floor, c k_measured dx)`).
    pub measured_k_force_step: bool,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            max_steps: 1000,
            time_limit_s: 60.0,
            settle_timeout_s: 2.0,
            min_settle_s: 0.01,
            poll_period_s: 0.001,
            contact_threshold_n: 0.05,
            hold_s: 1.0,
            lift: LiftProfile::default(),
            sample_hz: 80.0,
            slip_drop_n: 0.02,
            slip_drop_fraction: 0.1,
            respond_to_slip: true,
            max_slip_responses: 5,
            slip_tolerance_mm: 5.0,
            refuse_infeasible: true,
            measured_k_force_step: false,
        }
    }
}

impl ControllerConfig {
    /// Checks the settings, naming the field at fault.
    pub fn validate(&self) -> Result<(), InputError> {
        check_range("max_steps", f64::from(self.max_steps), 1.0, false, 1e6, "")?;
        check_range("time_limit_s", self.time_limit_s, 0.0, true, 3600.0, " s")?;
        check_range(
            "settle_timeout_s",
            self.settle_timeout_s,
            0.0,
            true,
            60.0,
            " s",
        )?;
        check_range(
            "contact_threshold_n",
            self.contact_threshold_n,
            0.0,
            true,
            100.0,
            " N",
        )?;
        check_range("min_settle_s", self.min_settle_s, 0.0, false, 10.0, " s")?;
        // Bounded: a long poll is a sleep that Ctrl-C cannot cut short.
        check_range("poll_period_s", self.poll_period_s, 0.0, true, 1.0, " s")?;
        check_range("hold_s", self.hold_s, 0.0, false, 3600.0, " s")?;
        check_range(
            "accel_m_per_s2",
            self.lift.accel_m_per_s2,
            0.0,
            true,
            100.0,
            " m/s²",
        )?;
        check_range(
            "speed_mm_per_s",
            self.lift.speed_mm_per_s,
            0.0,
            true,
            1e4,
            " mm/s",
        )?;
        check_range("height_mm", self.lift.height_mm, 0.0, false, 2000.0, " mm")?;
        check_range("sample_hz", self.sample_hz, 1.0, false, 1e4, " Hz")?;
        check_range("slip_drop_n", self.slip_drop_n, 0.0, false, 100.0, " N")?;
        check_range(
            "slip_drop_fraction",
            self.slip_drop_fraction,
            0.0,
            false,
            1.0,
            "",
        )?;
        check_range(
            "slip_tolerance_mm",
            self.slip_tolerance_mm,
            0.0,
            false,
            1000.0,
            " mm",
        )?;
        Ok(())
    }
}

/// Why a grasp was stopped by a guard.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum AbortReason {
    /// The next step would close below the minimum aperture.
    MinAperture,
    /// The force limit reached the gripper's maximum without enough contact force.
    MaxForce,
    /// The closing took more steps than allowed.
    MaxSteps,
    /// The closing took longer than allowed.
    TimeLimit,
}

impl AbortReason {
    /// The reason in words.
    pub fn describe(&self) -> &'static str {
        match self {
            Self::MinAperture => "reached the minimum aperture without enough contact force",
            Self::MaxForce => "reached the maximum force without enough contact force",
            Self::MaxSteps => "took more closing steps than allowed",
            Self::TimeLimit => "took longer than the time limit",
        }
    }
}

/// How a grasp ended.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Outcome {
    /// Lifted and held to the end of the hold (any slip answered in time), or held in
    /// place where nothing lifts.
    Held,
    /// An incomplete grasp (a check) reached its force and opened again.
    Checked,
    /// The object slid out of or through the fingers.
    Slipped,
    /// The object was damaged (known in simulation only).
    Damaged,
    /// The required force exceeds the gripper's maximum; nothing moved.
    Infeasible {
        /// The force the plan needs, N.
        required_force_n: f64,
        /// The most the gripper can apply, N.
        max_force_n: f64,
    },
    /// A guard stopped the grasp.
    Aborted {
        /// Which guard.
        reason: AbortReason,
    },
}

impl Outcome {
    /// `true` for a held object or a completed check.
    pub fn is_success(&self) -> bool {
        matches!(self, Self::Held | Self::Checked)
    }

    /// A short name: `held`, `checked`, `slipped`, `damaged`, `infeasible`, `aborted`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Held => "held",
            Self::Checked => "checked",
            Self::Slipped => "slipped",
            Self::Damaged => "damaged",
            Self::Infeasible { .. } => "infeasible",
            Self::Aborted { .. } => "aborted",
        }
    }
}

/// Where the time went, on the gripper's clock, s.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Timings {
    /// From the first command until the contact force was reached (or a guard fired), s.
    pub closing_s: f64,
    /// Lift and hold (or opening again after a check), s.
    pub hold_s: f64,
    /// The whole grasp, s.
    pub total_s: f64,
}

/// Everything a grasp produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct GraspReport {
    /// Which strategy ran (`dg`, `in_place_2n`, ...).
    pub strategy: String,
    /// How it ended.
    pub outcome: Outcome,
    /// Aperture at the end, mm.
    pub final_aperture_mm: f64,
    /// Force limit in effect at the end, N.
    pub applied_force_n: f64,
    /// Contact force sensed when closing ended, N.
    pub contact_force_n: f64,
    /// Contact force sensed at the end of the hold, N.
    pub final_contact_force_n: f64,
    /// Stiffness measured while closing, if enough samples were taken.
    pub stiffness: Option<Stiffness>,
    /// Every closing step and slip response.
    pub steps: Vec<StepRecord>,
    /// How many times slip was detected while holding.
    pub slip_events: u32,
    /// Whether an arm lifted the object (a gripper without an arm holds in place).
    pub lifted: bool,
    /// Whether the arm set the object down again and the fingers opened (absent: no).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub set_down: bool,
    /// Where the time went.
    pub timings: Timings,
    /// What the simulator knows about the object (absent on hardware).
    pub ground_truth: Option<GroundTruth>,
}

impl GraspReport {
    /// The measured spring constant (least-squares slope), N/m.
    pub fn measured_k_n_per_m(&self) -> Option<f64> {
        self.stiffness.map(|s| s.k_n_per_m)
    }

    /// A report for a plan refused before anything moved.
    pub fn infeasible(strategy: &str, required_force_n: f64, max_force_n: f64) -> Self {
        Self {
            strategy: strategy.to_string(),
            outcome: Outcome::Infeasible {
                required_force_n,
                max_force_n,
            },
            final_aperture_mm: f64::NAN,
            applied_force_n: 0.0,
            contact_force_n: 0.0,
            final_contact_force_n: 0.0,
            stiffness: None,
            steps: Vec::new(),
            slip_events: 0,
            lifted: false,
            set_down: false,
            timings: Timings::default(),
            ground_truth: None,
        }
    }
}

/// Runs Algorithm 1 on `gripper` with `params`. See the [module docs](self).
///
/// Errors are gripper faults; the caller must leave the gripper safe.
pub fn run_adaptive<G: Gripper>(
    gripper: &mut G,
    params: &GraspParams,
    config: &ControllerConfig,
) -> Result<GraspReport, GripperError> {
    run_adaptive_observed(gripper, params, config, &mut NoObserver, "dg")
}

/// [`run_adaptive`] that reports every command, sample and step to `observer`, and
/// names the strategy in the report.
pub fn run_adaptive_observed<G: Gripper>(
    gripper: &mut G,
    params: &GraspParams,
    config: &ControllerConfig,
    observer: &mut dyn Observer,
    strategy: &str,
) -> Result<GraspReport, GripperError> {
    if !params.feasible && config.refuse_infeasible {
        return Ok(GraspReport::infeasible(
            strategy,
            params.required_force_n,
            params.limits.max_force_n,
        ));
    }
    let mut session = Session::new(gripper, config, observer);
    let closing = Closing {
        start_aperture_mm: params.start_aperture_mm,
        dx_mm: params.dx_mm,
        initial_force_n: params.target_force_n,
        df_n: params.df_n,
        target_force_n: params.target_force_n,
        strictly_above: true,
        limits: params.limits,
        measured_k_step: config
            .measured_k_force_step
            .then_some((params.damping, params.min_df_n)),
    };
    let end = session.close(&closing)?;
    let response = if config.respond_to_slip {
        SlipResponse::Step {
            dx_mm: params.dx_mm,
            df_n: params.df_n,
            max_responses: config.max_slip_responses,
        }
    } else {
        SlipResponse::None
    };
    if let Some(reason) = end.guard {
        session.release(params.start_aperture_mm, end.force_limit_n)?;
        return Ok(session.finish(strategy, Outcome::Aborted { reason }, &end));
    }
    if params.complete_grasp {
        session.hold(&end, response, &params.limits, &config.lift, config.hold_s)?;
        session.set_down()?;
        Ok(session.finish(strategy, Outcome::Held, &end))
    } else {
        session.release(params.start_aperture_mm, end.force_limit_n)?;
        Ok(session.finish(strategy, Outcome::Checked, &end))
    }
}

#[cfg(test)]
mod tests;
