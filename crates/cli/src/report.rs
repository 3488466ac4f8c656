//! `heavylift report`: every experiment, side by side with the thesis, in one command.
//!
//! Runs the experiments in parallel (each deterministic), shows a progress bar per experiment
//! on a terminal (plain lines otherwise), and writes, as each experiment finishes,
//! `DIR/NAME/` (its CSV series, SVG plots, `result.json`, `config.toml`) and a fresh
//! `DIR/index.html` and `DIR/summary.json`. The page opens with the headline table (the
//! figures each experiment declares in its `[[headline]]` TOML entries, beside the thesis),
//! then one section per experiment: headline figures, checks, the metrics the thesis states,
//! notes, the plots (linked SVG files), and, folded, every metric, the per-trial results and
//! the CSV files. Until the last experiment is done, and when the run is interrupted
//! (SIGINT/SIGTERM: temporary files are removed), the page says it is incomplete.
//! `DIR/headline.md` is the headline table as Markdown; `--readme README.md` writes it into
//! the README's generated block.
//!
//! The HTML comes from a minijinja template (`report.html`, auto-escaped); numbers are shown
//! with [`heavylift_experiments::display`]'s rules. Exit code: 0 when every experiment ran
//! and passed its checks, 1 when any check failed, 2 when any experiment errored.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use clap::Args;
use heavylift_experiments::display;
use heavylift_experiments::headline::{self, Status};
use heavylift_experiments::output::{write_atomic, write_outcome};
use heavylift_experiments::thesis::thesis_section;
use heavylift_experiments::{registry, ExperimentConfig, ExperimentEntry, MetricValue, Outcome};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use serde::Serialize;
use serde_json::{json, Value};

/// Arguments of `heavylift report`.
#[derive(Args, Debug)]
#[command(
    after_help = "Exit code: 0 when every experiment passed its checks, 1 when a check failed, 2 when an
experiment errored. `heavylift report` runs everything (a minute or two on 2 cores); after it,
`heavylift report --readme README.md` also rewrites the README's results table.

Examples:
  heavylift report --only plant-contact-press --out report-press
  heavylift report --only plant-contact-press,plant-friction-breakaway --jobs 2 --quiet"
)]
pub struct ReportArgs {
    /// Output folder (index.html, summary.json, headline.md, one folder per experiment).
    #[arg(long, default_value = "report")]
    pub out: PathBuf,
    /// Run only these experiments (comma separated names; a name given twice runs once).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Parallel jobs, 1-256 (default: the number of cores).
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=256))]
    pub jobs: Option<u16>,
    /// After a complete run, rewrite the headline block of this README (between its
    /// `<!-- headline:begin` and `<!-- headline:end -->` markers) with the new table.
    #[arg(long, value_name = "README")]
    pub readme: Option<PathBuf>,
}

/// What happened to one experiment, kept for the page once its files are written (the
/// series' rows are dropped: they live in the CSV files).
struct Entry {
    spec: &'static ExperimentEntry,
    config: Option<ExperimentConfig>,
    result: Result<Outcome, String>,
    wall_s: f64,
    /// (file, rows, columns) of each series.
    series: Vec<(String, usize, Vec<String>)>,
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
                series: Vec::new(),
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
            || heavylift_experiments::plot::with_palette(|| (spec.run)(&cfg)),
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
        series: Vec::new(),
    }
}

// ------------------------------------------------------------------------- page context

#[derive(Serialize)]
struct HeadlineCtx {
    experiment: String,
    section: String,
    label: String,
    value: String,
    thesis: String,
    source: String,
    status: &'static str,
    class: &'static str,
    first: bool,
    span: usize,
}

fn status_class(s: Status) -> &'static str {
    match s {
        Status::Pass => "pass",
        Status::Fail => "fail",
        Status::NotChecked => "muted",
        Status::Missing => "error",
    }
}

fn headline_rows(e: &Entry) -> Vec<headline::Row> {
    let Some(config) = &e.config else {
        return Vec::new();
    };
    headline::rows(e.spec, config, e.result.as_ref().ok()).unwrap_or_default()
}

fn headline_ctx(rows: &[headline::Row]) -> Vec<HeadlineCtx> {
    let mut out: Vec<HeadlineCtx> = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        let first = i == 0 || rows[i - 1].experiment != r.experiment;
        let span = if first {
            rows[i..]
                .iter()
                .take_while(|x| x.experiment == r.experiment)
                .count()
        } else {
            0
        };
        out.push(HeadlineCtx {
            experiment: r.experiment.clone(),
            section: r.section.clone(),
            label: r.label.clone(),
            value: r.value.clone(),
            thesis: r.thesis.clone(),
            source: r.source.clone(),
            status: r.status.word(),
            class: status_class(r.status),
            first,
            span,
        });
    }
    out
}

/// The unit of the metric a check is about (its first token), for showing the measured value.
fn check_unit(o: &Outcome, check: &str) -> &'static str {
    let first = check
        .trim_start_matches('|')
        .split(|c: char| c.is_whitespace() || c == '|')
        .next()
        .unwrap_or("");
    o.unit(first).unwrap_or("")
}

/// `trials.N.field` metrics as a table: the fields (with units) and one row per trial.
fn trials_table(o: &Outcome) -> Option<(Vec<String>, Vec<Vec<String>>)> {
    let mut fields: Vec<(String, &'static str)> = Vec::new();
    let mut by_trial: BTreeMap<u64, BTreeMap<String, String>> = BTreeMap::new();
    for (k, v) in &o.metrics {
        let Some(rest) = k.strip_prefix("trials.") else {
            continue;
        };
        let Some((idx, field)) = rest.split_once('.') else {
            continue;
        };
        let Ok(idx) = idx.parse::<u64>() else {
            continue;
        };
        let unit = o.unit(k).unwrap_or("");
        if !fields.iter().any(|(f, _)| f == field) {
            fields.push((field.to_string(), unit));
        }
        by_trial
            .entry(idx)
            .or_default()
            .insert(field.to_string(), display::value(v, unit));
    }
    if by_trial.is_empty() {
        return None;
    }
    let columns = fields
        .iter()
        .map(|(f, u)| match *u {
            "" | "1" | "bool" | "count" | "index" => f.clone(),
            u => format!("{f} ({u})"),
        })
        .collect();
    let rows = by_trial
        .into_iter()
        .map(|(i, vals)| {
            let mut row = vec![i.to_string()];
            row.extend(
                fields
                    .iter()
                    .map(|(f, _)| vals.get(f).cloned().unwrap_or_else(|| "—".into())),
            );
            row
        })
        .collect();
    Some((columns, rows))
}

fn is_trial_metric(k: &str) -> bool {
    k.strip_prefix("trials.")
        .and_then(|r| r.split_once('.'))
        .is_some_and(|(i, _)| i.parse::<u64>().is_ok())
}

fn experiment_ctx(e: &Entry) -> Value {
    let spec = e.spec;
    let thesis = e
        .config
        .as_ref()
        .and_then(|c| thesis_section(c).ok())
        .unwrap_or_default();
    let (status, class) = match &e.result {
        Ok(o) if o.pass() => ("passed", "pass"),
        Ok(_) => ("checks failed", "fail"),
        Err(_) => ("error", "error"),
    };
    let mut ctx = json!({
        "name": spec.name,
        "section": spec.section,
        "title": spec.title,
        "figures": thesis.figures,
        "status": status,
        "class": class,
        "wall": format!("{:.1}", e.wall_s),
        "checks_passed": 0,
        "checks_total": 0,
    });
    let o = match &e.result {
        Err(msg) => {
            ctx["error"] = json!(msg);
            return ctx;
        }
        Ok(o) => o,
    };
    ctx["checks_passed"] = json!(o.checks.iter().filter(|c| c.pass).count());
    ctx["checks_total"] = json!(o.checks.len());
    ctx["headline"] = json!(headline_ctx(&headline_rows(e)));
    ctx["checks"] = o
        .checks
        .iter()
        .map(|c| {
            json!({
                "name": c.name,
                "pass": c.pass,
                "value": display::with_unit(&c.value, check_unit(o, &c.name)),
            })
        })
        .collect();
    ctx["compared"] = thesis
        .values
        .iter()
        .map(|t| {
            let value = match (o.metrics.get(&t.metric), o.unit(&t.metric)) {
                (Some(v), Some(u)) => display::with_unit(v, u),
                _ => "—".into(),
            };
            let tv = match (t.value, &t.text) {
                (Some(x), _) => display::with_unit(&MetricValue::Number(x), &t.unit),
                (None, Some(text)) => text.clone(),
                (None, None) => String::new(),
            };
            json!({"metric": t.metric, "value": value, "thesis": tv, "source": t.source})
        })
        .collect();
    ctx["notes"] = json!(o.notes);
    ctx["plots"] = o
        .plots
        .iter()
        .map(|p| json!({"file": p.file, "caption": p.caption}))
        .collect();
    ctx["metrics"] = o
        .metrics
        .iter()
        .filter(|(k, _)| !is_trial_metric(k))
        .map(|(k, v)| {
            let unit = o.unit(k).unwrap_or("");
            json!({"metric": k, "value": display::value(v, unit), "unit": unit})
        })
        .collect();
    if let Some((columns, rows)) = trials_table(o) {
        ctx["trials"] = json!({"columns": columns, "rows": rows});
    }
    ctx["series"] = e
        .series
        .iter()
        .map(|(file, rows, cols)| json!({"file": file, "rows": rows, "columns": cols.join(", ")}))
        .collect();
    ctx
}

/// The page for the experiments done so far. `pending` are the selected ones not finished.
fn render_page(
    entries: &[&Entry],
    pending: &[&str],
    total_s: f64,
    interrupted: bool,
) -> Result<String, String> {
    let mut env = minijinja::Environment::new();
    env.add_template("report.html", include_str!("report.html"))
        .map_err(|e| format!("report template: {e}"))?;
    let (mut passed, mut failed, mut errored) = (0, 0, 0);
    for e in entries {
        match &e.result {
            Ok(o) if o.pass() => passed += 1,
            Ok(_) => failed += 1,
            Err(_) => errored += 1,
        }
    }
    let headline: Vec<headline::Row> = entries.iter().flat_map(|e| headline_rows(e)).collect();
    let ctx = json!({
        "report": {
            "version": env!("CARGO_PKG_VERSION"),
            "revision": git_revision().unwrap_or_else(|| "unknown".into()),
            "done": entries.len(),
            "total": entries.len() + pending.len(),
            "wall": format!("{total_s:.1}"),
            "passed": passed, "failed": failed, "errored": errored,
            "complete": pending.is_empty() && !interrupted,
            "interrupted": interrupted,
        },
        "headline": headline_ctx(&headline),
        "experiments": entries.iter().map(|e| experiment_ctx(e)).collect::<Vec<_>>(),
        "pending": pending,
        "robustness": Vec::<Value>::new(),
    });
    env.get_template("report.html")
        .and_then(|t| t.render(ctx))
        .map_err(|e| format!("rendering the report: {e}"))
}

fn summary_json(entries: &[&Entry], pending: &[&str], total_s: f64) -> Value {
    let mut summary = serde_json::Map::new();
    let (mut passed, mut failed, mut errored) = (0, 0, 0);
    for e in entries {
        let v = match &e.result {
            Ok(o) => {
                if o.pass() {
                    passed += 1
                } else {
                    failed += 1
                }
                let mut j = o.to_json();
                j["wall_s"] = json!(e.wall_s);
                j
            }
            Err(msg) => {
                errored += 1;
                json!({"experiment": e.spec.name, "error": msg, "pass": false, "wall_s": e.wall_s})
            }
        };
        summary.insert(e.spec.name.to_string(), v);
    }
    let headline: Vec<headline::Row> = entries.iter().flat_map(|e| headline_rows(e)).collect();
    json!({
        "tool": "heavylift",
        "version": env!("CARGO_PKG_VERSION"),
        "git_revision": git_revision(),
        "total_wall_s": total_s,
        "complete": pending.is_empty(),
        "pending": pending,
        "passed": passed, "failed": failed, "errors": errored,
        "headline": headline,
        "experiments": summary,
    })
}

fn git_revision() -> Option<String> {
    let out = std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .stderr(std::process::Stdio::null())
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

// ------------------------------------------------------------------------- the run's state

/// Everything the workers and the signal handler share. Every write to the output folder
/// happens with this lock held, so an interrupt never lands between a temporary file's
/// creation and its rename.
struct State {
    dir: PathBuf,
    selected: Vec<&'static ExperimentEntry>,
    done: BTreeMap<usize, Entry>,
    start: Instant,
}

impl State {
    fn pending(&self) -> Vec<&'static str> {
        self.selected
            .iter()
            .enumerate()
            .filter(|(i, _)| !self.done.contains_key(i))
            .map(|(_, s)| s.name)
            .collect()
    }

    /// Rewrite index.html and summary.json for what is done.
    fn write_page(&self, interrupted: bool) -> Result<(), String> {
        let entries: Vec<&Entry> = self.done.values().collect();
        let pending = self.pending();
        let total = self.start.elapsed().as_secs_f64();
        let html = render_page(&entries, &pending, total, interrupted)?;
        let summary = summary_json(&entries, &pending, total);
        let io = |e: std::io::Error| format!("writing {}: {e}", self.dir.display());
        write_atomic(
            &self.dir.join("summary.json"),
            serde_json::to_string_pretty(&summary)
                .unwrap_or_default()
                .as_bytes(),
        )
        .map_err(io)?;
        write_atomic(&self.dir.join("index.html"), html.as_bytes()).map_err(io)
    }

    /// Write a finished experiment's folder, keep its summary, refresh the page.
    fn finish(&mut self, i: usize, mut entry: Entry) -> Result<(), String> {
        let folder = self.dir.join(entry.spec.name);
        if let (Ok(o), Some(c)) = (&mut entry.result, &entry.config) {
            // A previous run's files (e.g. a plot since renamed) must not linger.
            let _ = std::fs::remove_dir_all(&folder);
            write_outcome(&folder, o, c)
                .map_err(|e| format!("writing {}: {e}", folder.display()))?;
            entry.series = o
                .series
                .iter()
                .map(|s| (format!("{}.csv", s.name), s.rows.len(), s.columns.clone()))
                .collect();
            for s in &mut o.series {
                s.rows = Vec::new();
            }
        }
        self.done.insert(i, entry);
        self.write_page(false)
    }
}

/// Remove the temporary files (`.NAME.tmp-PID`) this process left in `dir` and its
/// experiment folders.
fn remove_temporaries(dir: &Path) {
    let tag = format!(".tmp-{}", std::process::id());
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            let p = e.path();
            let name = e.file_name().to_string_lossy().into_owned();
            if p.is_dir() && d == dir {
                stack.push(p);
            } else if name.starts_with('.') && name.ends_with(&tag) {
                let _ = std::fs::remove_file(&p);
            }
        }
    }
}

/// Check `dir` can be written before spending minutes on the run.
fn prepare_out(dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("--out {}: {e}", dir.display()))?;
    let probe = dir.join(format!(".heavylift-write-test-{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|e| format!("--out {}: {e}", dir.display()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// The experiments `--only` names, each once, in the order given (all when empty).
fn select(only: &[String]) -> Result<Vec<&'static ExperimentEntry>, String> {
    if only.is_empty() {
        return Ok(registry().iter().collect());
    }
    let mut v: Vec<&'static ExperimentEntry> = Vec::new();
    for name in only {
        let e = heavylift_experiments::find(name.trim()).map_err(|e| e.to_string())?;
        if !v.iter().any(|x| x.name == e.name) {
            v.push(e);
        }
    }
    Ok(v)
}

/// Run `heavylift report`.
pub fn run(args: &ReportArgs) -> Result<ExitCode, String> {
    let selected = select(&args.only)?;
    if selected.is_empty() {
        return Err("no experiments registered".into());
    }
    if let Some(readme) = &args.readme {
        let text = std::fs::read_to_string(readme)
            .map_err(|e| format!("--readme {}: {e}", readme.display()))?;
        headline::block(&text).ok_or_else(|| {
            format!(
                "--readme {}: no `{}` ... `{}` block",
                readme.display(),
                headline::README_BEGIN,
                headline::README_END
            )
        })?;
    }
    prepare_out(&args.out)?;
    let jobs = args.jobs.map(usize::from).unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let state = Arc::new(Mutex::new(State {
        dir: args.out.clone(),
        selected: selected.clone(),
        done: BTreeMap::new(),
        start: Instant::now(),
    }));
    // The page exists from the start and says it is incomplete until the end.
    state
        .lock()
        .map_err(|_| "internal error: poisoned state")?
        .write_page(false)?;
    {
        let state = Arc::clone(&state);
        let dir = args.out.clone();
        ctrlc::set_handler(move || {
            // Hold the lock to the end: no worker writes after this.
            let guard = state.lock();
            remove_temporaries(&dir);
            if let Ok(s) = &guard {
                let _ = s.write_page(true);
                eprintln!(
                    "report: interrupted; {} of {} experiments written to {} (marked incomplete)",
                    s.done.len(),
                    s.selected.len(),
                    dir.join("index.html").display()
                );
            }
            std::process::exit(130);
        })
        .map_err(|e| format!("installing the interrupt handler: {e}"))?;
    }

    let terminal = std::io::stderr().is_terminal() && crate::log::info_enabled();
    let multi = MultiProgress::new();
    let style =
        ProgressStyle::with_template("{prefix:>28} [{bar:30}] {percent:>3}% {elapsed:>4} {msg}")
            .map_err(|e| e.to_string())?
            .progress_chars("=> ");
    let queue: Mutex<Vec<(usize, &'static ExperimentEntry)>> =
        Mutex::new(selected.iter().copied().enumerate().rev().collect());
    let write_error: Mutex<Option<String>> = Mutex::new(None);
    std::thread::scope(|s| {
        for _ in 0..jobs.min(selected.len()) {
            let (queue, state, multi, style, write_error) =
                (&queue, &state, &multi, &style, &write_error);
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
                    info!("report: running {}", spec.name);
                }
                let entry = run_one(spec, bar.clone());
                let status = match &entry.result {
                    Ok(o) if o.pass() => "passed".to_string(),
                    Ok(_) => "checks failed".to_string(),
                    Err(e) => format!("error: {e}"),
                };
                let wall = entry.wall_s;
                if let Ok(o) = &entry.result {
                    for c in o.checks.iter().filter(|c| !c.pass) {
                        debug!("report: {}: FAIL {}", spec.name, c.name);
                    }
                }
                match &bar {
                    Some(b) => {
                        b.set_position(1000);
                        b.finish_with_message(format!("{status} ({wall:.1} s)"));
                    }
                    None => info!("report: {} {} ({:.1} s)", spec.name, status, wall),
                }
                let written = match state.lock() {
                    Ok(mut st) => st.finish(i, entry),
                    Err(_) => Err("internal error: poisoned state".into()),
                };
                if let Err(e) = written {
                    if let Ok(mut w) = write_error.lock() {
                        w.get_or_insert(e);
                    }
                    if let Ok(mut q) = queue.lock() {
                        q.clear(); // stop: the folder cannot be written
                    }
                }
            });
        }
    });
    if let Some(e) = write_error.into_inner().ok().flatten() {
        return Err(e);
    }
    let st = state.lock().map_err(|_| "internal error: poisoned state")?;
    let entries: Vec<&Entry> = st.done.values().collect();
    let rows: Vec<headline::Row> = entries.iter().flat_map(|e| headline_rows(e)).collect();
    let md = headline::markdown(&rows);
    write_atomic(&args.out.join("headline.md"), md.as_bytes())
        .map_err(|e| format!("writing {}: {e}", args.out.display()))?;
    if let Some(readme) = &args.readme {
        let text = std::fs::read_to_string(readme)
            .map_err(|e| format!("--readme {}: {e}", readme.display()))?;
        let new = headline::replace_block(&text, &md)
            .map_err(|e| format!("--readme {}: {e}", readme.display()))?;
        write_atomic(readme, new.as_bytes())
            .map_err(|e| format!("--readme {}: {e}", readme.display()))?;
        info!("report: wrote the headline table into {}", readme.display());
    }
    let total = st.start.elapsed().as_secs_f64();
    let errors = entries.iter().filter(|e| e.result.is_err()).count();
    let failed = entries
        .iter()
        .filter(|e| matches!(&e.result, Ok(o) if !o.pass()))
        .count();
    info!(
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
