//! The paper's Table 2 (successes out of 10 per object and strategy), for comparison.

use std::collections::BTreeMap;

const TABLE2_CSV: &str = include_str!("../../data/paper_table2_success.csv");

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

#[cfg(test)]
mod tests {
    use super::*;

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
