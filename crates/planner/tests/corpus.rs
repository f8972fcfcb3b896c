//! Table-driven tests over the response fixtures in `tests/fixtures`.

use deligrasp_planner::{
    parse_descriptor, parse_direct, parse_json_response, parse_ripeness, ApertureRange,
    DeviationDirection, Field, Level, MassRelation, ParseError, ParsedPlan,
};
use std::path::Path;

fn fixture(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()))
}

#[derive(Debug, Clone, Copy)]
enum Format {
    Template,
    Json,
}

fn parse(file: &str, format: Format) -> Result<ParsedPlan, ParseError> {
    let text = fixture(file);
    match format {
        Format::Template => parse_descriptor(&text, &ApertureRange::default()),
        Format::Json => parse_json_response(&text, &ApertureRange::default()),
    }
}

use DeviationDirection::{Higher, Lower};
use Format::{Json, Template};
use Level::{High, Low, Medium};

/// file, format, [mass_g, k_n_per_m, mu, goal_mm, dx_mm, df_n],
/// complete, weight, compliance, deviation (direction, force_n), a warning substring.
type Row = (
    &'static str,
    Format,
    [f64; 6],
    bool,
    Option<Level>,
    Option<Level>,
    Option<(DeviationDirection, Option<f64>)>,
    Option<&'static str>,
);

#[rustfmt::skip]
const OK_CASES: &[Row] = &[
    ("plain.txt", Template, [5.0, 50.0, 0.8, 18.0, 1.0, 0.01], true, Some(Low), Some(High), None, None),
    ("code_fence.txt", Template, [150.0, 500.0, 0.8, 45.0, 2.0, 0.1], true, Some(Medium), Some(Low), None, None),
    ("bold.txt", Template, [10.0, 50.0, 0.4, 59.5, 5.0, 0.025], true, Some(Low), Some(High), None, None),
    ("bullets_dash.txt", Template, [20.0, 200.0, 0.5, 19.82, 2.0, 0.04], true, Some(Low), Some(Medium), None, None),
    ("bullets_dot.txt", Template, [50.0, 1000.0, 0.5, 46.64, 2.0, 0.2], true, Some(Low), Some(Low), None, None),
    ("no_bullets.txt", Template, [50.0, 100.0, 0.8, 4.19, 2.0, 0.02], true, Some(Low), Some(High), None, None),
    // The think block holds an echoed template and a wrong 300 g: ignored.
    ("think_block.txt", Template, [250.0, 200.0, 0.6, 53.3, 2.0, 0.04], true, Some(Medium), Some(Medium), None, None),
    ("orphan_think.txt", Template, [200.0, 500.0, 0.5, 46.4, 2.0, 0.1], true, Some(Medium), Some(Medium), None, None),
    ("missing_end.txt", Template, [500.0, 300.0, 0.4, 61.11, 5.0, 0.15], true, Some(Medium), Some(Medium), None, Some("no [end of description] marker")),
    ("ranges.txt", Template, [500.0, 150.0, 0.4, 35.08, 2.0, 0.03], true, Some(High), Some(Low), None, Some("midpoint")),
    ("approx_words.txt", Template, [150.0, 500.0, 0.8, 40.0, 2.0, 0.1], true, Some(Medium), Some(Low), None, None),
    ("commas.txt", Template, [1000.0, 1500.0, 0.5, 27.5, 5.0, 0.75], true, Some(High), Some(Medium), None, None),
    ("exponents.txt", Template, [925.0, 2000.0, 0.5, 85.0, 2.0, 0.4], true, Some(High), Some(Low), None, None),
    // Units other than the template's are converted, with a warning.
    ("numbered_kg.txt", Template, [900.0, 200.0, 0.5, 75.0, 5.0, 0.1], true, Some(High), Some(Medium), None, Some("converted 0.9 kg")),
    ("deviation_with_force.txt", Template, [200.0, 500.0, 0.5, 55.0, 1.0, 0.05], false, Some(Medium), Some(Medium), Some((Lower, Some(0.5))), None),
    ("deviation_without_force.txt", Template, [500.0, 150.0, 0.4, 35.0, 2.0, 0.03], true, Some(High), Some(Low), Some((Higher, None)), None),
    ("deviation_free_order.txt", Template, [5.0, 50.0, 0.8, 18.0, 1.0, 0.01], true, Some(Low), Some(High), Some((Lower, Some(0.05))), Some("converted 50 mN")),
    ("deviation_because.txt", Template, [5.0, 50.0, 0.8, 18.0, 1.0, 0.01], true, Some(Low), Some(High), Some((Lower, None)), None),
    // An optional line left as the template is ignored, not an error.
    ("deviation_unfilled.txt", Template, [5.0, 20.0, 0.5, 7.8, 2.0, 0.01], true, Some(Low), Some(High), None, Some("unfilled placeholder")),
    ("template_echo.txt", Template, [6.0, 60.0, 0.7, 16.0, 1.0, 0.01], true, Some(Low), Some(High), None, Some("2 description blocks")),
    ("cot.txt", Template, [300.0, 500.0, 0.5, 70.0, 2.0, 0.1], true, None, Some(Medium), None, None),
    ("cot_markdown.txt", Template, [75.0, 100.0, 0.9, 30.0, 3.0, 0.03], true, None, Some(High), None, None),
    ("json_fenced.json", Json, [250.0, 200.0, 0.6, 53.3, 2.0, 0.04], true, Some(Medium), Some(Medium), None, None),
    ("json_bare.json", Json, [5.0, 50.0, 0.8, 5.98, 1.0, 0.01], true, Some(Low), Some(High), None, None),
    ("json_prose.json", Json, [200.0, 500.0, 0.5, 55.0, 1.0, 0.05], false, Some(Medium), Some(Medium), Some((Lower, Some(0.5))), Some("unknown keys")),
    (
        "json_deviation_no_force.json",
        Json,
        [500.0, 150.0, 0.4, 35.0, 2.0, 0.03],
        true,
        None,
        None,
        Some((Higher, None)),
        None,
    ),
];

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * b.abs().max(1.0)
}

#[test]
fn ok_cases_parse_to_expected_values() {
    let mut failures = Vec::new();
    for (file, format, nums, complete, weight, compliance, deviation, warning) in OK_CASES {
        let plan = match parse(file, *format) {
            Ok(p) => p,
            Err(e) => {
                failures.push(format!("{file}: unexpected error: {e}"));
                continue;
            }
        };
        let got = [
            plan.mass_g,
            plan.k_n_per_m,
            plan.friction_coefficient,
            plan.goal_aperture_mm,
            plan.dx_mm,
            plan.df_n,
        ];
        for (i, (g, e)) in got.iter().zip(nums.iter()).enumerate() {
            if !close(*g, *e) {
                failures.push(format!("{file}: value #{i}: got {g}, expected {e}"));
            }
        }
        if plan.complete_grasp != *complete {
            failures.push(format!("{file}: complete_grasp {}", plan.complete_grasp));
        }
        if plan.weight != *weight || plan.compliance != *compliance {
            failures.push(format!(
                "{file}: levels {:?} {:?}",
                plan.weight, plan.compliance
            ));
        }
        let dev = plan
            .force_deviation
            .as_ref()
            .map(|d| (d.direction, d.force_n));
        if dev != *deviation {
            failures.push(format!("{file}: deviation {dev:?}"));
        }
        if plan.grasp_description.is_empty() {
            failures.push(format!("{file}: empty description"));
        }
        if let Some(w) = warning {
            if !plan.warnings.iter().any(|x| x.contains(w)) {
                failures.push(format!(
                    "{file}: no warning containing {w:?} in {:?}",
                    plan.warnings
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn deviation_reason_and_description_text() {
    let p = parse("deviation_with_force.txt", Template).unwrap();
    let d = p.force_deviation.unwrap();
    assert_eq!(
        d.reason,
        "the ripeness check only needing a light, non-damaging squeeze"
    );
    assert!(p.grasp_description.starts_with("a probe of an avocado"));
    let p = parse("deviation_without_force.txt", Template).unwrap();
    assert_eq!(
        p.force_deviation.unwrap().reason,
        "the smooth wet surface of the bottle"
    );
}

#[test]
fn cot_comparisons_are_read() {
    let p = parse("cot.txt", Template).unwrap();
    let c = p.mass_comparisons.unwrap();
    let l = c.lighter.unwrap();
    let h = c.heavier.unwrap();
    assert_eq!((l.object.as_str(), l.mass_g), ("a lemon", 100.0));
    assert_eq!((h.object.as_str(), h.mass_g), ("a grapefruit", 400.0));
    assert_eq!(c.typical_mass_g, Some(200.0));
    assert_eq!(c.relation_to_typical, Some(MassRelation::Greater));
    assert_eq!(
        c.user_specification.as_deref(),
        Some("the avocado is larger than usual")
    );

    let p = parse("cot_markdown.txt", Template).unwrap();
    let c = p.mass_comparisons.unwrap();
    assert_eq!(c.typical_mass_g, Some(20.0));
    assert_eq!(c.heavier.map(|h| h.mass_g), Some(250.0));
    // Non-CoT responses have no comparisons.
    assert!(parse("plain.txt", Template)
        .unwrap()
        .mass_comparisons
        .is_none());
}

#[test]
fn direct_cases() {
    let r = ApertureRange::default();
    let p = parse_direct(&fixture("direct.txt"), &r).unwrap();
    assert_eq!(
        (
            p.goal_aperture_mm,
            p.f_min_n,
            p.dx_mm,
            p.df_n,
            p.complete_grasp
        ),
        (6.4, 0.2, 1.0, 0.1, true)
    );
    let p = parse_direct(&fixture("direct_fenced.txt"), &r).unwrap();
    assert_eq!(
        (p.goal_aperture_mm, p.f_min_n, p.dx_mm, p.df_n),
        (105.0, 8.0, 5.0, 2.0)
    );
    assert!(p
        .warnings
        .iter()
        .any(|w| w.contains("no [end of description]")));
}

#[test]
fn ripeness_case() {
    let r = parse_ripeness(&fixture("ripeness.txt")).unwrap();
    let got: Vec<(&str, Option<f64>)> = r
        .items
        .iter()
        .map(|i| (i.label.as_str(), i.days_until_eating))
        .collect();
    assert_eq!(
        got,
        vec![("k1", Some(0.5)), ("k2", Some(3.0)), ("k3", Some(7.0))]
    );
}

#[derive(Debug, Clone, Copy)]
enum Parser {
    Descriptor,
    Direct,
    Json,
}

fn error_kind(e: &ParseError) -> &'static str {
    match e {
        ParseError::NoDescriptionBlock => "NoDescriptionBlock",
        ParseError::NoJsonObject => "NoJsonObject",
        ParseError::InvalidJson { .. } => "InvalidJson",
        ParseError::MissingField { .. } => "MissingField",
        ParseError::PlaceholderLeft { .. } => "PlaceholderLeft",
        ParseError::InvalidNumber { .. } => "InvalidNumber",
        ParseError::NonFinite { .. } => "NonFinite",
        ParseError::InvalidChoice { .. } => "InvalidChoice",
        ParseError::WrongType { .. } => "WrongType",
        ParseError::OutOfRange { .. } => "OutOfRange",
        ParseError::Conflict { .. } => "Conflict",
        _ => "other",
    }
}

/// file, parser, error kind, field, a piece of the offending line the message must quote.
#[rustfmt::skip]
const ERROR_CASES: &[(&str, Parser, &str, Option<Field>, &str)] = &[
    ("err_no_block.txt", Parser::Descriptor, "NoDescriptionBlock", None, ""),
    ("err_only_think.txt", Parser::Descriptor, "NoDescriptionBlock", None, ""),
    ("err_negative_unicode.txt", Parser::Descriptor, "OutOfRange", Some(Field::MassG), "mass of −5 grams"),
    ("err_mass_zero.txt", Parser::Descriptor, "OutOfRange", Some(Field::MassG), "mass of 0 grams"),
    ("err_mass_huge.txt", Parser::Descriptor, "OutOfRange", Some(Field::MassG), "200,000"),
    ("err_mass_no_number.txt", Parser::Descriptor, "InvalidNumber", Some(Field::MassG), "a few grams"),
    ("err_placeholder_mass.txt", Parser::Descriptor, "PlaceholderLeft", Some(Field::MassG), "[PNUM: 0.0]"),
    ("err_placeholder_choice.txt", Parser::Descriptor, "PlaceholderLeft", Some(Field::CompleteGrasp), "{CHOICE: [complete, incomplete]}"),
    ("err_placeholder_description.txt", Parser::Descriptor, "PlaceholderLeft", Some(Field::GraspDescription), "[GRASP_DESCRIPTION: <str>]"),
    ("err_k_low.txt", Parser::Descriptor, "OutOfRange", Some(Field::KNPerM), "constant of 0.5"),
    ("err_k_nan.txt", Parser::Descriptor, "NonFinite", Some(Field::KNPerM), "constant of NaN"),
    ("err_k_high.txt", Parser::Descriptor, "OutOfRange", Some(Field::KNPerM), "2e6"),
    ("err_mu_high.txt", Parser::Descriptor, "OutOfRange", Some(Field::FrictionCoefficient), "coefficient of 2.5"),
    ("err_mu_zero.txt", Parser::Descriptor, "OutOfRange", Some(Field::FrictionCoefficient), "coefficient of 0"),
    ("err_goal_aperture.txt", Parser::Descriptor, "OutOfRange", Some(Field::GoalApertureMm), "to 150 mm"),
    ("err_goal_below_min.txt", Parser::Descriptor, "OutOfRange", Some(Field::GoalApertureMm), "to 0.5 mm"),
    ("err_goal_inf.txt", Parser::Descriptor, "NonFinite", Some(Field::GoalApertureMm), "infinity"),
    ("err_slip_closure_zero.txt", Parser::Descriptor, "OutOfRange", Some(Field::DxMm), "additional 0 mm"),
    ("err_slip_closure_big.txt", Parser::Descriptor, "OutOfRange", Some(Field::DxMm), "additional 120 mm"),
    ("err_slip_force_negative.txt", Parser::Descriptor, "OutOfRange", Some(Field::DfN), "by -0.1"),
    ("err_slip_force_overflow.txt", Parser::Descriptor, "NonFinite", Some(Field::DfN), "1e999"),
    ("err_missing_mu.txt", Parser::Descriptor, "MissingField", Some(Field::FrictionCoefficient), "friction coefficient"),
    ("err_missing_goal.txt", Parser::Descriptor, "MissingField", Some(Field::GoalApertureMm), "goal aperture"),
    ("err_conflict_mass.txt", Parser::Descriptor, "Conflict", Some(Field::MassG), "mass of 50 grams"),
    ("err_weight_ambiguous.txt", Parser::Descriptor, "InvalidChoice", Some(Field::Weight), "high or low weight"),
    ("err_deviation_negative.txt", Parser::Descriptor, "OutOfRange", Some(Field::ForceDeviation), "at −0.2 Newtons"),
    ("err_cot_placeholder.txt", Parser::Descriptor, "PlaceholderLeft", Some(Field::MassBounds), "[example object: <str>]"),
    ("err_cot_negative_mass.txt", Parser::Descriptor, "OutOfRange", Some(Field::MassG), "greater mass of -300 grams"),
    ("err_direct_min_force_zero.txt", Parser::Direct, "OutOfRange", Some(Field::FMinN), "is 0 Newtons"),
    ("err_direct_missing_min_force.txt", Parser::Direct, "MissingField", Some(Field::FMinN), "minimum grasp force"),
    ("err_json_mass_negative.json", Parser::Json, "OutOfRange", Some(Field::MassG), "\"mass_g\": -5"),
    ("err_json_missing_k.json", Parser::Json, "MissingField", Some(Field::KNPerM), ""),
    ("err_json_invalid.json", Parser::Json, "InvalidJson", None, ""),
    ("err_json_nan.json", Parser::Json, "NonFinite", Some(Field::FrictionCoefficient), "\"friction_coefficient\": \"NaN\""),
    ("err_json_weight_bad.json", Parser::Json, "InvalidChoice", Some(Field::Weight), "feathery"),
    ("err_json_goal.json", Parser::Json, "OutOfRange", Some(Field::GoalApertureMm), "\"goal_aperture_mm\": 250"),
    ("err_json_complete_type.json", Parser::Json, "WrongType", Some(Field::CompleteGrasp), "\"complete_grasp\": 3"),
    ("err_json_none.json", Parser::Json, "NoJsonObject", None, ""),
];

#[test]
fn error_cases_name_the_field_and_quote_the_line() {
    let r = ApertureRange::default();
    let mut failures = Vec::new();
    for (file, parser, kind, field, quoted) in ERROR_CASES {
        let text = fixture(file);
        let err = match parser {
            Parser::Descriptor => parse_descriptor(&text, &r).err(),
            Parser::Direct => parse_direct(&text, &r).err(),
            Parser::Json => parse_json_response(&text, &r).err(),
        };
        let Some(err) = err else {
            failures.push(format!("{file}: parsed, expected {kind}"));
            continue;
        };
        let msg = err.to_string();
        if error_kind(&err) != *kind {
            failures.push(format!(
                "{file}: got {} ({msg}), expected {kind}",
                error_kind(&err)
            ));
        }
        if err.field() != *field {
            failures.push(format!(
                "{file}: field {:?}, expected {field:?} ({msg})",
                err.field()
            ));
        }
        if let Some(f) = field {
            if !msg.contains(&format!("`{}`", f.name())) {
                failures.push(format!("{file}: message does not name `{f}`: {msg}"));
            }
        }
        if !msg.contains(quoted) {
            failures.push(format!("{file}: message does not quote {quoted:?}: {msg}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn every_fixture_is_in_a_table() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    let listed: Vec<&str> = OK_CASES
        .iter()
        .map(|r| r.0)
        .chain(ERROR_CASES.iter().map(|r| r.0))
        .chain(["direct.txt", "direct_fenced.txt", "ripeness.txt"])
        .collect();
    for entry in std::fs::read_dir(dir).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        assert!(
            listed.contains(&name.as_str()),
            "fixture {name} has no expected outcome"
        );
    }
}

#[test]
fn aperture_range_is_a_parser_input() {
    let text = fixture("code_fence.txt"); // goal aperture 45 mm
    let narrow = ApertureRange {
        min_mm: 1.0,
        max_mm: 40.0,
        ..ApertureRange::default()
    };
    let err = parse_descriptor(&text, &narrow).unwrap_err();
    assert_eq!(err.field(), Some(Field::GoalApertureMm));
    let bogus = ApertureRange {
        min_mm: 50.0,
        max_mm: 10.0,
        ..ApertureRange::default()
    };
    assert!(matches!(
        parse_descriptor(&text, &bogus),
        Err(ParseError::InvalidApertureRange { .. })
    ));
}
