//! The project's data and derivation against the paper's tables, kept as CSV in `data/`.

use std::path::PathBuf;

use deligrasp_core::catalog;
use deligrasp_core::params::{Estimates, GraspParams};
use deligrasp_runtime::config::Config;
use deligrasp_runtime::pipeline::{plan, GraspRequest};

fn paper_csv(name: &str) -> Vec<Vec<String>> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines().skip(1).map(split_csv_line).collect()
}

/// Splits one CSV line, honouring double-quoted cells that contain commas.
fn split_csv_line(line: &str) -> Vec<String> {
    let mut cells = vec![String::new()];
    let mut quoted = false;
    for ch in line.chars() {
        match ch {
            '"' => quoted = !quoted,
            ',' if !quoted => cells.push(String::new()),
            _ => cells.last_mut().unwrap().push(ch),
        }
    }
    cells.into_iter().map(|c| c.trim().to_string()).collect()
}

/// One unit in the last digit the paper printed: it rounds some values and truncates
/// others (4.0875 N prints as 4.08).
fn printed_tolerance(printed: &str) -> f64 {
    let decimals = printed.split('.').nth(1).map_or(0, str::len);
    10f64.powi(-(decimals as i32)) + 1e-12
}

fn num(row: &[String], i: usize) -> f64 {
    row[i].parse().unwrap()
}

#[test]
fn f_min_and_df_match_the_papers_dg_rows() {
    // id,success,mass,mu,k,f_min,f_err,dF,dx,...
    let rows = paper_csv("paper_dg_policies.csv");
    assert_eq!(rows.len(), 12);
    for row in rows {
        let (mass_g, mu, k, f_min, df, dx) = (
            num(&row, 2),
            num(&row, 3),
            num(&row, 4),
            num(&row, 5),
            num(&row, 7),
            num(&row, 8),
        );
        let e = Estimates {
            mass_g,
            friction_coefficient: mu,
            k_n_per_m: k,
            width_mm: 50.0,
            dx_mm: dx,
            ..Estimates::PICK
        };
        let p = GraspParams::from_estimates(&e, &Default::default(), &Default::default()).unwrap();
        // Ours must agree with what the paper printed, to its last digit. Rows 4 and 6 of
        // the paper itself print m x 10 / mu rather than m x 9.81 / mu (0.063 for 0.0613,
        // 1.88 for 1.839): those agree to 3%.
        let tolerance = if ["4", "6"].contains(&row[0].as_str()) {
            0.03 * f_min
        } else {
            printed_tolerance(&row[5])
        };
        assert!(
            (p.required_force_n - f_min).abs() <= tolerance,
            "row {}: F_min {} vs paper {f_min}",
            row[0],
            p.required_force_n
        );
        assert!(
            (p.df_n - df).abs() < 1e-9,
            "row {}: dF {} vs paper {df}",
            row[0],
            p.df_n
        );
        assert_eq!(p.feasible, f_min <= 16.0, "row {}", row[0]);
    }
}

#[test]
fn the_documented_examples_hold_exactly() {
    let p = |m, mu, k, dx| {
        GraspParams::from_estimates(
            &Estimates {
                mass_g: m,
                friction_coefficient: mu,
                k_n_per_m: k,
                width_mm: 50.0,
                dx_mm: dx,
                ..Estimates::PICK
            },
            &Default::default(),
            &Default::default(),
        )
        .unwrap()
    };
    assert!((p(5.0, 0.5, 20.0, 2.0).required_force_n - 0.0981).abs() < 1e-12);
    assert!((p(50.0, 0.5, 1000.0, 2.0).df_n - 0.2).abs() < 1e-12);
    let rice = p(1000.0, 0.5, 200.0, 5.0);
    assert!((rice.required_force_n - 19.62).abs() < 1e-12);
    assert!(!rice.feasible);
}

#[test]
fn the_catalog_matches_the_papers_object_table() {
    // id,object,width_mm,mass_g,f_min_n,llm_description,invalidating_deformation,k,k_max
    for row in paper_csv("delicate_objects.csv") {
        let id: u32 = row[0].parse().unwrap();
        let o = catalog::all().iter().find(|o| o.id == id).unwrap();
        assert_eq!(o.name, row[1]);
        assert_eq!(o.width_mm, num(&row, 2), "{}", o.name);
        assert_eq!(o.mass_g, num(&row, 3), "{}", o.name);
        assert_eq!(o.measured_k_n_per_m, num(&row, 7), "{}", o.name);
        assert_eq!(
            catalog::find(&row[5]).map(|f| f.id),
            Some(id),
            "alias {}",
            row[5]
        );
    }
}

#[test]
fn reference_estimates_match_the_papers_policies() {
    let config = Config::default();
    let dg = paper_csv("paper_dg_policies.csv");
    let direct = paper_csv("paper_dg_direct_policies.csv");
    for o in catalog::all() {
        let p = plan(&GraspRequest::new(o.description()), &config).unwrap();
        let row = dg.iter().find(|r| r[0] == o.id.to_string()).unwrap();
        assert_eq!(p.estimates.mass_g, num(row, 2), "{}", o.name);
        assert_eq!(p.estimates.friction_coefficient, num(row, 3), "{}", o.name);
        assert_eq!(p.estimates.k_n_per_m, num(row, 4), "{}", o.name);
        assert_eq!(p.estimates.dx_mm, num(row, 8), "{}", o.name);
        let d = direct.iter().find(|r| r[0] == o.id.to_string()).unwrap();
        let r = deligrasp_runtime::reference::lookup_direct(o.id).unwrap();
        assert_eq!(
            (r.f_min_n, r.df_n, r.dx_mm),
            (num(d, 2), num(d, 3), num(d, 4))
        );
    }
}
