//! The real-time loop: a dedicated thread that runs one [`Session`] control period every
//! `control_period / speed` of wall time, applies the commands the server sends between
//! periods, publishes the state at 50 Hz and feeds the recorder at the experiments' 100 Hz.
//!
//! # Accounting
//! Period `k` is due at `epoch + k·period`. The thread sleeps until it is due, then runs
//! it; its **lateness** (start − due) is the period jitter. A period that starts more than
//! one period late is an **overrun** (the loop fell a whole period behind, e.g. a slow
//! step or a busy machine); the loop then runs back to back until it has caught up, so
//! simulated time keeps pace with wall time on average. A backlog over 100 ms is dropped
//! (a **resync**: the epoch restarts), so a stalled machine does not make the simulation
//! race afterwards. The **worst update** is the longest controller `update`; the worst
//! period adds the plant steps and the bookkeeping. Lateness and update time go into every
//! recorded row; the totals go into the state and the recording's summary.
//!
//! `std::thread::sleep` wakes 50-100 µs late on a stock Linux kernel, which shows up as
//! jitter; no busy-waiting (the machine is shared).

use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use tokio::sync::{oneshot, watch};

use crate::api::{InputRequest, State, TimingMsg};
use crate::record::{Recorder, RowMsg};
use crate::session::Session;
use crate::StationError;

/// State publishing period (50 Hz: the page's WebSocket stream), wall time.
pub const PUBLISH_PERIOD: Duration = Duration::from_millis(20);
/// Recording period, simulated time, s (the experiments' `record_period_s`).
pub const RECORD_PERIOD_S: f64 = 0.01;
/// A backlog beyond this is dropped (resync).
const MAX_BACKLOG: Duration = Duration::from_millis(100);
/// Summary rewrite period (a killed station leaves at most this much unsummarised).
const SUMMARY_PERIOD: Duration = Duration::from_secs(2);

/// A command to the real-time thread.
pub enum Command {
    /// An operator input (validated).
    Input(InputRequest),
    /// Live parameter changes; the answer is the new live values or the error.
    Params(
        serde_json::Map<String, serde_json::Value>,
        oneshot::Sender<Result<serde_json::Map<String, serde_json::Value>, StationError>>,
    ),
    /// Replace the session (a new or restarted scenario, built off the real-time thread).
    Swap(Box<Session>),
    /// Stop the thread (the recording is finished).
    Shutdown,
}

/// What the thread publishes to the server.
#[derive(Clone)]
pub struct Published {
    /// The latest state.
    pub state: watch::Receiver<Arc<State>>,
    /// The scene (static), changes on a swap.
    pub scene: watch::Receiver<Arc<crate::server::SceneMsg>>,
}

/// The running thread.
pub struct LoopHandle {
    /// Commands.
    pub tx: Sender<Command>,
    /// Publications.
    pub published: Published,
    thread: Option<JoinHandle<()>>,
}

impl LoopHandle {
    /// Stops the thread and waits for it (the recording is finished).
    pub fn shutdown(&mut self) {
        let _ = self.tx.send(Command::Shutdown);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for LoopHandle {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// Running statistics of the loop.
#[derive(Clone, Copy, Debug, Default)]
struct Stats {
    msg: TimingMsg,
    window_start: Option<Instant>,
    window_sim_s: f64,
    window_late_sum_us: f64,
    window_late_max_us: f64,
    window_count: u64,
}

impl Stats {
    fn new(speed: f64) -> Self {
        Self {
            msg: TimingMsg {
                speed,
                ..TimingMsg::default()
            },
            ..Self::default()
        }
    }

    fn period(
        &mut self,
        now: Instant,
        late_us: f64,
        overrun: bool,
        update_us: f64,
        work_us: f64,
        dt: f64,
    ) {
        let m = &mut self.msg;
        m.periods += 1;
        m.overruns += overrun as u64;
        m.jitter_worst_us = m.jitter_worst_us.max(late_us);
        m.worst_update_us = m.worst_update_us.max(update_us);
        m.worst_period_us = m.worst_period_us.max(work_us);
        let start = *self.window_start.get_or_insert(now);
        self.window_sim_s += dt;
        self.window_late_sum_us += late_us;
        self.window_late_max_us = self.window_late_max_us.max(late_us);
        self.window_count += 1;
        let wall = now.duration_since(start).as_secs_f64();
        if wall >= 1.0 {
            m.jitter_mean_us = self.window_late_sum_us / self.window_count as f64;
            m.jitter_max_us = self.window_late_max_us;
            m.achieved_speed = self.window_sim_s / wall;
            self.window_start = Some(now);
            self.window_sim_s = 0.0;
            self.window_late_sum_us = 0.0;
            self.window_late_max_us = 0.0;
            self.window_count = 0;
        }
    }

    /// A new session starts: the worst-case figures restart with it.
    fn restart(&mut self) {
        *self = Self::new(self.msg.speed);
    }
}

/// Starts the thread with `session` at `speed` × real time, recording into `recorder`
/// (None: no recording).
pub fn spawn(
    session: Session,
    speed: f64,
    recorder: Option<Recorder>,
) -> Result<LoopHandle, StationError> {
    if !(speed.is_finite() && speed > 0.0 && speed <= 100.0) {
        return Err(StationError::invalid(
            "speed",
            format!("{speed} is outside (0, 100]"),
        ));
    }
    let (tx, rx) = std::sync::mpsc::channel();
    let state0 = Arc::new(session.state());
    let scene0 = Arc::new(crate::server::SceneMsg::of(&session, "live"));
    let (state_tx, state_rx) = watch::channel(state0);
    let (scene_tx, scene_rx) = watch::channel(scene0);
    let thread = std::thread::Builder::new()
        .name("heavylift-rt".into())
        .spawn(move || run(session, speed, recorder, rx, state_tx, scene_tx))
        .map_err(|e| StationError::Io(format!("cannot start the real-time thread: {e}")))?;
    Ok(LoopHandle {
        tx,
        published: Published {
            state: state_rx,
            scene: scene_rx,
        },
        thread: Some(thread),
    })
}

fn publish(session: &Session, stats: &Stats, paused: bool, tx: &watch::Sender<Arc<State>>) {
    let mut s = session.state();
    s.timing = stats.msg;
    s.timing.paused = paused;
    let _ = tx.send(Arc::new(s));
}

fn run(
    mut session: Session,
    speed: f64,
    mut recorder: Option<Recorder>,
    rx: Receiver<Command>,
    state_tx: watch::Sender<Arc<State>>,
    scene_tx: watch::Sender<Arc<crate::server::SceneMsg>>,
) {
    let origin = Instant::now();
    let mut stats = Stats::new(speed);
    let mut period = Duration::from_secs_f64(session.control_period_s() / speed);
    let mut record_every = ((RECORD_PERIOD_S / session.control_period_s()).round() as u64).max(1);
    let mut epoch = Instant::now();
    let mut k: u64 = 0;
    let mut paused = false;
    let mut last_publish = origin;
    let mut last_summary = origin;
    let mut row = Vec::with_capacity(128);
    let mut row_late_us = 0.0f64;
    let mut row_update_us = 0.0f64;
    if let Some(r) = &mut recorder {
        r.start(&session);
    }
    loop {
        // Commands between periods (and, while paused or stopped, a 20 ms wait for one).
        let wait = if paused || session.failed().is_some() {
            PUBLISH_PERIOD
        } else {
            Duration::ZERO
        };
        let first = if wait.is_zero() {
            rx.try_recv().ok()
        } else {
            match rx.recv_timeout(wait) {
                Ok(c) => Some(c),
                Err(RecvTimeoutError::Timeout) => None,
                Err(RecvTimeoutError::Disconnected) => Some(Command::Shutdown),
            }
        };
        let mut next = first;
        while let Some(c) = next.take() {
            match c {
                Command::Input(i) => {
                    if let Some(p) = i.pause {
                        if p != paused {
                            paused = p;
                            // Resume from now: a pause is not a backlog.
                            epoch = Instant::now();
                            k = 0;
                        }
                    }
                    session.input(&i, origin.elapsed().as_secs_f64());
                }
                Command::Params(changes, reply) => {
                    let r = session.set_params(&changes).map(|()| session.params());
                    let _ = reply.send(r);
                }
                Command::Swap(s) => {
                    if let Some(r) = &mut recorder {
                        r.finish(&session, &stats.msg);
                    }
                    session = *s;
                    if let Some(r) = &mut recorder {
                        r.start(&session);
                    }
                    stats.restart();
                    period = Duration::from_secs_f64(session.control_period_s() / speed);
                    record_every =
                        ((RECORD_PERIOD_S / session.control_period_s()).round() as u64).max(1);
                    epoch = Instant::now();
                    k = 0;
                    paused = false;
                    let _ = scene_tx.send(Arc::new(crate::server::SceneMsg::of(&session, "live")));
                }
                Command::Shutdown => {
                    if let Some(r) = &mut recorder {
                        r.finish(&session, &stats.msg);
                    }
                    publish(&session, &stats, paused, &state_tx);
                    return;
                }
            }
            next = rx.try_recv().ok();
        }
        let now = Instant::now();
        if paused || session.failed().is_some() {
            if now.duration_since(last_publish) >= PUBLISH_PERIOD {
                publish(&session, &stats, paused, &state_tx);
                last_publish = now;
            }
            continue;
        }
        let due = epoch + period.mul_f64(k as f64);
        if now < due {
            std::thread::sleep(due - now);
        }
        let woke = Instant::now();
        let late = woke.saturating_duration_since(due);
        if late > MAX_BACKLOG {
            stats.msg.resyncs += 1;
            epoch = woke;
            k = 0;
        }
        let late_us = if late > MAX_BACKLOG {
            0.0
        } else {
            late.as_secs_f64() * 1e6
        };
        let overrun = late > period && late <= MAX_BACKLOG;
        if session.step(origin.elapsed().as_secs_f64()).is_err() {
            publish(&session, &stats, paused, &state_tx);
            continue;
        }
        k += 1;
        let update_us = session.last_update_ns() as f64 * 1e-3;
        row_late_us = row_late_us.max(late_us);
        row_update_us = row_update_us.max(update_us);
        let samples = stats.msg.periods + 1;
        if samples % record_every == 0 {
            if let Some(r) = &mut recorder {
                session.record_row((row_late_us, row_update_us), &mut row);
                r.row(RowMsg::from_slice(&row));
            }
            row_late_us = 0.0;
            row_update_us = 0.0;
        }
        let done = Instant::now();
        stats.period(
            done,
            late_us,
            overrun,
            update_us,
            done.duration_since(woke).as_secs_f64() * 1e6,
            session.control_period_s(),
        );
        if done.duration_since(last_publish) >= PUBLISH_PERIOD {
            publish(&session, &stats, paused, &state_tx);
            last_publish = done;
        }
        if done.duration_since(last_summary) >= SUMMARY_PERIOD {
            if let Some(r) = &mut recorder {
                r.summary(&session, &stats.msg);
            }
            last_summary = done;
        }
    }
}
