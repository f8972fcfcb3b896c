//! The paper's Table 2 (successes out of 10 per object and strategy), for comparison.

use std::collections::BTreeMap;
use std::sync::OnceLock;

use deligrasp_core::catalog;

use super::calibration::{catalog_id, cells, numbered_rows, DataError};

const TABLE2_CSV: &str = include_str!("../../../../data/paper_table2_success.csv");
const FAILURES_CSV: &str = include_str!("../../../../data/paper_baseline_failures.csv");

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

const TABLE2_FILE: &str = "data/paper_table2_success.csv";

/// Table 2 by strategy name: every column for every catalog object (read once).
pub fn table2() -> Result<&'static BTreeMap<String, PaperColumn>, DataError> {
    static TABLE: OnceLock<Result<BTreeMap<String, PaperColumn>, DataError>> = OnceLock::new();
    TABLE
        .get_or_init(|| parse_table2(TABLE2_CSV))
        .as_ref()
        .map_err(Clone::clone)
}

fn parse_table2(text: &str) -> Result<BTreeMap<String, PaperColumn>, DataError> {
    let error = |line: usize, reason: String| DataError::new(TABLE2_FILE, line, reason);
    let mut lines = numbered_rows(text);
    let header: Vec<&str> = lines
        .next()
        .map(|(_, h)| h.split(',').map(str::trim).collect())
        .unwrap_or_default();
    let positions = COLUMNS
        .iter()
        .map(|(paper, ours)| {
            header
                .iter()
                .position(|h| h == paper)
                .map(|i| (i, *ours))
                .ok_or_else(|| error(1, format!("no column {paper}")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut table: BTreeMap<String, PaperColumn> = BTreeMap::new();
    for (line, row) in lines {
        let cells = cells(TABLE2_FILE, line, row, header.len())?;
        let id = catalog_id(cells[0])
            .ok_or_else(|| error(line, format!("id {:?} is not a catalog id", cells[0])))?;
        for (i, ours) in &positions {
            let successes = cells[*i]
                .parse::<u32>()
                .ok()
                .filter(|v| *v <= 10)
                .ok_or_else(|| {
                    error(
                        line,
                        format!("{} is {:?}, not successes out of 10", header[*i], cells[*i]),
                    )
                })?;
            table
                .entry(ours.to_string())
                .or_default()
                .insert(id, successes);
        }
    }
    let last = text.lines().count();
    for o in catalog::all() {
        if !table.values().all(|column| column.contains_key(&o.id)) {
            return Err(error(
                last,
                format!("no row for object {} ({})", o.id, o.name),
            ));
        }
    }
    Ok(table)
}

/// The failure modes by (strategy, object id).
pub type FailureModes = BTreeMap<(String, u32), FailureMode>;

/// How a baseline's failed grasps of an object failed, as the paper describes them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FailureMode {
    /// The object slid out.
    Slip,
    /// The object was deformed or damaged.
    Damage,
    /// Damaged after the lift began, in the closed loop of the hold, not by the closing
    /// force (the paper says so of the 0.5 N In-Motion grasp on the raspberry).
    DamageInHold,
}

const FAILURES_FILE: &str = "data/paper_baseline_failures.csv";

/// The failure modes the paper's results section names, by (strategy, object id)
/// (`data/paper_baseline_failures.csv`). Pairs it does not describe are absent; a pair
/// named twice is an error, since it would hide which sentence counts. Read once.
pub fn failure_modes() -> Result<&'static FailureModes, DataError> {
    static MODES: OnceLock<Result<FailureModes, DataError>> = OnceLock::new();
    MODES
        .get_or_init(|| parse_failure_modes(FAILURES_CSV))
        .as_ref()
        .map_err(Clone::clone)
}

fn parse_failure_modes(text: &str) -> Result<FailureModes, DataError> {
    const HEADER: &str = "strategy,objects,failure,paper_says";
    let header = text.lines().next().unwrap_or_default().trim();
    if header != HEADER {
        return Err(DataError::new(
            FAILURES_FILE,
            1,
            format!("header is {header:?}, expected {HEADER:?}"),
        ));
    }
    let mut modes = BTreeMap::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        if line.trim().is_empty() {
            continue;
        }
        let error = |reason: String| DataError::new(FAILURES_FILE, i + 1, reason);
        // The last field is quoted prose; the first three hold no commas.
        let cells: Vec<&str> = line.splitn(4, ',').map(str::trim).collect();
        let [strategy, objects, failure, quote] = cells[..] else {
            return Err(error(format!(
                "{} fields, expected strategy,objects,failure,paper_says",
                cells.len()
            )));
        };
        if !BASELINES.contains(&strategy) {
            return Err(error(format!(
                "strategy {strategy:?} is not a baseline ({})",
                BASELINES.join(", ")
            )));
        }
        let mode = match failure {
            "slip" => FailureMode::Slip,
            "damage" => FailureMode::Damage,
            "damage_in_hold" => FailureMode::DamageInHold,
            other => {
                return Err(error(format!(
                    "failure {other:?} is not slip, damage or damage_in_hold"
                )))
            }
        };
        if quote.trim_matches('"').trim().is_empty() {
            return Err(error("paper_says is empty: quote the paper".into()));
        }
        let ids: Vec<u32> = if objects == "all" {
            catalog::all().iter().map(|o| o.id).collect()
        } else {
            objects
                .split(';')
                .map(|id| {
                    catalog_id(id)
                        .ok_or_else(|| error(format!("objects: {id:?} is not a catalog id")))
                })
                .collect::<Result<_, _>>()?
        };
        for id in ids {
            if modes.insert((strategy.to_string(), id), mode).is_some() {
                return Err(error(format!("{strategy} on object {id} is named twice")));
            }
        }
    }
    Ok(modes)
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_calibrated_baselines_are_the_strategy_tables_in_the_same_order() {
        let ours: Vec<&str> = deligrasp_core::strategy::Strategy::baselines()
            .map(|s| s.name())
            .collect();
        assert_eq!(ours, BASELINES);
    }

    use super::*;

    #[test]
    fn failure_modes_cover_what_the_paper_names() {
        let m = failure_modes().unwrap();
        assert_eq!(m[&("force_limited".to_string(), 8)], FailureMode::Damage);
        // The rice bag cannot be damaged: its force-limited failures are not named.
        assert!(!m.contains_key(&("force_limited".to_string(), 12)));
        assert_eq!(m[&("visual".to_string(), 12)], FailureMode::Slip);
        assert_eq!(m[&("in_place_2n".to_string(), 4)], FailureMode::Damage);
        assert_eq!(
            m[&("in_motion_0_5n".to_string(), 4)],
            FailureMode::DamageInHold
        );
        assert_eq!(m[&("in_place_2n".to_string(), 9)], FailureMode::Slip);
        assert_eq!(m[&("in_motion_0_5n".to_string(), 11)], FailureMode::Slip);
        // The avocado is named for both kinds under In Motion: no mode.
        assert!(!m.contains_key(&("in_motion_1_5n".to_string(), 10)));
        // Nor the taco under In Place 10 N: the paper's "lighter objects" are 1-4.
        assert!(!m.contains_key(&("in_place_10n".to_string(), 5)));
    }

    #[test]
    fn bad_failure_rows_name_their_line() {
        let header = "strategy,objects,failure,paper_says\n";
        for (rows, reason) in [
            ("visual,all,slip,\"q\"\nvisual,3,slip,\"q\"", "named twice"),
            ("dg,all,slip,\"q\"", "not a baseline"),
            (
                "visual,all,crush,\"q\"",
                "not slip, damage or damage_in_hold",
            ),
            ("visual,1;x,slip,\"q\"", "not a catalog id"),
            ("visual,1,slip,\"\"", "paper_says is empty"),
            ("visual,1", "2 fields"),
        ] {
            let e = parse_failure_modes(&format!("{header}{rows}\n")).unwrap_err();
            assert!(e.reason.contains(reason), "{rows}: {e}");
            assert!(e.to_string().starts_with(FAILURES_FILE), "{e}");
        }
        let e = parse_failure_modes(&format!(
            "{header}visual,1,slip,\"q\"\nvisual,1,slip,\"q\"\n"
        ))
        .unwrap_err();
        assert_eq!(e.line, 3);
    }

    #[test]
    fn table2_has_the_papers_rates() {
        let t = table2().unwrap();
        let rate = |name: &str| t[name].values().sum::<u32>() as f64 / 120.0;
        assert!((rate("dg") - 0.792).abs() < 0.01);
        assert!((rate("dg_direct") - 0.70).abs() < 0.01);
        assert!((rate("in_motion_0_5n") - 0.55).abs() < 0.01);
        assert!((rate("force_limited") - 0.283).abs() < 0.01);
        assert_eq!(t["visual"][&2], 10);
        let bad = TABLE2_CSV.replacen("1,Paper Airplane,10", "1,Paper Airplane,12", 1);
        let e = parse_table2(&bad).unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.reason.contains("dg is \"12\""), "{e}");
        let short: String = TABLE2_CSV
            .lines()
            .take(12)
            .map(|l| format!("{l}\n"))
            .collect();
        assert!(parse_table2(&short)
            .unwrap_err()
            .reason
            .contains("object 12"));
    }
}
