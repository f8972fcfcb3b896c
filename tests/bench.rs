//! `deligrasp bench`: deterministic for a seed, the documented JSON shape, a small run.

use std::process::Command;

fn bench(args: &[&str]) -> std::process::Output {
    let dir = tempfile::tempdir().unwrap();
    Command::new(env!("CARGO_BIN_EXE_deligrasp"))
        .arg("bench")
        .args(args)
        .current_dir(dir.path())
        .output()
        .expect("the binary runs")
}

const SMALL: &[&str] = &[
    "--trials",
    "2",
    "--objects",
    "raspberry,avocado,bag of rice",
    "--json",
];

#[test]
fn a_small_run_has_the_documented_shape() {
    let o = bench(SMALL);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let names = [
        "dg",
        "dg_direct",
        "in_place_10n",
        "in_place_2n",
        "in_motion_1_5n",
        "in_motion_0_5n",
        "visual",
        "force_limited",
        "dg_plus",
    ];
    for name in names {
        let s = &doc["strategies"][name];
        let rate = s["success_rate"]
            .as_f64()
            .unwrap_or_else(|| panic!("{name}: no success_rate"));
        assert!((0.0..=1.0).contains(&rate), "{name}: {rate}");
        let per_object = s["per_object"].as_object().unwrap();
        assert_eq!(
            per_object.keys().collect::<Vec<_>>(),
            ["10", "12", "4"],
            "{name}"
        );
        let successes: u64 = per_object.values().map(|v| v.as_u64().unwrap()).sum();
        assert!((rate - successes as f64 / 6.0).abs() < 1e-12, "{name}");
        let f = &s["failures"];
        let failed: u64 = ["slip", "damage", "infeasible", "aborted"]
            .iter()
            .map(|k| f[*k].as_u64().unwrap())
            .sum();
        assert_eq!(
            successes + failed,
            6,
            "{name}: every trial succeeded or failed once"
        );
        assert!(s["mean_execution_s"].as_f64().unwrap() > 0.0 || name == "dg_plus");
    }
    // The paper's numbers for the same objects, side by side.
    assert_eq!(doc["paper"]["dg"]["per_object"]["4"], 9);
    assert!((doc["paper"]["dg"]["success_rate"].as_f64().unwrap() - 18.0 / 30.0).abs() < 1e-12);
    // dg_plus refuses the rice bag before moving; the paper's dg tries it.
    assert_eq!(doc["strategies"]["dg_plus"]["failures"]["infeasible"], 2);
    assert_eq!(doc["strategies"]["dg"]["failures"]["infeasible"], 0);
}

#[test]
fn the_bench_is_deterministic_for_a_seed() {
    let a = bench(SMALL);
    let b = bench(SMALL);
    assert_eq!(a.stdout, b.stdout);
    let mut other = SMALL.to_vec();
    other.extend(["--seed", "5"]);
    let c = bench(&other);
    let doc = |o: &std::process::Output| -> serde_json::Value {
        serde_json::from_slice(&o.stdout).unwrap()
    };
    assert_eq!(doc(&c)["seed"], 5);
}

#[test]
fn text_and_markdown_tables_show_the_paper_beside_the_simulation() {
    let o = bench(&[
        "--trials",
        "2",
        "--objects",
        "raspberry",
        "--strategies",
        "dg,visual",
    ]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0));
    assert!(
        out.contains("4 Raspberry") && out.contains("/9") && out.contains("success (paper)"),
        "{out}"
    );
    let o = bench(&[
        "--trials",
        "2",
        "--objects",
        "4",
        "--strategies",
        "dg",
        "--markdown",
    ]);
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("| object | dg |"));
}

#[test]
fn bad_lists_exit_1_naming_the_entry() {
    let o = bench(&["--strategies", "dg,yolo"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("yolo"));
    let o = bench(&["--objects", "grand piano"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("grand piano"));
    let o = bench(&["--trials", "0"]);
    assert_eq!(o.status.code(), Some(1));
}
