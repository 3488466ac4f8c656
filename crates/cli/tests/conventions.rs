//! The command-line conventions of docs/conventions.md section 1, end to end through the binary:
//! `list`, `show`, `run --json` (one object, the stable keys), `--set` errors that name the
//! key, unknown names, `--out` determinism (two runs give identical CSV bytes), `model`
//! input checks, and complete `--help` for every subcommand.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_heavylift")
}

fn run(args: &[&str]) -> Output {
    Command::new(bin())
        .args(args)
        .output()
        .expect("binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).expect("stdout is UTF-8")
}

fn stderr(o: &Output) -> String {
    String::from_utf8(o.stderr.clone()).expect("stderr is UTF-8")
}

/// A user error: non-zero exit, nothing on stdout, a message on stderr containing `needle`,
/// and never a panic.
fn assert_user_error(args: &[&str], needle: &str) {
    let o = run(args);
    let err = stderr(&o);
    assert!(!o.status.success(), "{args:?} succeeded");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    assert!(
        err.contains(needle),
        "{args:?}: stderr does not mention `{needle}`: {err}"
    );
    assert!(stdout(&o).trim().is_empty(), "{args:?} printed on stdout");
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("heavylift-cli-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn experiment_names() -> Vec<String> {
    let o = run(&["list"]);
    assert!(o.status.success());
    stdout(&o)
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .map(String::from)
        .collect()
}

#[test]
fn list_names_every_thesis_experiment_with_its_section() {
    let o = run(&["list"]);
    assert!(o.status.success());
    let text = stdout(&o);
    for name in [
        "representative-task",
        "friction-extraction",
        "force-impact",
        "endpoint-spiral",
        "aligned-insertion",
        "misaligned-insertion",
        "adept-joint-sinusoids",
        "adept-cartesian-square",
        "adept-friction-extraction",
        "adept-horizontal-impact",
        "adept-vertical-impact",
        "adept-chamfer-insertion",
        "adept-corner-settling",
        "adept-slot-sliding",
        "adept-two-lug-insertion",
    ] {
        let line = text
            .lines()
            .find(|l| l.split_whitespace().next() == Some(name))
            .unwrap_or_else(|| panic!("{name} not listed"));
        let section = line.split_whitespace().nth(1).unwrap_or("");
        assert!(
            section.starts_with(|c: char| c.is_ascii_digit()) || section == "App.",
            "{name}: no thesis section in `{line}`"
        );
    }
    // Names are kebab-case.
    for name in experiment_names() {
        assert!(
            name.chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-'),
            "{name} is not kebab-case"
        );
    }
}

#[test]
fn show_prints_the_toml_the_experiment_runs_on() {
    for name in experiment_names() {
        let o = run(&["show", &name]);
        assert!(o.status.success(), "show {name}: {}", stderr(&o));
        let table: toml::Table =
            toml::from_str(&stdout(&o)).unwrap_or_else(|e| panic!("show {name} is not TOML: {e}"));
        assert_eq!(
            table.get("name").and_then(|v| v.as_str()),
            Some(name.as_str())
        );
    }
    assert_user_error(&["show", "no-such-experiment"], "no-such-experiment");
}

#[test]
fn run_json_is_one_object_with_the_stable_keys_and_out_is_deterministic() {
    let a = temp_dir("a");
    let b = temp_dir("b");
    let mut results = Vec::new();
    for dir in [&a, &b] {
        let o = run(&[
            "run",
            "plant-contact-press",
            "--json",
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        // Exactly one JSON value on stdout, logs on stderr.
        let text = stdout(&o);
        let mut stream = serde_json::Deserializer::from_str(&text).into_iter::<Value>();
        let v = stream.next().expect("a JSON object").expect("valid JSON");
        assert!(
            stream.next().is_none(),
            "more than one JSON value on stdout"
        );
        assert_eq!(v["experiment"], "plant-contact-press");
        assert!(v["metrics"].is_object() && !v["metrics"].as_object().unwrap().is_empty());
        // `metrics` stays name -> number; `units` gives every metric's unit by the same name.
        let units = v["units"].as_object().expect("units object");
        for (k, m) in v["metrics"].as_object().unwrap() {
            assert!(m.is_number() || m.is_boolean(), "metric {k} = {m}");
            let u = units
                .get(k)
                .and_then(Value::as_str)
                .unwrap_or_else(|| panic!("metric {k} has no unit"));
            assert!(!u.is_empty(), "metric {k}: empty unit");
            assert_eq!(m.is_boolean(), u == "bool", "metric {k}: unit {u} for {m}");
        }
        assert_eq!(units.len(), v["metrics"].as_object().unwrap().len());
        assert_eq!(units["applied_force_n"], "N");
        assert_eq!(units["penetration_m"], "m");
        let checks = v["checks"].as_array().expect("checks array");
        assert!(!checks.is_empty());
        for c in checks {
            for key in ["name", "value", "limit", "pass"] {
                assert!(c.get(key).is_some(), "check without `{key}`: {c}");
            }
        }
        let all = checks.iter().all(|c| c["pass"] == true);
        assert_eq!(
            v["pass"], all,
            "`pass` is not the conjunction of the checks"
        );
        results.push(v);
    }
    assert_eq!(results[0], results[1], "two runs gave different JSON");
    let csvs = csv_files(&a);
    assert!(!csvs.is_empty(), "--out wrote no CSV");
    for name in csvs {
        let x = std::fs::read(a.join(&name)).unwrap();
        let y = std::fs::read(b.join(&name)).expect("same files in both runs");
        assert!(x == y, "{name} differs between two identical runs");
        // Header names carry units or frames, and every row has the header's width.
        let text = String::from_utf8(x).unwrap();
        let mut lines = text.lines();
        let width = lines.next().unwrap().split(',').count();
        assert!(width > 1);
        assert!(
            lines.all(|l| l.split(',').count() == width),
            "{name}: ragged rows"
        );
    }
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

fn csv_files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".csv"))
        .collect();
    v.sort();
    v
}

#[test]
fn bad_names_and_overrides_are_errors_that_name_the_culprit() {
    assert_user_error(
        &["run", "no-such-experiment", "--json"],
        "no-such-experiment",
    );
    assert_user_error(
        &[
            "run",
            "plant-contact-press",
            "--set",
            "no.such.key=1",
            "--json",
        ],
        "no.such.key",
    );
    assert_user_error(
        &["run", "plant-contact-press", "--set", "seed", "--json"],
        "seed",
    );
    // A value of the wrong type names the key.
    assert_user_error(
        &["run", "plant-contact-press", "--set", "seed=abc", "--json"],
        "seed",
    );
}

#[test]
fn model_rejects_bad_configurations_and_prints_the_documented_fields() {
    let o = run(&[
        "model",
        "heavy-lift-light",
        "--q",
        "0,-1.2,1.1,0.8,0.5,0.3",
        "--qd",
        "0.1,0,0,0,0,0",
        "--qdd",
        "0,0,0,0,0,0.2",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    for key in [
        "endpoint_pose",
        "jacobian_base",
        "jacobian_endpoint",
        "mass_matrix",
        "gravity_torque",
        "inverse_dynamics",
        "effective_inertia",
    ] {
        assert!(v.get(key).is_some(), "model --json lacks `{key}`");
    }
    assert_user_error(
        &["model", "heavy-lift-light", "--q", "0,1", "--json"],
        "--q",
    );
    assert_user_error(
        &[
            "model",
            "heavy-lift-light",
            "--q",
            "0,NaN,0,0,0,0",
            "--json",
        ],
        "finite",
    );
    assert_user_error(
        &["model", "no-such-robot", "--q", "0,0,0,0", "--json"],
        "no-such-robot",
    );
    let dir = temp_dir("robot");
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "name = \"bad\"\n[[joints]]\nkind = \"helical\"\n").unwrap();
    let o = run(&["model", bad.to_str().unwrap(), "--q", "0", "--json"]);
    assert!(!o.status.success());
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    assert!(stderr(&o).contains("bad.toml"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_subcommand_has_complete_help() {
    let o = run(&["--help"]);
    assert!(o.status.success());
    let top = stdout(&o);
    for sub in ["model", "list", "show", "run", "tune", "report"] {
        assert!(top.contains(sub), "top-level help does not list `{sub}`");
        let o = run(&[sub, "--help"]);
        assert!(o.status.success(), "{sub} --help failed");
        let text = stdout(&o);
        assert!(text.contains("Usage:"), "{sub} --help has no usage");
        assert!(text.lines().count() > 3, "{sub} --help is a stub");
    }
}
