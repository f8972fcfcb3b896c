//! The paper's twelve delicate objects as project data (`data/objects.csv`), with the
//! simulator's own parameters for each. See `data/README.md` for every column's origin.

use std::sync::OnceLock;

use serde::Serialize;

use crate::sim::SimObject;

const OBJECTS_CSV: &str = include_str!("../data/objects.csv");

/// One object of the catalog.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CatalogObject {
    /// The paper's id (1..12).
    pub id: u32,
    /// The paper's name, e.g. `Raspberry`.
    pub name: String,
    /// Descriptions that name this object, lower case; the paper's LLM input phrase first.
    pub aliases: Vec<String>,
    /// Width across the closing axis, mm.
    pub width_mm: f64,
    /// Measured mass, g.
    pub mass_g: f64,
    /// Measured spring constant, N/m.
    pub measured_k_n_per_m: f64,
    /// What counts as damage.
    pub invalidating_deformation: String,
    /// True friction coefficient in the simulator.
    pub friction_coefficient: f64,
    /// Damage threshold in the simulator, N (infinite: never damaged).
    pub damage_force_n: f64,
    /// Width lost per mm of slip, mm/mm (negative: widens, as a cup toward its rim).
    pub taper: f64,
    /// Slide distance before the object leaves the fingers, mm.
    pub grip_length_mm: f64,
    /// Share of the carried weight the load sensing sees.
    pub load_coupling: f64,
    /// Compression over which the object doubles its stiffness, mm (infinite: linear).
    pub stiffening_mm: f64,
    /// How round the object is across the grasp (0: flat sides, 1: a sphere or cylinder):
    /// an off-centre grasp of a round object meets a narrower chord.
    pub roundness: f64,
}

impl CatalogObject {
    /// The object as the simulator models it.
    pub fn sim_object(&self) -> SimObject {
        SimObject {
            name: self.name.clone(),
            width_mm: self.width_mm,
            mass_g: self.mass_g,
            k_n_per_m: self.measured_k_n_per_m,
            friction_coefficient: self.friction_coefficient,
            damage_force_n: self.damage_force_n,
            taper: self.taper,
            grip_length_mm: self.grip_length_mm,
            load_coupling: self.load_coupling,
            stiffening_mm: self.stiffening_mm,
        }
    }

    /// The paper's description of the object for the LLM (its first alias).
    pub fn description(&self) -> &str {
        self.aliases
            .first()
            .map_or(self.name.as_str(), String::as_str)
    }
}

/// All catalog objects, in the paper's order.
pub fn all() -> &'static [CatalogObject] {
    static CATALOG: OnceLock<Vec<CatalogObject>> = OnceLock::new();
    // The CSV is compiled in and checked by the tests, so a failure here is a build defect.
    CATALOG.get_or_init(|| parse(OBJECTS_CSV).expect("data/objects.csv is valid"))
}

/// Every object's description, comma-separated, for messages that list what is known.
pub fn known_descriptions() -> String {
    all()
        .iter()
        .map(CatalogObject::description)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Lower-cases, trims and collapses whitespace, so descriptions compare by their words.
pub fn normalize(description: &str) -> String {
    description
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
        .to_lowercase()
}

/// Finds an object by its name, one of its aliases or its id, ignoring case and spacing.
///
/// ```
/// use deligrasp_core::catalog;
/// assert_eq!(catalog::find("Raspberry").unwrap().id, 4);
/// assert_eq!(catalog::find("paper cup filled with water").unwrap().id, 8);
/// assert!(catalog::find("grand piano").is_none());
/// ```
pub fn find(description: &str) -> Option<&'static CatalogObject> {
    let wanted = normalize(description);
    all().iter().find(|o| {
        normalize(&o.name) == wanted || o.aliases.contains(&wanted) || o.id.to_string() == wanted
    })
}

fn parse(csv: &str) -> Result<Vec<CatalogObject>, String> {
    let mut lines = csv
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines.next().ok_or("empty catalog")?;
    let columns: Vec<&str> = header.split(',').collect();
    let mut objects = Vec::new();
    for (index, line) in lines {
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != columns.len() {
            return Err(format!(
                "line {}: {} cells, expected {}",
                index + 1,
                cells.len(),
                columns.len()
            ));
        }
        let cell = |name: &str| -> Result<&str, String> {
            columns
                .iter()
                .position(|c| *c == name)
                .and_then(|i| cells.get(i).copied())
                .ok_or_else(|| format!("missing column {name}"))
        };
        let num = |name: &str| -> Result<f64, String> {
            let text = cell(name)?.trim();
            text.parse::<f64>()
                .map_err(|e| format!("line {}, {name}: {text:?}: {e}", index + 1))
        };
        objects.push(CatalogObject {
            id: num("id")? as u32,
            name: cell("name")?.trim().to_string(),
            aliases: cell("aliases")?
                .split(';')
                .map(normalize)
                .filter(|a| !a.is_empty())
                .collect(),
            width_mm: num("width_mm")?,
            mass_g: num("mass_g")?,
            measured_k_n_per_m: num("measured_k_n_per_m")?,
            invalidating_deformation: cell("invalidating_deformation")?.trim().to_string(),
            friction_coefficient: num("friction_coefficient")?,
            damage_force_n: num("damage_force_n")?,
            taper: num("taper")?,
            grip_length_mm: num("grip_length_mm")?,
            load_coupling: num("load_coupling")?,
            stiffening_mm: num("stiffening_mm")?,
            roundness: num("roundness")?,
        });
    }
    Ok(objects)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn catalog_parses_and_objects_are_valid() {
        let objects = parse(OBJECTS_CSV).unwrap();
        assert_eq!(objects.len(), 12);
        for (i, o) in objects.iter().enumerate() {
            assert_eq!(o.id as usize, i + 1);
            o.sim_object().validate().unwrap();
        }
        assert_eq!(objects[11].damage_force_n, f64::INFINITY);
    }

    #[test]
    fn finds_by_alias_name_and_id() {
        assert_eq!(find("  RASPBERRY ").unwrap().name, "Raspberry");
        assert_eq!(find("yuba (dried tofu skin)").unwrap().id, 3);
        assert_eq!(find("Bag (rice)").unwrap().id, 12);
        assert_eq!(find("bag of rice").unwrap().id, 12);
        assert_eq!(find("9").unwrap().name, "Bag (noodles)");
        assert!(find("").is_none());
    }

    #[test]
    fn matches_the_paper_table() {
        // Widths and masses from the paper's Table 1.
        let o = find("avocado").unwrap();
        assert_eq!(
            (o.width_mm, o.mass_g, o.measured_k_n_per_m),
            (60.0, 204.0, 298.66)
        );
    }
}
