//! The simulator's calibration: for every catalog object, a weighted set of parameter
//! values (particles) that the paper's six baseline columns allow, read from
//! `data/bench_calibration.csv` (written by `deligrasp bench --fit`).
//!
//! The baselines squeeze harder than DeliGrasp, so they leave some parameters loosely
//! bound (a raspberry that is crushed by every baseline may be slippery or not). Rather
//! than pick one value by a rule, each trial of the benchmark draws its object from the
//! whole posterior, so a prediction carries the uncertainty the baselines leave.

use deligrasp_core::catalog::{self, CatalogObject};
use serde::Serialize;

use super::trial::mix;

const CALIBRATION_CSV: &str = include_str!("../../../../data/bench_calibration.csv");

/// One set of the fitted parameters and its posterior weight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Particle {
    /// Posterior probability (the weights of one object sum to 1).
    pub weight: f64,
    /// True friction coefficient.
    pub friction_coefficient: f64,
    /// Contact force that damages the object, N (infinite: never).
    pub damage_force_n: f64,
    /// Compression over which the object doubles its stiffness, mm (infinite: linear).
    pub stiffening_mm: f64,
}

impl Particle {
    /// A certain (weight 1) particle with `object`'s own values.
    pub fn of(object: &CatalogObject) -> Self {
        Self {
            weight: 1.0,
            friction_coefficient: object.friction_coefficient,
            damage_force_n: object.damage_force_n,
            stiffening_mm: object.stiffening_mm,
        }
    }

    /// `object` with this particle's values.
    pub fn apply(&self, object: &CatalogObject) -> CatalogObject {
        CatalogObject {
            friction_coefficient: self.friction_coefficient,
            damage_force_n: self.damage_force_n,
            stiffening_mm: self.stiffening_mm,
            ..object.clone()
        }
    }
}

/// A catalog object with the posterior over its simulator parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibratedObject {
    /// The catalog object (geometry, mass, stiffness; its own friction and damage values
    /// are the hand-set ones that `deligrasp grasp` uses).
    pub object: CatalogObject,
    /// The posterior, heaviest first; never empty.
    pub particles: Vec<Particle>,
}

impl CalibratedObject {
    /// An object whose parameters are certain: its own catalog values.
    pub fn certain(object: &CatalogObject) -> Self {
        Self {
            object: object.clone(),
            particles: vec![Particle::of(object)],
        }
    }

    /// Catalog id.
    pub fn id(&self) -> u32 {
        self.object.id
    }

    /// The object for trial `index` of `trials`: the particles are drawn by systematic
    /// sampling (one uniform offset per seed and object, then evenly spaced), so ten
    /// trials meet the posterior in proportion rather than by luck.
    ///
    /// ```
    /// use deligrasp_runtime::bench::calibration::{CalibratedObject, Particle};
    /// use deligrasp_core::catalog;
    /// let raspberry = catalog::find("raspberry").unwrap();
    /// let half = |mu| Particle { weight: 0.5, friction_coefficient: mu, ..Particle::of(raspberry) };
    /// let c = CalibratedObject { object: raspberry.clone(), particles: vec![half(0.3), half(0.9)] };
    /// let slippery = (0..10).filter(|t| c.for_trial(0, *t, 10).friction_coefficient == 0.3);
    /// assert_eq!(slippery.count(), 5);
    /// ```
    pub fn for_trial(&self, seed: u64, index: u32, trials: u32) -> CatalogObject {
        let offset = (mix(seed, self.object.id, u32::MAX) >> 11) as f64 / (1u64 << 53) as f64;
        let u = (f64::from(index) + offset) / f64::from(trials.max(1));
        let total: f64 = self.particles.iter().map(|p| p.weight).sum();
        let mut cumulative = 0.0;
        for p in &self.particles {
            cumulative += p.weight / total;
            if u < cumulative {
                return p.apply(&self.object);
            }
        }
        self.particles
            .last()
            .map_or_else(|| self.object.clone(), |p| p.apply(&self.object))
    }
}

/// A data file built into the benchmark could not be read: a bug in the build, so
/// reported (naming the file, line and field), not panicked on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file} line {line}: {reason}")]
pub struct DataError {
    /// The file, relative to the repository.
    pub file: &'static str,
    /// 1-based line in the file.
    pub line: usize,
    /// What is wrong.
    pub reason: String,
}

impl DataError {
    /// What is wrong at `line` of `file`.
    pub(crate) fn new(file: &'static str, line: usize, reason: impl Into<String>) -> Self {
        Self {
            file,
            line,
            reason: reason.into(),
        }
    }
}

/// The rows of a built-in CSV file with their 1-based line numbers, blank lines and `#`
/// comments left out; the first is the header.
pub(crate) fn numbered_rows(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l))
        .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'))
}

/// Row `line` of `file` split at its commas and trimmed: an error unless it has the
/// header's `fields` fields.
pub(crate) fn cells<'a>(
    file: &'static str,
    line: usize,
    row: &'a str,
    fields: usize,
) -> Result<Vec<&'a str>, DataError> {
    let cells: Vec<&str> = row.split(',').map(str::trim).collect();
    if cells.len() == fields {
        Ok(cells)
    } else {
        Err(DataError::new(
            file,
            line,
            format!("{} fields, the header has {fields}", cells.len()),
        ))
    }
}

const CALIBRATION_FILE: &str = "data/bench_calibration.csv";

fn calibration_error(line: usize, reason: impl Into<String>) -> DataError {
    DataError::new(CALIBRATION_FILE, line, reason)
}

/// Parses the calibration CSV: `#` lines are comments; one row per particle. Every
/// value is range-checked and every id must be a catalog object's.
pub fn parse(text: &str) -> Result<Vec<(u32, Particle)>, DataError> {
    let mut rows = numbered_rows(text);
    let Some((header_line, header)) = rows.next() else {
        return Err(calibration_error(1, "no header"));
    };
    let header: Vec<&str> = header.split(',').map(str::trim).collect();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| calibration_error(header_line, format!("no column {name}")))
    };
    let columns = [
        column("id")?,
        column("weight")?,
        column("friction_coefficient")?,
        column("damage_force_n")?,
        column("stiffening_mm")?,
    ];
    let mut particles = Vec::new();
    for (line, row) in rows {
        let cells = cells(CALIBRATION_FILE, line, row, header.len())?;
        // (column, the value's range in words, whether it holds)
        let number = |c: usize, range: &str, ok: fn(f64) -> bool| -> Result<f64, DataError> {
            let name = header[columns[c]];
            let value = cells[columns[c]].parse::<f64>().map_err(|_| {
                calibration_error(
                    line,
                    format!("{name} is {:?}, not a number", cells[columns[c]]),
                )
            })?;
            if ok(value) {
                Ok(value)
            } else {
                Err(calibration_error(
                    line,
                    format!("{name} = {value} is out of range ({range})"),
                ))
            }
        };
        let id = catalog_id(cells[columns[0]])
            .ok_or_else(|| calibration_error(line, "id is not a catalog object's id"))?;
        particles.push((
            id,
            Particle {
                weight: number(1, "0 to 1", |w| (0.0..=1.0).contains(&w))?,
                friction_coefficient: number(2, "above 0, finite", |m| m > 0.0 && m.is_finite())?,
                damage_force_n: number(3, "above 0; inf: never", |d| d > 0.0)?,
                stiffening_mm: number(4, "above 0; inf: linear", |s| s > 0.0)?,
            },
        ));
    }
    Ok(particles)
}

/// The catalog's objects with their fitted posteriors: the objects the benchmark grasps.
/// An object the file does not cover keeps its catalog values, with certainty.
pub fn calibrated_objects() -> &'static [CalibratedObject] {
    &loaded().0
}

/// Whether the built-in calibration file parsed and covers every catalog object:
/// `deligrasp bench` refuses to run uncalibrated rather than quietly grasp with the
/// catalog's hand-set values.
pub fn check() -> Result<(), DataError> {
    loaded().1.clone().map_or(Ok(()), Err)
}

/// The calibrated objects, and the error that left them uncalibrated if any.
fn loaded() -> &'static (Vec<CalibratedObject>, Option<DataError>) {
    static LOADED: std::sync::OnceLock<(Vec<CalibratedObject>, Option<DataError>)> =
        std::sync::OnceLock::new();
    LOADED.get_or_init(|| {
        let (particles, mut error) = match parse(CALIBRATION_CSV) {
            Ok(p) => (p, None),
            Err(e) => (Vec::new(), Some(e)),
        };
        // Every object needs a posterior: one left out would be grasped with its
        // hand-set values, unannounced.
        if error.is_none() {
            let lines = CALIBRATION_CSV.lines().count();
            error = uncovered(&particles).map(|o| {
                calibration_error(
                    lines,
                    format!("no particle with weight for object {} ({})", o.id, o.name),
                )
            });
        }
        let objects = catalog::all()
            .iter()
            .map(|o| {
                let own: Vec<Particle> = particles
                    .iter()
                    .filter(|(id, p)| *id == o.id && p.weight > 0.0)
                    .map(|(_, p)| *p)
                    .collect();
                if own.is_empty() {
                    CalibratedObject::certain(o)
                } else {
                    CalibratedObject {
                        object: o.clone(),
                        particles: own,
                    }
                }
            })
            .collect();
        (objects, error)
    })
}

/// `text` read as the id of a catalog object, as the benchmark's data files write it.
pub(crate) fn catalog_id(text: &str) -> Option<u32> {
    text.trim()
        .parse::<u32>()
        .ok()
        .filter(|id| catalog::all().iter().any(|o| o.id == *id))
}

/// The first catalog object without a particle of positive weight in `particles`.
fn uncovered(particles: &[(u32, Particle)]) -> Option<&'static CatalogObject> {
    catalog::all().iter().find(|o| {
        !particles
            .iter()
            .any(|(id, p)| *id == o.id && p.weight > 0.0)
    })
}

/// The calibrated object for a catalog object.
pub fn calibrated(object: &CatalogObject) -> Option<&'static CalibratedObject> {
    calibrated_objects().iter().find(|c| c.id() == object.id)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_file_covers_every_object_with_normalised_weights() {
        let parsed = parse(CALIBRATION_CSV).unwrap();
        for o in catalog::all() {
            let total: f64 = parsed
                .iter()
                .filter(|(id, _)| *id == o.id)
                .map(|(_, p)| p.weight)
                .sum();
            assert!(
                (total - 1.0).abs() < 1e-3,
                "{}: weights sum to {total}",
                o.name
            );
        }
    }

    #[test]
    fn the_default_perception_model_is_the_fitted_one() {
        let line = CALIBRATION_CSV
            .lines()
            .find(|l| l.starts_with("# perception: width error N("))
            .unwrap();
        let r = super::super::Randomisation::default();
        let expected = format!(
            "# perception: width error N({}, {}) mm",
            r.width_bias_mm, r.width_sd_mm
        );
        assert_eq!(line, expected, "refit? update Randomisation::default()");
    }

    #[test]
    fn bad_rows_name_their_line_and_field() {
        let text = "# comment\nid,weight,friction_coefficient,damage_force_n,stiffening_mm\n\
                    4,0.5,0.3,inf,8\n4,half,0.3,inf,8\n";
        let e = parse(text).unwrap_err();
        assert_eq!(e.line, 4);
        assert!(e.reason.contains("weight"), "{e}");
        assert!(
            e.to_string()
                .starts_with("data/bench_calibration.csv line 4"),
            "{e}"
        );
        // The header's own line, past the comments.
        let e = parse("# one\n# two\nid,weight\n").unwrap_err();
        assert_eq!(e.line, 3);
        assert!(e.reason.contains("friction_coefficient"), "{e}");
        let header = "id,weight,friction_coefficient,damage_force_n,stiffening_mm\n";
        for (row, field) in [
            ("4,0.5,-0.3,inf,8", "friction_coefficient"),
            ("4,0.5,NaN,inf,8", "friction_coefficient"),
            ("4,1.5,0.3,inf,8", "weight"),
            ("4,0.5,0.3,0,8", "damage_force_n"),
            ("99,0.5,0.3,inf,8", "id"),
            ("4,0.5,0.3,inf", "fields"),
        ] {
            let e = parse(&format!("{header}{row}\n")).unwrap_err();
            assert_eq!(e.line, 2, "{row}");
            assert!(e.reason.contains(field), "{row}: {e}");
        }
        assert!(
            check().is_ok(),
            "the shipped file parses and covers every object"
        );
        let mut all = parse(CALIBRATION_CSV).unwrap();
        assert!(uncovered(&all).is_none());
        all.retain(|(id, _)| *id != 7);
        assert_eq!(uncovered(&all).map(|o| o.id), Some(7));
    }

    #[test]
    fn systematic_sampling_follows_the_weights() {
        let o = catalog::find("avocado").unwrap();
        let p = |weight, mu| Particle {
            weight,
            friction_coefficient: mu,
            ..Particle::of(o)
        };
        let c = CalibratedObject {
            object: o.clone(),
            particles: vec![p(0.7, 0.5), p(0.2, 0.8), p(0.1, 1.0)],
        };
        for seed in 0..20 {
            let drawn: Vec<f64> = (0..10)
                .map(|t| c.for_trial(seed, t, 10).friction_coefficient)
                .collect();
            let count = |mu: f64| drawn.iter().filter(|d| **d == mu).count();
            assert_eq!(
                (count(0.5), count(0.8), count(1.0)),
                (7, 2, 1),
                "seed {seed}"
            );
        }
        assert_eq!(
            CalibratedObject::certain(o)
                .for_trial(3, 1, 2)
                .friction_coefficient,
            o.friction_coefficient
        );
    }
}
