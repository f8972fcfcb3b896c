//! The parsers never panic, whatever the model writes.

use deligrasp_planner::{
    parse_descriptor, parse_direct, parse_json_response, parse_ripeness, ApertureRange,
};
use proptest::prelude::*;

const VALID: &str = include_str!("fixtures/deviation_with_force.txt");
const VALID_COT: &str = include_str!("fixtures/cot_markdown.txt");
const VALID_JSON: &str = include_str!("fixtures/json_prose.json");

fn run_all(text: &str) {
    let r = ApertureRange::default();
    let _ = parse_descriptor(text, &r);
    let _ = parse_direct(text, &r);
    let _ = parse_json_response(text, &r);
    let _ = parse_ripeness(text);
}

/// Pieces that steer the parsers into their interesting branches.
fn token() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("[start of description]".to_string()),
        Just("[end of description]".to_string()),
        Just("<think>".to_string()),
        Just("</think>".to_string()),
        Just("{".to_string()),
        Just("```".to_string()),
        Just("\n* ".to_string()),
        Just("[PNUM: 0.0]".to_string()),
        Just("approximate mass of ".to_string()),
        Just("spring constant of ".to_string()),
        Just("because of ".to_string()),
        Just("than the default minimum grasp force".to_string()),
        Just("compared to typical".to_string()),
        Just("−".to_string()),
        Just("1e999".to_string()),
        Just("200-300".to_string()),
        Just("0,5".to_string()),
        Just("\"mass_g\": ".to_string()),
        "[0-9.,eE+-]{1,8}",
        "\\PC{0,12}",
    ]
}

/// Cuts `s` at the nearest char boundary at or below `i`.
fn floor_boundary(s: &str, i: usize) -> usize {
    let mut i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text(s in "\\PC{0,400}") {
        run_all(&s);
    }

    #[test]
    fn arbitrary_bytes_as_text(b in proptest::collection::vec(any::<u8>(), 0..400)) {
        run_all(&String::from_utf8_lossy(&b));
    }

    #[test]
    fn token_soup(parts in proptest::collection::vec(token(), 0..40)) {
        run_all(&parts.concat());
    }

    #[test]
    fn mutated_valid_response(
        which in 0usize..3,
        edits in proptest::collection::vec((any::<prop::sample::Index>(), 0usize..40, token()), 1..6),
    ) {
        let mut s = [VALID, VALID_COT, VALID_JSON][which].to_string();
        for (at, len, insert) in edits {
            let start = floor_boundary(&s, at.index(s.len() + 1));
            let end = floor_boundary(&s, start + len);
            s.replace_range(start..end, &insert);
        }
        run_all(&s);
    }
}

#[test]
fn large_inputs_finish() {
    // Linear-time parsing: many markers, braces and lines must not blow up.
    let chunk = "[start of description]\n* The object has an approximate mass of 5 grams\n{\"a\": [1, {\n</think><think>";
    let big = chunk.repeat(5_000);
    run_all(&big);
    let braces = "{".repeat(200_000);
    run_all(&braces);
}
