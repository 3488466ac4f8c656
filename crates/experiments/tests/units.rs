//! Every metric declares its unit where it is recorded: each `.metric(name, value, unit)`
//! call in the experiments' source names a known unit that agrees with the unit token in the
//! metric's name (`_m` → `m`, `_pct` → `%`, ...). Units computed at run time (a joint's `N` or
//! `N·m`) are checked by `Outcome::unit_problems` in the tests that run the experiments.

use std::path::{Path, PathBuf};

use heavylift_experiments::outcome::{is_known_unit, unit_implied_by_name, UNITS};
use heavylift_experiments::Outcome;

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("source folder") {
        let p = e.expect("entry").path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The top-level, comma-separated arguments of every `.metric(` call in `text`, with the
/// line it starts on. String literals are skipped so commas and brackets inside them do not
/// count.
fn metric_calls(text: &str) -> Vec<(usize, Vec<String>)> {
    let bytes: Vec<char> = text.chars().collect();
    let needle: Vec<char> = ".metric(".chars().collect();
    let mut calls = Vec::new();
    let mut i = 0;
    while i + needle.len() <= bytes.len() {
        if bytes[i..i + needle.len()] != needle[..] {
            i += 1;
            continue;
        }
        let line = bytes[..i].iter().filter(|c| **c == '\n').count() + 1;
        let mut p = i + needle.len();
        let (mut depth, mut in_str) = (1, false);
        let mut args = Vec::new();
        let mut cur = String::new();
        while p < bytes.len() {
            let c = bytes[p];
            if in_str {
                if c == '\\' {
                    cur.push(c);
                    p += 1;
                    cur.push(bytes[p]);
                    p += 1;
                    continue;
                }
                if c == '"' {
                    in_str = false;
                }
            } else {
                match c {
                    '"' => in_str = true,
                    '(' | '[' | '{' => depth += 1,
                    ')' | ']' | '}' => {
                        depth -= 1;
                        if depth == 0 {
                            break;
                        }
                    }
                    ',' if depth == 1 => {
                        args.push(cur.trim().to_string());
                        cur.clear();
                        p += 1;
                        continue;
                    }
                    _ => {}
                }
            }
            cur.push(c);
            p += 1;
        }
        if !cur.trim().is_empty() {
            args.push(cur.trim().to_string());
        }
        calls.push((line, args));
        i = p;
    }
    calls
}

/// The literal text of a name argument (`"a_m"` or `format!("b_{x}_n", ...)`), placeholders
/// removed; `None` when the name is computed otherwise.
fn name_template(arg: &str) -> Option<String> {
    let s = arg.strip_prefix("format!(").unwrap_or(arg);
    let s = s.strip_prefix('"')?;
    let end = s.find('"')?;
    let mut out = String::new();
    let mut depth = 0;
    for c in s[..end].chars() {
        match c {
            '{' => {
                depth += 1;
                out.push(' ');
            }
            '}' => depth -= 1,
            _ if depth == 0 => out.push(c),
            _ => {}
        }
    }
    Some(out)
}

#[test]
fn every_metric_call_declares_a_known_unit_that_agrees_with_its_name() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/experiments");
    let mut files = Vec::new();
    sources(&root, &mut files);
    files.sort();
    let mut problems = Vec::new();
    let mut literal_units = 0;
    let mut total = 0;
    for f in &files {
        let text = std::fs::read_to_string(f).expect("read source");
        let rel = f.strip_prefix(&root).unwrap().display().to_string();
        for (line, args) in metric_calls(&text) {
            total += 1;
            if args.len() != 3 {
                problems.push(format!("{rel}:{line}: {} arguments", args.len()));
                continue;
            }
            let unit_arg = &args[2];
            let Some(unit) = unit_arg.strip_prefix('"').and_then(|u| u.strip_suffix('"')) else {
                continue; // computed per joint: checked at run time by unit_problems
            };
            literal_units += 1;
            if !is_known_unit(unit) {
                problems.push(format!("{rel}:{line}: unknown unit `{unit}`"));
            }
            if let Some(name) = name_template(&args[0]) {
                if let Some(implied) = unit_implied_by_name(&name) {
                    if implied != unit {
                        problems.push(format!(
                            "{rel}:{line}: `{}` declares `{unit}` but its name says `{implied}`",
                            args[0]
                        ));
                    }
                }
            }
        }
    }
    assert!(
        total > 300,
        "found only {total} metric calls: the scan is broken"
    );
    assert!(literal_units > 280, "{literal_units} literal units");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_unit_list_is_unique_and_described() {
    for (i, (u, meaning)) in UNITS.iter().enumerate() {
        assert!(!u.is_empty() && !meaning.is_empty());
        assert!(UNITS[..i].iter().all(|(v, _)| v != u), "`{u}` listed twice");
    }
}

#[test]
fn names_imply_units_by_their_last_unit_token() {
    for (name, unit) in [
        ("max_tracking_error_m.compensated", Some("m")),
        ("trials.peak_contact_force_n_max", Some("N")),
        ("fit_error_nm_mean.j4", Some("N·m")),
        ("range_velocity_max_rad_s.j5", Some("rad/s")),
        ("identified_stiffness_n_per_m", Some("N/m")),
        ("identified_damping_n_s_per_m", Some("N·s/m")),
        (
            "sea.rms_apparent_gravity_magnitude_change_m_s2",
            Some("m/s²"),
        ),
        ("covered_area_m2.lugs", Some("m²")),
        ("torque_disturbance_compensated_pct.j3", Some("%")),
        ("max_tracking_error_time_s.pd", Some("s")),
        ("drift_per_s", Some("1/s")),
        ("j1.positive.a3_deg", Some("deg")),
        ("alpha2.j4", None),
        ("trials.count", None),
        ("steady_force_ratio", None),
    ] {
        assert_eq!(unit_implied_by_name(name), unit, "{name}");
    }
}

#[test]
fn unit_problems_names_a_unit_that_contradicts_the_name_or_is_unknown() {
    let mut o = Outcome::new("x");
    o.metric("settling_time_s", 1.0, "s");
    o.metric("ratio", 0.5, "1");
    o.flag("passed", true);
    assert!(o.unit_problems().is_empty(), "{:?}", o.unit_problems());
    o.metric("peak_force_n", 3.0, "m");
    o.metric("gain", 2.0, "furlong");
    let p = o.unit_problems();
    assert_eq!(p.len(), 2, "{p:?}");
    assert!(
        p[0].contains("furlong") && p[1].contains("peak_force_n"),
        "{p:?}"
    );
    let json = o.to_json();
    assert_eq!(json["units"]["settling_time_s"], "s");
    assert_eq!(json["units"]["passed"], "bool");
    assert_eq!(json["metrics"]["settling_time_s"], 1.0);
}
