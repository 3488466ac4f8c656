//! `heavylift report`: the page, the JSON and each experiment's folder are written; killing
//! the report midway leaves no file that looks complete but is truncated.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use heavylift_experiments::outcome::{is_known_unit, unit_implied_by_name};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_heavylift")
}

fn fast_experiments() -> Vec<String> {
    let out = Command::new(bin()).arg("list").output().expect("list runs");
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let names: Vec<String> = text
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .map(String::from)
        .collect();
    assert!(!names.is_empty(), "no experiments registered");
    names
        .into_iter()
        .filter(|n| n.starts_with("plant-"))
        .collect()
}

#[test]
fn report_writes_page_summary_and_folders() {
    let only = fast_experiments();
    assert!(
        !only.is_empty(),
        "the plant experiments are the fast ones this test uses"
    );
    let dir = std::env::temp_dir().join(format!("heavylift-report-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let status = Command::new(bin())
        .args(["report", "--jobs", "2", "--only", &only.join(","), "--out"])
        .arg(&dir)
        .status()
        .expect("report runs");
    // 0 (all passed) or 1 (a check failed) — both mean every experiment ran.
    assert!(
        matches!(status.code(), Some(0) | Some(1)),
        "exit {status:?}"
    );
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    assert!(html.trim_end().ends_with("</html>"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    for name in &only {
        assert!(
            html.contains(&format!("<section id=\"{name}\"")),
            "{name} section"
        );
        assert!(
            summary["experiments"][name]["metrics"].is_object(),
            "{name} in summary.json"
        );
        // Every metric has a known unit that agrees with its name (runtime-chosen units
        // such as a joint's N or N·m included).
        let metrics = summary["experiments"][name]["metrics"].as_object().unwrap();
        let units = summary["experiments"][name]["units"].as_object().unwrap();
        assert_eq!(metrics.len(), units.len(), "{name}: a metric without unit");
        for (k, u) in units {
            let u = u.as_str().unwrap();
            assert!(is_known_unit(u), "{name}.{k}: unknown unit {u}");
            if let Some(implied) = unit_implied_by_name(k) {
                assert_eq!(u, implied, "{name}.{k}");
            }
        }
        let folder = dir.join(name);
        assert!(folder.join("result.json").exists() && folder.join("config.toml").exists());
        let svgs = std::fs::read_dir(&folder)
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .path()
                    .extension()
                    .is_some_and(|x| x == "svg")
            })
            .count();
        let section = html
            .split(&format!("<section id=\"{name}\""))
            .nth(1)
            .unwrap()
            .split("</section>")
            .next()
            .unwrap();
        assert_eq!(
            section.matches(".svg\" alt=").count(),
            svgs,
            "{name}: every plot is shown (linked SVG)"
        );
        assert!(
            !section.contains("<svg"),
            "{name}: plots are linked, not inlined"
        );
        // Headline figures, folded metric table, linked CSVs.
        assert!(
            section.contains("class=\"headline\""),
            "{name}: headline table"
        );
        assert!(
            section.contains("<details class=\"all-metrics\">"),
            "{name}"
        );
        assert!(section.contains(".csv\">"), "{name}: CSV links");
    }
    assert!(summary["git_revision"].is_string() || summary["git_revision"].is_null());
    assert_eq!(summary["complete"], true);
    assert!(
        !html.contains("id=\"incomplete\""),
        "a complete report says it is incomplete"
    );
    assert!(html.contains("id=\"headline-table\""));
    let md = std::fs::read_to_string(dir.join("headline.md")).unwrap();
    assert!(
        md.contains("| plant-contact-press (") && md.contains("normal force error"),
        "{md}"
    );
    assert!(html.len() < 3_000_000, "index.html is {} bytes", html.len());
    // A second run replaces the first.
    let status = Command::new(bin())
        .args(["report", "--only", &only[0], "--out"])
        .arg(&dir)
        .status()
        .unwrap();
    assert!(matches!(status.code(), Some(0) | Some(1)));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["experiments"].as_object().unwrap().len(), 1);
    let _ = std::fs::remove_dir_all(&dir);
}

fn assert_complete_or_absent(dir: &Path) {
    for entry in walk(dir) {
        let name = entry.file_name().unwrap().to_string_lossy().to_string();
        if name.starts_with('.') && name.contains(".tmp-") {
            continue; // a temporary file, never mistaken for a result
        }
        let text = std::fs::read_to_string(&entry).unwrap_or_default();
        match entry.extension().and_then(|e| e.to_str()) {
            Some("json") => assert!(
                serde_json::from_str::<serde_json::Value>(&text).is_ok(),
                "{} truncated",
                entry.display()
            ),
            Some("svg") => assert!(
                text.trim_end().ends_with("</svg>"),
                "{} truncated",
                entry.display()
            ),
            Some("html") => assert!(
                text.trim_end().ends_with("</html>"),
                "{} truncated",
                entry.display()
            ),
            Some("csv") => {
                let mut lines = text.lines();
                let cols = lines.next().map(|h| h.split(',').count()).unwrap_or(0);
                assert!(text.ends_with('\n'), "{} truncated", entry.display());
                assert!(
                    lines.all(|l| l.split(',').count() == cols),
                    "{} ragged",
                    entry.display()
                );
            }
            Some("toml") => assert!(
                text.parse::<toml::Table>().is_ok(),
                "{} truncated",
                entry.display()
            ),
            _ => {}
        }
    }
}

fn walk(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                out.extend(walk(&p));
            } else {
                out.push(p);
            }
        }
    }
    out
}

#[test]
fn killing_the_report_leaves_no_truncated_file() {
    let dir = std::env::temp_dir().join(format!("heavylift-report-kill-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    for delay_ms in [300u64, 1500] {
        let mut child = Command::new(bin())
            .args(["report", "--jobs", "2", "--out"])
            .arg(&dir)
            .spawn()
            .expect("report starts");
        std::thread::sleep(Duration::from_millis(delay_ms));
        let _ = child.kill();
        let _ = child.wait();
        assert_complete_or_absent(&dir);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
