//! `aligned-insertion` (thesis 3.3.3, Figures 34-38) and `misaligned-insertion` (3.3.4,
//! Figures 39-43): the payload starts below and beside the slot of the wing, is pushed up
//! into the wing, then across towards the slot until the lugs drop in; aligned, it is then
//! slid along the slot by a push at 45° to it; misaligned (3° in pitch and yaw), the
//! contact torques level and turn it until both lugs enter. Success is geometric only
//! ([`super::geometry`]).

use heavylift_sim::scenes::{LightPayloadParams, SlottedWingParams};
use heavylift_sim::ContactParams;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::geometry::{attitude_deg, lug_state, Lug};
use super::operated::{record_nominal, EnvelopeParams, OperatedController, OperatedRun};
use super::params::{
    in_range, invalid, ramp, ContactWeightParams, ControllerParams, FrictionParams, PoseParams,
    SensorParams, SuccessParams, TimingParams,
};
use super::plots::{self, desired_in_mating, endpoint_in_mating, Arrow};
use super::setup::{run_scene, RunRecord, SceneParams, Wing};
use crate::operator::OperatorParams;

use crate::metrics;
use crate::plot::{Chart, PlotSeries};
use crate::registry::{ExperimentEntry, RunError};
use crate::{ConfigError, ExperimentConfig, Outcome, Plot};

/// The embedded TOML (repository `experiments/aligned-insertion.toml`).
pub const ALIGNED_TOML: &str = include_str!("../../../../../experiments/aligned-insertion.toml");
/// The embedded TOML (repository `experiments/misaligned-insertion.toml`).
pub const MISALIGNED_TOML: &str =
    include_str!("../../../../../experiments/misaligned-insertion.toml");

/// Registry entry of `aligned-insertion`.
pub const ALIGNED_ENTRY: ExperimentEntry = ExperimentEntry {
    name: "aligned-insertion",
    section: "3.3.3",
    title: "Aligned insertion: open-loop pushes put both lugs in the slot, then slide the payload along it",
    toml: ALIGNED_TOML,
    run: run_aligned,
};

/// Registry entry of `misaligned-insertion`.
pub const MISALIGNED_ENTRY: ExperimentEntry = ExperimentEntry {
    name: "misaligned-insertion",
    section: "3.3.4",
    title: "Misaligned insertion: 3° pitch and yaw errors corrected by contact torques, inserted within 15 s",
    toml: MISALIGNED_TOML,
    run: run_misaligned,
};

/// The scripted user forces (handle = payload axes).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UserParams {
    /// Start of the upward (payload +Y) push, s. Range [0, duration]. Kept to the end.
    pub lift_start_s: f64,
    /// Upward force, N. Range [0, 1000].
    pub lift_force_n: f64,
    /// Start of the horizontal push towards the slot (payload −X when the start offset is
    /// on the +X side, +X otherwise), s. Range [0, duration].
    pub approach_start_s: f64,
    /// Its magnitude, N. Range [0, 1000].
    pub approach_force_n: f64,
    /// Replace the approach push by a push along the slot at `slide_angle_deg` from the slot
    /// axis (still pressing towards the far wall) at `slide_start_s`.
    pub slide: bool,
    /// Start of the slide push, s. Range [approach_start_s, duration].
    pub slide_start_s: f64,
    /// Its magnitude, N. Range [0, 1000].
    pub slide_force_n: f64,
    /// Angle of the slide push from the slot axis (payload +Z) towards the far wall, deg.
    /// Range [0, 90].
    pub slide_angle_deg: f64,
    /// Ramp of every change, s. Range [0, 5].
    pub ramp_s: f64,
}

/// How the metrics are read (besides the geometric success of [`SuccessParams`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricParams {
    /// Check `insertion_time_s <= goal_time_s` (the 15 s goal of 3.3.4).
    pub check_goal_time: bool,
    /// The goal, s. Range (0, 120].
    pub goal_time_s: f64,
    /// During the slide, the payload is jammed when it travels less than `jam_min_travel_m`
    /// along the slot over any `jam_window_s`, s. Range (0, 60].
    pub jam_window_s: f64,
    /// See `jam_window_s`, m. Range [0, 0.1].
    pub jam_min_travel_m: f64,
    /// Averaging window of `max_contact_force_filtered_n` (the sustained force, without the
    /// damper spikes of impacts), s. Range [control period, 5].
    pub force_filter_s: f64,
    /// Figure 38: length of the slide window plotted, s. Range (0, 60].
    pub slide_plot_s: f64,
    /// Figure 38: period of the sampled force arrows, s (thesis: 1 Hz). Range (0, 10].
    pub arrow_period_s: f64,
    /// Figure 38: arrow length per newton of input force, m/N. Range (0, 1].
    pub arrow_m_per_n: f64,
    /// Figure 38: contact arrows are drawn at this fraction of the input arrows' scale
    /// (thesis: 1/5, so that they compare with the input force times k_U). Range (0, 10].
    pub contact_arrow_scale: f64,
}

/// Every parameter of an insertion experiment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlotParams {
    /// Seed of the sensor noise (inert while the noise levels are 0).
    pub seed: u64,
    /// How the plant's link 6 holds the payload: `plant.gripper` of the TOML, read by
    /// [`crate::ExperimentConfig::gripper`] (not part of this schema).
    #[serde(skip)]
    pub gripper: heavylift_sim::Gripper,
    /// Robot.
    pub robot: String,
    /// Timing.
    pub timing: TimingParams,
    /// Poses: reference insertion pose and the start offset / misalignment.
    pub pose: PoseParams,
    /// Joint friction.
    pub friction: FrictionParams,
    /// Controller.
    pub controller: ControllerParams,
    /// Sensors.
    pub sensors: SensorParams,
    /// Contact.
    pub contact: ContactParams,
    /// Payload.
    pub payload: LightPayloadParams,
    /// Contact weights of the lug samples.
    pub contact_weights: ContactWeightParams,
    /// Slotted wing.
    pub wing: SlottedWingParams,
    /// User forces.
    pub user: UserParams,
    /// Geometric success.
    pub success: SuccessParams,
    /// Metric settings.
    pub metrics: MetricParams,
    /// Extra runs reported for information (no checks).
    pub variants: VariantParams,
    /// heavylift's insertion mode for the operated runs and sweep trials.
    pub operated_controller: OperatedController,
    /// The perceiving operator of the operated runs and sweep trials.
    pub operator: OperatorParams,
    /// What a sweep trial draws.
    pub envelope: EnvelopeParams,
}

/// Extra runs of the thesis's open-loop pushes, reported for information (never checked).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariantParams {
    /// Also run the mirror image of the start (offset X, yaw and roll negated): metrics
    /// `*.mirrored`.
    pub mirrored_side: bool,
}

impl Default for VariantParams {
    fn default() -> Self {
        Self {
            mirrored_side: true,
        }
    }
}

/// Lug sampling of the slot experiments, m: 12.7 mm (half the flat-wing experiments'
/// 25.4 mm). With 25.4 mm a lug's top face carries only three samples across its 47 mm, so
/// the slot's sharp far edge can sink between them: a lug crossing the slot rose 2-3 mm with
/// its top face straddling the far wall, and the edge then held it back with the wall
/// normal (−500 N across) for seconds — a catch the geometry does not allow (a lug whose
/// top is under the far wing cannot rise). At 12.7 mm (5 × 7 samples on the top face) the
/// edge cannot hide, and 6.35 mm (9 × 13) gives the same outcome for every randomised
/// trial of `misaligned-insertion`, insertion times within 0.11 s and peak forces within 5 %.
pub const SLOT_LUG_SPACING_M: f64 = 0.0127;

/// Samples on one lug's top face at [`SLOT_LUG_SPACING_M`] (5 across × 7 along, for both
/// lug widths): the lug weight 1/35 makes a lug pressed flat the thesis's one
/// spring-damper (see [`ContactWeightParams`]).
pub const SLOT_LUG_TOP_SAMPLES: usize = 35;

/// The two-lug payload of the slot experiments: [`super::default_payload`] sampled at
/// [`SLOT_LUG_SPACING_M`].
pub fn slot_payload() -> LightPayloadParams {
    let mut p = super::default_payload();
    p.lug_sampling.max_spacing_m = SLOT_LUG_SPACING_M;
    p
}

impl SlotParams {
    /// The defaults of `aligned-insertion` (3.3.3).
    pub fn aligned() -> Self {
        Self {
            seed: 1,
            gripper: heavylift_sim::Gripper::Rigid,
            robot: "heavy-lift-light".into(),
            timing: TimingParams {
                duration_s: 20.0,
                ..TimingParams::default()
            },
            pose: PoseParams {
                q_ref: super::default_q_ref(),
                offset_m: [-0.1, -0.04, 0.0],
                misalignment_deg: [0.0; 3],
            },
            friction: FrictionParams::default(),
            controller: ControllerParams::default(),
            sensors: SensorParams::default(),
            contact: ContactParams::default(),
            payload: slot_payload(),
            contact_weights: ContactWeightParams {
                lug_point_weight: 1.0 / SLOT_LUG_TOP_SAMPLES as f64,
            },
            wing: SlottedWingParams::default(),
            user: UserParams {
                lift_start_s: 3.0,
                lift_force_n: 100.0,
                approach_start_s: 7.0,
                approach_force_n: 100.0,
                slide: true,
                slide_start_s: 14.0,
                slide_force_n: 70.7,
                slide_angle_deg: 45.0,
                ramp_s: 0.2,
            },
            success: SuccessParams::default(),
            variants: VariantParams::default(),
            operated_controller: OperatedController::default(),
            operator: OperatorParams::default(),
            envelope: EnvelopeParams::default(),
            metrics: MetricParams {
                check_goal_time: false,
                goal_time_s: 15.0,
                jam_window_s: 2.0,
                jam_min_travel_m: 0.001,
                force_filter_s: 0.1,
                slide_plot_s: 2.0,
                arrow_period_s: 1.0,
                arrow_m_per_n: 1e-4,
                contact_arrow_scale: 0.2,
            },
        }
    }

    /// The defaults of `misaligned-insertion` (3.3.4).
    pub fn misaligned() -> Self {
        let a = Self::aligned();
        Self {
            timing: TimingParams {
                duration_s: 18.0,
                ..a.timing
            },
            pose: PoseParams {
                offset_m: [-0.1, -0.08, 0.0],
                misalignment_deg: [3.0, -3.0, 0.0],
                ..a.pose.clone()
            },
            user: UserParams {
                lift_start_s: 2.0,
                lift_force_n: 100.0,
                approach_start_s: 7.0,
                approach_force_n: 150.0,
                slide: false,
                slide_start_s: 18.0,
                slide_force_n: 0.0,
                slide_angle_deg: 45.0,
                ramp_s: 0.2,
            },
            metrics: MetricParams {
                check_goal_time: true,
                ..a.metrics
            },
            ..a
        }
    }

    /// Checks every field that does not need the robot.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.timing.validate()?;
        self.friction.validate()?;
        self.controller.validate()?;
        self.sensors.validate()?;
        self.contact_weights.validate()?;
        self.success.validate()?;
        self.contact
            .validate()
            .map_err(|e| invalid("contact", e.to_string()))?;
        self.payload
            .validate()
            .map_err(|e| invalid("payload", e.to_string()))?;
        self.wing
            .validate()
            .map_err(|e| invalid("wing", e.to_string()))?;
        let d = self.timing.duration_s;
        let u = &self.user;
        in_range("user.lift_start_s", u.lift_start_s, 0.0, d)?;
        in_range("user.lift_force_n", u.lift_force_n, 0.0, 1000.0)?;
        in_range("user.approach_start_s", u.approach_start_s, 0.0, d)?;
        in_range("user.approach_force_n", u.approach_force_n, 0.0, 1000.0)?;
        in_range("user.slide_start_s", u.slide_start_s, u.approach_start_s, d)?;
        in_range("user.slide_force_n", u.slide_force_n, 0.0, 1000.0)?;
        in_range("user.slide_angle_deg", u.slide_angle_deg, 0.0, 90.0)?;
        in_range("user.ramp_s", u.ramp_s, 0.0, 5.0)?;
        let m = &self.metrics;
        in_range("metrics.goal_time_s", m.goal_time_s, 1e-9, 120.0)?;
        in_range("metrics.jam_window_s", m.jam_window_s, 1e-3, 60.0)?;
        in_range("metrics.jam_min_travel_m", m.jam_min_travel_m, 0.0, 0.1)?;
        in_range(
            "metrics.force_filter_s",
            m.force_filter_s,
            self.timing.control_period_s,
            5.0,
        )?;
        in_range("metrics.slide_plot_s", m.slide_plot_s, 1e-3, 60.0)?;
        in_range("metrics.arrow_period_s", m.arrow_period_s, 1e-3, 10.0)?;
        in_range("metrics.arrow_m_per_n", m.arrow_m_per_n, 1e-12, 1.0)?;
        in_range(
            "metrics.contact_arrow_scale",
            m.contact_arrow_scale,
            1e-9,
            10.0,
        )?;
        self.operated_controller.validate()?;
        self.operator.validate("operator")?;
        self.envelope.validate()?;
        Ok(())
    }

    /// The scene of a run from the start `pose` (the operator station steps the same scene).
    pub fn scene<'a>(&'a self, pose: &'a PoseParams) -> SceneParams<'a> {
        SceneParams {
            robot: &self.robot,
            seed: self.seed,
            timing: self.timing,
            pose,
            friction: self.friction,
            controller: self.controller,
            sensors: self.sensors,
            contact: self.contact,
            payload: self.payload,
            lug_point_weight: self.contact_weights.lug_point_weight,
            wing: Wing::Slotted(self.wing),
            gripper: self.gripper,
            mismatch: Default::default(),
        }
    }

    /// Runs one start pose.
    fn run_pose(&self, pose: &PoseParams, progress: (f64, f64)) -> Result<RunRecord, RunError> {
        run_scene(&self.scene(pose), &|t| self.user_force(pose, t), progress)
    }

    /// The mirror image of the start about the slot's plane: offset X, yaw and roll negated.
    pub fn mirrored_pose(&self) -> PoseParams {
        let mut q = self.pose.clone();
        q.offset_m[0] = -q.offset_m[0];
        q.misalignment_deg[1] = -q.misalignment_deg[1];
        q.misalignment_deg[2] = -q.misalignment_deg[2];
        q
    }

    /// Sign of the payload X direction towards the slot from `pose`.
    pub(super) fn toward(pose: &PoseParams) -> f64 {
        if pose.offset_m[0] > 0.0 {
            -1.0
        } else {
            1.0
        }
    }

    /// The handle force at `t` (handle axes) for a start `pose`.
    pub fn user_force(&self, pose: &PoseParams, t: f64) -> Vector3<f64> {
        let u = &self.user;
        let x = Self::toward(pose);
        let up = Vector3::y() * u.lift_force_n * ramp(t, u.lift_start_s, u.ramp_s);
        let approach = Vector3::x() * x * u.approach_force_n;
        let mut horizontal = approach * ramp(t, u.approach_start_s, u.ramp_s);
        if u.slide {
            let a = u.slide_angle_deg.to_radians();
            let slide = (Vector3::z() * a.cos() + Vector3::x() * x * a.sin()) * u.slide_force_n;
            horizontal += (slide - approach) * ramp(t, u.slide_start_s, u.ramp_s);
        }
        up + horizontal
    }
}

/// Metrics of an insertion run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SlotMetrics {
    /// Both lugs were inserted together for at least `success.hold_s`.
    pub inserted: bool,
    /// Both lugs inserted at the end of the run.
    pub inserted_at_end: bool,
    /// Start of the first stretch of at least `success.hold_s` with both lugs inserted, s
    /// (NaN if never).
    pub insertion_time_s: f64,
    /// First time each lug's top rose above the wing surface between the walls, s.
    pub front_entry_s: f64,
    /// See `front_entry_s`.
    pub rear_entry_s: f64,
    /// Final depth of each lug, m.
    pub front_depth_m: f64,
    /// See `front_depth_m`.
    pub rear_depth_m: f64,
    /// Final wall margin of each lug, m.
    pub front_margin_m: f64,
    /// See `front_margin_m`.
    pub rear_margin_m: f64,
    /// Largest |contact force| (1 kHz samples, impact spikes included), N.
    pub max_contact_force_n: f64,
    /// Largest |contact force| averaged over `force_filter_s`, N.
    pub max_contact_force_filtered_n: f64,
    /// Largest |contact torque| about the endpoint, N·m.
    pub max_contact_torque_nm: f64,
    /// Travel of the payload along the slot after the slide started, m.
    pub slide_distance_m: f64,
    /// Smallest travel along the slot over any jam window of the slide, m.
    pub min_window_travel_m: f64,
    /// Jammed: the watchdog latched, or the slide stalled.
    pub jammed: bool,
    /// Final attitude against the slot (pitch, yaw, roll), deg.
    pub final_attitude_deg: [f64; 3],
    /// First contact of the payload with the wing, s.
    pub first_contact_s: f64,
}

/// Index of the first sample that starts a run of at least `hold` consecutive `true`s.
pub fn first_held(flags: &[bool], hold: usize) -> Option<usize> {
    let mut start = None;
    for (i, &f) in flags.iter().enumerate() {
        if f {
            let s0 = *start.get_or_insert(i);
            if i + 1 - s0 >= hold {
                return Some(s0);
            }
        } else {
            start = None;
        }
    }
    None
}

/// Reads the metrics of a run.
pub fn slot_metrics(p: &SlotParams, r: &RunRecord) -> SlotMetrics {
    let s = &r.samples;
    let st = |i: usize, lug: Lug| lug_state(&s[i], &p.payload, &p.wing, lug, &p.success);
    let n = s.len();
    let both: Vec<bool> = (0..n)
        .map(|i| st(i, Lug::Front).inserted && st(i, Lug::Rear).inserted)
        .collect();
    let hold = (p.success.hold_s / p.timing.control_period_s).round() as usize;
    let first = first_held(&both, hold.max(1));
    let inserted = first.is_some();
    let insertion_time = first.map(|k| s[k].t).unwrap_or(f64::NAN);
    let inserted_at_end = both.last().copied().unwrap_or(false);
    let entry = |lug: Lug| {
        (0..n)
            .find(|&i| {
                let l = st(i, lug);
                l.depth_m > 0.0
                    && l.wall_margin_m >= -(p.success.wall_tolerance_m + s[i].max_depth_m)
            })
            .map(|i| s[i].t)
            .unwrap_or(f64::NAN)
    };
    let last = n.saturating_sub(1);
    let (fl, rl) = if n > 0 {
        (st(last, Lug::Front), st(last, Lug::Rear))
    } else {
        let z = super::geometry::LugState {
            depth_m: f64::NAN,
            wall_margin_m: f64::NAN,
            top_center: Vector3::zeros(),
            inserted: false,
        };
        (z, z)
    };
    let mag: Vec<f64> = s.iter().map(|x| x.contact_force_endpoint.norm()).collect();
    let w = ((p.metrics.force_filter_s / p.timing.control_period_s).round() as usize).max(1);
    let mut filt = 0.0f64;
    let mut acc = 0.0;
    for i in 0..n {
        acc += mag[i];
        if i >= w {
            acc -= mag[i - w];
        }
        if i + 1 >= w {
            filt = filt.max(acc / w as f64);
        }
    }
    // Slide: along-slot travel of the payload origin.
    let z = |i: usize| s[i].payload_in_task.translation.vector.z;
    let slide_idx: Vec<usize> = (0..n)
        .filter(|&i| p.user.slide && s[i].t >= p.user.slide_start_s)
        .collect();
    let slide_distance = match (slide_idx.first(), slide_idx.last()) {
        (Some(&a), Some(&b)) => (z(b) - z(a)).abs(),
        _ => f64::NAN,
    };
    let jw = ((p.metrics.jam_window_s / p.timing.control_period_s).round() as usize).max(1);
    let mut min_travel = f64::INFINITY;
    if slide_idx.len() > jw {
        for k in 0..slide_idx.len() - jw {
            let d = (z(slide_idx[k + jw]) - z(slide_idx[k])).abs();
            min_travel = min_travel.min(d);
        }
    }
    let stalled = min_travel.is_finite() && min_travel < p.metrics.jam_min_travel_m;
    let first_contact = s
        .iter()
        .find(|x| x.contacts_per_primitive.iter().any(|c| *c > 0))
        .map(|x| x.t)
        .unwrap_or(f64::NAN);
    SlotMetrics {
        inserted,
        inserted_at_end,
        insertion_time_s: insertion_time,
        front_entry_s: entry(Lug::Front),
        rear_entry_s: entry(Lug::Rear),
        front_depth_m: fl.depth_m,
        rear_depth_m: rl.depth_m,
        front_margin_m: fl.wall_margin_m,
        rear_margin_m: rl.wall_margin_m,
        max_contact_force_n: metrics::max(&mag),
        max_contact_force_filtered_n: filt,
        max_contact_torque_nm: metrics::max(
            &s.iter()
                .map(|x| x.contact_torque_endpoint.norm())
                .collect::<Vec<_>>(),
        ),
        slide_distance_m: slide_distance,
        min_window_travel_m: if min_travel.is_finite() {
            min_travel
        } else {
            f64::NAN
        },
        jammed: r.watchdog_event.is_some() || stalled,
        final_attitude_deg: s.last().map(attitude_deg).unwrap_or([f64::NAN; 3]),
        first_contact_s: first_contact,
    }
}

fn outcome(name: &str, p: &SlotParams, r: &RunRecord) -> Outcome {
    let m = slot_metrics(p, r);
    let mut out = Outcome::new(name);
    out.flag("inserted", m.inserted);
    out.flag("inserted_at_end", m.inserted_at_end);
    out.metric("insertion_time_s", m.insertion_time_s, "s");
    out.metric("front_lug_entry_time_s", m.front_entry_s, "s");
    out.metric("rear_lug_entry_time_s", m.rear_entry_s, "s");
    out.metric("front_lug_depth_m", m.front_depth_m, "m");
    out.metric("rear_lug_depth_m", m.rear_depth_m, "m");
    out.metric("front_lug_wall_margin_m", m.front_margin_m, "m");
    out.metric("rear_lug_wall_margin_m", m.rear_margin_m, "m");
    out.metric("max_contact_force_n", m.max_contact_force_n, "N");
    out.metric(
        "max_contact_force_filtered_n",
        m.max_contact_force_filtered_n,
        "N",
    );
    out.metric("max_contact_torque_nm", m.max_contact_torque_nm, "N·m");
    out.metric("first_contact_time_s", m.first_contact_s, "s");
    out.metric("final_pitch_deg", m.final_attitude_deg[0], "deg");
    out.metric("final_yaw_deg", m.final_attitude_deg[1], "deg");
    out.metric("final_roll_deg", m.final_attitude_deg[2], "deg");
    out.flag("watchdog_tripped", r.watchdog_event.is_some());
    out.flag("jammed", m.jammed);
    if p.user.slide {
        out.metric("slide_distance_m", m.slide_distance_m, "m");
        out.metric("min_slide_window_travel_m", m.min_window_travel_m, "m");
        // Figure 36: the wall's reaction across the slot rises to near k_U × 100 N = 500 N
        // before the slide and averages ~250 N during it.
        let t0 = p.user.slide_start_s;
        let across = |a: f64, b: f64| {
            metrics::mean(
                &r.samples
                    .iter()
                    .filter(|x| x.t >= a && x.t < b)
                    .map(|x| x.contact_force_endpoint.x.abs())
                    .collect::<Vec<_>>(),
            )
        };
        out.metric("wall_force_before_slide_n", across(t0 - 1.0, t0), "N");
        out.metric(
            "wall_force_during_slide_n",
            across(t0 + p.user.ramp_s + 0.5, p.timing.duration_s + 1.0),
            "N",
        );
    }
    if p.metrics.check_goal_time {
        out.metric("goal_time_s", p.metrics.goal_time_s, "s");
    }
    out.metric("max_contact_points", r.max_contacts as f64, "count");
    out.check_flag("inserted", true);
    if p.metrics.check_goal_time {
        out.check("insertion_time_s", "<=", p.metrics.goal_time_s);
    }
    if p.user.slide {
        out.check_flag("jammed", false);
    }
    if let Some(e) = &r.watchdog_event {
        out.notes.push(format!("jam watchdog event: {e}"));
    }
    if let Some(e) = &r.fault {
        out.notes.push(format!("controller fault latched: {e}"));
    }
    out.notes.push(format!(
        "inserted = both lugs' top corners and wing-surface sections within the slot walls \
         (±{} m plus the contact's current penetration) and their tops within {} m of the {} m slot depth, together for at least {} s; \
         insertion_time_s = when that first began",
        p.success.wall_tolerance_m, p.success.depth_tolerance_m, p.wing.slot_depth_m, p.success.hold_s
    ));
    out.series.push(plots::series_of(
        r,
        &name.replace('-', "_"),
        p.timing.record_every(),
    ));
    out
}

/// Largest |roll| of the payload against the slot over a run, deg.
fn max_abs_roll(r: &RunRecord) -> f64 {
    r.samples
        .iter()
        .map(|s| attitude_deg(s)[2].abs())
        .fold(0.0, f64::max)
}

/// How a run ended, by geometry alone (lug positions against the slot).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TrialOutcome {
    /// Both lugs inserted together for `success.hold_s`.
    Inserted,
    /// Both lugs entered the slot (top above the wing surface between the walls) but were
    /// never at full depth together for `success.hold_s`.
    EnteredNotSeated,
    /// Only one lug entered the slot.
    OneLugEntered,
    /// No lug entered: the payload's lugs went past the slot's far wall on the wing
    /// underside (the lug top never rose into the slot while it was over it).
    CrossedTheSlot,
    /// No lug entered and none reached the far wall.
    DidNotReachTheSlot,
}

impl TrialOutcome {
    /// A short text for the notes.
    pub fn describe(&self) -> &'static str {
        match self {
            Self::Inserted => "inserted",
            Self::EnteredNotSeated => {
                "both lugs entered the slot but never reached full depth together"
            }
            Self::OneLugEntered => "one lug entered the slot, the other did not",
            Self::CrossedTheSlot => {
                "the lugs slid past the slot on the wing underside without entering it"
            }
            Self::DidNotReachTheSlot => "the lugs did not reach the slot",
        }
    }
}

/// Classifies a run from the start `pose` with metrics `m`.
pub fn classify(p: &SlotParams, pose: &PoseParams, r: &RunRecord, m: &SlotMetrics) -> TrialOutcome {
    let front = m.front_entry_s.is_finite();
    let rear = m.rear_entry_s.is_finite();
    if m.inserted {
        TrialOutcome::Inserted
    } else if front && rear {
        TrialOutcome::EnteredNotSeated
    } else if front || rear {
        TrialOutcome::OneLugEntered
    } else {
        // Past the far wall: some lug top centre beyond it on the side the push goes to.
        let far = 0.5 * p.wing.slot_width_m;
        let x = SlotParams::toward(pose);
        let crossed = r.samples.iter().any(|s| {
            [Lug::Front, Lug::Rear].iter().any(|&l| {
                x * lug_state(s, &p.payload, &p.wing, l, &p.success)
                    .top_center
                    .x
                    > far
            })
        });
        if crossed {
            TrialOutcome::CrossedTheSlot
        } else {
            TrialOutcome::DidNotReachTheSlot
        }
    }
}

/// The main run with its outcome, plus the variants' metrics.
fn run_all(name: &str, p: &SlotParams) -> Result<(Outcome, RunRecord, OperatedRun), RunError> {
    let v = &p.variants;
    // The operated pair (both sides, stopped once decided) weighs about one thesis run.
    let runs = 2 + usize::from(v.mirrored_side);
    let span = 1.0 / runs as f64;
    let r = p.run_pose(&p.pose, (0.0, span))?;
    let mut out = outcome(name, p, &r);
    out.metric("max_abs_roll_deg", max_abs_roll(&r), "deg");
    let mut k = 1.0;
    if v.mirrored_side {
        let pose = p.mirrored_pose();
        let rm = p.run_pose(&pose, (k * span, span))?;
        k += 1.0;
        let m = slot_metrics(p, &rm);
        out.flag("inserted.mirrored", m.inserted);
        out.metric("insertion_time_s.mirrored", m.insertion_time_s, "s");
        out.metric("max_abs_roll_deg.mirrored", max_abs_roll(&rm), "deg");
        out.flag("jammed.mirrored", m.jammed);
    }
    let op = record_nominal(&mut out, p, (k * span, span))?;
    Ok((out, r, op))
}

fn event_lines(p: &SlotParams) -> Vec<(String, f64)> {
    let u = &p.user;
    let mut v = vec![
        ("lift".to_string(), u.lift_start_s),
        ("approach".to_string(), u.approach_start_s),
    ];
    if u.slide {
        v.push(("slide".to_string(), u.slide_start_s));
    }
    v
}

pub(super) fn depth_chart(p: &SlotParams, r: &RunRecord) -> Chart {
    let st = |s: &super::setup::Sample, lug| lug_state(s, &p.payload, &p.wing, lug, &p.success);
    Chart {
        title: "Lug insertion depth (top above the wing underside) and wall margin".into(),
        x_label: "time (s)".into(),
        y_label: "m".into(),
        series: vec![
            PlotSeries::line(
                "front lug depth",
                plots::trace(r, |s| st(s, Lug::Front).depth_m),
            ),
            PlotSeries::line(
                "rear lug depth",
                plots::trace(r, |s| st(s, Lug::Rear).depth_m),
            ),
            PlotSeries::line(
                "front lug wall margin",
                plots::trace(r, |s| st(s, Lug::Front).wall_margin_m),
            ),
            PlotSeries::line(
                "rear lug wall margin",
                plots::trace(r, |s| st(s, Lug::Rear).wall_margin_m),
            ),
        ],
        hlines: vec![("slot depth".into(), p.wing.slot_depth_m)],
        vlines: event_lines(p),
        ..Default::default()
    }
}

pub(super) fn attitude_chart(p: &SlotParams, r: &RunRecord) -> Chart {
    Chart {
        title: "Payload attitude against the slot".into(),
        x_label: "time (s)".into(),
        y_label: "deg".into(),
        series: vec![
            PlotSeries::line("pitch (about X)", plots::trace(r, |s| attitude_deg(s)[0])),
            PlotSeries::line("yaw (about Y)", plots::trace(r, |s| attitude_deg(s)[1])),
            PlotSeries::line("roll (about Z)", plots::trace(r, |s| attitude_deg(s)[2])),
        ],
        vlines: event_lines(p),
        ..Default::default()
    }
}

/// The randomised starts by outcome: in the pitch-yaw plane when the misalignment is
/// jittered, else in the offset across-along plane.
fn slide_plot(p: &SlotParams, r: &RunRecord) -> Plot {
    let t0 = p.user.slide_start_s;
    let t1 = t0 + p.metrics.slide_plot_s;
    let window: Vec<&super::setup::Sample> = r
        .samples
        .iter()
        .filter(|s| s.t >= t0 && s.t <= t1)
        .collect();
    // Plot axes: along the slot (mating z) horizontal, across (mating x) vertical.
    let actual: Vec<(f64, f64)> = window
        .iter()
        .map(|s| {
            let e = endpoint_in_mating(r, s);
            (e.z, e.x)
        })
        .collect();
    let desired: Vec<(f64, f64)> = window
        .iter()
        .map(|s| {
            let d = desired_in_mating(r, s);
            (d.z, d.x)
        })
        .collect();
    let mut arrows = Vec::new();
    let mut next = t0;
    let k = p.metrics.arrow_m_per_n;
    for s in &window {
        if s.t + 1e-9 < next {
            continue;
        }
        next += p.metrics.arrow_period_s;
        let e = endpoint_in_mating(r, s);
        let rot = s.payload_in_task.rotation;
        let fc = rot * s.contact_force_endpoint;
        let fu = rot * s.user_handle.force;
        let kc = k * p.metrics.contact_arrow_scale;
        arrows.push(Arrow {
            at: (e.z, e.x),
            v: (fc.z * kc, fc.x * kc),
            family: 0,
        });
        arrows.push(Arrow {
            at: (e.z, e.x),
            v: (fu.z * k, fu.x * k),
            family: 1,
        });
    }
    let svg = plots::quiver_svg(
        &format!(
            "Top view of the slide, {t0:.0}-{t1:.0} s (cf. Figure 38); contact arrows at {:.2}× the input scale",
            p.metrics.contact_arrow_scale
        ),
        "along the slot, wing z (m)",
        "across the slot, wing x (m)",
        &[
            ("actual endpoint".into(), actual),
            ("desired endpoint".into(), desired),
        ],
        &arrows,
        &["contact force (on payload)", "input force"],
    );
    Plot {
        file: "slide_top_view.svg".into(),
        caption: "Actual and desired endpoint with contact and input forces at 1 Hz (Figure 38)"
            .into(),
        svg,
    }
}

/// Runs `aligned-insertion`.
pub fn run_aligned(config: &ExperimentConfig) -> Result<Outcome, RunError> {
    let mut p: SlotParams = config.typed()?;
    p.gripper = config.gripper()?;
    p.validate()?;
    let (mut out, r, op) = run_all("aligned-insertion", &p)?;
    let k_u = p.controller.user_gain;
    let ev = event_lines(&p);
    out.plots = vec![
        plots::chart_plot(
            "forces_x.svg",
            "Input and contact forces along payload X (Figure 36)",
            &plots::force_chart(
                &r,
                "Forces along payload X (across the slot; cf. Figure 36)",
                0,
                "X",
                k_u,
                &ev,
            ),
        ),
        plots::chart_plot(
            "forces_z.svg",
            "Input and contact forces along payload Z (Figure 37)",
            &plots::force_chart(
                &r,
                "Forces along payload Z (along the slot; cf. Figure 37)",
                2,
                "Z",
                k_u,
                &ev,
            ),
        ),
        plots::chart_plot(
            "forces_y.svg",
            "Input and contact forces along payload Y",
            &plots::force_chart(&r, "Forces along payload Y (up)", 1, "Y", k_u, &ev),
        ),
        plots::chart_plot(
            "endpoint.svg",
            "Desired and actual endpoint in the wing axes (Figure 35)",
            &plots::endpoint_chart(&r, "Desired and actual endpoint, wing axes (cf. Figure 35)"),
        ),
        slide_plot(&p, &r),
        plots::chart_plot(
            "lug_depth.svg",
            "Lug depth and wall margin",
            &depth_chart(&p, &r),
        ),
        plots::chart_plot("attitude.svg", "Payload attitude", &attitude_chart(&p, &r)),
    ];
    out.plots.push(plots::chart_plot(
        "operator_lug_depth.svg",
        "The perceiving operator from the nominal start: lug depth and wall margin",
        &depth_chart(&p, &op.record),
    ));
    Ok(out)
}

/// Runs `misaligned-insertion`.
pub fn run_misaligned(config: &ExperimentConfig) -> Result<Outcome, RunError> {
    let mut p: SlotParams = config.typed()?;
    p.gripper = config.gripper()?;
    p.validate()?;
    let (mut out, r, op) = run_all("misaligned-insertion", &p)?;
    let k_u = p.controller.user_gain;
    let ev = event_lines(&p);
    out.plots = vec![
        plots::chart_plot(
            "forces_y.svg",
            "Contact and input forces along payload Y (Figure 40)",
            &plots::force_chart(
                &r,
                "Forces along payload Y (up; cf. Figure 40)",
                1,
                "Y",
                k_u,
                &ev,
            ),
        ),
        plots::chart_plot(
            "forces_x.svg",
            "Contact and input forces along payload X (Figure 41)",
            &plots::force_chart(
                &r,
                "Forces along payload X (across the slot; cf. Figure 41)",
                0,
                "X",
                k_u,
                &ev,
            ),
        ),
        plots::chart_plot(
            "torque_pitch.svg",
            "Contact torque about the pitch axis, payload X (Figure 42)",
            &plots::torque_chart(
                &r,
                "Contact torque about payload X, pitch (cf. Figure 42)",
                0,
                &ev,
            ),
        ),
        plots::chart_plot(
            "torque_yaw.svg",
            "Contact torque about the yaw axis, payload Y (Figure 43)",
            &plots::torque_chart(
                &r,
                "Contact torque about payload Y, yaw (cf. Figure 43)",
                1,
                &ev,
            ),
        ),
        plots::chart_plot(
            "endpoint.svg",
            "Desired and actual endpoint in the wing axes",
            &plots::endpoint_chart(&r, "Desired and actual endpoint, wing axes"),
        ),
        plots::chart_plot(
            "lug_depth.svg",
            "Lug depth and wall margin",
            &depth_chart(&p, &r),
        ),
        plots::chart_plot("attitude.svg", "Payload attitude", &attitude_chart(&p, &r)),
    ];
    out.plots.push(plots::chart_plot(
        "operator_lug_depth.svg",
        "The perceiving operator from the nominal start: lug depth and wall margin",
        &depth_chart(&p, &op.record),
    ));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_tomls_match_the_parameter_type_and_defaults() {
        for (name, toml, expect) in [
            ("aligned-insertion", ALIGNED_TOML, SlotParams::aligned()),
            (
                "misaligned-insertion",
                MISALIGNED_TOML,
                SlotParams::misaligned(),
            ),
        ] {
            let c = ExperimentConfig::parse(name, toml).unwrap();
            let p: SlotParams = c.typed().unwrap();
            p.validate().unwrap();
            assert_eq!(p, expect, "{name}");
            crate::thesis::thesis_section(&c).unwrap();
        }
    }

    #[test]
    fn validation_names_the_key() {
        let mut p = SlotParams::aligned();
        p.user.slide_start_s = p.user.approach_start_s - 1.0;
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .contains("user.slide_start_s"));
        let mut p = SlotParams::aligned();
        p.envelope.contact_mu = [0.4, 0.3];
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .contains("envelope.contact_mu[1]"));
        let mut p = SlotParams::aligned();
        p.operator.eyes.rate_hz = 0.0;
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .contains("operator.eyes.rate_hz"));
        let mut p = SlotParams::misaligned();
        p.success.hold_s = -1.0;
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .contains("success.hold_s"));
    }

    #[test]
    fn user_forces_follow_the_thesis_timeline() {
        let p = SlotParams::aligned();
        let f = |t| p.user_force(&p.pose, t);
        assert_eq!(f(2.9), Vector3::zeros());
        assert!((f(5.0) - Vector3::new(0.0, 100.0, 0.0)).norm() < 1e-12);
        // The slot is on the +X side of a start offset to −X: the push is towards +X.
        assert!((f(10.0) - Vector3::new(100.0, 100.0, 0.0)).norm() < 1e-12);
        // 70.7 N at 45° to the slot: 50 N along, 50 N across (towards the far wall).
        let s = f(15.0);
        assert!(
            (s.x - 70.7 * 0.5f64.sqrt()).abs() < 1e-9 && (s.z - 70.7 * 0.5f64.sqrt()).abs() < 1e-9
        );
        assert!((s.y - 100.0).abs() < 1e-12);
        // Mirrored start: the push across changes sign, the slide component does not.
        let m = p.mirrored_pose();
        assert!((p.user_force(&m, 10.0).x + 100.0).abs() < 1e-12);
        let q = SlotParams::misaligned();
        assert!((q.user_force(&q.pose, 10.0) - Vector3::new(150.0, 100.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn slot_lug_weight_is_one_over_the_top_face_samples() {
        let p = slot_payload();
        let g = p.build().unwrap();
        let top = p.lug_top_y();
        for lug in 0..2u16 {
            let n = g
                .points()
                .iter()
                .filter(|s| s.primitive == lug && (s.position_payload.y - top).abs() < 1e-12)
                .count();
            assert_eq!(n, SLOT_LUG_TOP_SAMPLES, "lug {lug}");
        }
        let a = SlotParams::aligned();
        assert!(
            (a.contact_weights.lug_point_weight * SLOT_LUG_TOP_SAMPLES as f64 - 1.0).abs() < 1e-15
        );
    }

    #[test]
    fn first_held_needs_the_whole_hold() {
        let f = [false, true, true, false, true, true, true, true];
        assert_eq!(first_held(&f, 2), Some(1));
        assert_eq!(first_held(&f, 3), Some(4));
        assert_eq!(first_held(&f, 5), None);
        assert_eq!(first_held(&[], 1), None);
    }
}
