//! Replay of a recording (`heavylift replay FILE`): a player thread that publishes the
//! recorded states at 50 Hz through the same channels as the live loop, so the page is the
//! same page, with a time slider instead of the inputs. The arm is drawn from the recorded
//! joint positions (forward kinematics of the robot file), the payload from its recorded
//! pose; the scene comes from the recording's summary.

use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Instant;

use heavylift_control::Mode;
use heavylift_model::{forward_kinematics, Data, Model};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::Serialize;
use tokio::sync::{oneshot, watch};

use crate::api::{ReplayRequest, State, Supervisor, TimingMsg, WrenchMsg};
use crate::realtime::{Published, PUBLISH_PERIOD};
use crate::record::Recording;
use crate::scenario::pose16;
use crate::server::{ReplayExtent, SceneMsg};
use crate::session::{
    quat, safe_state_of_code, safe_state_words, skeleton, stop_of_code, stop_words,
};
use crate::task::ScenarioStatus;
use crate::StationError;

/// Largest number of points per chart series sent to the page.
const MAX_SERIES_POINTS: usize = 5000;

/// A command to the player.
pub enum ReplayCommand {
    /// Seek, play, pause, speed.
    Request(ReplayRequest),
    /// The chart series of the whole recording.
    Series(oneshot::Sender<SeriesMsg>),
    /// Stop.
    Shutdown,
}

/// The charts of a whole recording (downsampled to at most 5000 points).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SeriesMsg {
    /// Time, s.
    pub t_s: Vec<f64>,
    /// Contact force of the charts, N.
    pub contact_force_n: Vec<f64>,
    /// Its target (force-impact), N (null where none).
    pub contact_target_n: Vec<Option<f64>>,
    /// |handle force|, N.
    pub handle_force_n: Vec<f64>,
    /// Tracking error, m.
    pub tracking_error_m: Vec<f64>,
}

/// The running player.
pub struct ReplayHandle {
    /// Commands.
    pub tx: Sender<ReplayCommand>,
    /// Publications.
    pub published: Published,
    thread: Option<JoinHandle<()>>,
}

impl ReplayHandle {
    /// Stops the player.
    pub fn shutdown(&mut self) {
        let _ = self.tx.send(ReplayCommand::Shutdown);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for ReplayHandle {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// Column indices of a recording.
struct Cols {
    t: usize,
    mode: usize,
    estop: usize,
    /// `stop_button` and `safe_state` (recordings made before the supervisor's stops
    /// have neither).
    stop: Option<(usize, usize)>,
    safe: usize,
    fault: usize,
    watchdog: usize,
    q: usize,
    q_des: usize,
    endpoint: usize,
    desired: usize,
    payload: usize,
    handle: usize,
    joystick: usize,
    contact: usize,
    points: usize,
    chart: usize,
    target: usize,
    tracking: usize,
    inserted: usize,
    success: usize,
    peak: usize,
    singular: usize,
    late: usize,
    update: usize,
}

impl Cols {
    fn new(r: &Recording, n: usize) -> Result<Self, StationError> {
        let c = |name: &str| {
            r.column(name)
                .ok_or_else(|| StationError::Io(format!("the recording has no column `{name}`")))
        };
        let starts = |prefix: &str| {
            r.columns
                .iter()
                .position(|c| c.starts_with(prefix))
                .ok_or_else(|| StationError::Io(format!("the recording has no column `{prefix}*`")))
        };
        let (q, q_des) = (starts("q1_")?, starts("q_des1_")?);
        if q_des < q + n || r.columns.len() < q_des + n {
            return Err(StationError::Io(format!(
                "the recording's joint columns do not fit a {n}-joint robot"
            )));
        }
        Ok(Self {
            t: c("t_s")?,
            mode: c("insertion_mode")?,
            estop: c("estop")?,
            stop: r.column("stop_button").zip(r.column("safe_state")),
            safe: c("safe_action")?,
            fault: c("fault")?,
            watchdog: c("watchdog")?,
            q,
            q_des,
            endpoint: c("endpoint_x_base_m")?,
            desired: c("desired_x_base_m")?,
            payload: c("payload_x_base_m")?,
            handle: c("handle_force_x_handle_n")?,
            joystick: c("joystick_vx_base_m_s")?,
            contact: c("contact_force_x_endpoint_n")?,
            points: c("contact_points")?,
            chart: c("chart_contact_force_n")?,
            target: c("contact_target_n")?,
            tracking: c("tracking_error_m")?,
            inserted: c("inserted")?,
            success: c("success")?,
            peak: c("peak_contact_force_n")?,
            singular: c("singularity_measure")?,
            late: c("lateness_us")?,
            update: c("update_us")?,
        })
    }
}

fn pose_at(r: &[f64], i: usize) -> Isometry3<f64> {
    let rot = quat(r[i + 3], r[i + 4], r[i + 5], r[i + 6]);
    Isometry3::from_parts(
        Translation3::new(r[i], r[i + 1], r[i + 2]),
        UnitQuaternion::from_rotation_matrix(&rot),
    )
}

fn v3(r: &[f64], i: usize) -> [f64; 3] {
    [r[i], r[i + 1], r[i + 2]]
}

struct Player {
    rec: Recording,
    cols: Cols,
    model: Model,
    data: Data,
    duration: f64,
}

impl Player {
    fn index_at(&self, t: f64) -> usize {
        let rows = &self.rec.rows;
        let k = rows.partition_point(|r| r[self.cols.t] <= t);
        k.saturating_sub(1).min(rows.len().saturating_sub(1))
    }

    fn state(&mut self, k: usize, playing: bool, speed: f64) -> State {
        let c = &self.cols;
        let n = self.model.dof();
        let Some(r) = self.rec.rows.get(k) else {
            return State {
                source: "replay".into(),
                error: Some("the recording has no rows".into()),
                ..State::default()
            };
        };
        let q = r[c.q..c.q + n].to_vec();
        let endpoint = pose_at(r, c.endpoint);
        let mut handle_pose = endpoint;
        let mut skel = Vec::new();
        if forward_kinematics(&self.model, &mut self.data, &q).is_ok() {
            let h = &self.data.handle;
            handle_pose = Isometry3::from_parts(
                Translation3::from(h.translation.vector),
                UnitQuaternion::from_rotation_matrix(&h.rotation),
            );
            skel = skeleton(&self.model, &self.data, &q, &endpoint);
        }
        let desired = Isometry3::from_parts(
            Translation3::new(r[c.desired], r[c.desired + 1], r[c.desired + 2]),
            endpoint.rotation,
        );
        let hf = Vector3::new(r[c.handle], r[c.handle + 1], r[c.handle + 2]);
        let cf = Vector3::new(r[c.contact], r[c.contact + 1], r[c.contact + 2]);
        let estop = r[c.estop] != 0.0;
        let (stop, safe_state) = match c.stop {
            Some((b, s)) => (stop_of_code(r[b]), Some(safe_state_of_code(r[s]))),
            None => (None, None),
        };
        let safe = match r[c.safe] as i64 {
            1 => "hold",
            2 => "brake",
            _ => "none",
        };
        let final_status = &self.rec.summary.status;
        let target = r[c.target];
        let t = r[c.t];
        let mut joystick = [0.0; 6];
        joystick.copy_from_slice(&r[c.joystick..c.joystick + 6]);
        State {
            t_s: t,
            scenario: Some(self.rec.summary.scene.scenario),
            source: "replay".into(),
            mode: if r[c.mode] != 0.0 {
                Mode::Insertion
            } else {
                Mode::Position
            },
            mode_requested: if r[c.mode] != 0.0 {
                Mode::Insertion
            } else {
                Mode::Position
            },
            mode_refused: None,
            supervisor: Supervisor {
                lifecycle: "active".into(),
                estop,
                stop,
                safe_state: safe_state
                    .map(|s| safe_state_words(s).to_string())
                    .unwrap_or_default(),
                safe_action: safe.into(),
                fault: (r[c.fault] != 0.0).then(|| "a fault was latched".into()),
                watchdog: (r[c.watchdog] != 0.0).then(|| "the watchdog was latched".into()),
                warning: None,
                safety_event: None,
                ack_refused: None,
                safety: Default::default(),
                words: format!(
                    "Replay of {} at {:.1}/{:.1} s{}",
                    self.rec.dir.display(),
                    t,
                    self.duration,
                    match stop {
                        Some(b) => format!(" ({} engaged here)", stop_words(Some(b))),
                        None if estop => " (E-STOP engaged here)".to_string(),
                        None => String::new(),
                    }
                ),
            },
            q,
            q_des: r[c.q_des..c.q_des + n].to_vec(),
            endpoint_pose: pose16(&endpoint),
            desired_endpoint_pose: pose16(&desired),
            payload_pose: pose16(&pose_at(r, c.payload)),
            handle_pose: pose16(&handle_pose),
            skeleton_base_m: skel,
            handle_wrench: WrenchMsg {
                force_n: v3(r, c.handle),
                torque_nm: v3(r, c.handle + 3),
            },
            handle_force_base_n: (handle_pose.rotation * hf).into(),
            joystick_twist_base: joystick,
            contact_wrench: WrenchMsg {
                force_n: v3(r, c.contact),
                torque_nm: v3(r, c.contact + 3),
            },
            contact_force_base_n: (endpoint.rotation * cf).into(),
            contacts: Vec::new(),
            contact_count: r[c.points] as usize,
            singularity_measure: r[c.singular],
            limits: Vec::new(),
            status: ScenarioStatus {
                phase: if r[c.success] != 0.0 {
                    "success reached".into()
                } else {
                    "replay".into()
                },
                success: r[c.success] != 0.0,
                inserted: r[c.inserted] != 0.0,
                elapsed_s: None,
                time_to_success_s: final_status.time_to_success_s,
                peak_contact_force_n: r[c.peak],
                contact_force_n: r[c.chart],
                contact_target_n: target.is_finite().then_some(target),
                tracking_error_m: r[c.tracking],
                max_tracking_error_m: final_status.max_tracking_error_m,
                reached: final_status.reached,
                next_target: None,
                score: format!("recorded score: {}", final_status.score),
            },
            timing: TimingMsg {
                speed,
                paused: !playing,
                jitter_max_us: r[c.late],
                worst_update_us: r[c.update],
                ..self.rec.summary.timing
            },
            params: self.rec.summary.params.clone(),
            error: None,
        }
    }

    fn series(&self) -> SeriesMsg {
        let c = &self.cols;
        let rows = &self.rec.rows;
        let every = rows.len().div_ceil(MAX_SERIES_POINTS).max(1);
        let mut s = SeriesMsg::default();
        for r in rows.iter().step_by(every) {
            s.t_s.push(r[c.t]);
            s.contact_force_n.push(r[c.chart]);
            let t = r[c.target];
            s.contact_target_n.push(t.is_finite().then_some(t));
            s.handle_force_n
                .push(Vector3::new(r[c.handle], r[c.handle + 1], r[c.handle + 2]).norm());
            s.tracking_error_m.push(r[c.tracking]);
        }
        s
    }
}

/// Starts the player on a recording (paused at its start).
pub fn spawn(rec: Recording) -> Result<ReplayHandle, StationError> {
    let s = &rec.summary;
    let robot = s
        .spec
        .robot
        .clone()
        .unwrap_or_else(|| s.scene.robot.clone());
    let model =
        heavylift_model::load(&robot).map_err(|e| StationError::invalid("robot", e.to_string()))?;
    let cols = Cols::new(&rec, model.dof())?;
    let duration = rec.rows.last().map(|r| r[cols.t]).unwrap_or(0.0);
    let mut scene = SceneMsg::new(s.scene.clone(), "replay");
    scene.replay = Some(ReplayExtent {
        duration_s: duration,
        rows: rec.rows.len(),
    });
    scene.recording = Some(rec.dir.display().to_string());
    let mut player = Player {
        data: Data::new(&model),
        model,
        cols,
        rec,
        duration,
    };
    let (state_tx, state_rx) = watch::channel(Arc::new(player.state(0, false, 1.0)));
    let (_scene_tx, scene_rx) = watch::channel(Arc::new(scene));
    let (tx, rx) = std::sync::mpsc::channel();
    let thread = std::thread::Builder::new()
        .name("heavylift-replay".into())
        .spawn(move || {
            // Keep the scene sender alive with the player (its receivers see no change).
            let _scene = _scene_tx;
            play(player, rx, state_tx)
        })
        .map_err(|e| StationError::Io(format!("cannot start the replay thread: {e}")))?;
    Ok(ReplayHandle {
        tx,
        published: Published {
            state: state_rx,
            scene: scene_rx,
        },
        thread: Some(thread),
    })
}

fn play(mut p: Player, rx: Receiver<ReplayCommand>, tx: watch::Sender<Arc<State>>) {
    let t0 = p.rec.rows.first().map(|r| r[p.cols.t]).unwrap_or(0.0);
    let mut t = t0;
    let mut playing = false;
    let mut speed = 1.0;
    let mut last = Instant::now();
    loop {
        match rx.recv_timeout(PUBLISH_PERIOD) {
            Ok(ReplayCommand::Request(r)) => {
                if let Some(s) = r.t_s {
                    t = s.clamp(t0, p.duration);
                }
                if let Some(v) = r.speed {
                    speed = v;
                }
                if let Some(pl) = r.playing {
                    playing = pl;
                    if playing && t >= p.duration {
                        t = t0;
                    }
                }
            }
            Ok(ReplayCommand::Series(reply)) => {
                let _ = reply.send(p.series());
            }
            Ok(ReplayCommand::Shutdown) | Err(RecvTimeoutError::Disconnected) => return,
            Err(RecvTimeoutError::Timeout) => {}
        }
        let now = Instant::now();
        if playing {
            t += speed * now.duration_since(last).as_secs_f64();
            if t >= p.duration {
                t = p.duration;
                playing = false;
            }
        }
        last = now;
        let k = p.index_at(t);
        let _ = tx.send(Arc::new(p.state(k, playing, speed)));
    }
}
