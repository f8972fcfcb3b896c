//! The paper's Table 2 (successes out of 10 per object and strategy), for comparison.

use std::collections::BTreeMap;

const TABLE2_CSV: &str = include_str!("../../data/paper_table2_success.csv");
const FAILURES_CSV: &str = include_str!("../../data/paper_baseline_failures.csv");

/// Successes out of 10 per object id, for one strategy column of Table 2.
pub type PaperColumn = BTreeMap<u32, u32>;

/// The paper's column names mapped to ours.
const COLUMNS: [(&str, &str); 10] = [
    ("dg", "dg"),
    ("dg_ft", "dg_ft"),
    ("dg_ft_cot", "dg_ft_cot"),
    ("dg_direct", "dg_direct"),
    ("in_place_10n", "in_place_10n"),
    ("in_place_2n", "in_place_2n"),
    ("in_motion_1_5n", "in_motion_1_5n"),
    ("in_motion_0_5n", "in_motion_0_5n"),
    ("visual", "visual"),
    ("force_limited", "force_limited"),
];

/// The six baseline columns the simulator is calibrated against.
pub const BASELINES: [&str; 6] = [
    "in_place_10n",
    "in_place_2n",
    "in_motion_1_5n",
    "in_motion_0_5n",
    "visual",
    "force_limited",
];

/// Table 2 by strategy name.
pub fn table2() -> BTreeMap<String, PaperColumn> {
    let mut lines = TABLE2_CSV.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let mut table: BTreeMap<String, PaperColumn> = BTreeMap::new();
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        let Some(id) = cells.first().and_then(|c| c.trim().parse::<u32>().ok()) else {
            continue;
        };
        for (paper, ours) in COLUMNS {
            let value = header
                .iter()
                .position(|h| h.trim() == paper)
                .and_then(|i| cells.get(i))
                .and_then(|c| c.trim().parse::<u32>().ok());
            if let Some(v) = value {
                table.entry(ours.to_string()).or_default().insert(id, v);
            }
        }
    }
    table
}

/// How a baseline's failed grasps of an object failed, as the paper describes them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FailureMode {
    /// The object slid out.
    Slip,
    /// The object was deformed or damaged.
    Damage,
}

/// The failure modes the paper's results section names, by (strategy, object id)
/// (`data/paper_baseline_failures.csv`). Pairs it does not describe are absent.
pub fn failure_modes() -> BTreeMap<(String, u32), FailureMode> {
    let mut modes = BTreeMap::new();
    for line in FAILURES_CSV.lines().skip(1) {
        // The last field is quoted prose; the first three hold no commas.
        let cells: Vec<&str> = line.splitn(4, ',').map(str::trim).collect();
        let (Some(strategy), Some(objects), Some(failure)) =
            (cells.first(), cells.get(1), cells.get(2))
        else {
            continue;
        };
        let mode = match *failure {
            "slip" => FailureMode::Slip,
            "damage" => FailureMode::Damage,
            _ => continue,
        };
        let ids: Vec<u32> = if *objects == "all" {
            (1..=12).collect()
        } else {
            objects
                .split(';')
                .filter_map(|i| i.trim().parse().ok())
                .collect()
        };
        for id in ids {
            modes.insert((strategy.to_string(), id), mode);
        }
    }
    modes
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failure_modes_cover_what_the_paper_names() {
        let m = failure_modes();
        assert_eq!(m[&("force_limited".to_string(), 7)], FailureMode::Damage);
        assert_eq!(m[&("visual".to_string(), 12)], FailureMode::Slip);
        assert_eq!(m[&("in_place_2n".to_string(), 4)], FailureMode::Damage);
        assert_eq!(m[&("in_place_2n".to_string(), 9)], FailureMode::Slip);
        assert_eq!(m[&("in_motion_0_5n".to_string(), 11)], FailureMode::Slip);
        // Described with both kinds: no mode.
        assert!(!m.contains_key(&("in_motion_1_5n".to_string(), 10)));
        for (strategy, _) in m.keys() {
            assert!(BASELINES.contains(&strategy.as_str()), "{strategy}");
        }
    }

    #[test]
    fn table2_has_the_papers_rates() {
        let t = table2();
        let rate = |name: &str| t[name].values().sum::<u32>() as f64 / 120.0;
        assert!((rate("dg") - 0.792).abs() < 0.01);
        assert!((rate("dg_direct") - 0.70).abs() < 0.01);
        assert!((rate("in_motion_0_5n") - 0.55).abs() < 0.01);
        assert!((rate("force_limited") - 0.283).abs() < 0.01);
        assert_eq!(t["visual"][&2], 10);
    }
}
