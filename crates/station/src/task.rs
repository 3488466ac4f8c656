//! Success detection and the score line of each scenario, with the experiments' own
//! definitions: the insertions' geometric lug test ([`heavylift_experiments::experiments::insertion::geometry::lug_state`],
//! held for `success.hold_s`), force-impact's settling band around k_U × the push, the
//! representative task's perpendicular tracking error and its 2.5 cm goal
//! ([`heavylift_experiments::metrics::point_segment_distance`] over the same window), the
//! AdeptOne's pocket test. Times count from the operator's first input (the experiments
//! count from the scripted user's first push).
//!
//! Each task is updated once per control period; nothing here allocates after
//! construction.

use std::collections::VecDeque;

use heavylift_experiments::experiments::insertion::geometry::{lug_state, Lug};
use heavylift_experiments::experiments::insertion::params::SuccessParams;
use heavylift_experiments::metrics::point_segment_distance;
use heavylift_experiments::rig::Sample;
use heavylift_sim::scenes::{LightPayloadParams, SlottedWingParams};
use nalgebra::{Isometry3, Vector3};
use serde::{Deserialize, Serialize};

use crate::adept::AdeptTask;

/// What a task sees of one control period besides the rig's sample (true plant values, as
/// the experiments' metrics use them).
#[derive(Clone, Copy, Debug)]
pub(crate) struct TaskSample<'a> {
    /// The rig's sample of the period.
    pub s: &'a Sample,
    /// Scenario time, s (the plant's time minus the scenario's start).
    pub t: f64,
    /// Control period, s.
    pub dt: f64,
    /// Time of the operator's first input, scenario time, s (None before it).
    pub first_input_t: Option<f64>,
    /// The controller's effective user gain k_U.
    pub user_gain: f64,
}

/// Where the scenario stands (part of the state the page shows).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ScenarioStatus {
    /// What is happening, in plain words.
    pub phase: String,
    /// The scenario's success has been reached (latched).
    pub success: bool,
    /// The success condition holds right now (both lugs inserted; both lugs touching).
    pub inserted: bool,
    /// Time since the operator's first input, s (null before it).
    pub elapsed_s: Option<f64>,
    /// Time from the first input to success, s.
    pub time_to_success_s: Option<f64>,
    /// Largest contact force so far (magnitude at 1 kHz; force-impact: the wing's normal
    /// force), N.
    pub peak_contact_force_n: f64,
    /// The contact force of the charts now (as the peak), N.
    pub contact_force_n: f64,
    /// The force the contact should settle at (force-impact: k_U × the upward handle
    /// force), N; null where there is none.
    pub contact_target_n: Option<f64>,
    /// Tracking error now (free transport: the experiment's perpendicular error; else the
    /// distance between desired and measured endpoint), m.
    pub tracking_error_m: f64,
    /// Largest tracking error so far, m.
    pub max_tracking_error_m: f64,
    /// Targets reached (free transport).
    pub reached: usize,
    /// Index of the next target (free transport), null when done.
    pub next_target: Option<usize>,
    /// The score line.
    pub score: String,
}

/// The scenario's success tracker.
pub(crate) enum Task {
    Transport(TransportTask),
    Impact(ImpactTask),
    Slot(SlotTask),
    Adept(Box<AdeptTask>),
}

impl Task {
    /// Updates with one control period.
    pub fn update(&mut self, s: &TaskSample) {
        match self {
            Task::Transport(t) => t.update(s),
            Task::Impact(t) => t.update(s),
            Task::Slot(t) => t.update(s),
            Task::Adept(t) => t.update(s),
        }
    }

    /// The status.
    pub fn status(&self) -> &ScenarioStatus {
        match self {
            Task::Transport(t) => &t.status,
            Task::Impact(t) => &t.status,
            Task::Slot(t) => &t.status,
            Task::Adept(t) => t.status(),
        }
    }
}

/// Elapsed time since the first input, and the common bookkeeping.
pub(crate) fn elapsed(s: &TaskSample) -> Option<f64> {
    s.first_input_t.map(|t0| (s.t - t0).max(0.0))
}

/// `x` in cm with one decimal.
fn cm(x: f64) -> String {
    format!("{:.1} cm", 100.0 * x)
}

/// A waypoint of the free transport.
#[derive(Clone, Debug)]
pub(crate) struct Waypoint {
    pub name: String,
    pub pose: Isometry3<f64>,
}

/// Free transport through the representative task's waypoints.
pub(crate) struct TransportTask {
    waypoints: Vec<Waypoint>,
    goal_m: f64,
    /// Samples every `record_period` (the experiment's 10 ms): desired, actual.
    history: VecDeque<(Vector3<f64>, Vector3<f64>)>,
    back: usize,
    ahead: usize,
    every: usize,
    count: usize,
    status: ScenarioStatus,
}

/// The experiment's record period (the metric's sampling), s.
const TRACK_PERIOD_S: f64 = 0.01;

impl TransportTask {
    pub fn new(waypoints: Vec<Waypoint>, goal_m: f64, back_s: f64, ahead_s: f64) -> Self {
        let back = (back_s / TRACK_PERIOD_S).round() as usize;
        let ahead = (ahead_s / TRACK_PERIOD_S).round() as usize;
        Self {
            waypoints,
            goal_m,
            history: VecDeque::with_capacity(back + ahead + 2),
            back,
            ahead,
            every: 0,
            count: 0,
            status: ScenarioStatus {
                reached: 1,
                next_target: Some(1),
                phase: "drive to waypoint B (joystick: position mode)".into(),
                ..ScenarioStatus::default()
            },
        }
    }

    fn update(&mut self, s: &TaskSample) {
        if self.every == 0 {
            self.every = ((TRACK_PERIOD_S / s.dt).round() as usize).max(1);
        }
        let st = &mut self.status;
        st.elapsed_s = elapsed(s);
        let p = s.s.endpoint;
        if let Some(k) = st.next_target {
            if (p - self.waypoints[k].pose.translation.vector).norm() <= self.goal_m {
                st.reached = k + 1;
                if k + 1 < self.waypoints.len() {
                    st.next_target = Some(k + 1);
                    st.phase = format!(
                        "{} reached; drive to waypoint {}",
                        self.waypoints[k].name,
                        self.waypoints[k + 1].name
                    );
                } else {
                    st.next_target = None;
                    st.success = true;
                    st.inserted = true;
                    st.time_to_success_s = st.elapsed_s;
                    st.phase = format!("all {} waypoints reached", self.waypoints.len());
                }
            }
        }
        self.count += 1;
        if self.count % self.every == 0 {
            if self.history.len() == self.history.capacity() {
                self.history.pop_front();
            }
            self.history.push_back((s.s.desired, p));
            // The sample `ahead` periods ago, against the desired path from `back` before
            // it to `ahead` after it (metrics::perpendicular_tracking_error).
            let n = self.history.len();
            if n > self.ahead {
                let i = n - 1 - self.ahead;
                let actual = self.history[i].1;
                let lo = i.saturating_sub(self.back);
                let e = if n == 1 {
                    (actual - self.history[0].0).norm()
                } else {
                    (lo..n - 1)
                        .map(|j| {
                            point_segment_distance(
                                &actual,
                                &self.history[j].0,
                                &self.history[j + 1].0,
                            )
                        })
                        .fold(f64::INFINITY, f64::min)
                };
                st.tracking_error_m = e;
                st.max_tracking_error_m = st.max_tracking_error_m.max(e);
            }
        }
        let total = self.waypoints.len();
        st.score = format!(
            "{}/{} waypoints{} · tracking error {} now, {} max (goal {})",
            st.reached,
            total,
            st.time_to_success_s
                .map(|t| format!(" in {t:.1} s"))
                .unwrap_or_default(),
            cm(st.tracking_error_m),
            cm(st.max_tracking_error_m),
            cm(self.goal_m)
        );
    }
}

/// Force impact: push the payload up into the flat wing.
pub(crate) struct ImpactTask {
    band_pct: f64,
    window_s: f64,
    first_contact: Option<f64>,
    both_contact: Option<f64>,
    in_band_since: Option<f64>,
    status: ScenarioStatus,
}

impl ImpactTask {
    pub fn new(band_pct: f64, window_s: f64) -> Self {
        Self {
            band_pct,
            window_s,
            first_contact: None,
            both_contact: None,
            in_band_since: None,
            status: ScenarioStatus {
                phase: "push up on the handle (insertion mode)".into(),
                ..ScenarioStatus::default()
            },
        }
    }

    fn update(&mut self, s: &TaskSample) {
        let st = &mut self.status;
        st.elapsed_s = elapsed(s);
        // The experiment's normal force: the wing pushing down, −payload Y (endpoint axes).
        let normal = -s.s.contact_force_endpoint.y;
        st.contact_force_n = normal;
        st.peak_contact_force_n = st.peak_contact_force_n.max(normal);
        st.tracking_error_m = (s.s.desired - s.s.endpoint).norm();
        st.max_tracking_error_m = st.max_tracking_error_m.max(st.tracking_error_m);
        let touching = [
            s.s.contacts_per_primitive[0] > 0,
            s.s.contacts_per_primitive[1] > 0,
        ];
        if self.first_contact.is_none() && (touching[0] || touching[1]) {
            self.first_contact = Some(s.t);
        }
        let both = touching[0] && touching[1];
        if self.both_contact.is_none() && both {
            self.both_contact = Some(s.t);
        }
        st.inserted = both;
        let push = s.s.user_handle.force.y;
        let target = s.user_gain * push;
        st.contact_target_n = (push > 1.0).then_some(target);
        let band = target * self.band_pct / 100.0;
        let in_band = both && push > 1.0 && (normal - target).abs() <= band;
        if in_band {
            let since = *self.in_band_since.get_or_insert(s.t);
            if !st.success && s.t - since >= self.window_s {
                st.success = true;
                st.time_to_success_s = s.first_input_t.map(|t0| since - t0);
            }
        } else {
            self.in_band_since = None;
        }
        st.phase = match (touching, in_band) {
            ([false, false], _) => "free: push up on the handle".into(),
            ([true, false], _) | ([false, true], _) => "one lug on the wing".into(),
            (_, false) => "both lugs on the wing: hold your push steady".into(),
            (_, true) => format!(
                "both lugs on the wing, contact force within {} % of k_U × your push",
                self.band_pct
            ),
        };
        let rel = |t: Option<f64>| {
            t.zip(s.first_input_t)
                .map(|(t, t0)| format!("{:.1} s", t - t0))
                .unwrap_or_else(|| "—".into())
        };
        st.score = format!(
            "first lug {} · both lugs {} · contact {:.0} N for k_U × push = {:.0} N · peak {:.0} N{}",
            rel(self.first_contact),
            rel(self.both_contact),
            normal.max(0.0),
            target.max(0.0),
            st.peak_contact_force_n,
            if st.success { " · settled" } else { "" }
        );
    }
}

/// The two-lug insertion into the wing's slot (aligned or misaligned start).
pub(crate) struct SlotTask {
    payload: LightPayloadParams,
    wing: SlottedWingParams,
    success: SuccessParams,
    hold: usize,
    run: usize,
    status: ScenarioStatus,
}

impl SlotTask {
    pub fn new(
        payload: LightPayloadParams,
        wing: SlottedWingParams,
        success: SuccessParams,
        hold: usize,
    ) -> Self {
        Self {
            payload,
            wing,
            success,
            hold: hold.max(1),
            run: 0,
            status: ScenarioStatus {
                phase: "guide the lugs up into the slot with the handle (insertion mode)".into(),
                ..ScenarioStatus::default()
            },
        }
    }

    fn update(&mut self, s: &TaskSample) {
        let st = &mut self.status;
        st.elapsed_s = elapsed(s);
        let f = lug_state(s.s, &self.payload, &self.wing, Lug::Front, &self.success);
        let r = lug_state(s.s, &self.payload, &self.wing, Lug::Rear, &self.success);
        let both = f.inserted && r.inserted;
        st.inserted = both;
        let force = s.s.contact_force_endpoint.norm();
        st.contact_force_n = force;
        st.peak_contact_force_n = st.peak_contact_force_n.max(force);
        st.tracking_error_m = (s.s.desired - s.s.endpoint).norm();
        st.max_tracking_error_m = st.max_tracking_error_m.max(st.tracking_error_m);
        self.run = if both { self.run + 1 } else { 0 };
        if !st.success && self.run >= self.hold {
            st.success = true;
            let start = s.t - (self.hold - 1) as f64 * s.dt;
            st.time_to_success_s = s.first_input_t.map(|t0| start - t0);
        }
        let depth_mm = |d: f64| format!("{:.0} mm", 1e3 * d.max(0.0));
        st.phase = if st.success {
            "inserted".into()
        } else if both {
            "both lugs in the slot: hold".into()
        } else if f.depth_m > 0.0 || r.depth_m > 0.0 {
            format!(
                "lugs entering: front {} / rear {} deep (slot {:.0} mm)",
                depth_mm(f.depth_m),
                depth_mm(r.depth_m),
                1e3 * self.wing.slot_depth_m
            )
        } else if s.s.contacts_per_primitive.iter().any(|c| *c > 0) {
            "in contact below the wing: slide towards the slot".into()
        } else {
            "free: lift the lugs to the wing and find the slot".into()
        };
        st.score = format!(
            "{} · peak contact force {:.0} N · front {} / rear {} deep",
            match st.time_to_success_s {
                Some(t) if st.success => format!("inserted in {t:.1} s"),
                _ if st.success => "inserted".into(),
                _ => "not inserted".into(),
            },
            st.peak_contact_force_n,
            depth_mm(f.depth_m),
            depth_mm(r.depth_m),
        );
    }
}
