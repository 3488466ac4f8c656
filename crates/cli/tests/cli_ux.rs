//! The CLI as a script or a person meets it: exit codes, "did you mean", `--json` as the
//! only JSON, every `--help` and README example runs, completions and man page, and the
//! input and file problems of issue #14 item 8 (tiny time steps, huge values, device files,
//! duplicate names, `--jobs 0`, an unwritable `--out`, a closed pipe, an interrupted report).

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_heavylift")
}

fn run_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(bin())
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .output()
        .expect("binary runs")
}

fn run(args: &[&str]) -> Output {
    run_in(&std::env::temp_dir(), args)
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("heavylift-ux-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn assert_error(args: &[&str], needle: &str) {
    let o = run(args);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    assert!(err.contains(needle), "{args:?}: no `{needle}` in: {err}");
}

#[test]
fn run_exits_1_when_a_check_fails_and_0_when_all_pass() {
    let ok = run(&["run", "plant-contact-press", "--json"]);
    assert_eq!(ok.status.code(), Some(0), "{}", text(&ok.stderr));
    let failing = run(&[
        "run",
        "plant-contact-press",
        "--json",
        "--set",
        "checks.normal_force_tolerance_pct=1e-12",
    ]);
    assert_eq!(failing.status.code(), Some(1), "{}", text(&failing.stderr));
    let v: serde_json::Value = serde_json::from_slice(&failing.stdout).unwrap();
    assert_eq!(v["pass"], false);
}

#[test]
fn mistyped_names_get_a_suggestion() {
    assert_error(&["run", "force-imapct"], "did you mean `force-impact`?");
    assert_error(&["show", "ship-motoin"], "did you mean `ship-motion`?");
    assert_error(
        &["model", "heavy-lift-lite"],
        "did you mean `heavy-lift-light`?",
    );
    assert_error(
        &[
            "run",
            "plant-contact-press",
            "--set",
            "contact.stiffness=1e6",
        ],
        "did you mean `contact.stiffness_n_per_m`?",
    );
    assert_error(
        &["report", "--only", "plant-contact-pres", "--out", "/tmp/x"],
        "did you mean `plant-contact-press`?",
    );
}

#[test]
fn json_only_with_json() {
    let human = run(&["model", "heavy-lift-light"]);
    assert!(human.status.success());
    let out = text(&human.stdout);
    assert!(serde_json::from_str::<serde_json::Value>(&out).is_err());
    assert!(
        out.contains("singularity measure") && out.contains("mass matrix"),
        "{out}"
    );
    let json = run(&["model", "heavy-lift-light", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).expect("--json is JSON");
    assert!(v["mass_matrix"].is_array());
    let run_text = run(&["run", "plant-contact-press"]);
    assert!(serde_json::from_slice::<serde_json::Value>(&run_text.stdout).is_err());
    assert!(text(&run_text.stdout).contains("applied_force_n"));
}

#[test]
fn model_without_q_is_not_singular_and_a_singular_q_is_named() {
    for robot in ["heavy-lift-light", "heavy-lift-heavy", "adept-one"] {
        let o = run(&["model", robot, "--json"]);
        assert!(o.status.success(), "{robot}");
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["near_singularity"], false, "{robot}");
        let ci = v["cartesian_inertia"]
            .as_array()
            .expect("Cartesian inertia");
        for (i, row) in ci.iter().enumerate() {
            let d = row[i].as_f64().unwrap();
            assert!(
                d > 0.0 && d < 1e6,
                "{robot}: Cartesian inertia diagonal {d}"
            );
        }
    }
    // q5 = 0: the heavy-lift wrist singularity.
    let o = run(&[
        "model",
        "heavy-lift-light",
        "--q",
        "0,-1.2,1.1,0.8,0,0.3",
        "--json",
    ]);
    assert!(o.status.success());
    assert!(text(&o.stderr).contains("near a singularity"));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["near_singularity"], true);
    assert!(
        v.get("cartesian_inertia").is_none(),
        "1e17 inertias printed"
    );
}

/// The `Examples:` lines of a `--help` text, as argument lists (redirections dropped).
fn help_examples(help: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut in_examples = false;
    for line in help.lines() {
        if line.trim_end().ends_with("Examples:") || line.trim_end().ends_with("Example:") {
            in_examples = true;
            continue;
        }
        if in_examples {
            let l = line.trim();
            let Some(rest) = l.strip_prefix("heavylift ") else {
                in_examples = !l.is_empty() && line.starts_with(' ');
                continue;
            };
            let cmd = rest.split(['>', '|']).next().unwrap_or("");
            let cmd = cmd.split("&&").next().unwrap_or("");
            out.push(cmd.split_whitespace().map(String::from).collect());
        }
    }
    out
}

fn subcommands() -> Vec<Vec<String>> {
    let mut v: Vec<Vec<String>> = vec![vec![]];
    for s in [
        "model",
        "list",
        "show",
        "run",
        "report",
        "tune",
        "bench",
        "sweep",
        "station",
        "replay",
        "completions",
        "manpage",
    ] {
        v.push(vec![s.into()]);
    }
    let tune = text(&run(&["tune", "--help"]).stdout);
    let mut in_cmds = false;
    for line in tune.lines() {
        if line.starts_with("Commands:") {
            in_cmds = true;
            continue;
        }
        if in_cmds {
            match line.split_whitespace().next() {
                // A command line is indented two spaces (a wrapped description, more).
                Some(name)
                    if line.starts_with("  ")
                        && !line.starts_with("   ")
                        && name.chars().all(|c| c.is_ascii_lowercase() || c == '-')
                        && name != "help" =>
                {
                    v.push(vec!["tune".into(), name.into()])
                }
                _ if line.trim().is_empty() => in_cmds = false,
                _ => {}
            }
        }
    }
    v
}

/// `station` and `replay` serve a page until stopped: their examples are checked by parsing
/// (`--help` after the example's arguments), not by running them.
fn is_server(args: &[&str]) -> bool {
    matches!(args.first(), Some(&"station") | Some(&"replay"))
}

#[test]
fn every_help_example_runs() {
    let dir = temp_dir("help");
    let readme = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../README.md");
    let mut ran = 0;
    for sub in subcommands() {
        let mut args: Vec<&str> = sub.iter().map(String::as_str).collect();
        args.push("--help");
        let o = run(&args);
        assert!(o.status.success(), "{args:?}");
        for ex in help_examples(&text(&o.stdout)) {
            // A copy of the README for `report --readme README.md`.
            std::fs::copy(&readme, dir.join("README.md")).unwrap();
            let mut a: Vec<&str> = ex.iter().map(String::as_str).collect();
            if is_server(&a) {
                a.push("--help");
            }
            let r = run_in(&dir, &a);
            let err = text(&r.stderr);
            assert!(
                matches!(r.status.code(), Some(0) | Some(1)),
                "`heavylift {}` exited {:?}: {err}",
                ex.join(" "),
                r.status.code()
            );
            ran += 1;
        }
    }
    assert!(ran >= 8, "only {ran} examples found");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_readme_command_runs() {
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../README.md"))
            .unwrap();
    let dir = temp_dir("readme");
    let mut ran = 0;
    for line in readme.lines() {
        let Some(rest) = line.trim().strip_prefix("cargo run --release -- ") else {
            continue;
        };
        let cmd = rest.split('#').next().unwrap_or("");
        let cmd = cmd.split(['>', '|']).next().unwrap_or("").trim();
        let mut args: Vec<&str> = cmd.split_whitespace().collect();
        if args == ["report"] {
            continue; // the main job: .ci/run runs exactly this command
        }
        if is_server(&args) {
            args.push("--help"); // a server runs until stopped: check its arguments parse
        }
        let r = run_in(&dir, &args);
        assert!(
            matches!(r.status.code(), Some(0) | Some(1)),
            "README `{cmd}` exited {:?}: {}",
            r.status.code(),
            text(&r.stderr)
        );
        ran += 1;
    }
    assert!(ran >= 4, "only {ran} README commands found");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn completions_and_man_page() {
    for shell in ["bash", "zsh", "fish"] {
        let o = run(&["completions", shell]);
        assert!(o.status.success());
        assert!(text(&o.stdout).contains("report"), "{shell}");
    }
    let man = run(&["manpage"]);
    assert!(man.status.success());
    assert!(text(&man.stdout).starts_with(".ie") || text(&man.stdout).contains(".TH heavylift"));
}

#[test]
fn bad_inputs_are_refused_with_a_message() {
    assert_error(
        &[
            "run",
            "plant-contact-press",
            "--set",
            "timing.physics_dt_s=1e-9",
        ],
        "timing.physics_dt_s",
    );
    assert_error(
        &[
            "run",
            "plant-contact-press",
            "--set",
            "contact.stiffness_n_per_m=1e308",
        ],
        "magnitude",
    );
    assert_error(&["model", "/dev/zero"], "not a regular file");
    let o = run(&["report", "--jobs", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("--jobs"));
    // An --out that cannot be a folder fails before the run, not after it.
    let file = temp_dir("outfile").join("a-file");
    std::fs::write(&file, "x").unwrap();
    let t = Instant::now();
    assert_error(
        &[
            "report",
            "--only",
            "plant-contact-press",
            "--out",
            file.to_str().unwrap(),
        ],
        "--out",
    );
    assert_error(
        &[
            "run",
            "plant-contact-press",
            "--out",
            file.to_str().unwrap(),
        ],
        "--out",
    );
    assert!(t.elapsed() < Duration::from_secs(5), "the run went first");
}

#[test]
fn a_closed_pipe_ends_quietly() {
    use std::io::Read;
    for args in [
        vec!["model", "heavy-lift-light", "--urdf"],
        vec!["show", "ship-motion"],
    ] {
        let mut child = Command::new(bin())
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut out = child.stdout.take().unwrap();
        let mut first = [0u8; 16];
        out.read_exact(&mut first).unwrap();
        drop(out); // like `| head -c 16`
        let mut err = String::new();
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        let status = child.wait().unwrap();
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(status.code().is_some(), "{args:?} died of a signal");
    }
}

#[test]
fn report_runs_a_name_given_twice_once() {
    let dir = temp_dir("twice");
    let o = run(&[
        "report",
        "--only",
        "plant-contact-press,plant-contact-press",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        matches!(o.status.code(), Some(0) | Some(1)),
        "{}",
        text(&o.stderr)
    );
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    assert_eq!(
        html.matches("<section id=\"plant-contact-press\"").count(),
        1
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(unix)]
#[test]
fn an_interrupted_report_keeps_what_finished_and_says_it_is_incomplete() {
    let dir = temp_dir("sigterm");
    let mut child = Command::new(bin())
        .args([
            "report",
            "--jobs",
            "1",
            "--only",
            "plant-contact-press,ship-motion",
            "--out",
        ])
        .arg(&dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Each experiment's files are written as soon as it finishes.
    let t = Instant::now();
    while !dir.join("plant-contact-press/result.json").exists() {
        assert!(
            t.elapsed() < Duration::from_secs(300),
            "first experiment never written"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    std::thread::sleep(Duration::from_millis(300));
    let pid = child.id().to_string();
    assert!(Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .unwrap()
        .success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{status:?}");
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    assert!(html.contains("id=\"incomplete\"") && html.contains("interrupted"));
    assert!(html.contains("<section id=\"plant-contact-press\""));
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .flat_map(|e| {
            if e.path().is_dir() {
                std::fs::read_dir(e.path())
                    .unwrap()
                    .flatten()
                    .collect::<Vec<_>>()
            } else {
                vec![e]
            }
        })
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
