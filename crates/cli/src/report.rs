//! `heavylift report`: every experiment, side by side with the thesis, in one command.
//!
//! Runs the experiments in parallel (each deterministic), shows a progress bar per experiment
//! on a terminal (plain lines otherwise), and writes `DIR/index.html` (one self-contained
//! page, plots inline), `DIR/summary.json` and `DIR/NAME/` (each experiment's CSV series, SVG
//! plots, result and configuration). Every file is written to a temporary name and renamed.
//! Exit code: 0 when every experiment ran and passed its checks, 1 when any check failed,
//! 2 when any experiment errored.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use clap::Args;
use heavylift_experiments::output::{write_atomic, write_outcome};
use heavylift_experiments::thesis::thesis_section;
use heavylift_experiments::{registry, ExperimentConfig, ExperimentEntry, MetricValue, Outcome};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use serde_json::json;

/// Arguments of `heavylift report`.
#[derive(Args, Debug)]
pub struct ReportArgs {
    /// Output folder (index.html, summary.json, one folder per experiment).
    #[arg(long, default_value = "report")]
    pub out: PathBuf,
    /// Run only these experiments (comma separated names).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Parallel jobs (default: the number of cores).
    #[arg(long)]
    pub jobs: Option<usize>,
}

/// What happened to one experiment.
struct Entry {
    spec: &'static ExperimentEntry,
    config: Option<ExperimentConfig>,
    result: Result<Outcome, String>,
    wall_s: f64,
}

fn run_one(spec: &'static ExperimentEntry, bar: Option<ProgressBar>) -> Entry {
    let start = Instant::now();
    let config = match ExperimentConfig::parse(spec.name, spec.toml) {
        Ok(c) => c,
        Err(e) => {
            return Entry {
                spec,
                config: None,
                result: Err(e.to_string()),
                wall_s: 0.0,
            }
        }
    };
    let cfg = config.clone();
    let sink_bar = bar.clone();
    let result = std::panic::catch_unwind(move || {
        heavylift_experiments::progress::with_sink(
            move |f| {
                if let Some(b) = &sink_bar {
                    b.set_position((f * 1000.0) as u64);
                }
            },
            || (spec.run)(&cfg),
        )
    });
    let result = match result {
        Ok(Ok(o)) => Ok(o),
        Ok(Err(e)) => Err(e.to_string()),
        Err(p) => Err(format!(
            "panicked: {}",
            p.downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_default()
        )),
    };
    Entry {
        spec,
        config: Some(config),
        result,
        wall_s: start.elapsed().as_secs_f64(),
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn fmt_metric(v: &MetricValue) -> String {
    match v {
        MetricValue::Number(x) if x.is_finite() => {
            if x.abs() >= 1e4 || (x.abs() < 1e-3 && *x != 0.0) {
                format!("{x:.4e}")
            } else {
                format!("{x:.4}")
            }
        }
        MetricValue::Number(_) => "NaN".into(),
        MetricValue::Bool(b) => b.to_string(),
    }
}

fn section_html(e: &Entry, html: &mut String) {
    let spec = e.spec;
    let (status, class) = match &e.result {
        Ok(o) if o.pass() => ("passed", "pass"),
        Ok(_) => ("checks failed", "fail"),
        Err(_) => ("error", "error"),
    };
    let thesis = e
        .config
        .as_ref()
        .and_then(|c| thesis_section(c).ok())
        .unwrap_or_default();
    html.push_str(&format!(
        "<section id=\"{n}\" class=\"experiment\"><h2>{n} <span class=\"{class}\">{status}</span></h2>\n<p class=\"meta\">Thesis section {s}{figs} &middot; {t} &middot; {w:.1} s wall</p>\n",
        n = esc(spec.name),
        s = esc(spec.section),
        figs = if thesis.figures.is_empty() { String::new() } else { format!(", {}", esc(&thesis.figures)) },
        t = esc(spec.title),
        w = e.wall_s
    ));
    match &e.result {
        Err(msg) => html.push_str(&format!("<pre class=\"error\">{}</pre>\n", esc(msg))),
        Ok(o) => {
            html.push_str(
                "<table><tr><th>metric</th><th>heavylift</th><th>thesis</th><th>source</th></tr>\n",
            );
            for (k, v) in &o.metrics {
                let tv = thesis.values.iter().find(|t| &t.metric == k);
                let (tval, src) = match tv {
                    Some(t) => (
                        t.value
                            .map(|x| format!("{x} {}", t.unit))
                            .or_else(|| t.text.clone())
                            .unwrap_or_default(),
                        t.source.clone(),
                    ),
                    None => (String::new(), String::new()),
                };
                let value = match (v, o.unit(k)) {
                    (MetricValue::Number(_), Some(u)) => format!("{} {u}", fmt_metric(v)),
                    _ => fmt_metric(v),
                };
                html.push_str(&format!(
                    "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
                    esc(k),
                    esc(&value),
                    esc(&tval),
                    esc(&src)
                ));
            }
            html.push_str("</table>\n<h3>Checks</h3><ul class=\"checks\">\n");
            for c in &o.checks {
                html.push_str(&format!(
                    "<li class=\"{}\">{} &mdash; measured {}</li>\n",
                    if c.pass { "pass" } else { "fail" },
                    esc(&c.name),
                    esc(&fmt_metric(&c.value))
                ));
            }
            html.push_str("</ul>\n");
            if !o.notes.is_empty() {
                html.push_str("<h3>Notes</h3><ul>\n");
                for n in &o.notes {
                    html.push_str(&format!("<li>{}</li>\n", esc(n)));
                }
                html.push_str("</ul>\n");
            }
            for p in &o.plots {
                html.push_str(&format!(
                    "<figure class=\"plot\" data-file=\"{}\">{}<figcaption>{}</figcaption></figure>\n",
                    esc(&p.file),
                    strip_xml_decl(&p.svg),
                    esc(&p.caption)
                ));
            }
        }
    }
    html.push_str("</section>\n");
}

fn strip_xml_decl(svg: &str) -> &str {
    match svg.find("<svg") {
        Some(i) => &svg[i..],
        None => svg,
    }
}

fn write_report(dir: &Path, entries: &[Entry], total_s: f64) -> std::io::Result<()> {
    let (mut passed, mut failed, mut errored) = (0, 0, 0);
    for e in entries {
        match &e.result {
            Ok(o) if o.pass() => passed += 1,
            Ok(_) => failed += 1,
            Err(_) => errored += 1,
        }
    }
    let mut html = String::new();
    html.push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>heavylift report</title>\n<style>\nbody{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}\ntable{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #ccc;padding:3px 8px;text-align:left}\n.pass{color:#1a7f37}.fail{color:#b35900}.error{color:#c00}\nh2 span{font-size:0.6em;margin-left:0.5em}.meta{color:#555}\nfigure.plot{margin:1em 0}figure.plot svg{max-width:100%;height:auto;border:1px solid #eee}\nsection.experiment{border-top:2px solid #ddd;margin-top:2em}\n</style></head><body>\n");
    html.push_str(&format!(
        "<h1>heavylift report</h1>\n<p>heavylift {} &middot; revision {} &middot; {} experiments in {:.1} s</p>\n",
        env!("CARGO_PKG_VERSION"),
        esc(&git_revision().unwrap_or_else(|| "unknown".into())),
        entries.len(),
        total_s
    ));
    html.push_str(&format!(
        "<table id=\"summary\"><tr><th>passed</th><th>checks failed</th><th>errors</th></tr><tr><td class=\"pass\">{passed}</td><td class=\"fail\">{failed}</td><td class=\"error\">{errored}</td></tr></table>\n"
    ));
    html.push_str("<table><tr><th>experiment</th><th>section</th><th>status</th><th>checks</th><th>wall (s)</th></tr>\n");
    for e in entries {
        let (status, checks) = match &e.result {
            Ok(o) => (
                if o.pass() {
                    "<span class=\"pass\">pass</span>"
                } else {
                    "<span class=\"fail\">fail</span>"
                },
                format!(
                    "{}/{}",
                    o.checks.iter().filter(|c| c.pass).count(),
                    o.checks.len()
                ),
            ),
            Err(_) => ("<span class=\"error\">error</span>", "-".into()),
        };
        html.push_str(&format!(
            "<tr><td><a href=\"#{n}\">{n}</a></td><td>{}</td><td>{status}</td><td>{checks}</td><td>{:.1}</td></tr>\n",
            esc(e.spec.section),
            e.wall_s,
            n = esc(e.spec.name)
        ));
    }
    html.push_str("</table>\n");
    for e in entries {
        section_html(e, &mut html);
    }
    html.push_str("</body></html>\n");

    let mut summary = serde_json::Map::new();
    for e in entries {
        let v = match &e.result {
            Ok(o) => {
                let mut j = o.to_json();
                j["wall_s"] = json!(e.wall_s);
                j
            }
            Err(msg) => {
                json!({"experiment": e.spec.name, "error": msg, "pass": false, "wall_s": e.wall_s})
            }
        };
        summary.insert(e.spec.name.to_string(), v);
    }
    let summary = json!({
        "tool": "heavylift",
        "version": env!("CARGO_PKG_VERSION"),
        "git_revision": git_revision(),
        "total_wall_s": total_s,
        "passed": passed, "failed": failed, "errors": errored,
        "experiments": summary,
    });
    for e in entries {
        if let (Ok(o), Some(c)) = (&e.result, &e.config) {
            write_outcome(&dir.join(e.spec.name), o, c)?;
        }
    }
    write_atomic(
        &dir.join("summary.json"),
        serde_json::to_string_pretty(&summary)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    // index.html last: its presence means the report is complete.
    write_atomic(&dir.join("index.html"), html.as_bytes())
}

fn git_revision() -> Option<String> {
    let out = std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// Run `heavylift report`.
pub fn run(args: &ReportArgs) -> Result<ExitCode, String> {
    let all = registry();
    let selected: Vec<&'static ExperimentEntry> = if args.only.is_empty() {
        all.iter().collect()
    } else {
        let mut v = Vec::new();
        for name in &args.only {
            v.push(heavylift_experiments::find(name).map_err(|e| e.to_string())?);
        }
        v
    };
    if selected.is_empty() {
        return Err("no experiments registered".into());
    }
    let jobs = args
        .jobs
        .unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
        })
        .clamp(1, 64);
    let terminal = std::io::stderr().is_terminal();
    let multi = MultiProgress::new();
    let style = ProgressStyle::with_template("{prefix:>28} [{bar:30}] {percent:>3}% {elapsed}")
        .map_err(|e| e.to_string())?
        .progress_chars("=> ");
    let start = Instant::now();
    let queue: Arc<Mutex<Vec<(usize, &'static ExperimentEntry)>>> = Arc::new(Mutex::new(
        selected.iter().copied().enumerate().rev().collect(),
    ));
    let results: Arc<Mutex<BTreeMap<usize, Entry>>> = Arc::new(Mutex::new(BTreeMap::new()));
    std::thread::scope(|s| {
        for _ in 0..jobs.min(selected.len()) {
            let queue = Arc::clone(&queue);
            let results = Arc::clone(&results);
            let multi = &multi;
            let style = &style;
            s.spawn(move || loop {
                let next = queue.lock().ok().and_then(|mut q| q.pop());
                let Some((i, spec)) = next else { break };
                let bar = terminal.then(|| {
                    let b = multi.add(ProgressBar::new(1000));
                    b.set_style(style.clone());
                    b.set_prefix(spec.name);
                    b
                });
                if !terminal {
                    eprintln!("report: running {}", spec.name);
                }
                let entry = run_one(spec, bar.clone());
                let status = match &entry.result {
                    Ok(o) if o.pass() => "passed".to_string(),
                    Ok(_) => "checks failed".to_string(),
                    Err(e) => format!("error: {e}"),
                };
                match &bar {
                    Some(b) => b.finish_with_message(status),
                    None => eprintln!("report: {} {} ({:.1} s)", spec.name, status, entry.wall_s),
                }
                if let Ok(mut r) = results.lock() {
                    r.insert(i, entry);
                }
            });
        }
    });
    let entries: Vec<Entry> = match Arc::try_unwrap(results) {
        Ok(m) => m
            .into_inner()
            .map_err(|_| "internal error: poisoned results".to_string())?
            .into_values()
            .collect(),
        Err(_) => return Err("internal error: results still shared".into()),
    };
    let total = start.elapsed().as_secs_f64();
    write_report(&args.out, &entries, total)
        .map_err(|e| format!("writing {}: {e}", args.out.display()))?;
    let errors = entries.iter().filter(|e| e.result.is_err()).count();
    let failed = entries
        .iter()
        .filter(|e| matches!(&e.result, Ok(o) if !o.pass()))
        .count();
    eprintln!(
        "report: {} experiments, {} passed, {} failed checks, {} errors, {:.1} s -> {}",
        entries.len(),
        entries.len() - errors - failed,
        failed,
        errors,
        total,
        args.out.join("index.html").display()
    );
    Ok(if errors > 0 {
        ExitCode::from(2)
    } else if failed > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
