//! Calibration of the simulator's per-object parameters against the paper's six baseline
//! columns only (the DeliGrasp columns stay held out).
//!
//! For each object every candidate (true friction, damage threshold, stiffening) on a
//! grid is simulated under the six baselines; the paper's counts, and how its results
//! section says those baselines failed (slip or damage, `data/paper_baseline_failures.csv`),
//! then weigh it by their likelihood, times a prior. What the fit keeps is the posterior, not a best
//! point: the baselines squeeze harder than DeliGrasp does, so they bound some values
//! only from one side, and a benchmark trial should meet every value they allow in
//! proportion (see [`super::calibration`]). One perception model (width error), shared
//! by all objects, and how far the paper's failure-mode prose is to be trusted are chosen
//! together by the baselines' total evidence.

use std::fmt::Write as _;

use deligrasp_core::catalog::CatalogObject;
use deligrasp_core::Outcome;
use serde::Serialize;

use super::calibration::{CalibratedObject, Particle};
use super::paper::FailureMode;
use super::{paper, per_object, run_trial, BenchOptions, Randomisation, Strategy, Trial};
use crate::config::Config;
use crate::Error;

/// Candidate true friction coefficients (uneven: finer where the paper's objects sit; the
/// log-normal prior below carries the weighting, not the spacing).
const FRICTION: [f64; 14] = [
    0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2, 1.5, 2.0,
];
/// Candidate damage thresholds, N, from below what DeliGrasp applies to a raspberry to
/// never (infinity); steps grow with the value (ratios 1.25-1.7), flat prior over them.
const DAMAGE_N: [f64; 17] = [
    0.1,
    0.15,
    0.2,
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
    20.0,
    f64::INFINITY,
];
/// Candidate stiffening lengths, mm (infinite: linear).
const STIFFENING_MM: [f64; 4] = [f64::INFINITY, 20.0, 8.0, 4.0];
/// Candidate perception biases (mean width error), mm: fitted once for all objects.
const WIDTH_BIAS_MM: [f64; 5] = [0.0, -1.0, -2.0, -3.0, -4.0];
/// Candidate perception spreads (width error standard deviation), mm (down to 0.5:
/// a fit on a grid starting at 1 mm chose 1 mm, its edge).
const WIDTH_SD_MM: [f64; 4] = [0.5, 1.0, 2.0, 3.0];
/// The final posterior simulates this many times more trials per candidate than the
/// search for the perception model, so its likelihoods are less noisy.
pub const POSTERIOR_TRIALS_FACTOR: u32 = 4;
/// Particles kept per object: the heaviest, until they hold this much probability...
const KEPT_PROBABILITY: f64 = 0.995;
/// ...or there are this many (a bound on the file, set well above what the posteriors
/// need: 48 left a quarter of the raspberry's posterior out).
const MAX_PARTICLES: usize = 256;
/// Friction prior: log-normal around 0.5 (pads on everyday objects; the paper's own
/// estimates range 0.4-0.8), one standard deviation a factor of 2.
const FRICTION_PRIOR_CENTRE: f64 = 0.5;
const FRICTION_PRIOR_SD: f64 = std::f64::consts::LN_2;
/// Each paper column is 10 trials.
const PAPER_TRIALS: u32 = 10;
/// Candidate reliabilities of the paper's prose about failure modes: the probability that
/// a sentence is right about whether all the failures of a (strategy, object) row it
/// covers were of the named kind (0.5: it tells nothing; 1: it is exact). Chosen with the
/// perception model by the baselines' total evidence; it needs no extra simulation.
const MODE_RELIABILITY: [f64; 6] = [0.5, 0.75, 0.9, 0.95, 0.99, 1.0];

/// One baseline column of one object: (strategy, simulated successes out of 10 expected
/// under the posterior, paper successes out of 10).
pub type Column = (String, f64, u32);

/// A particle of the posterior and what the baselines did with it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FittedParticle {
    /// The parameters and their posterior weight.
    #[serde(flatten)]
    pub particle: Particle,
    /// Simulated successes per baseline (in [`paper::BASELINES`] order), out of the
    /// fit's trials per candidate.
    pub successes: Vec<u32>,
}

/// The fit of one object.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectFit {
    /// Catalog id.
    pub id: u32,
    /// Catalog name.
    pub name: String,
    /// Simulated trials per candidate.
    pub trials: u32,
    /// The posterior, heaviest first (weights sum to 1).
    pub particles: Vec<FittedParticle>,
    /// Per baseline column: posterior-expected simulated successes vs the paper's, of 10.
    pub columns: Vec<Column>,
    /// Log marginal likelihood of the paper's six counts under the prior.
    pub log_evidence: f64,
    /// Candidates on the grid.
    pub candidates: usize,
    /// Posterior probability the kept particles held before they were renormalised.
    pub retained_probability: f64,
}

/// The whole calibration: one perception model for all objects, a posterior per object.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fit {
    /// The fitted trial distributions (perception bias and spread; the rest as given).
    pub randomisation: Randomisation,
    /// The chosen reliability of the paper's failure-mode prose (see [`log_likelihood`]).
    pub mode_reliability: f64,
    /// Per object.
    pub objects: Vec<ObjectFit>,
    /// Sum of the objects' log evidence.
    pub log_evidence: f64,
    /// Trials per candidate in the search for the perception model.
    pub search_trials: u32,
}

/// What one baseline did over a candidate's simulated trials.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Counts {
    /// Held.
    pub held: u32,
    /// Slid out.
    pub slip: u32,
    /// Damaged.
    pub damage: u32,
    /// Of those damaged, how many first after the lift began.
    pub damage_in_hold: u32,
    /// Ended otherwise (a guard stopped it).
    pub other: u32,
}

impl Counts {
    fn total(&self) -> u32 {
        self.held + self.slip + self.damage + self.other
    }
}

/// Log-likelihood of the paper's `paper` successes out of 10 when the simulator did
/// `sim`. Where the paper says how that column failed on the object (`mode`), its sentence
/// is read as a report, right with probability `reliability`, of whether every failed
/// trial of the row was of the named kind: one sentence is one statement about a row, not
/// one label per failed trial, so a row whose failures the simulator gets wrong costs at
/// most about `ln(reliability / (1 - reliability))` beyond its counts, however many
/// failed. Without a mode (or with no failures to describe) only success and failure are
/// told apart. The simulator's outcome probabilities are not taken at their sampled
/// frequencies: the paper's ten trials are scored by their predictive probability under a
/// Dirichlet with a quarter of a trial on each of the four outcomes (held, slip, damage,
/// other) plus the simulated counts. So a candidate simulated a few times is judged with
/// the uncertainty of its few trials, and sampling alone never rules it out. The prior is
/// the same whether or not a mode is stated, so prose trusted at 0.5 changes no ranking.
///
/// ```
/// use deligrasp_runtime::bench::fit::{log_likelihood, Counts};
/// use deligrasp_runtime::bench::paper::FailureMode;
/// let crushed = Counts { damage: 10, ..Counts::default() };
/// let dropped = Counts { slip: 10, ..Counts::default() };
/// // The paper: 0 of 10, and they slipped (a statement we trust at 0.9).
/// let slip = Some(FailureMode::Slip);
/// assert!(log_likelihood(&dropped, 0, slip, 0.9) > log_likelihood(&crushed, 0, slip, 0.9));
/// // Without a stated mode both fit a 0 of 10 equally.
/// assert_eq!(log_likelihood(&dropped, 0, None, 0.9), log_likelihood(&crushed, 0, None, 0.9));
/// ```
pub fn log_likelihood(
    sim: &Counts,
    paper: u32,
    mode: Option<FailureMode>,
    reliability: f64,
) -> f64 {
    debug_assert!(
        (0.0..=1.0).contains(&reliability),
        "reliability {reliability}"
    );
    let n = f64::from(sim.total()) + 1.0;
    let held = paper.min(PAPER_TRIALS);
    let failures = PAPER_TRIALS - held;
    // ln of the predictive probability of one sequence: held trials, then failures.
    let sequence = |a_held: f64, a_failed: f64| {
        rising_ln(a_held, held) + rising_ln(a_failed, failures) - rising_ln(n, PAPER_TRIALS)
    };
    match mode.filter(|_| failures > 0) {
        None => sequence(
            f64::from(sim.held) + 0.25,
            f64::from(sim.total() - sim.held) + 0.75,
        ),
        Some(mode) => {
            let failed = match mode {
                FailureMode::Slip => sim.slip,
                FailureMode::Damage => sim.damage,
                FailureMode::DamageInHold => sim.damage_in_hold,
            };
            let a_held = f64::from(sim.held) + 0.25;
            let a_named = f64::from(failed) + 0.25;
            let a_rest = f64::from(sim.total() - sim.held - failed) + 0.5;
            // ln P(every failure named), and ln P(some not) = ln(P(failed) - P(all named)),
            // written so that it does not cancel when nearly every failure is named.
            let all_named = sequence(a_held, a_named);
            let any = sequence(a_held, a_named + a_rest);
            let some_not = any + (-(all_named - any).exp_m1()).ln();
            log_sum_exp(
                [
                    reliability.ln() + all_named,
                    (1.0 - reliability).ln() + some_not,
                ]
                .into_iter(),
            )
        }
    }
}

/// `ln(a (a + 1) ... (a + m - 1))`: the log of a rising factorial, for the Dirichlet
/// predictive probabilities of [`log_likelihood`].
fn rising_ln(a: f64, m: u32) -> f64 {
    (0..m).map(|i| (a + f64::from(i)).ln()).sum()
}

/// Log prior of a friction coefficient (unnormalised).
fn log_prior(mu: f64) -> f64 {
    -0.5 * ((mu / FRICTION_PRIOR_CENTRE).ln() / FRICTION_PRIOR_SD).powi(2)
}

/// `ln(sum(exp(x)))`, stably.
fn log_sum_exp(xs: impl Iterator<Item = f64> + Clone) -> f64 {
    let max = xs.clone().fold(f64::NEG_INFINITY, f64::max);
    if !max.is_finite() {
        return max;
    }
    max + xs.map(|x| (x - max).exp()).sum::<f64>().ln()
}

/// What the six baselines did on `object` over `trials` trials.
fn baseline_counts(
    object: &CatalogObject,
    trials: u32,
    seed: u64,
    randomisation: &Randomisation,
    config: &Config,
) -> Result<Vec<Counts>, Error> {
    let limits = (
        config.gripper.min_aperture_mm,
        config.gripper.max_aperture_mm,
    );
    let drawn: Vec<Trial> = (0..trials)
        .map(|t| Trial::draw(seed, object, t, randomisation, limits))
        .collect();
    Strategy::baselines()
        .map(|s| {
            let mut counts = Counts::default();
            for t in &drawn {
                let trial = run_trial(s, object, t, config)?;
                match trial.outcome {
                    Outcome::Held | Outcome::Checked => counts.held += 1,
                    Outcome::Slipped => counts.slip += 1,
                    Outcome::Damaged => {
                        counts.damage += 1;
                        counts.damage_in_hold += u32::from(trial.damaged_in_hold);
                    }
                    Outcome::Infeasible { .. } | Outcome::Aborted { .. } => counts.other += 1,
                }
            }
            Ok(counts)
        })
        .collect()
}

/// The paper's six baseline counts for an object.
fn paper_counts(id: u32) -> Result<Vec<u32>, Error> {
    let table = paper::table2()?;
    paper::BASELINES
        .iter()
        .map(|s| {
            table
                .get(*s)
                .and_then(|c| c.get(&id))
                .copied()
                .ok_or_else(|| Error::Missing {
                    field: "paper Table 2",
                    hint: format!("no {s} count for object {id}"),
                })
        })
        .collect()
}

/// One point of an object's parameter grid and what the six baselines did with it.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// The parameters (weight unused).
    pub particle: Particle,
    /// Per baseline, in [`paper::BASELINES`] order.
    pub counts: Vec<Counts>,
}

/// Runs the six baselines on every candidate of `object`'s grid, `trials` simulated
/// trials each, under one perception model.
pub fn simulate_candidates(
    object: &CatalogObject,
    trials: u32,
    seed: u64,
    randomisation: &Randomisation,
    config: &Config,
) -> Result<Vec<Candidate>, Error> {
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
    let mut candidates = Vec::new();
    for &mu in &FRICTION {
        for &damage in damages {
            for &stiffening in &STIFFENING_MM {
                let particle = Particle {
                    weight: 0.0,
                    friction_coefficient: mu,
                    damage_force_n: damage,
                    stiffening_mm: stiffening,
                };
                let counts =
                    baseline_counts(&particle.apply(object), trials, seed, randomisation, config)?;
                candidates.push(Candidate { particle, counts });
            }
        }
    }
    Ok(candidates)
}

/// The posterior of one object from its simulated candidates, trusting the paper's
/// failure-mode prose at `reliability`.
pub fn score_object(
    object: &CatalogObject,
    simulated: &[Candidate],
    trials: u32,
    reliability: f64,
) -> Result<ObjectFit, Error> {
    let paper = paper_counts(object.id)?;
    let named = paper::failure_modes()?;
    let modes: Vec<Option<FailureMode>> = paper::BASELINES
        .iter()
        .map(|s| named.get(&(s.to_string(), object.id)).copied())
        .collect();
    // (particle with unnormalised log posterior as weight, successes, log prior)
    let mut scored: Vec<(Particle, Vec<u32>, f64)> = simulated
        .iter()
        .map(|c| {
            let prior = log_prior(c.particle.friction_coefficient);
            let likelihood: f64 = c
                .counts
                .iter()
                .zip(paper.iter().zip(&modes))
                .map(|(c, (p, m))| log_likelihood(c, *p, *m, reliability))
                .sum();
            let particle = Particle {
                weight: prior + likelihood,
                ..c.particle
            };
            (particle, c.counts.iter().map(|c| c.held).collect(), prior)
        })
        .collect();
    let candidates = scored.len();
    let log_joint = log_sum_exp(scored.iter().map(|c| c.0.weight));
    let log_prior_total = log_sum_exp(scored.iter().map(|c| c.2));
    for c in &mut scored {
        c.0.weight = (c.0.weight - log_joint).exp();
    }
    scored.sort_by(|a, b| b.0.weight.total_cmp(&a.0.weight));
    let mut kept = Vec::new();
    let mut held = 0.0;
    for (particle, successes, _) in scored {
        if held >= KEPT_PROBABILITY || kept.len() >= MAX_PARTICLES {
            break;
        }
        held += particle.weight;
        kept.push(FittedParticle {
            particle,
            successes,
        });
    }
    for k in &mut kept {
        k.particle.weight /= held.max(f64::MIN_POSITIVE);
    }
    let scale = f64::from(PAPER_TRIALS) / f64::from(trials.max(1));
    let columns = paper::BASELINES
        .iter()
        .enumerate()
        .map(|(c, name)| {
            let expected: f64 = kept
                .iter()
                .map(|k| k.particle.weight * f64::from(k.successes[c]) * scale)
                .sum();
            (name.to_string(), expected, paper[c])
        })
        .collect();
    Ok(ObjectFit {
        id: object.id,
        name: object.name.clone(),
        trials,
        particles: kept,
        columns,
        log_evidence: log_joint - log_prior_total,
        candidates,
        retained_probability: held,
    })
}

/// The posterior of one object under one perception model, `trials` simulated trials
/// per candidate, trusting the failure-mode prose at `reliability`.
pub fn fit_object(
    object: &CatalogObject,
    trials: u32,
    seed: u64,
    randomisation: &Randomisation,
    reliability: f64,
    config: &Config,
) -> Result<ObjectFit, Error> {
    let simulated = simulate_candidates(object, trials, seed, randomisation, config)?;
    score_object(object, &simulated, trials, reliability)
}

/// The seed of the fit's simulated trials for `--seed seed`: a stream apart from the
/// benchmark's own trials at that seed, so the baseline error `deligrasp bench` reports
/// is measured on trials the fit did not see.
pub fn fit_seed(seed: u64) -> u64 {
    super::trial::mix(seed, 0, u32::MAX)
}

/// What [`fit`] reports as it goes: it runs for about 25 minutes at the default trials.
#[derive(Debug, Clone, PartialEq)]
pub enum FitProgress {
    /// Perception model `index` (from 1) of `of` was scored.
    Model {
        /// Which model, from 1.
        index: usize,
        /// How many the search scores.
        of: usize,
        /// Its mean width error, mm.
        width_bias_mm: f64,
        /// Its width error's spread, mm.
        width_sd_mm: f64,
        /// `(failure-mode reliability, log evidence)` at each reliability tried.
        evidence: Vec<(f64, f64)>,
    },
    /// The search is over: each object's posterior is computed under the chosen model.
    Posterior {
        /// The chosen model's mean width error, mm.
        width_bias_mm: f64,
        /// The chosen model's spread, mm.
        width_sd_mm: f64,
        /// The chosen failure-mode reliability.
        mode_reliability: f64,
        /// Simulated trials per candidate.
        trials: u32,
    },
}

impl std::fmt::Display for FitProgress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Model {
                index,
                of,
                width_bias_mm,
                width_sd_mm,
                evidence,
            } => {
                write!(
                    f,
                    "fit: perception model {index}/{of}: width error N({width_bias_mm}, \
                     {width_sd_mm}) mm, log evidence by failure-mode reliability"
                )?;
                evidence
                    .iter()
                    .try_for_each(|(r, e)| write!(f, " {r}: {e:.1}"))
            }
            Self::Posterior {
                width_bias_mm,
                width_sd_mm,
                mode_reliability,
                trials,
            } => write!(
                f,
                "fit: posterior under N({width_bias_mm}, {width_sd_mm}) mm, failure-mode \
                 reliability {mode_reliability}, at {trials} trials per candidate ..."
            ),
        }
    }
}

/// Fits the perception model (bias and spread of the width error, shared by all objects)
/// by the baselines' total evidence at `options.trials` per candidate, then each
/// object's posterior under it at [`POSTERIOR_TRIALS_FACTOR`] times as many, telling
/// `progress` after each perception model and before the posterior.
pub fn fit(
    options: &BenchOptions,
    config: &Config,
    progress: &mut dyn FnMut(&FitProgress),
) -> Result<Fit, Error> {
    let objects: Vec<&'static CatalogObject> = options
        .objects
        .iter()
        .map(|c: &&'static CalibratedObject| &c.object)
        .collect();
    let trials = options.trials.max(1);
    let seed = fit_seed(options.seed);
    // (log evidence, perception model, failure-mode reliability)
    let mut best: Option<(f64, Randomisation, f64)> = None;
    let models = WIDTH_BIAS_MM.len() * WIDTH_SD_MM.len();
    for (i, (&width_bias_mm, &width_sd_mm)) in WIDTH_BIAS_MM
        .iter()
        .flat_map(|b| WIDTH_SD_MM.iter().map(move |s| (b, s)))
        .enumerate()
    {
        let randomisation = Randomisation {
            width_bias_mm,
            width_sd_mm,
            ..options.randomisation
        };
        let simulated = per_object(&objects, |o| {
            simulate_candidates(o, trials, seed, &randomisation, config)
        })?;
        let mut scores = Vec::with_capacity(MODE_RELIABILITY.len());
        for reliability in MODE_RELIABILITY {
            let mut evidence = 0.0;
            for (o, candidates) in objects.iter().zip(&simulated) {
                evidence += score_object(o, candidates, trials, reliability)?.log_evidence;
            }
            scores.push((reliability, evidence));
            if best.is_none_or(|(e, _, _)| evidence > e) {
                best = Some((evidence, randomisation, reliability));
            }
        }
        progress(&FitProgress::Model {
            index: i + 1,
            of: models,
            width_bias_mm,
            width_sd_mm,
            evidence: scores,
        });
    }
    let Some((_, randomisation, reliability)) = best else {
        return Err(Error::Invalid {
            field: "fit",
            hint: "no candidate perception model".into(),
        });
    };
    let posterior_trials = trials.saturating_mul(POSTERIOR_TRIALS_FACTOR);
    progress(&FitProgress::Posterior {
        width_bias_mm: randomisation.width_bias_mm,
        width_sd_mm: randomisation.width_sd_mm,
        mode_reliability: reliability,
        trials: posterior_trials,
    });
    let fits = per_object(&objects, |o| {
        fit_object(
            o,
            posterior_trials,
            seed,
            &randomisation,
            reliability,
            config,
        )
    })?;
    Ok(Fit {
        randomisation,
        mode_reliability: reliability,
        log_evidence: fits.iter().map(|f| f.log_evidence).sum(),
        objects: fits,
        search_trials: trials,
    })
}

/// Expected simulated and paper success rates of baseline column `c` over all objects.
fn column_rates(fit: &Fit, c: usize) -> (f64, f64) {
    let (sim, paper) = fit
        .objects
        .iter()
        .filter_map(|f| f.columns.get(c))
        .fold((0.0, 0.0), |(s, p), (_, sim, pc)| {
            (s + sim, p + f64::from(*pc))
        });
    let n = (fit.objects.len() as f64 * f64::from(PAPER_TRIALS)).max(1.0);
    (sim / n, paper / n)
}

/// The calibration file `data/bench_calibration.csv`: comment lines with how it was
/// written (`written_by`, the command that refits it) and the perception model and the
/// fit's error per column, then one row per particle.
pub fn to_csv(fit: &Fit, written_by: &str) -> String {
    let r = &fit.randomisation;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# Written by `{written_by}`: the posterior over each \
         object's simulator parameters given the paper's six baseline columns (DG and DG-D held out), \
         on simulated trials apart from the benchmark's."
    );
    let _ = writeln!(
        out,
        "# perception: width error N({}, {}) mm",
        r.width_bias_mm, r.width_sd_mm
    );
    let _ = writeln!(
        out,
        "# failure modes: each of the paper's sentences right about a row it covers with probability {}",
        fit.mode_reliability
    );
    let trials = fit.objects.first().map_or(0, |o| o.trials);
    let _ = writeln!(
        out,
        "# successes columns: simulated, out of {trials} trials per particle, in the order {}",
        paper::BASELINES.join(", ")
    );
    for (c, name) in paper::BASELINES.iter().enumerate() {
        let (sim, paper) = column_rates(fit, c);
        let _ = writeln!(
            out,
            "# {name}: posterior {:.1}% vs paper {:.1}% ({:+.1} points)",
            100.0 * sim,
            100.0 * paper,
            100.0 * (sim - paper)
        );
    }
    for o in &fit.objects {
        let cols: Vec<String> = o
            .columns
            .iter()
            .map(|(_, sim, p)| format!("{sim:.1}/{p}"))
            .collect();
        let _ = writeln!(
            out,
            "# {} {}: expected/paper {}; {} particles of {} candidates, holding {:.1}% of the posterior",
            o.id,
            o.name,
            cols.join(" "),
            o.particles.len(),
            o.candidates,
            100.0 * o.retained_probability
        );
    }
    let _ = writeln!(
        out,
        "id,name,weight,friction_coefficient,damage_force_n,stiffening_mm,{}",
        paper::BASELINES.join(",")
    );
    for o in &fit.objects {
        for k in &o.particles {
            let p = &k.particle;
            let s: Vec<String> = k.successes.iter().map(u32::to_string).collect();
            let _ = writeln!(
                out,
                "{},{},{:.6},{},{},{},{}",
                o.id,
                o.name,
                p.weight,
                p.friction_coefficient,
                p.damage_force_n,
                p.stiffening_mm,
                s.join(",")
            );
        }
    }
    out
}

/// How many steps [`fit`] takes: one per perception model searched, then the posterior
/// (announced by [`FitProgress::Posterior`], done when `fit` returns).
pub fn progress_steps() -> u64 {
    (WIDTH_BIAS_MM.len() * WIDTH_SD_MM.len() + 1) as u64
}

#[cfg(test)]
mod tests {
    use super::*;
    use deligrasp_core::catalog;

    #[test]
    fn likelihood_prefers_the_matching_rate_and_never_rules_out() {
        let held = |held, slip| Counts {
            held,
            slip,
            ..Counts::default()
        };
        let ll = |c: &Counts, paper, mode| log_likelihood(c, paper, mode, 0.8);
        assert!(ll(&held(7, 3), 7, None) > ll(&held(4, 6), 7, None));
        assert!(ll(&held(7, 3), 7, None) > ll(&held(10, 0), 7, None));
        assert!(ll(&held(0, 40), 10, None).is_finite());
        assert!(ll(&held(40, 0), 0, Some(FailureMode::Damage)).is_finite());
        // The stated failure mode counts: damage where the paper saw slips costs.
        let crushed = Counts {
            held: 7,
            damage: 3,
            ..Counts::default()
        };
        let slip = Some(FailureMode::Slip);
        assert!(ll(&held(7, 3), 7, slip) > ll(&crushed, 7, slip));
        // ... but prose weighs, it does not rule out: with the counts matched, the wrong
        // kind costs at most ln(0.8 / 0.2), once for the row however many trials failed.
        let penalty = ll(&held(7, 3), 7, slip) - ll(&crushed, 7, slip);
        let bound = (0.8_f64 / 0.2).ln();
        assert!(
            penalty > 0.5 * bound && penalty <= bound + 1e-9,
            "{penalty} vs {bound}"
        );
        let wrong_many = Counts {
            damage: 10,
            ..Counts::default()
        };
        let many = ll(&held(0, 10), 0, slip) - ll(&wrong_many, 0, slip);
        assert!(many > 0.5 * bound && many <= bound + 1e-9, "{many}");
        // Exact prose (1.0) stays finite; prose right half the time tells the kinds apart
        // no more than the counts do.
        assert!(log_likelihood(&crushed, 7, slip, 1.0).is_finite());
        let half = |c: &Counts| log_likelihood(c, 7, slip, 0.5);
        assert!((half(&held(7, 3)) - half(&crushed)).abs() < 1e-12);
        // Prose trusted at 0.5 is a constant factor: it reorders nothing.
        for c in [held(7, 3), crushed, held(2, 8), held(0, 10)] {
            let gap = log_likelihood(&c, 7, slip, 0.5) - log_likelihood(&c, 7, None, 0.5);
            assert!((gap - 0.5_f64.ln()).abs() < 1e-9, "{c:?}: {gap}");
        }
        // A row that never failed has nothing for the prose to describe.
        assert_eq!(ll(&held(10, 0), 10, slip), ll(&held(10, 0), 10, None));
    }

    #[test]
    fn damage_in_hold_tells_a_crush_while_closing_from_one_in_the_loop() {
        // Ten crushed each: one while closing, one after the lift began.
        let closing = Counts {
            damage: 10,
            ..Counts::default()
        };
        let in_hold = Counts {
            damage: 10,
            damage_in_hold: 10,
            ..Counts::default()
        };
        let mode = Some(FailureMode::DamageInHold);
        assert!(log_likelihood(&in_hold, 0, mode, 0.95) > log_likelihood(&closing, 0, mode, 0.95));
        // Read only as damage, the two are the same.
        let damage = Some(FailureMode::Damage);
        assert_eq!(
            log_likelihood(&in_hold, 0, damage, 0.95),
            log_likelihood(&closing, 0, damage, 0.95)
        );
    }

    #[test]
    fn the_prior_peaks_at_ordinary_friction() {
        assert!(log_prior(0.5) > log_prior(0.25));
        assert!((log_prior(0.25) - log_prior(1.0)).abs() < 1e-12);
    }

    #[test]
    fn a_posterior_is_normalised_and_weighs_the_baselines() {
        let o = catalog::find("mandarin").unwrap();
        let config = Config::default();
        let f = fit_object(o, 2, 0, &Randomisation::default(), 0.9, &config).unwrap();
        let total: f64 = f.particles.iter().map(|p| p.particle.weight).sum();
        assert!((total - 1.0).abs() < 1e-9);
        assert!(f.particles.len() <= MAX_PARTICLES);
        assert!(f.log_evidence.is_finite() && f.log_evidence < 0.0);
        // Every baseline held the mandarin 10/10 in the paper: the posterior expects
        // mostly successes where the simulator can deliver them (visual does not: a
        // perceived width too wide leaves the fingers short of it), and it is heavier on
        // parameters that held more often.
        let expected = |name: &str| f.columns.iter().find(|c| c.0 == name).unwrap().1;
        for name in [
            "in_place_10n",
            "in_place_2n",
            "in_motion_1_5n",
            "force_limited",
        ] {
            assert!(expected(name) > 9.0, "{name}: {:?}", f.columns);
        }
        let held = |p: &FittedParticle| p.successes.iter().sum::<u32>();
        let (first, last) = (&f.particles[0], &f.particles[f.particles.len() - 1]);
        assert!(held(first) >= held(last), "{first:?} vs {last:?}");
    }

    #[test]
    fn the_file_round_trips_through_the_parser() {
        let o = catalog::find("raspberry").unwrap();
        let config = Config::default();
        let r = Randomisation::default();
        let object = fit_object(o, 1, 0, &r, 0.9, &config).unwrap();
        let fit = Fit {
            randomisation: r,
            mode_reliability: 0.9,
            log_evidence: object.log_evidence,
            objects: vec![object.clone()],
            search_trials: 1,
        };
        let parsed = super::super::calibration::parse(&to_csv(&fit, "a test")).unwrap();
        assert_eq!(parsed.len(), object.particles.len());
        for ((id, p), k) in parsed.iter().zip(&object.particles) {
            assert_eq!(*id, 4);
            assert!((p.weight - k.particle.weight).abs() < 1e-6);
            assert_eq!(p.friction_coefficient, k.particle.friction_coefficient);
            assert_eq!(p.damage_force_n, k.particle.damage_force_n);
        }
    }
}
