//! `deligrasp plan`, `ripeness` and `grasp` through the planner: on the fixtures corpus
//! (`--response-file`) and against a live mock LLM on 127.0.0.1.

use std::path::{Path, PathBuf};
use std::process::Output;

use serde_json::{json, Value};
use wiremock::matchers::{header, method, path};
use wiremock::{Mock, MockServer, ResponseTemplate};

mod isolated;
use isolated::{err, out, run_in};

const KEY: &str = "sk-cli-SECRET-424242";

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("crates/planner/tests/fixtures")
        .join(name)
}

fn doc(o: &Output) -> Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}{}", out(o), err(o)))
}

const KEYS: [&str; 12] = [
    "mass_g",
    "friction_coefficient",
    "k_n_per_m",
    "goal_aperture_mm",
    "dx_mm",
    "df_n",
    "f_min_n",
    "target_force_n",
    "complete_grasp",
    "feasible",
    "warnings",
    "variant",
];

#[test]
fn catalog_objects_plan_from_the_seed_with_no_llm() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(dir.path(), &["plan", "raspberry", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    let d = doc(&o);
    for k in KEYS {
        assert!(d.get(k).is_some(), "missing {k}: {d}");
    }
    assert_eq!(d["source"], "seed");
    assert_eq!(d["mass_g"], 5.0);
    assert_eq!(d["target_force_n"], 0.15);
    assert_eq!(d["df_n"], 0.01);
    let o = run_in(dir.path(), &["plan", "raspberry"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(out(&o).contains("f_min_n"), "{}", out(&o));
}

#[test]
fn response_files_from_the_corpus() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&str, &[&str], f64)] = &[
        ("code_fence.txt", &[], 150.0),
        ("cot.txt", &["--variant", "cot"], f64::NAN),
        ("json_fenced.json", &["--format", "json"], f64::NAN),
    ];
    for (file, extra, mass) in cases {
        let f = fixture(file);
        let mut args = vec![
            "plan",
            "an object",
            "--width-mm",
            "50",
            "--json",
            "--response-file",
        ];
        args.push(f.to_str().unwrap());
        args.extend_from_slice(extra);
        let o = run_in(dir.path(), &args);
        assert_eq!(o.status.code(), Some(0), "{file}: {}", err(&o));
        let d = doc(&o);
        assert_eq!(d["source"], "response_file");
        if !mass.is_nan() {
            assert_eq!(d["mass_g"], *mass, "{file}");
        }
        let mass = d["mass_g"].as_f64().unwrap();
        let mu = d["friction_coefficient"].as_f64().unwrap();
        if d["force_deviation"].is_null() {
            assert!((d["f_min_n"].as_f64().unwrap() - mass / 1000.0 * 9.81 / mu).abs() < 1e-9);
        }
    }
    let f = fixture("direct.txt");
    let o = run_in(
        dir.path(),
        &[
            "plan",
            "x",
            "--width-mm",
            "50",
            "--variant",
            "direct",
            "--json",
            "--response-file",
            f.to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    assert_eq!(doc(&o)["variant"], "direct");
    // Errors: exit 1, the field named, no panic.
    for (file, field) in [
        ("err_mu_high.txt", "friction_coefficient"),
        ("err_placeholder_mass.txt", "mass_g"),
        ("err_no_block.txt", "start of description"),
    ] {
        let f = fixture(file);
        let o = run_in(
            dir.path(),
            &[
                "plan",
                "x",
                "--width-mm",
                "50",
                "--response-file",
                f.to_str().unwrap(),
            ],
        );
        assert_eq!(o.status.code(), Some(1), "{file}");
        assert!(err(&o).contains(field), "{file}: {}", err(&o));
        assert!(!err(&o).contains("panicked"));
    }
    // An infeasible plan is still a plan: exit 0, feasible false.
    let heavy = dir.path().join("heavy.txt");
    let text = std::fs::read_to_string(fixture("code_fence.txt"))
        .unwrap()
        .replace("150 grams", "3000 grams");
    std::fs::write(&heavy, text).unwrap();
    let o = run_in(
        dir.path(),
        &[
            "plan",
            "x",
            "--width-mm",
            "50",
            "--json",
            "--response-file",
            heavy.to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    assert_eq!(doc(&o)["feasible"], false);
}

#[test]
fn unknown_objects_without_an_llm_say_how_to_configure_one() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(dir.path(), &["plan", "grand piano", "--width-mm", "100"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        err(&o).contains("base_url") && err(&o).contains("--llm-base-url"),
        "{}",
        err(&o)
    );
    let o = run_in(
        dir.path(),
        &["ripeness", "--item", "avocado", "--k", "65", "--k", "143"],
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(err(&o).contains("needs an LLM"), "{}", err(&o));
    let f = fixture("ripeness.txt");
    let o = run_in(
        dir.path(),
        &[
            "ripeness",
            "--item",
            "avocado",
            "--k",
            "65",
            "--k",
            "143",
            "--k",
            "335",
            "--json",
            "--response-file",
            f.to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    let d = doc(&o);
    assert_eq!(d["ranking"][0]["label"], "k1");
    assert_eq!(d["ranking"][0]["k_n_per_m"], 65.0);
    assert_eq!(d["ranking"][1]["days_until_eating"], 3.0);
}

fn descriptor(mass_g: f64) -> String {
    std::fs::read_to_string(fixture("code_fence.txt"))
        .unwrap()
        .replace("150 grams", &format!("{mass_g} grams"))
}

fn completion(texts: &[String]) -> Value {
    let choices: Vec<Value> = texts
        .iter()
        .map(|t| json!({"message": {"role": "assistant", "content": t}}))
        .collect();
    json!({"choices": choices})
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn plans_against_a_live_mock_server() {
    let server = MockServer::start().await;
    assert!(server.uri().starts_with("http://127.0.0.1:"));
    Mock::given(method("POST"))
        .and(path("/v1/chat/completions"))
        .and(header("authorization", format!("Bearer {KEY}").as_str()))
        .respond_with(ResponseTemplate::new(200).set_body_json(completion(&[
            descriptor(150.0),
            descriptor(150.0),
            descriptor(90.0),
        ])))
        .mount(&server)
        .await;
    let url = format!("{}/v1", server.uri());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_path_buf();
    let run = move |args: Vec<String>, key: bool| {
        let mut c = isolated::command(&d);
        c.args(&args);
        if key {
            c.env("OPENAI_API_KEY", KEY);
        }
        c.output().expect("runs")
    };
    let args = |extra: &[&str]| -> Vec<String> {
        let mut a: Vec<String> = [
            "plan",
            "A Ceramic Figurine",
            "--width-mm",
            "50",
            "--json",
            "--samples",
            "3",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let o = {
        let (run, a) = (run.clone(), args(&["--llm-base-url", &url]));
        tokio::task::spawn_blocking(move || run(a, true))
            .await
            .unwrap()
    };
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    let j = doc(&o);
    assert_eq!(j["source"], "llm");
    assert_eq!(j["mass_g"], 150.0);
    assert_eq!(j["samples_valid"], 3);
    let agreement = j["agreement"].as_array().unwrap();
    assert!(agreement
        .iter()
        .any(|a| a["field"] == "mass_g" && a["agreeing"] == 2));
    assert!(!out(&o).contains(KEY) && !err(&o).contains(KEY));
    // The answer is cached: a second run needs no server.
    let o = {
        let (run, a) = (
            run.clone(),
            args(&["--llm-base-url", "http://127.0.0.1:9/v1"]),
        );
        tokio::task::spawn_blocking(move || run(a, false))
            .await
            .unwrap()
    };
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    assert_eq!(doc(&o)["source"], "cache");
    // --refresh asks again; without the key the mock has no match (HTTP 404), exit 1.
    let o = {
        let (run, a) = (run.clone(), args(&["--llm-base-url", &url, "--refresh"]));
        tokio::task::spawn_blocking(move || run(a, false))
            .await
            .unwrap()
    };
    assert_eq!(o.status.code(), Some(1), "{}", out(&o));
    // grasp plans through the same path, with the LLM configured in deligrasp.toml.
    std::fs::write(
        dir.path().join("deligrasp.toml"),
        format!("[planner]\nbase_url = \"{url}\"\nmodel = \"mock\"\n"),
    )
    .unwrap();
    let o = {
        let run = run.clone();
        let a: Vec<String> = ["grasp", "glass ornament", "--width-mm", "50"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        tokio::task::spawn_blocking(move || run(a, true))
            .await
            .unwrap()
    };
    assert!(
        matches!(o.status.code(), Some(0) | Some(2)),
        "{}{}",
        out(&o),
        err(&o)
    );
    assert!(
        out(&o).contains("asked the LLM") && out(&o).contains("mass 150 g"),
        "{}",
        out(&o)
    );
}

// Saved answers (`--response-file`) are read through one capped reader: more than 1 MiB
// is refused naming the file and the cap, and an endless file ends at once.

fn plan_saved(dir: &Path, file: &str) -> Output {
    run_in(dir, &["plan", "raspberry", "--response-file", file])
}

fn ripeness_saved(dir: &Path, file: &str) -> Output {
    run_in(
        dir,
        &[
            "ripeness",
            "--item",
            "avocado",
            "--k",
            "65",
            "--k",
            "143",
            "--response-file",
            file,
        ],
    )
}

#[test]
fn a_response_file_over_1_mib_is_refused_naming_the_file_and_the_cap() {
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.txt");
    std::fs::write(&big, "mass: 5 g\n".repeat(110_000)).unwrap();
    let just_fits = dir.path().join("fits.txt");
    std::fs::write(&just_fits, vec![b' '; 1024 * 1024]).unwrap();
    for command in [plan_saved, ripeness_saved] {
        let out = command(dir.path(), big.to_str().unwrap());
        let e = err(&out);
        assert_eq!(out.status.code(), Some(1), "{e}");
        assert!(
            e.contains("--response-file") && e.contains("big.txt") && e.contains("1 MiB"),
            "{e}"
        );
        // 1 MiB exactly is read (and then found to hold no answer).
        let out = command(dir.path(), just_fits.to_str().unwrap());
        let e = err(&out);
        assert_eq!(out.status.code(), Some(1), "{e}");
        assert!(
            e.contains("could not be used") && !e.contains("1 MiB"),
            "{e}"
        );
    }
}

#[test]
fn an_endless_response_file_ends_with_the_cap_error() {
    let dir = tempfile::tempdir().unwrap();
    for command in [plan_saved, ripeness_saved] {
        let out = command(dir.path(), "/dev/zero");
        let e = err(&out);
        assert_eq!(out.status.code(), Some(1), "{e}");
        assert!(e.contains("/dev/zero") && e.contains("1 MiB"), "{e}");
    }
}

#[test]
fn the_cap_is_in_the_help() {
    let dir = tempfile::tempdir().unwrap();
    for args in [&["plan", "--help"][..], &["ripeness", "--help"]] {
        let out = run_in(dir.path(), args);
        let help = String::from_utf8_lossy(&out.stdout);
        assert!(help.contains("at most 1 MiB"), "{help}");
    }
}

#[test]
fn a_saved_answer_with_a_step_no_servo_can_make_is_refused_with_the_bound() {
    let dir = tempfile::tempdir().unwrap();
    for (written, shown) in [
        ("1e-30", "1e-30"),
        (
            "0.0000000000000000000000000000000000000049",
            "0.0000000000000000000000000000000000000049",
        ),
    ] {
        let saved = dir.path().join("tiny.txt");
        let text = std::fs::read_to_string(fixture("code_fence.txt"))
            .unwrap()
            .replace(
                "close an additional 2 mm",
                &format!("close an additional {written} mm"),
            );
        std::fs::write(&saved, text).unwrap();
        let o = run_in(
            dir.path(),
            &[
                "plan",
                "x",
                "--width-mm",
                "50",
                "--response-file",
                saved.to_str().unwrap(),
            ],
        );
        let e = err(&o);
        assert_eq!(o.status.code(), Some(1), "{}{e}", out(&o));
        assert!(
            e.contains("dx_mm") && e.contains("[0.47, 105) mm") && e.contains(shown),
            "{e}"
        );
        // The value read is printed short, whatever was written.
        assert!(e.lines().all(|l| l.len() < 400), "{e}");
    }
}

/// Planning's warnings reach the user of `grasp` as well as of `plan`: the library
/// returns them, the CLI prints them (the grasp still runs, from the seed).
#[test]
fn a_corrupt_property_cache_is_warned_about_by_grasp_and_plan() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache").join("deligrasp");
    std::fs::create_dir_all(&cache).unwrap();
    for args in [
        &["grasp", "raspberry", "--no-log"][..],
        &["plan", "raspberry"][..],
    ] {
        // Each run replaces the bad file when it stores its answer.
        std::fs::write(cache.join("properties.json"), "{not json").unwrap();
        let o = run_in(dir.path(), args);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", err(&o));
        // `grasp` warns on stderr; `plan` lists it with the plan on stdout.
        let shown = format!("{}{}", out(&o), err(&o));
        assert!(
            shown.contains("property cache") && shown.contains("not a valid cache file"),
            "{args:?}: {shown}"
        );
    }
}
