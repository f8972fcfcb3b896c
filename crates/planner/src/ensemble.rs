//! Combining N answers into one plan, as the paper does: the mode of each estimate
//! (ties: the median of the tied values), with at least ceil(N/2) valid answers.

use serde::{Deserialize, Serialize};

use crate::{DirectPlan, LlmPlan, ParsedPlan};

/// How many of the valid answers agree with the value a field took.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FieldAgreement {
    /// The field (`mass_g`, `friction_coefficient`, ...).
    pub field: String,
    /// The value chosen (numbers only; booleans as 0/1).
    pub value: f64,
    /// Answers that gave exactly this value.
    pub agreeing: usize,
    /// Valid answers.
    pub valid: usize,
}

/// Why an ensemble gave no plan.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("only {valid} of {requested} answers were valid, at least {needed} are needed; first problems: {}", .problems.join("; "))]
pub struct EnsembleError {
    /// Answers asked for.
    pub requested: usize,
    /// Valid answers.
    pub valid: usize,
    /// ceil(requested / 2).
    pub needed: usize,
    /// The first few errors, as text.
    pub problems: Vec<String>,
}

/// Most valid answers needed: ceil(n / 2), at least 1.
pub fn quorum(n: usize) -> usize {
    n.div_ceil(2).max(1)
}

/// Values compare equal when they agree to 6 significant digits.
fn bucket(v: f64) -> i64 {
    if v == 0.0 || !v.is_finite() {
        return 0;
    }
    let digits = 6 - 1 - v.abs().log10().floor() as i32;
    let scaled = v * 10f64.powi(digits);
    scaled.round() as i64 ^ ((digits as i64) << 48)
}

fn median(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => sorted.get(n / 2).copied().unwrap_or(f64::NAN),
        _ => {
            let a = sorted.get(n / 2 - 1).copied().unwrap_or(f64::NAN);
            let b = sorted.get(n / 2).copied().unwrap_or(f64::NAN);
            (a + b) / 2.0
        }
    }
}

/// The mode of `values` and how many gave it; ties go to the median of the tied values.
///
/// ```
/// use deligrasp_planner::mode;
/// assert_eq!(mode(&[5.0, 5.0, 7.0]), (5.0, 2));
/// assert_eq!(mode(&[100.0, 200.0, 300.0]), (200.0, 1)); // three-way tie: median
/// assert_eq!(mode(&[1.0, 1.0, 3.0, 3.0]), (2.0, 2));
/// ```
pub fn mode(values: &[f64]) -> (f64, usize) {
    let mut groups: Vec<(i64, f64, usize)> = Vec::new();
    for &v in values {
        let b = bucket(v);
        match groups.iter_mut().find(|g| g.0 == b) {
            Some(g) => g.2 += 1,
            None => groups.push((b, v, 1)),
        }
    }
    let best = groups.iter().map(|g| g.2).max().unwrap_or(0);
    let mut tied: Vec<f64> = groups.iter().filter(|g| g.2 == best).map(|g| g.1).collect();
    tied.sort_by(f64::total_cmp);
    (median(&tied), best)
}

/// Mode of booleans; a tie keeps the first answer's value.
fn mode_bool(values: &[bool]) -> (bool, usize) {
    let t = values.iter().filter(|b| **b).count();
    let f = values.len() - t;
    let first = values.first().copied().unwrap_or(true);
    if t > f || (t == f && first) {
        (true, t)
    } else {
        (false, f)
    }
}

/// The most common value of any comparable field; a tie keeps the earliest.
fn mode_of<T: PartialEq + Clone>(values: &[T]) -> Option<T> {
    let mut best: Option<(&T, usize)> = None;
    for v in values {
        let c = values.iter().filter(|w| *w == v).count();
        if best.is_none_or(|(_, bc)| c > bc) {
            best = Some((v, c));
        }
    }
    best.map(|(v, _)| v.clone())
}

struct Acc {
    agreement: Vec<FieldAgreement>,
    valid: usize,
}

impl Acc {
    fn num(&mut self, field: &str, values: Vec<f64>) -> f64 {
        let (value, agreeing) = mode(&values);
        self.agreement.push(FieldAgreement {
            field: field.to_string(),
            value,
            agreeing,
            valid: self.valid,
        });
        value
    }

    fn flag(&mut self, field: &str, values: Vec<bool>) -> bool {
        let (value, agreeing) = mode_bool(&values);
        self.agreement.push(FieldAgreement {
            field: field.to_string(),
            value: if value { 1.0 } else { 0.0 },
            agreeing,
            valid: self.valid,
        });
        value
    }
}

fn combine_descriptor(plans: &[&ParsedPlan], acc: &mut Acc) -> Option<ParsedPlan> {
    let first = *plans.first()?;
    let pick = |f: fn(&ParsedPlan) -> f64| plans.iter().map(|p| f(p)).collect::<Vec<_>>();
    let mass_g = acc.num("mass_g", pick(|p| p.mass_g));
    let friction_coefficient = acc.num("friction_coefficient", pick(|p| p.friction_coefficient));
    let k_n_per_m = acc.num("k_n_per_m", pick(|p| p.k_n_per_m));
    let goal_aperture_mm = acc.num("goal_aperture_mm", pick(|p| p.goal_aperture_mm));
    let dx_mm = acc.num("dx_mm", pick(|p| p.dx_mm));
    let df_n = acc.num("df_n", pick(|p| p.df_n));
    let complete_grasp = acc.flag(
        "complete_grasp",
        plans.iter().map(|p| p.complete_grasp).collect(),
    );
    let deviates = acc.flag(
        "force_deviation",
        plans.iter().map(|p| p.force_deviation.is_some()).collect(),
    );
    let force_deviation = if deviates {
        let devs: Vec<_> = plans
            .iter()
            .filter_map(|p| p.force_deviation.clone())
            .collect();
        let direction = mode_of(&devs.iter().map(|d| d.direction).collect::<Vec<_>>());
        let forces: Vec<f64> = devs
            .iter()
            .filter(|d| Some(d.direction) == direction)
            .filter_map(|d| d.force_n)
            .collect();
        let force_n = if forces.is_empty() {
            None
        } else {
            Some(acc.num("target_force_n", forces))
        };
        devs.iter()
            .find(|d| Some(d.direction) == direction)
            .map(|d| crate::ForceDeviation {
                direction: d.direction,
                force_n,
                reason: d.reason.clone(),
            })
    } else {
        None
    };
    // The description and CoT reasoning of the answer closest to the chosen mass.
    let closest = plans
        .iter()
        .min_by(|a, b| {
            (a.mass_g - mass_g)
                .abs()
                .total_cmp(&(b.mass_g - mass_g).abs())
        })
        .copied()
        .unwrap_or(first);
    let mut warnings: Vec<String> = Vec::new();
    for p in plans {
        for w in &p.warnings {
            if !warnings.contains(w) {
                warnings.push(w.clone());
            }
        }
    }
    Some(ParsedPlan {
        grasp_description: closest.grasp_description.clone(),
        complete_grasp,
        weight: mode_of(&plans.iter().map(|p| p.weight).collect::<Vec<_>>()).flatten(),
        mass_g,
        compliance: mode_of(&plans.iter().map(|p| p.compliance).collect::<Vec<_>>()).flatten(),
        k_n_per_m,
        friction_coefficient,
        goal_aperture_mm,
        dx_mm,
        df_n,
        force_deviation,
        mass_comparisons: closest.mass_comparisons.clone(),
        warnings,
    })
}

fn combine_direct(plans: &[&DirectPlan], acc: &mut Acc) -> Option<DirectPlan> {
    plans.first()?;
    let pick = |f: fn(&DirectPlan) -> f64| plans.iter().map(|p| f(p)).collect::<Vec<_>>();
    let mut warnings: Vec<String> = Vec::new();
    for p in plans {
        for w in &p.warnings {
            if !warnings.contains(w) {
                warnings.push(w.clone());
            }
        }
    }
    Some(DirectPlan {
        goal_aperture_mm: acc.num("goal_aperture_mm", pick(|p| p.goal_aperture_mm)),
        complete_grasp: acc.flag(
            "complete_grasp",
            plans.iter().map(|p| p.complete_grasp).collect(),
        ),
        f_min_n: acc.num("f_min_n", pick(|p| p.f_min_n)),
        df_n: acc.num("df_n", pick(|p| p.df_n)),
        dx_mm: acc.num("dx_mm", pick(|p| p.dx_mm)),
        warnings,
    })
}

/// Combines the answers to `requested` queries into one plan and per-field agreement.
///
/// # Errors
/// [`EnsembleError`] when fewer than ceil(requested / 2) answers are valid.
///
/// ```
/// use deligrasp_planner::{combine, quorum};
/// assert_eq!(quorum(10), 5);
/// let answers: Vec<Result<deligrasp_planner::LlmPlan, String>> = vec![Err("no block".into())];
/// assert!(combine(&answers, 1).is_err());
/// ```
pub fn combine<E: std::fmt::Display>(
    answers: &[Result<LlmPlan, E>],
    requested: usize,
) -> Result<(LlmPlan, Vec<FieldAgreement>), EnsembleError> {
    let valid: Vec<&LlmPlan> = answers.iter().filter_map(|a| a.as_ref().ok()).collect();
    let needed = quorum(requested);
    let fail = || EnsembleError {
        requested,
        valid: valid.len(),
        needed,
        problems: answers
            .iter()
            .filter_map(|a| a.as_ref().err().map(ToString::to_string))
            .take(3)
            .collect(),
    };
    if valid.len() < needed {
        return Err(fail());
    }
    let descriptors: Vec<&ParsedPlan> = valid
        .iter()
        .filter_map(|p| match p {
            LlmPlan::Descriptor(d) => Some(d),
            LlmPlan::Direct(_) => None,
        })
        .collect();
    let directs: Vec<&DirectPlan> = valid
        .iter()
        .filter_map(|p| match p {
            LlmPlan::Direct(d) => Some(d),
            LlmPlan::Descriptor(_) => None,
        })
        .collect();
    let mut acc = Acc {
        agreement: Vec::new(),
        valid: valid.len(),
    };
    let plan = if descriptors.len() >= directs.len() {
        acc.valid = descriptors.len();
        combine_descriptor(&descriptors, &mut acc).map(LlmPlan::Descriptor)
    } else {
        acc.valid = directs.len();
        combine_direct(&directs, &mut acc).map(LlmPlan::Direct)
    };
    plan.map(|p| (p, acc.agreement)).ok_or_else(fail)
}
