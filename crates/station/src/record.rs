//! Recordings: every session writes its signals and a summary into its own folder,
//! `DIR/<UTC date-time>-<scenario>/`:
//!
//! * `signals.csv` — one row per 10 ms of simulated time (the experiments'
//!   `record_period_s`), one column per signal, SI units and frames in the header names,
//!   values in Rust's `{:e}` form: the format of the experiments' series
//!   ([`heavylift_experiments::Series::to_csv`]), written as the session runs.
//! * `summary.json` — the scenario (name, robot, seed, start, overrides), the scene, the
//!   columns, the score and scenario status, the real-time accounting, the live parameter
//!   values, the session's events (inputs that matter, parameter changes, e-stops,
//!   success). Rewritten every 2 s and at the end, so a killed station leaves a usable
//!   recording.
//!
//! The writing happens on a thread of its own; the real-time thread hands it fixed-size
//! rows through a bounded channel and never waits (a full channel drops the row and counts
//! it in `dropped_rows`).

use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::thread::JoinHandle;

use serde::{Deserialize, Serialize};

use crate::api::TimingMsg;
use crate::scenario::{ScenarioSpec, SceneInfo};
use crate::session::{Event, Session};
use crate::task::ScenarioStatus;
use crate::StationError;

/// Most columns a row can have (a 6-joint robot records 68).
pub const MAX_COLUMNS: usize = 96;
/// Format tag of `summary.json`.
pub const FORMAT: &str = "heavylift-station-recording-1";
/// File names.
pub const SIGNALS: &str = "signals.csv";
/// File names.
pub const SUMMARY: &str = "summary.json";

/// One row, fixed size (no allocation on the real-time thread).
#[derive(Clone, Copy, Debug)]
pub struct RowMsg {
    len: usize,
    v: [f64; MAX_COLUMNS],
}

impl RowMsg {
    /// A row from `v` (truncated to [`MAX_COLUMNS`]).
    pub fn from_slice(v: &[f64]) -> Self {
        let len = v.len().min(MAX_COLUMNS);
        let mut a = [0.0; MAX_COLUMNS];
        a[..len].copy_from_slice(&v[..len]);
        Self { len, v: a }
    }

    /// The values.
    pub fn values(&self) -> &[f64] {
        &self.v[..self.len]
    }
}

/// `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// [`FORMAT`].
    pub format: String,
    /// The scenario that was asked for.
    pub spec: ScenarioSpec,
    /// The scene.
    pub scene: SceneInfo,
    /// Start, UTC (`YYYY-MM-DDTHH:MM:SSZ`).
    pub started_utc: String,
    /// Simulated duration, s.
    pub duration_s: f64,
    /// The signals file (relative to the summary).
    pub signals: String,
    /// Its columns.
    pub columns: Vec<String>,
    /// Rows written.
    pub rows: u64,
    /// Rows dropped (the writer fell behind).
    pub dropped_rows: u64,
    /// Scenario status at the end: success, time, peak force, score line.
    pub status: ScenarioStatus,
    /// Real-time accounting.
    pub timing: TimingMsg,
    /// Live parameter values at the end.
    pub params: serde_json::Map<String, serde_json::Value>,
    /// What happened.
    pub events: Vec<Event>,
    /// The session ended normally (false while it runs, or when the station was killed).
    pub finished: bool,
}

impl Summary {
    fn of(session: &Session, timing: &TimingMsg, started_utc: &str, finished: bool) -> Self {
        Self {
            format: FORMAT.into(),
            spec: session.spec().clone(),
            scene: session.scene().clone(),
            started_utc: started_utc.into(),
            duration_s: session.time_s(),
            signals: SIGNALS.into(),
            columns: session.record_columns(),
            rows: 0,
            dropped_rows: 0,
            status: session.scenario_status().clone(),
            timing: *timing,
            params: session.params(),
            events: session.events().to_vec(),
            finished,
        }
    }
}

// Rows are the common message and are sent by value so that the real-time thread never
// allocates; the rare summaries are boxed.
#[allow(clippy::large_enum_variant)]
enum Msg {
    Start(PathBuf, Box<Summary>),
    Row(RowMsg),
    Summary(Box<Summary>),
    Finish(Box<Summary>),
}

/// The recorder (see the module documentation).
pub struct Recorder {
    root: PathBuf,
    tx: Option<SyncSender<Msg>>,
    thread: Option<JoinHandle<()>>,
    dropped: u64,
    started_utc: String,
    sessions: Vec<PathBuf>,
}

/// `YYYY-MM-DDTHH:MM:SSZ` of the system clock (civil-from-days, Howard Hinnant's
/// algorithm; no date crate needed for one timestamp).
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + (m <= 2) as i64;
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60
    )
}

fn write_summary(dir: &Path, s: &Summary) {
    if let Ok(text) = serde_json::to_string_pretty(s) {
        if let Err(e) =
            heavylift_experiments::output::write_atomic(&dir.join(SUMMARY), text.as_bytes())
        {
            eprintln!(
                "station: cannot write the summary in {}: {e}",
                dir.display()
            );
        }
    }
}

fn writer(rx: Receiver<Msg>) {
    let mut dir = PathBuf::new();
    let mut csv: Option<BufWriter<File>> = None;
    let mut rows = 0u64;
    let mut line = String::with_capacity(2048);
    for m in rx {
        match m {
            Msg::Start(d, summary) => {
                dir = d;
                rows = 0;
                csv = match File::create(dir.join(SIGNALS)) {
                    Ok(f) => {
                        let mut w = BufWriter::new(f);
                        let _ = writeln!(w, "{}", summary.columns.join(","));
                        Some(w)
                    }
                    Err(e) => {
                        eprintln!("station: cannot record into {}: {e}", dir.display());
                        None
                    }
                };
                write_summary(&dir, &summary);
            }
            Msg::Row(r) => {
                if let Some(w) = &mut csv {
                    line.clear();
                    for (i, v) in r.values().iter().enumerate() {
                        if i > 0 {
                            line.push(',');
                        }
                        use std::fmt::Write as _;
                        let _ = write!(line, "{v:e}");
                    }
                    line.push('\n');
                    let _ = w.write_all(line.as_bytes());
                    rows += 1;
                    if rows % 100 == 0 {
                        let _ = w.flush();
                    }
                }
            }
            Msg::Summary(mut s) | Msg::Finish(mut s) => {
                if let Some(w) = &mut csv {
                    let _ = w.flush();
                }
                s.rows = rows;
                if s.finished {
                    csv = None;
                }
                write_summary(&dir, &s);
            }
        }
    }
}

impl Recorder {
    /// Records under `root` (created when missing).
    pub fn new(root: &Path) -> Result<Self, StationError> {
        std::fs::create_dir_all(root).map_err(|e| {
            StationError::Io(format!(
                "cannot create the recording folder {}: {e}",
                root.display()
            ))
        })?;
        let (tx, rx) = sync_channel(4096);
        let thread = std::thread::Builder::new()
            .name("heavylift-recorder".into())
            .spawn(move || writer(rx))
            .map_err(|e| StationError::Io(format!("cannot start the recorder: {e}")))?;
        Ok(Self {
            root: root.to_path_buf(),
            tx: Some(tx),
            thread: Some(thread),
            dropped: 0,
            started_utc: String::new(),
            sessions: Vec::new(),
        })
    }

    /// The recording folders started so far.
    pub fn sessions(&self) -> &[PathBuf] {
        &self.sessions
    }

    fn send(&mut self, m: Msg) {
        if let Some(tx) = &self.tx {
            let _ = tx.send(m);
        }
    }

    /// Starts the recording of `session`.
    pub fn start(&mut self, session: &Session) {
        self.started_utc = utc_now();
        let stamp: String = self
            .started_utc
            .chars()
            .filter(|c| c.is_ascii_digit() || *c == 'T')
            .collect();
        let base = format!("{}-{}", stamp.replace('T', "-"), session.spec().name.name());
        let mut dir = self.root.join(&base);
        let mut k = 2;
        while dir.exists() {
            dir = self.root.join(format!("{base}-{k}"));
            k += 1;
        }
        if let Err(e) = std::fs::create_dir_all(&dir) {
            eprintln!("station: cannot create {}: {e}", dir.display());
        }
        self.dropped = 0;
        self.sessions.push(dir.clone());
        let s = Summary::of(session, &TimingMsg::default(), &self.started_utc, false);
        self.send(Msg::Start(dir, Box::new(s)));
    }

    /// Queues one row (never blocks; counts a row it had to drop).
    pub fn row(&mut self, r: RowMsg) {
        if let Some(tx) = &self.tx {
            match tx.try_send(Msg::Row(r)) {
                Ok(()) => {}
                Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                    self.dropped += 1
                }
            }
        }
    }

    fn summary_msg(&self, session: &Session, timing: &TimingMsg, finished: bool) -> Box<Summary> {
        let mut s = Summary::of(session, timing, &self.started_utc, finished);
        s.dropped_rows = self.dropped;
        Box::new(s)
    }

    /// Rewrites the summary (never blocks).
    pub fn summary(&mut self, session: &Session, timing: &TimingMsg) {
        let m = Msg::Summary(self.summary_msg(session, timing, false));
        if let Some(tx) = &self.tx {
            let _ = tx.try_send(m);
        }
    }

    /// Finishes the recording of `session` (waits for the writer to take the message).
    pub fn finish(&mut self, session: &Session, timing: &TimingMsg) {
        let m = Msg::Finish(self.summary_msg(session, timing, true));
        self.send(m);
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        self.tx = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A recording read back (for replay).
#[derive(Clone, Debug)]
pub struct Recording {
    /// Its folder.
    pub dir: PathBuf,
    /// The summary.
    pub summary: Summary,
    /// Column names.
    pub columns: Vec<String>,
    /// Rows.
    pub rows: Vec<Vec<f64>>,
}

impl Recording {
    /// Reads a recording: its folder, its `summary.json` or its `signals.csv`.
    pub fn load(path: &Path) -> Result<Self, StationError> {
        let dir = if path.is_dir() {
            path.to_path_buf()
        } else {
            path.parent().map(Path::to_path_buf).unwrap_or_default()
        };
        let io = |what: &Path, e: std::io::Error| {
            StationError::Io(format!("cannot read {}: {e}", what.display()))
        };
        let sp = dir.join(SUMMARY);
        let text = std::fs::read_to_string(&sp).map_err(|e| io(&sp, e))?;
        let summary: Summary = serde_json::from_str(&text).map_err(|e| {
            StationError::Io(format!("{} is not a station summary: {e}", sp.display()))
        })?;
        if summary.format != FORMAT {
            return Err(StationError::Io(format!(
                "{}: format `{}`, expected `{FORMAT}`",
                sp.display(),
                summary.format
            )));
        }
        let cp = dir.join(&summary.signals);
        let f = File::open(&cp).map_err(|e| io(&cp, e))?;
        let mut lines = BufReader::new(f).lines();
        let header = lines
            .next()
            .transpose()
            .map_err(|e| io(&cp, e))?
            .ok_or_else(|| StationError::Io(format!("{} is empty", cp.display())))?;
        let columns: Vec<String> = header.split(',').map(str::to_string).collect();
        let mut rows = Vec::new();
        for (i, l) in lines.enumerate() {
            let l = l.map_err(|e| io(&cp, e))?;
            let row: Result<Vec<f64>, _> = l.split(',').map(str::parse::<f64>).collect();
            match row {
                Ok(r) if r.len() == columns.len() => rows.push(r),
                // A station killed mid-write leaves a partial last line: stop there.
                _ => {
                    eprintln!(
                        "station: {} line {} is incomplete; replaying the {} rows before it",
                        cp.display(),
                        i + 2,
                        rows.len()
                    );
                    break;
                }
            }
        }
        Ok(Self {
            dir,
            summary,
            columns,
            rows,
        })
    }

    /// Index of a column.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }
}
