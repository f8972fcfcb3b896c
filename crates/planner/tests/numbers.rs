//! Numbers a model writes: every estimate has a lower bound (a closing step below one
//! servo tick cannot move the fingers), refusals print numbers short, and quote what the
//! model wrote, once, not a re-serialised value in doubled quotes.

use deligrasp_planner::{parse_descriptor, parse_json_response, ApertureRange, Field, ParseError};

fn json_answer(key: &str, written: &str) -> String {
    let mut fields = vec![
        ("grasp_description", "\"pick a mandarin\""),
        ("complete_grasp", "true"),
        ("weight", "\"medium\""),
        ("mass_g", "150"),
        ("compliance", "\"low\""),
        ("k_n_per_m", "500"),
        ("friction_coefficient", "0.8"),
        ("goal_aperture_mm", "45"),
        ("dx_mm", "2"),
        ("df_n", "0.1"),
        ("force_deviation", "null"),
    ];
    for f in &mut fields {
        if f.0 == key {
            f.1 = written;
        }
    }
    let body: Vec<String> = fields
        .iter()
        .map(|(k, v)| format!("\"{k}\": {v}"))
        .collect();
    format!("{{{}}}", body.join(", "))
}

fn text_answer(slip_mm: &str, mu: &str) -> String {
    format!(
        "[start of description]
* This is a new grasp.
* In accordance with the user instruction, this grasp should be [a gentle pick of a mandarin].
* This is a complete grasp.
* This grasp does not contain multiple grasps.
* This grasp is for an object with medium weight.
* The object has an approximate mass of 150 grams
* This grasp is for an object with low compliance.
* The object has an approximate spring constant of 500 Newtons per meter.
* The gripper and object have an approximate friction coefficient of {mu}
* This grasp should set the goal aperture to 45 mm.
* If the gripper slips, this grasp should close an additional {slip_mm} mm.
* If the gripper slips, this grasp should increase the output force by 0.1 Newtons.
[end of description]"
    )
}

fn refused_field(e: &ParseError) -> Option<Field> {
    match e {
        ParseError::OutOfRange { field, .. } => Some(*field),
        _ => None,
    }
}

#[test]
fn a_closing_step_below_one_servo_tick_is_refused_with_the_bound() {
    let r = ApertureRange::default();
    for written in ["4.9e-38", "1e-30", "0.3"] {
        let e = parse_json_response(&json_answer("dx_mm", written), &r).unwrap_err();
        assert_eq!(refused_field(&e), Some(Field::DxMm), "{written}: {e}");
        assert!(e.to_string().contains("[0.47, 105)"), "{e}");
        let e = parse_descriptor(&text_answer(written, "0.8"), &r).unwrap_err();
        assert_eq!(refused_field(&e), Some(Field::DxMm), "{written}: {e}");
    }
    assert!(parse_json_response(&json_answer("dx_mm", "0.5"), &r).is_ok());
}

#[test]
fn every_estimate_refuses_the_vanishingly_small() {
    let r = ApertureRange::default();
    for (key, field) in [
        ("mass_g", Field::MassG),
        ("friction_coefficient", Field::FrictionCoefficient),
        ("k_n_per_m", Field::KNPerM),
    ] {
        for written in ["5e-324", "1e-30"] {
            let e = parse_json_response(&json_answer(key, written), &r).unwrap_err();
            assert_eq!(refused_field(&e), Some(field), "{key} {written}: {e}");
        }
    }
    let deviation = r#"{"direction": "lower", "force_n": 1e-30, "reason": "soft"}"#;
    let e = parse_json_response(&json_answer("force_deviation", deviation), &r).unwrap_err();
    assert_eq!(refused_field(&e), Some(Field::ForceDeviation), "{e}");
}

#[test]
fn refusals_print_tiny_numbers_short() {
    let r = ApertureRange::default();
    let e = parse_descriptor(&text_answer("2", "5e-324"), &r).unwrap_err();
    let shown = e.to_string();
    assert!(shown.len() < 300, "{} characters: {shown}", shown.len());
    assert!(shown.contains("5e-324 is outside"), "{shown}");
}

#[test]
fn refusals_quote_what_the_model_wrote_without_doubled_quotes() {
    let r = ApertureRange::default();
    // serde_json would re-serialise this as 4.9e-38.
    let written = "0.000000000000000000000000000000000000049";
    let e = parse_json_response(&json_answer("dx_mm", written), &r).unwrap_err();
    let shown = e.to_string();
    assert!(shown.contains(&format!("\"dx_mm\": {written}")), "{shown}");
    assert!(!shown.contains("\"\""), "doubled quotes: {shown}");
    let e = parse_json_response(&json_answer("mass_g", "\"about -5 g\""), &r).unwrap_err();
    let shown = e.to_string();
    assert!(shown.ends_with("in \"mass_g\": \"about -5 g\""), "{shown}");
    // A template line keeps one pair of quotes around it.
    let e = parse_descriptor(&text_answer("1e-30", "0.8"), &r).unwrap_err();
    let shown = e.to_string();
    assert!(
        shown.ends_with(
            "in \"* If the gripper slips, this grasp should close an additional 1e-30 mm.\""
        ),
        "{shown}"
    );
}
