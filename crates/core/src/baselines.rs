//! The grasp strategies the paper compared DeliGrasp against, on the same [`Gripper`]
//! trait and the same session mechanics as the adaptive controller.
//!
//! - **In-Place**: close step by step until the contact force reaches 2 N or 10 N, lift.
//! - **In-Motion**: close until 0.5 N or 1.5 N, then lift slowly (about 10 mm/s for 5 s)
//!   while an 80 Hz loop raises the force and closes in proportion to the force drop.
//! - **Visual**: close to the perceived width at the default 4 N force limit, lift.
//! - **Force-Limited**: close fully at the maximum force (16 N), lift.
//!
//! DeliGrasp-Direct is not here: it is the adaptive controller run from
//! [`GraspParams::from_direct`](crate::params::GraspParams::from_direct).

use serde::{Deserialize, Serialize};

use crate::controller::{
    Closing, ClosingEnd, ControllerConfig, GraspReport, Observer, Outcome, Phase, Session,
    SlipResponse,
};
use crate::gripper::{Gripper, GripperCommand, GripperError, LiftProfile};
use crate::limits::GripperLimits;

/// A classical baseline strategy.
///
/// ```
/// use deligrasp_core::{baselines::Baseline, catalog, controller::ControllerConfig,
///     sim::{SimConfig, SimGripper}, GripperLimits};
/// let mandarin = catalog::find("mandarin").unwrap();
/// let mut sim = SimGripper::new(mandarin.sim_object(), SimConfig::default(), 1);
/// let report = Baseline::ForceLimited
///     .run(&mut sim, mandarin.width_mm, &GripperLimits::magpie(), &ControllerConfig::default())
///     .unwrap();
/// assert_eq!(report.strategy, "force_limited");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Baseline {
    /// Close in `step_mm` steps at full force until the contact force reaches `threshold_n`.
    InPlace {
        /// Contact force to reach, N (the paper: 2 or 10).
        threshold_n: f64,
        /// Closing step, mm.
        step_mm: f64,
    },
    /// Close to `initial_force_n`, then lift slowly with proportional slip correction.
    InMotion {
        /// Contact force to reach before lifting, N (the paper: 0.5 or 1.5).
        initial_force_n: f64,
        /// Force added per N of force drop.
        kp_force: f64,
        /// Closure added per N of force drop, mm/N.
        kp_aperture_mm_per_n: f64,
        /// Force drop ignored as noise, N.
        deadband_n: f64,
        /// Closing step before the lift, mm.
        step_mm: f64,
    },
    /// Close to the perceived width at the gripper's default force.
    Visual,
    /// Close fully at the gripper's maximum force.
    ForceLimited,
}

impl Baseline {
    /// In-Place at 2 N.
    pub const IN_PLACE_2N: Self = Self::InPlace {
        threshold_n: 2.0,
        step_mm: 1.0,
    };
    /// In-Place at 10 N.
    pub const IN_PLACE_10N: Self = Self::InPlace {
        threshold_n: 10.0,
        step_mm: 1.0,
    };
    /// In-Motion from 1.5 N. The paper does not give its gains; these are the ones the
    /// authors' gripper notebook records for it (correlllab/MAGPIE,
    /// `tests/test_gripper.ipynb`). The law is not quite theirs: their code reacts to the
    /// change since the previous cycle, which fits the paper's baselines worse in this
    /// simulator (see the README's benchmark section).
    pub const IN_MOTION_1_5N: Self = Self::InMotion {
        initial_force_n: 1.5,
        kp_force: 0.5,
        kp_aperture_mm_per_n: 10.0,
        deadband_n: 0.05,
        step_mm: 1.0,
    };
    /// In-Motion from 0.5 N, with the higher gains the same notebook records for it (the
    /// paper: "more aggressive gain terms").
    pub const IN_MOTION_0_5N: Self = Self::InMotion {
        initial_force_n: 0.5,
        kp_force: 0.8,
        kp_aperture_mm_per_n: 15.0,
        deadband_n: 0.05,
        step_mm: 1.0,
    };

    /// The strategy's name as the benchmark and logs use it (`in_place_2n`, `visual`, ...).
    pub fn name(&self) -> String {
        let newtons = |f: f64| format!("{f}").replace('.', "_");
        match self {
            Self::InPlace { threshold_n, .. } => format!("in_place_{}n", newtons(*threshold_n)),
            Self::InMotion {
                initial_force_n, ..
            } => format!("in_motion_{}n", newtons(*initial_force_n)),
            Self::Visual => "visual".into(),
            Self::ForceLimited => "force_limited".into(),
        }
    }

    /// Runs the strategy on an object perceived `perceived_width_mm` wide.
    pub fn run<G: Gripper>(
        &self,
        gripper: &mut G,
        perceived_width_mm: f64,
        limits: &GripperLimits,
        config: &ControllerConfig,
    ) -> Result<GraspReport, GripperError> {
        self.run_observed(
            gripper,
            perceived_width_mm,
            limits,
            config,
            &mut crate::controller::NoObserver,
        )
    }

    /// [`Baseline::run`] that reports every command, sample and step to `observer`.
    pub fn run_observed<G: Gripper>(
        &self,
        gripper: &mut G,
        perceived_width_mm: f64,
        limits: &GripperLimits,
        config: &ControllerConfig,
        observer: &mut dyn Observer,
    ) -> Result<GraspReport, GripperError> {
        let name = self.name();
        let mut session = Session::new(gripper, config, observer);
        let (end, response, lift, hold_s) = match *self {
            Self::InPlace {
                threshold_n,
                step_mm,
            } => {
                let end = session.close(&closing_to(
                    threshold_n,
                    step_mm,
                    perceived_width_mm,
                    limits,
                ))?;
                (end, SlipResponse::None, config.lift, config.hold_s)
            }
            Self::InMotion {
                initial_force_n,
                kp_force,
                kp_aperture_mm_per_n,
                deadband_n,
                step_mm,
            } => {
                let end = session.close(&closing_to(
                    initial_force_n,
                    step_mm,
                    perceived_width_mm,
                    limits,
                ))?;
                let response = SlipResponse::Proportional {
                    kp_force,
                    kp_aperture_mm_per_n,
                    initial_force_n,
                    deadband_n,
                };
                // The paper's in-motion lift: about 10 mm/s for 5 s.
                let slow_lift = LiftProfile {
                    accel_m_per_s2: config.lift.accel_m_per_s2,
                    speed_mm_per_s: 10.0,
                    height_mm: 50.0,
                };
                (end, response, slow_lift, 0.0)
            }
            Self::Visual => {
                let end = close_once(
                    &mut session,
                    perceived_width_mm,
                    limits.default_force_n,
                    limits,
                )?;
                (end, SlipResponse::None, config.lift, config.hold_s)
            }
            Self::ForceLimited => {
                let end = close_once(
                    &mut session,
                    limits.min_aperture_mm,
                    limits.max_force_n,
                    limits,
                )?;
                (end, SlipResponse::None, config.lift, config.hold_s)
            }
        };
        // Naive strategies lift whatever they hold, even when closing ran out of travel.
        session.hold(&end, response, limits, &lift, hold_s)?;
        session.set_down()?;
        Ok(session.finish(&name, Outcome::Held, &end))
    }
}

/// In-Place style closing: full force, fixed steps, stop at the threshold.
fn closing_to(threshold_n: f64, step_mm: f64, width_mm: f64, limits: &GripperLimits) -> Closing {
    Closing {
        start_aperture_mm: width_mm + 2.0 * step_mm,
        dx_mm: step_mm,
        initial_force_n: limits.max_force_n,
        df_n: 0.0,
        target_force_n: threshold_n,
        strictly_above: false,
        limits: *limits,
        measured_k_step: None,
    }
}

/// One move to `aperture_mm` at `force_limit_n`, as a closing that ends where it settles.
fn close_once<G: Gripper>(
    session: &mut Session<'_, G>,
    aperture_mm: f64,
    force_limit_n: f64,
    limits: &GripperLimits,
) -> Result<ClosingEnd, GripperError> {
    let command = GripperCommand {
        aperture_mm: limits.clamp_aperture_mm(aperture_mm),
        force_limit_n: limits.clamp_force_n(force_limit_n),
    };
    // No approach came first: a set-down opens the fingers all the way.
    session.open_after_set_down_to(limits.max_aperture_mm);
    let state = session.settle(Phase::Close, command)?;
    session.mark_closed();
    Ok(ClosingEnd {
        guard: None,
        aperture_mm: command.aperture_mm,
        force_limit_n: command.force_limit_n,
        state,
        stiffness: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catalog;
    use crate::sim::{SimConfig, SimGripper};

    fn run(baseline: Baseline, object: &str) -> GraspReport {
        let o = catalog::find(object).unwrap();
        let mut sim = SimGripper::new(o.sim_object(), SimConfig::default(), 11);
        baseline
            .run(
                &mut sim,
                o.width_mm,
                &GripperLimits::magpie(),
                &ControllerConfig::default(),
            )
            .unwrap()
    }

    #[test]
    fn names_match_the_benchmark() {
        assert_eq!(Baseline::IN_PLACE_2N.name(), "in_place_2n");
        assert_eq!(Baseline::IN_PLACE_10N.name(), "in_place_10n");
        assert_eq!(Baseline::IN_MOTION_1_5N.name(), "in_motion_1_5n");
        assert_eq!(Baseline::IN_MOTION_0_5N.name(), "in_motion_0_5n");
    }

    #[test]
    fn force_limited_crushes_a_raspberry() {
        let r = run(Baseline::ForceLimited, "raspberry");
        assert_eq!(r.outcome, Outcome::Damaged);
    }

    #[test]
    fn force_limited_holds_a_stuffed_toy() {
        let r = run(Baseline::ForceLimited, "stuffed toy");
        assert_eq!(r.outcome, Outcome::Held, "{r:?}");
    }

    #[test]
    fn in_place_reaches_its_threshold_on_a_stiff_object() {
        let r = run(Baseline::IN_PLACE_2N, "bag of noodles");
        assert!(r.contact_force_n >= 2.0, "{}", r.contact_force_n);
        let r = run(Baseline::IN_PLACE_10N, "avocado");
        assert!(r.contact_force_n >= 10.0 || r.outcome == Outcome::Damaged);
    }

    #[test]
    fn visual_slips_when_the_width_is_overestimated() {
        let o = catalog::find("stuffed toy").unwrap();
        let mut sim = SimGripper::new(o.sim_object(), SimConfig::default(), 3);
        let r = Baseline::Visual
            .run(
                &mut sim,
                o.width_mm + 3.0,
                &GripperLimits::magpie(),
                &Default::default(),
            )
            .unwrap();
        assert_eq!(r.outcome, Outcome::Slipped);
    }

    #[test]
    fn in_motion_lifts_slowly_for_about_five_seconds() {
        let r = run(Baseline::IN_MOTION_1_5N, "mandarin");
        assert!(
            r.timings.hold_s > 4.9 && r.timings.hold_s < 5.5,
            "{:?}",
            r.timings
        );
        assert!(r.outcome.is_success(), "{:?}", r.outcome);
    }
}
