//! Calibration of the simulator's per-object parameters against the paper's six baseline
//! columns only (the DeliGrasp columns stay held out): for each object, the true friction,
//! damage threshold and stiffening that make the simulated baselines succeed as often as
//! the paper's did.

use deligrasp_core::catalog::CatalogObject;
use serde::Serialize;

use super::{paper, per_object, run_trial, BenchOptions, BenchStrategy, Randomisation, Trial};
use crate::config::Config;
use crate::Error;

/// Candidate true friction coefficients.
const FRICTION: [f64; 10] = [0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2];
/// Candidate damage thresholds, N.
const DAMAGE_N: [f64; 13] = [
    0.3,
    0.5,
    0.8,
    1.2,
    1.6,
    2.0,
    2.5,
    3.5,
    5.0,
    7.0,
    10.0,
    14.0,
    f64::INFINITY,
];
/// Candidate stiffening lengths, mm (infinite: linear).
const STIFFENING_MM: [f64; 4] = [f64::INFINITY, 20.0, 8.0, 4.0];
/// Candidate perception biases (mean width error), mm: fitted once for all objects.
const WIDTH_BIAS_MM: [f64; 5] = [0.0, -1.0, -2.0, -3.0, -4.0];
/// Candidate perception spreads (width error standard deviation), mm.
const WIDTH_SD_MM: [f64; 3] = [1.0, 2.0, 3.0];
/// Candidates within this much squared error of the best are indistinguishable at the
/// trial count: the fit takes a rule-based point of their region, not an arbitrary one.
const TIE_TOLERANCE: f64 = 1.0;

/// One baseline column of one object: (strategy, simulated successes, paper successes),
/// out of 10.
pub type Column = (String, f64, u32);

/// The fit of one object.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectFit {
    /// Catalog id.
    pub id: u32,
    /// Catalog name.
    pub name: String,
    /// Fitted true friction coefficient.
    pub friction_coefficient: f64,
    /// Fitted damage threshold, N.
    pub damage_force_n: f64,
    /// Fitted stiffening length, mm.
    pub stiffening_mm: f64,
    /// Per baseline column: (name, simulated successes, paper successes), out of 10.
    pub columns: Vec<Column>,
    /// Sum of squared differences over the six columns, in successes out of 10.
    pub squared_error: f64,
    /// How many candidates fitted as well as the best (their centre is the fit).
    pub tied_candidates: usize,
}

/// The whole calibration: one perception model for all objects, parameters per object.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fit {
    /// The fitted trial distributions (perception bias and spread; the rest as given).
    pub randomisation: Randomisation,
    /// Per object.
    pub objects: Vec<ObjectFit>,
    /// Sum of the objects' squared errors.
    pub squared_error: f64,
}

/// Simulated successes (out of 10) of the six baselines on `object`, and the squared
/// error against the paper.
fn evaluate(
    object: &CatalogObject,
    options: &BenchOptions,
    randomisation: &Randomisation,
    config: &Config,
    paper_counts: &[u32],
) -> Result<(Vec<Column>, f64), Error> {
    let limits = (
        config.gripper.min_aperture_mm,
        config.gripper.max_aperture_mm,
    );
    let scale = 10.0 / f64::from(options.trials.max(1));
    let trials: Vec<Trial> = (0..options.trials)
        .map(|t| Trial::draw(options.seed, object, t, randomisation, limits))
        .collect();
    let mut columns = Vec::new();
    let mut squared_error = 0.0;
    for (s, paper_count) in BenchStrategy::baselines().iter().zip(paper_counts) {
        let mut held = 0u32;
        for t in &trials {
            if run_trial(*s, object, t, config)?.outcome == deligrasp_core::Outcome::Held {
                held += 1;
            }
        }
        let sim = f64::from(held) * scale;
        squared_error += (sim - f64::from(*paper_count)).powi(2);
        columns.push((s.name(), sim, *paper_count));
    }
    Ok((columns, squared_error))
}

/// A mild prior on friction: pad-on-object coefficients are typically around 0.5 (the
/// paper's own estimates range 0.4-0.8), so among fits the baselines cannot tell apart,
/// ordinary friction wins. Half a squared success per e-fold away from 0.5.
fn friction_prior(mu: f64) -> f64 {
    0.5 * (mu / 0.5).ln().powi(2)
}

/// Fits one object under one perception model.
pub fn fit_object(
    object: &CatalogObject,
    options: &BenchOptions,
    randomisation: &Randomisation,
    config: &Config,
) -> Result<ObjectFit, Error> {
    let table = paper::table2();
    let paper_counts: Vec<u32> = BenchStrategy::baselines()
        .iter()
        .map(|s| {
            table
                .get(&s.name())
                .and_then(|c| c.get(&object.id))
                .copied()
                .unwrap_or(0)
        })
        .collect();
    // The paper names no invalidating deformation for some objects: they cannot be damaged.
    let never_damaged = object
        .invalidating_deformation
        .trim()
        .eq_ignore_ascii_case("none");
    let damages: &[f64] = if never_damaged {
        &[f64::INFINITY]
    } else {
        &DAMAGE_N
    };
    let mut scored = Vec::new();
    for &mu in &FRICTION {
        for &damage in damages {
            for &stiffening in &STIFFENING_MM {
                let candidate = CatalogObject {
                    friction_coefficient: mu,
                    damage_force_n: damage,
                    stiffening_mm: stiffening,
                    ..object.clone()
                };
                let (_, error) =
                    evaluate(&candidate, options, randomisation, config, &paper_counts)?;
                scored.push((mu, damage, stiffening, error + friction_prior(mu)));
            }
        }
    }
    let best = scored.iter().map(|c| c.3).fold(f64::INFINITY, f64::min);
    let tied: Vec<&(f64, f64, f64, f64)> = scored
        .iter()
        .filter(|c| c.3 <= best + TIE_TOLERANCE)
        .collect();
    // A rule-based point of the tied region, and a real candidate (so its parameters are
    // consistent with each other). Damage is only ever seen as a failure, which bounds
    // the threshold from above: take the largest threshold the baselines allow. Among
    // those, friction nearest the centre (geometric mean) of their range, then
    // stiffening nearest the centre of theirs.
    let damage = tied.iter().map(|c| c.1).fold(0.0, f64::max);
    let at_damage: Vec<&&(f64, f64, f64, f64)> = tied.iter().filter(|c| c.1 == damage).collect();
    let centre = |values: &mut dyn Iterator<Item = f64>| {
        let (sum, count) = values.fold((0.0, 0usize), |(s, k), v| (s + v, k + 1));
        sum / count.max(1) as f64
    };
    let mu_centre = centre(&mut at_damage.iter().map(|c| c.0.ln()));
    let curvature = |s: f64| if s.is_finite() { 1.0 / s } else { 0.0 };
    let curvature_centre = centre(&mut at_damage.iter().map(|c| curvature(c.2)));
    let chosen = at_damage
        .iter()
        .min_by(|a, b| {
            let key = |c: &(f64, f64, f64, f64)| {
                ((c.0.ln() - mu_centre).abs() * 1000.0).round()
                    + (curvature(c.2) - curvature_centre).abs()
            };
            key(a).total_cmp(&key(b))
        })
        .map_or((0.5, damage, f64::INFINITY), |c| (c.0, c.1, c.2));
    let (mu, damage, stiffening) = chosen;
    let fitted = CatalogObject {
        friction_coefficient: mu,
        damage_force_n: damage,
        stiffening_mm: stiffening,
        ..object.clone()
    };
    let (columns, squared_error) =
        evaluate(&fitted, options, randomisation, config, &paper_counts)?;
    Ok(ObjectFit {
        id: object.id,
        name: object.name.clone(),
        friction_coefficient: fitted.friction_coefficient,
        damage_force_n: fitted.damage_force_n,
        stiffening_mm: fitted.stiffening_mm,
        columns,
        squared_error,
        tied_candidates: tied.len(),
    })
}

/// Fits the perception model (bias and spread of the width error, shared by all objects)
/// and then each object's parameters, to the baseline columns only.
pub fn fit(options: &BenchOptions, config: &Config) -> Result<Fit, Error> {
    let mut best: Option<Fit> = None;
    for &width_bias_mm in &WIDTH_BIAS_MM {
        for &width_sd_mm in &WIDTH_SD_MM {
            let randomisation = Randomisation {
                width_bias_mm,
                width_sd_mm,
                ..options.randomisation
            };
            eprintln!("fit: width error N({width_bias_mm}, {width_sd_mm}) mm ...");
            let objects = per_object(&options.objects, |o| {
                fit_object(o, options, &randomisation, config)
            })?;
            let squared_error = objects.iter().map(|o| o.squared_error).sum();
            if best
                .as_ref()
                .is_none_or(|b| squared_error < b.squared_error)
            {
                best = Some(Fit {
                    randomisation,
                    objects,
                    squared_error,
                });
            }
        }
    }
    best.ok_or_else(|| Error::Missing {
        field: "fit",
        hint: "no candidate perception model".into(),
    })
}

/// `deligrasp bench --fit`: prints the fitted parameters and the error per column.
pub fn run_cli(options: &BenchOptions, config: &Config, json: bool) -> Result<u8, Error> {
    let fit = fit(options, config)?;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&fit).map_err(std::io::Error::other)?
        );
        return Ok(crate::cli::EXIT_OK);
    }
    let r = &fit.randomisation;
    println!(
        "# perception width error N({}, {}) mm; {} trials per candidate, seed {}",
        r.width_bias_mm, r.width_sd_mm, options.trials, options.seed
    );
    println!(
        "id,name,friction_coefficient,damage_force_n,stiffening_mm,{}",
        paper::BASELINES.join(",")
    );
    for f in &fit.objects {
        let cols: Vec<String> = f
            .columns
            .iter()
            .map(|(_, sim, p)| format!("{sim:.0}/{p}"))
            .collect();
        println!(
            "{},{},{},{},{},{}",
            f.id,
            f.name,
            f.friction_coefficient,
            f.damage_force_n,
            f.stiffening_mm,
            cols.join(",")
        );
    }
    for (c, name) in paper::BASELINES.iter().enumerate() {
        let (sim, paper): (f64, f64) = fit
            .objects
            .iter()
            .filter_map(|f| f.columns.get(c))
            .fold((0.0, 0.0), |(s, p), (_, sim, pc)| {
                (s + sim, p + f64::from(*pc))
            });
        let n = (fit.objects.len() * 10).max(1) as f64;
        println!(
            "# {name}: sim {:.1}% vs paper {:.1}% ({:+.1} points)",
            100.0 * sim / n,
            100.0 * paper / n,
            100.0 * (sim - paper) / n
        );
    }
    Ok(crate::cli::EXIT_OK)
}
