//! Human-readable output of `deligrasp grasp`: the plan, a line per controller step, the
//! outcome.

use std::path::Path;

use deligrasp_core::controller::{GraspReport, Observer, Outcome, Phase, StepRecord};
use deligrasp_core::dynamixel::bus::BusCounters;
use deligrasp_core::magpie::driver::ServoFault;
use deligrasp_core::physics::GRAVITY_M_PER_S2;
use deligrasp_core::printable::number;

use crate::config::Config;
use crate::pipeline::{EstimateSource, Planned};

/// Prints the plan: estimates, derived forces and every clamp.
pub fn print_plan(p: &Planned, config: &Config, config_file: Option<&Path>, backend: &str) {
    let e = &p.estimates;
    let q = &p.params;
    let source = match p.source {
        EstimateSource::Reference => "built-in catalog: the paper's GPT-4 estimates",
        EstimateSource::User => "given on the command line",
        EstimateSource::ReferenceAndUser => "the paper's estimates, with command-line overrides",
        EstimateSource::Cache => "the property cache: an earlier LLM answer",
        EstimateSource::Llm => "asked the LLM",
        EstimateSource::PlannerAndUser => "the planner's estimates, with command-line overrides",
    };
    let config_note =
        config_file.map_or("built-in defaults".to_string(), |f| f.display().to_string());
    outln!(
        "grasp   {:?} ({}), strategy {}, on {backend} [config: {config_note}]",
        p.description,
        p.verb,
        p.strategy
    );
    outln!(
        "plan    mass {} g, mu {}, k {} N/m, width {} mm, dx {} mm  ({source})",
        number(e.mass_g),
        number(e.friction_coefficient),
        number(e.k_n_per_m),
        number(e.width_mm),
        number(q.dx_mm)
    );
    if let Some(llm) = &p.llm {
        let form = llm.structured_output.as_ref().map_or(String::new(), |f| {
            format!(", JSON asked as {}: {}", f.json_mode.describe(), f.why)
        });
        outln!("llm     model {}{form}", llm.model);
    }
    if p.strategy == "dg" {
        outln!(
            "        F_min = m (g + a_lift) / mu = {:.4} kg x {:.2} m/s2 / {} = {:.3} N",
            e.mass_g / 1000.0,
            GRAVITY_M_PER_S2 + config.plan.lift_accel_m_per_s2,
            e.friction_coefficient,
            q.required_force_n
        );
        outln!(
            "        dF = max({} N, {} k dx) = {:.3} N",
            config.plan.min_df_n,
            config.plan.damping,
            q.df_n
        );
    } else if p.strategy == "dg_direct" {
        outln!(
            "        F_min {:.3} N and dF {:.3} N as stated directly (DG-Direct)",
            q.required_force_n,
            q.df_n
        );
    }
    for c in &q.clamps {
        outln!(
            "        clamp {}: {:.3} -> {:.3} ({})",
            c.field,
            c.from,
            c.to,
            c.reason
        );
    }
    let kind = if q.complete_grasp {
        format!("complete grasp: lift, hold {} s", config.controller.hold_s)
    } else {
        "incomplete grasp (check): open again after contact".to_string()
    };
    outln!(
        "        target {:.3} N, start aperture {:.1} mm, {kind}",
        q.target_force_n,
        q.start_aperture_mm
    );
    if !q.feasible {
        outln!(
            "        INFEASIBLE: needs {:.2} N, the gripper's maximum is {:.2} N; nothing will move",
            q.required_force_n, q.limits.max_force_n
        );
    }
}

/// Prints a line per controller step as it completes.
#[derive(Debug, Default)]
pub struct StepPrinter {
    header_done: bool,
}

impl Observer for StepPrinter {
    fn step(&mut self, s: &StepRecord) {
        if !self.header_done {
            // The columns are named as the JSON and the log name the fields.
            outln!(
                "{:>5}  {:<13} {:>7} {:>19} {:>13} {:>11} {:>15}",
                "step",
                "phase",
                "t_s",
                "command_aperture_mm",
                "force_limit_n",
                "aperture_mm",
                "contact_force_n"
            );
            self.header_done = true;
        }
        let phase = match s.phase {
            Phase::Approach => "approach",
            Phase::Close => "close",
            Phase::Hold => "hold",
            Phase::SlipResponse => "slip response",
            Phase::Release => "release",
        };
        outln!(
            "{:>5}  {:<13} {:>7.3} {:>19.2} {:>13.3} {:>11.2} {:>15.3}",
            s.index,
            phase,
            s.t_s,
            s.command_aperture_mm,
            s.force_limit_n,
            s.aperture_mm,
            s.contact_force_n
        );
    }
}

/// Prints the bus statistics and any servo faults of a run on hardware.
pub fn print_bus(counters: &BusCounters, faults: &[ServoFault]) {
    outln!(
        "bus     {} requests, {} replies, {} retried, {} timed out, {} bad checksums",
        counters.sent,
        counters.received,
        counters.retried,
        counters.timed_out,
        counters.bad_checksum
    );
    for f in faults {
        outln!(
            "        servo fault: motor {} reported {} (in reply to {})",
            f.id,
            f.flags,
            f.instruction
        );
    }
}

/// Prints the outcome and its numbers.
pub fn print_report(r: &GraspReport) {
    let verdict = match r.outcome {
        Outcome::Held if r.lifted => format!(
            "HELD: {}{}",
            if r.set_down {
                "lifted, held and set down"
            } else {
                "lifted and held"
            },
            if r.slip_events > 0 {
                ", the slip it felt answered"
            } else {
                " without slipping"
            }
        ),
        Outcome::Held => "HELD: holding in place with contact (no arm to lift)".to_string(),
        Outcome::Checked => "CHECKED: contact force reached, gripper opened again".to_string(),
        Outcome::Slipped => "SLIPPED: the object slid out of the fingers".to_string(),
        Outcome::Damaged => "DAMAGED: the contact force passed the object's damage threshold".to_string(),
        Outcome::Infeasible {
            required_force_n,
            max_force_n,
        } => format!(
            "INFEASIBLE: needs {required_force_n:.2} N, the gripper has {max_force_n:.2} N; nothing moved"
        ),
        Outcome::Aborted { reason } => format!("ABORTED: {}", reason.describe()),
    };
    outln!("outcome {verdict}");
    if matches!(r.outcome, Outcome::Infeasible { .. }) {
        return;
    }
    outln!(
        "        final aperture {:.2} mm, force limit {:.3} N, contact {:.3} N at closing, {:.3} N at the end",
        r.final_aperture_mm, r.applied_force_n, r.contact_force_n, r.final_contact_force_n
    );
    match r.stiffness {
        Some(s) => outln!(
            "        measured k {:.1} N/m (least squares over {} samples), k_max {:.1} N/m",
            s.k_n_per_m,
            s.samples,
            s.k_max_n_per_m
        ),
        None => outln!("        measured k: too few samples after contact"),
    }
    if r.slip_events > 0 {
        outln!(
            "        slip detected {} time(s) while holding",
            r.slip_events
        );
    }
    outln!(
        "        time {:.2} s closing + {:.2} s hold = {:.2} s (bus-timed)",
        r.timings.closing_s,
        r.timings.hold_s,
        r.timings.total_s
    );
    if let Some(t) = r.ground_truth {
        outln!(
            "        simulator: peak contact {:.3} N, slid {:.1} mm{}{}",
            t.peak_contact_force_n,
            t.slip_mm,
            match (t.damaged, t.damaged_in_hold) {
                (true, true) => ", damaged in the hold",
                (true, false) => ", damaged while closing",
                _ => "",
            },
            if t.dropped { ", dropped" } else { "" }
        );
    }
}
