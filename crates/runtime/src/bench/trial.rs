//! One randomised trial: where the object sits, what perception makes of its width, and
//! how its true friction and mass vary from the catalog's.

use deligrasp_core::catalog::CatalogObject;
use deligrasp_core::sim::SimObject;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// The distributions every trial is drawn from (documented in the README's benchmark
/// section). All normal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Randomisation {
    /// Mean error of the perceived width, mm (negative: perception sees the object
    /// narrower than it is, as a segmentation mask eroded at its edges does).
    pub width_bias_mm: f64,
    /// Standard deviation of the perceived width's error, mm.
    pub width_sd_mm: f64,
    /// Standard deviation of the object's offset from the grasp axis, mm; an off-centre
    /// grasp of a round object meets a narrower chord.
    pub placement_sd_mm: f64,
    /// Relative standard deviation of the true friction coefficient.
    pub friction_rel_sd: f64,
    /// Relative standard deviation of the true mass.
    pub mass_rel_sd: f64,
    /// Relative standard deviation of the damage threshold: no two raspberries are
    /// equally ripe.
    pub damage_rel_sd: f64,
}

impl Default for Randomisation {
    fn default() -> Self {
        Self {
            // Fitted to the baseline columns (`deligrasp bench --fit`).
            width_bias_mm: -1.0,
            width_sd_mm: 1.0,
            placement_sd_mm: 3.0,
            friction_rel_sd: 0.1,
            mass_rel_sd: 0.05,
            damage_rel_sd: 0.15,
        }
    }
}

/// One drawn trial.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// The object as it sits this time.
    pub object: SimObject,
    /// The width perception reports, mm.
    pub perceived_width_mm: f64,
    /// Seed of the simulator's sensor noise.
    pub sim_seed: u64,
}

/// Mixes the run's seed with the object and trial numbers (splitmix64), so every trial
/// has its own stream and every strategy meets the same trials.
pub(crate) fn mix(seed: u64, id: u32, trial: u32) -> u64 {
    let mut z = seed ^ (u64::from(id) << 32) ^ u64::from(trial);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn normal(rng: &mut ChaCha8Rng, mean: f64, sd: f64) -> f64 {
    match Normal::new(mean, sd.max(0.0)) {
        Ok(n) if sd > 0.0 => n.sample(rng),
        _ => mean,
    }
}

impl Trial {
    /// Draws trial `index` of `object` for the run seeded `seed`; perceived widths are
    /// clamped to `min_mm..=max_mm`, the gripper's aperture.
    pub fn draw(
        seed: u64,
        object: &CatalogObject,
        index: u32,
        r: &Randomisation,
        (min_mm, max_mm): (f64, f64),
    ) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(mix(seed, object.id, index));
        let mut sim = object.sim_object();
        let offset_mm = normal(&mut rng, 0.0, r.placement_sd_mm);
        let half = sim.width_mm / 2.0;
        let chord = 2.0 * (half * half - offset_mm.min(half).powi(2)).max(0.0).sqrt();
        sim.width_mm = sim.width_mm * (1.0 - object.roundness) + chord * object.roundness;
        sim.friction_coefficient = (object.friction_coefficient
            * (1.0 + normal(&mut rng, 0.0, r.friction_rel_sd)))
        .max(0.05);
        sim.mass_g = (object.mass_g * (1.0 + normal(&mut rng, 0.0, r.mass_rel_sd))).max(0.01);
        let damage_factor = (1.0 + normal(&mut rng, 0.0, r.damage_rel_sd)).max(0.2);
        sim.damage_force_n = object.damage_force_n * damage_factor;
        let perceived = object.width_mm + normal(&mut rng, r.width_bias_mm, r.width_sd_mm);
        Self {
            object: sim,
            perceived_width_mm: perceived.clamp(min_mm, max_mm),
            sim_seed: rng.gen(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use deligrasp_core::catalog;

    #[test]
    fn trials_are_reproducible_and_distinct() {
        let o = catalog::find("avocado").unwrap();
        let r = Randomisation::default();
        let a = Trial::draw(1, o, 0, &r, (1.0, 105.0));
        assert_eq!(a, Trial::draw(1, o, 0, &r, (1.0, 105.0)));
        assert_ne!(a, Trial::draw(1, o, 1, &r, (1.0, 105.0)));
        assert_ne!(a, Trial::draw(2, o, 0, &r, (1.0, 105.0)));
    }

    #[test]
    fn round_objects_meet_a_narrower_chord() {
        let o = catalog::find("avocado").unwrap();
        let r = Randomisation::default();
        for i in 0..20 {
            let t = Trial::draw(7, o, i, &r, (1.0, 105.0));
            assert!(t.object.width_mm <= o.width_mm + 1e-9);
        }
    }

    #[test]
    fn no_randomisation_gives_the_catalog_object() {
        let o = catalog::find("hard taco").unwrap();
        let r = Randomisation {
            width_bias_mm: 0.0,
            width_sd_mm: 0.0,
            placement_sd_mm: 0.0,
            friction_rel_sd: 0.0,
            mass_rel_sd: 0.0,
            damage_rel_sd: 0.0,
        };
        let t = Trial::draw(3, o, 0, &r, (1.0, 105.0));
        assert_eq!(t.object, o.sim_object());
        assert_eq!(t.perceived_width_mm, o.width_mm);
    }
}
