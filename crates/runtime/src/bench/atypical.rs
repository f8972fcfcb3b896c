//! The paper's four atypical objects, grasped by DeliGrasp from each model's mass
//! estimate: how much a wrong mass costs.

use deligrasp_core::catalog::CatalogObject;
use deligrasp_core::controller::{run_adaptive, ControllerConfig, Outcome};
use deligrasp_core::params::{Estimates, GraspParams};
use deligrasp_core::sim::SimGripper;
use serde::Serialize;

use super::{BenchOptions, Trial};
use crate::config::Config;
use crate::Error;

const OBJECTS_CSV: &str = include_str!("../../../../data/atypical_objects.csv");
const PAPER_CSV: &str = include_str!("../../../../data/paper_atypical_objects.csv");

/// The paper's estimate columns: (label, mass column, success column).
const ESTIMATES: [(&str, &str, &str); 4] = [
    ("dg", "dg_mass_g", "dg_success_pct"),
    ("dg_ft", "dg_ft_mass_g", "dg_ft_success_pct"),
    ("dg_cot", "dg_cot_mass_g", "dg_cot_success_pct"),
    ("dg_ft_cot", "dg_ft_cot_mass_g", "dg_ft_cot_success_pct"),
];

/// One object and estimate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AtypicalResult {
    /// The object.
    pub object: String,
    /// Its true mass, g.
    pub true_mass_g: f64,
    /// Which model's estimate (`dg`, `dg_ft`, `dg_cot`, `dg_ft_cot`).
    pub estimate: String,
    /// The estimated mass, g.
    pub mass_g: f64,
    /// Simulated success rate.
    pub success_rate: f64,
    /// The paper's success rate.
    pub paper_success_rate: f64,
}

fn table(csv: &str) -> Vec<Vec<(String, String)>> {
    let mut lines = csv.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<String> = lines
        .next()
        .unwrap_or_default()
        .split(',')
        .map(|h| h.trim().to_string())
        .collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(|c| c.trim().to_string()))
                .collect()
        })
        .collect()
}

fn get(row: &[(String, String)], key: &str) -> Option<String> {
    row.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone())
}

fn num(row: &[(String, String)], key: &str) -> Result<f64, Error> {
    get(row, key)
        .and_then(|v| v.parse().ok())
        .ok_or_else(|| Error::Invalid {
            field: "atypical object data",
            hint: format!("column {key} is missing or not a number"),
        })
}

/// Runs every atypical object with every estimate.
pub fn run(options: &BenchOptions, config: &Config) -> Result<Vec<AtypicalResult>, Error> {
    let paper = table(PAPER_CSV);
    let mut results = Vec::new();
    for (i, row) in table(OBJECTS_CSV).iter().enumerate() {
        let name = get(row, "object").unwrap_or_default();
        let Some(p) = paper
            .iter()
            .find(|p| get(p, "object").as_deref() == Some(name.as_str()))
        else {
            continue;
        };
        let object = CatalogObject {
            id: 100 + i as u32,
            name: name.clone(),
            aliases: vec![name.clone()],
            width_mm: num(row, "width_mm")?,
            mass_g: num(row, "mass_g")?,
            measured_k_n_per_m: num(row, "k_n_per_m")?,
            invalidating_deformation: String::new(),
            friction_coefficient: num(row, "friction_coefficient")?,
            damage_force_n: num(row, "damage_force_n")?,
            taper: num(row, "taper")?,
            grip_length_mm: num(row, "grip_length_mm")?,
            load_coupling: 0.1,
            stiffening_mm: f64::INFINITY,
            roundness: num(row, "roundness")?,
        };
        let limits = (
            config.gripper.min_aperture_mm,
            config.gripper.max_aperture_mm,
        );
        for (label, mass_col, pct_col) in ESTIMATES {
            let mass_g = num(p, mass_col)?;
            let mut held = 0;
            for t in 0..options.trials {
                let trial = Trial::draw(options.seed, &object, t, &options.randomisation, limits);
                // Only the mass is the model's: friction and stiffness are the object's own,
                // so the table isolates what the mass estimate costs.
                let e = Estimates {
                    mass_g,
                    friction_coefficient: object.friction_coefficient,
                    k_n_per_m: object.measured_k_n_per_m,
                    width_mm: trial.perceived_width_mm,
                    dx_mm: 2.0,
                    ..Estimates::PICK
                };
                let params = GraspParams::from_estimates(&e, &config.gripper, &config.plan)?;
                let mut sim = SimGripper::new(trial.object.clone(), config.sim, trial.sim_seed);
                let paper_dg = ControllerConfig {
                    respond_to_slip: false,
                    refuse_infeasible: false,
                    ..config.controller
                };
                if run_adaptive(&mut sim, &params, &paper_dg)?.outcome == Outcome::Held {
                    held += 1;
                }
            }
            results.push(AtypicalResult {
                object: name.clone(),
                true_mass_g: num(p, "true_mass_g")?,
                estimate: label.to_string(),
                mass_g,
                success_rate: f64::from(held) / f64::from(options.trials.max(1)),
                paper_success_rate: num(p, pct_col)? / 100.0,
            });
        }
    }
    Ok(results)
}

/// The results as a text table, with a closing line on what was run (`trials` each).
pub fn render_text(results: &[AtypicalResult], trials: u32) -> String {
    let mut out = format!(
        "{:<24} {:>11}  {:<10} {:>10} {:>8} {:>8}\n",
        "object", "true_mass_g", "estimate", "mass_g", "sim", "paper"
    );
    for r in results {
        out.push_str(&format!(
            "{:<24} {:>11}  {:<10} {:>10} {:>7.0}% {:>7.0}%\n",
            r.object,
            r.true_mass_g,
            r.estimate,
            r.mass_g,
            100.0 * r.success_rate,
            100.0 * r.paper_success_rate
        ));
    }
    out.push_str(&format!(
        "\nDeliGrasp (paper-faithful) from each model's mass estimate; friction and stiffness \
         are the objects' own, {trials} trials each.\n"
    ));
    out
}
