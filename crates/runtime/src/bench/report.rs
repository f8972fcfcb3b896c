//! The benchmark as a table like the paper's: successes per object and strategy, with the
//! paper's number beside each, then rates, failure modes and times.

use super::BenchReport;

fn cell(report: &BenchReport, strategy: &str, id: u32) -> String {
    let ours = report
        .strategies
        .get(strategy)
        .and_then(|s| s.per_object.get(&id.to_string()))
        .copied();
    let paper = report
        .paper
        .get(strategy)
        .and_then(|p| p.per_object.get(&id.to_string()))
        .copied();
    let scale = |v: u32| {
        // The paper ran 10 trials: scale ours to tens when the trial count differs.
        if report.trials == 10 {
            v.to_string()
        } else {
            format!(
                "{:.0}",
                f64::from(v) * 10.0 / f64::from(report.trials.max(1))
            )
        }
    };
    match (ours, paper) {
        (Some(o), Some(p)) => format!("{}/{p}", scale(o)),
        (Some(o), None) => scale(o),
        _ => "-".into(),
    }
}

fn rows(report: &BenchReport) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    let mut header = vec!["object".to_string()];
    header.extend(report.order.iter().cloned());
    rows.push(header);
    for (id, name) in &report.objects {
        let mut row = vec![format!("{id} {name}")];
        row.extend(report.order.iter().map(|s| cell(report, s, *id)));
        rows.push(row);
    }
    let pct = |v: f64| format!("{:.1}%", 100.0 * v);
    let summary = |label: &str, f: &dyn Fn(&str) -> String| {
        let mut row = vec![label.to_string()];
        row.extend(report.order.iter().map(|s| f(s)));
        row
    };
    rows.push(summary("success (sim)", &|s| {
        report
            .strategies
            .get(s)
            .map_or("-".into(), |r| pct(r.success_rate))
    }));
    rows.push(summary("success (paper)", &|s| {
        report
            .paper
            .get(s)
            .map_or("-".into(), |p| pct(p.success_rate))
    }));
    rows.push(summary("slip", &|s| {
        report
            .strategies
            .get(s)
            .map_or("-".into(), |r| r.failures.slip.to_string())
    }));
    rows.push(summary("damage", &|s| {
        report
            .strategies
            .get(s)
            .map_or("-".into(), |r| r.failures.damage.to_string())
    }));
    rows.push(summary("infeasible", &|s| {
        report
            .strategies
            .get(s)
            .map_or("-".into(), |r| r.failures.infeasible.to_string())
    }));
    rows.push(summary("aborted", &|s| {
        report
            .strategies
            .get(s)
            .map_or("-".into(), |r| r.failures.aborted.to_string())
    }));
    rows.push(summary("mean time (s)", &|s| {
        report
            .strategies
            .get(s)
            .map_or("-".into(), |r| format!("{:.2}", r.mean_execution_s))
    }));
    rows
}

fn footer(report: &BenchReport) -> Vec<String> {
    let mut lines = vec![format!(
        "{} trials per object and strategy, seed {}; cells are sim/paper successes out of 10.",
        report.trials, report.seed
    )];
    if let Some(e) = report.comparison.baseline_mean_error_pp {
        lines.push(format!(
            "calibrated: the six baseline columns differ from the paper by {e:.1} points on average"
        ));
    }
    for name in ["dg", "dg_direct"] {
        if let (Some(d), Some(p)) = (
            report.comparison.difference_pp.get(name),
            report.paper.get(name),
        ) {
            lines.push(format!(
                "predicted (held out): {name} {:.1}% vs the paper's {:.1}% ({d:+.1} points)",
                100.0 * (p.success_rate + d / 100.0),
                100.0 * p.success_rate
            ));
        }
    }
    if let Some(dg) = report.strategies.get("dg") {
        for name in &report.order {
            if let Some(rest) = name.strip_prefix("dg_plus") {
                if let Some(r) = report.strategies.get(name) {
                    let what = if rest.is_empty() {
                        "all improvements".to_string()
                    } else {
                        rest.trim_start_matches('_').replace('_', " ")
                    };
                    lines.push(format!(
                        "{name}: {:.1}% ({:+.1} points over dg) with {what}",
                        100.0 * r.success_rate,
                        100.0 * (r.success_rate - dg.success_rate)
                    ));
                }
            }
        }
    }
    lines
}

/// The report as an aligned text table, then its footer.
pub fn render_text(report: &BenchReport) -> String {
    let rows = rows(report);
    let widths: Vec<usize> = (0..rows.first().map_or(0, Vec::len))
        .map(|c| {
            rows.iter()
                .filter_map(|r| r.get(c))
                .map(|s| s.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    for row in &rows {
        let line: Vec<String> = row
            .iter()
            .zip(&widths)
            .enumerate()
            .map(|(i, (cell, w))| {
                if i == 0 {
                    format!("{cell:<w$}")
                } else {
                    format!("{cell:>w$}")
                }
            })
            .collect();
        out.push_str(line.join("  ").trim_end());
        out.push('\n');
    }
    out.push('\n');
    for line in footer(report) {
        out.push_str(&line);
        out.push('\n');
    }
    out
}

/// The report as a Markdown table, then its footer as a list.
pub fn render_markdown(report: &BenchReport) -> String {
    let rows = rows(report);
    let mut out = String::new();
    for (i, row) in rows.iter().enumerate() {
        out.push_str(&format!("| {} |\n", row.join(" | ")));
        if i == 0 {
            out.push_str(&format!("|{}\n", " --- |".repeat(row.len())));
        }
    }
    out.push('\n');
    for line in footer(report) {
        out.push_str(&format!("- {line}\n"));
    }
    out
}
