//! The slot insertions done by the perceiving operator ([`crate::operator`]) instead of the
//! thesis's open-loop pushes: the nominal start on both sides (metrics `operator.*`), and the
//! randomised trials of `heavylift sweep aligned-insertion | misaligned-insertion` drawn from
//! the experiment's `[envelope]` ([`EnvelopeParams`]).
//!
//! A trial draws its start (offset, misalignment, side), the plant's mismatch against the
//! controller (joint friction scale, contact friction, the controller's payload mass and
//! centre of mass), the force sensors' noise and post-tare drift, and the operator's delay,
//! all from its own seed. The operator sees the payload and the slot through its eyes only.
//! The trial stops once decided: inserted (both lugs inserted together for `success.hold_s`)
//! and still inserted `envelope.seated_check_s` later, the operator given up, or
//! `envelope.max_duration_s`.
//!
//! Success: inserted, still seated at the end, no controller fault or watchdog stop, and the
//! peak contact force (1 kHz, impacts included) below the controller's configured limit
//! (`watchdog.max_force_n`). The insertion time is counted from the operator's start.

use std::collections::BTreeMap;

use heavylift_sim::ContactParams;
use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::geometry::{lug_state, Lug};
use super::params::{in_range, PoseParams, SensorParams};
use super::setup::{misalignment_rotation, rig_spec, Mismatch, RunRecord, Sample};
use super::slot::{slot_metrics, SlotMetrics, SlotParams, TrialOutcome as Geometric};
use crate::operator::{Eyes, EyesParams, Feel, Operator, PerceivingHand, Phase, TaskKnowledge};
use crate::registry::RunError;
use crate::rig::{self, SensorDrift};
use crate::sweep::TrialOutcome;
use crate::{ConfigError, ExperimentConfig, Outcome};

/// The `[envelope]` of a slot insertion: what a sweep trial draws. Every range is uniform;
/// `±a` means `[−a, a]` around the experiment's nominal value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvelopeParams {
    /// Start offset around `pose.offset_m`, ± m per payload axis (X across, Y up, Z along).
    /// Each in [0, 0.3]. Default ±0.10, ±0.03, ±0.10 (issue 13).
    pub offset_m: [f64; 3],
    /// Misalignment around `pose.misalignment_deg`, ± deg about payload X (pitch), Y (yaw),
    /// Z (roll). Each in [0, 10]. Default ±5 each.
    pub misalignment_deg: [f64; 3],
    /// Draw the start side: each trial is mirrored (offset X, yaw and roll negated: the other
    /// side of the slot) with probability 1/2. Default true.
    pub both_sides: bool,
    /// The lug tops start at least this far below the wing (the start is lowered when a draw
    /// would put a lug closer or into the wing), m. Range [0, 0.1]. Default 0.01.
    pub min_clearance_m: f64,
    /// Scale of the plant's joint friction (all joints; the controller's compensation is not
    /// told), [lo, hi]. Each in [0, 3]. Default [0.7, 1.3].
    pub friction_scale: [f64; 2],
    /// Static contact friction coefficient, [lo, hi]; the dynamic one keeps the ratio of
    /// `contact`. Each in [0, 1.5]. Default [0.2, 0.45].
    pub contact_mu: [f64; 2],
    /// Force-sensor noise (both sensors, 1σ), [lo, hi] N. Each in [0, 100]. Default [0, 2].
    pub force_noise_n: [f64; 2],
    /// Torque-sensor noise, [lo, hi] N·m. Each in [0, 100]. Default [0, 0.5].
    pub torque_noise_nm: [f64; 2],
    /// Drift of each sensor force component after the tare, ± N. Range [0, 100]. Default 5.
    pub force_drift_n: f64,
    /// Drift of each torque component after the tare, ± N·m. Range [0, 100]. Default 1.
    pub torque_drift_nm: f64,
    /// The controller's payload mass error, ± fraction. Range [0, 0.5]. Default 0.1.
    pub payload_mass_error: f64,
    /// The controller's payload centre-of-mass error, ± m per axis. Range [0, 0.2]. Default
    /// 0.02.
    pub payload_com_error_m: f64,
    /// The operator's visual delay, [lo, hi] s. Each in [0, 1]. Default [0.15, 0.35].
    pub operator_delay_s: [f64; 2],
    /// Longest trial, s. Range (0, 120]. Default 30.
    pub max_duration_s: f64,
    /// After the insertion (held `success.hold_s`), the trial runs this much longer and the
    /// payload must still be inserted at its end, s. Range [0, 10]. Default 1.
    pub seated_check_s: f64,
}

impl Default for EnvelopeParams {
    fn default() -> Self {
        Self {
            offset_m: [0.10, 0.03, 0.10],
            misalignment_deg: [5.0; 3],
            both_sides: true,
            min_clearance_m: 0.01,
            friction_scale: [0.7, 1.3],
            contact_mu: [0.2, 0.45],
            force_noise_n: [0.0, 2.0],
            torque_noise_nm: [0.0, 0.5],
            force_drift_n: 5.0,
            torque_drift_nm: 1.0,
            payload_mass_error: 0.1,
            payload_com_error_m: 0.02,
            operator_delay_s: [0.15, 0.35],
            max_duration_s: 30.0,
            seated_check_s: 1.0,
        }
    }
}

fn range_ok(key: &str, r: [f64; 2], lo: f64, hi: f64) -> Result<(), ConfigError> {
    in_range(&format!("{key}[0]"), r[0], lo, hi)?;
    in_range(&format!("{key}[1]"), r[1], r[0], hi)
}

impl EnvelopeParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for i in 0..3 {
            in_range(
                &format!("envelope.offset_m[{i}]"),
                self.offset_m[i],
                0.0,
                0.3,
            )?;
            in_range(
                &format!("envelope.misalignment_deg[{i}]"),
                self.misalignment_deg[i],
                0.0,
                10.0,
            )?;
        }
        in_range("envelope.min_clearance_m", self.min_clearance_m, 0.0, 0.1)?;
        range_ok("envelope.friction_scale", self.friction_scale, 0.0, 3.0)?;
        range_ok("envelope.contact_mu", self.contact_mu, 0.0, 1.5)?;
        range_ok("envelope.force_noise_n", self.force_noise_n, 0.0, 100.0)?;
        range_ok("envelope.torque_noise_nm", self.torque_noise_nm, 0.0, 100.0)?;
        in_range("envelope.force_drift_n", self.force_drift_n, 0.0, 100.0)?;
        in_range("envelope.torque_drift_nm", self.torque_drift_nm, 0.0, 100.0)?;
        in_range(
            "envelope.payload_mass_error",
            self.payload_mass_error,
            0.0,
            0.5,
        )?;
        in_range(
            "envelope.payload_com_error_m",
            self.payload_com_error_m,
            0.0,
            0.2,
        )?;
        range_ok("envelope.operator_delay_s", self.operator_delay_s, 0.0, 1.0)?;
        in_range("envelope.max_duration_s", self.max_duration_s, 1e-3, 120.0)?;
        in_range("envelope.seated_check_s", self.seated_check_s, 0.0, 10.0)
    }
}

/// heavylift's insertion mode for the operated runs (the `[operated_controller]` block): what
/// differs from the thesis's law of `[controller]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatedController {
    /// The wrist carries the contact load (`controller.contact_feedforward.enabled`).
    /// Default true.
    pub contact_feedforward: bool,
    /// Gain on the handle torque, k_U,r. Range [0, 100]. Default 15.
    pub user_torque_gain: f64,
}

impl Default for OperatedController {
    fn default() -> Self {
        Self {
            contact_feedforward: true,
            user_torque_gain: 15.0,
        }
    }
}

impl OperatedController {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        in_range(
            "operated_controller.user_torque_gain",
            self.user_torque_gain,
            0.0,
            100.0,
        )
    }

    /// `p` with these settings.
    pub fn apply(&self, p: &mut SlotParams) {
        p.controller.contact_feedforward.enabled = self.contact_feedforward;
        p.controller.user_torque_gain = self.user_torque_gain;
    }
}

/// One operated run's set-up: the start, the plant's mismatch, the sensors, the contact and
/// the operator's eyes.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// The start.
    pub pose: PoseParams,
    /// Plant against controller.
    pub mismatch: Mismatch,
    /// Force sensors.
    pub sensors: SensorParams,
    /// Contact.
    pub contact: ContactParams,
    /// The operator's eyes.
    pub eyes: EyesParams,
    /// Seed of the plant's sensor noise and of the eyes.
    pub seed: u64,
}

impl Case {
    /// The experiment's nominal start and plant, mirrored when `mirrored`.
    pub fn nominal(p: &SlotParams, mirrored: bool) -> Self {
        Self {
            pose: if mirrored {
                p.mirrored_pose()
            } else {
                p.pose.clone()
            },
            mismatch: Mismatch::default(),
            sensors: p.sensors,
            contact: p.contact,
            eyes: p.operator.eyes,
            seed: p.seed,
        }
    }

    /// The case of trial seed `seed`, drawn from `p.envelope`, with the drawn values by name.
    /// A start the arm cannot reach (inverse kinematics outside the joint limits: the arm's
    /// extension covers ±0.2 m about the reference pose) is drawn again from the same stream,
    /// at most 50 times; `redraws` counts them.
    pub fn draw(p: &SlotParams, seed: u64) -> Result<(Self, BTreeMap<String, f64>), RunError> {
        let model = heavylift_model::load(&p.robot)
            .map_err(|e| super::params::invalid("robot", e.to_string()))?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for redraws in 0..50 {
            let (case, mut values) = Self::draw_once(p, &mut rng, seed);
            if super::setup::build_geometry(&p.scene(&case.pose), &model).is_ok() {
                values.insert("redraws".into(), redraws as f64);
                return Ok((case, values));
            }
        }
        Err(RunError::Failed(format!(
            "trial seed {seed}: no reachable start in 50 draws from the envelope"
        )))
    }

    fn draw_once(p: &SlotParams, rng: &mut ChaCha8Rng, seed: u64) -> (Self, BTreeMap<String, f64>) {
        let env = &p.envelope;
        // Every draw takes one number from the stream whatever its width, so that changing
        // one range of the envelope leaves the other draws of a trial as they were.
        let mut sym = |a: f64| a * rng.gen_range(-1.0..=1.0);
        let mut pose = p.pose.clone();
        for i in 0..3 {
            pose.offset_m[i] += sym(env.offset_m[i]);
            pose.misalignment_deg[i] += sym(env.misalignment_deg[i]);
        }
        let com = [
            sym(env.payload_com_error_m),
            sym(env.payload_com_error_m),
            sym(env.payload_com_error_m),
        ];
        let mass = 1.0 + sym(env.payload_mass_error);
        let drift = SensorDrift {
            after_s: 0.0,
            handle: heavylift_model::io::Wrench {
                force: Vector3::new(
                    sym(env.force_drift_n),
                    sym(env.force_drift_n),
                    sym(env.force_drift_n),
                ),
                torque: Vector3::new(
                    sym(env.torque_drift_nm),
                    sym(env.torque_drift_nm),
                    sym(env.torque_drift_nm),
                ),
            },
            contact: heavylift_model::io::Wrench {
                force: Vector3::new(
                    sym(env.force_drift_n),
                    sym(env.force_drift_n),
                    sym(env.force_drift_n),
                ),
                torque: Vector3::new(
                    sym(env.torque_drift_nm),
                    sym(env.torque_drift_nm),
                    sym(env.torque_drift_nm),
                ),
            },
        };
        let mut within = |r: [f64; 2]| r[0] + (r[1] - r[0]) * rng.gen_range(0.0..=1.0);
        let friction_scale = within(env.friction_scale);
        let mu = within(env.contact_mu);
        let force_noise = within(env.force_noise_n);
        let torque_noise = within(env.torque_noise_nm);
        let delay = within(env.operator_delay_s);
        let mirrored = env.both_sides && rng.gen_bool(0.5);
        if mirrored {
            pose.offset_m[0] = -pose.offset_m[0];
            pose.misalignment_deg[1] = -pose.misalignment_deg[1];
            pose.misalignment_deg[2] = -pose.misalignment_deg[2];
        }
        // Keep the lug tops below the wing.
        let top = highest_lug_corner(p, &pose);
        let lowered = (top + env.min_clearance_m).max(0.0);
        pose.offset_m[1] -= lowered;
        let mut contact = p.contact;
        let ratio = if contact.static_friction > 0.0 {
            contact.dynamic_friction / contact.static_friction
        } else {
            1.0
        };
        contact.static_friction = mu;
        contact.dynamic_friction = mu * ratio;
        let mut sensors = p.sensors;
        sensors.force_noise_n = force_noise;
        sensors.torque_noise_nm = torque_noise;
        let mut eyes = p.operator.eyes;
        eyes.delay_s = delay;
        let mut values = BTreeMap::new();
        for (i, a) in ["x", "y", "z"].iter().enumerate() {
            values.insert(format!("offset_{a}_m"), pose.offset_m[i]);
            values.insert(format!("com_error_{a}_m"), com[i]);
        }
        for (i, a) in ["pitch", "yaw", "roll"].iter().enumerate() {
            values.insert(format!("{a}_deg"), pose.misalignment_deg[i]);
        }
        values.insert("side".into(), if mirrored { -1.0 } else { 1.0 });
        values.insert("lowered_m".into(), lowered);
        values.insert("friction_scale".into(), friction_scale);
        values.insert("contact_mu".into(), mu);
        values.insert("force_noise_n".into(), force_noise);
        values.insert("torque_noise_nm".into(), torque_noise);
        values.insert("payload_mass_factor".into(), mass);
        values.insert("operator_delay_s".into(), delay);
        (
            Self {
                pose,
                mismatch: Mismatch {
                    friction_scale,
                    payload_mass_factor: mass,
                    payload_com_offset_m: com,
                    drift,
                },
                sensors,
                contact,
                eyes,
                seed,
            },
            values,
        )
    }
}

/// Height of the highest lug top corner above the wing underside at the start `pose`, m
/// (negative: below).
fn highest_lug_corner(p: &SlotParams, pose: &PoseParams) -> f64 {
    let pl = &p.payload;
    // The start payload pose in the mating frame: the reference payload frame is the mating
    // frame lowered by the lug top height.
    let rel = nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(
            pose.offset_m[0],
            pose.offset_m[1] - pl.lug_top_y(),
            pose.offset_m[2],
        ),
        misalignment_rotation(&pose.misalignment_deg),
    );
    let mut top = f64::NEG_INFINITY;
    for (w, z) in [
        (pl.front_lug_width_m, 0.5 * pl.lug_spacing_m),
        (pl.rear_lug_width_m, -0.5 * pl.lug_spacing_m),
    ] {
        for sx in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                let c = Point3::new(sx * 0.5 * w, pl.lug_top_y(), z + sz * 0.5 * pl.lug_length_m);
                top = top.max((rel * c).y);
            }
        }
    }
    top
}

/// The handle's (endpoint's) origin in the payload frame: where the operator holds it.
fn handle_payload(p: &SlotParams) -> Point3<f64> {
    heavylift_model::load(&p.robot)
        .map(|m| {
            let e = crate::rig::to_isometry(&m.endpoint.pose_in_last_link);
            let pl = crate::rig::to_isometry(&m.payload_frame.pose_in_last_link);
            Point3::from((pl.inverse() * e).translation.vector)
        })
        .unwrap_or_else(|_| Point3::origin())
}

/// What the operator knows of the slot task.
pub fn task_knowledge(p: &SlotParams) -> TaskKnowledge {
    let pl = &p.payload;
    let y = pl.lug_top_y();
    let z = 0.5 * pl.lug_spacing_m;
    TaskKnowledge {
        lug_tips_payload: [Point3::new(0.0, y, z), Point3::new(0.0, y, -z)],
        lug_half_width_m: 0.5 * pl.front_lug_width_m.max(pl.rear_lug_width_m),
        slot_half_width_m: 0.5 * p.wing.slot_width_m,
        seat_depth_m: [p.wing.slot_depth_m; 2],
        along_target_m: None,
        handle_payload: handle_payload(p),
    }
}

/// The controller as the practised operator feels it (free-space speed per push).
pub fn feel(p: &SlotParams) -> Feel {
    let c = &p.controller;
    let min = |v: [f64; 3]| v.iter().copied().fold(f64::INFINITY, f64::min);
    Feel {
        translational_m_s_per_n: c.user_gain * min(c.translational_admittance),
        rotational_rad_s_per_nm: c.user_torque_gain * min(c.rotational_admittance),
        rotational_compliance_rad_per_nm: 0.0,
    }
}

/// An operated run and how it ended.
#[derive(Clone, Debug)]
pub struct OperatedRun {
    /// The run.
    pub record: RunRecord,
    /// Its metrics (as the thesis runs').
    pub metrics: SlotMetrics,
    /// The outcome as a sweep reports it.
    pub outcome: TrialOutcome,
}

/// Runs `case` with the operator; `stop_early` ends the run once it is decided.
pub fn run_case(
    p: &SlotParams,
    case: &Case,
    stop_early: bool,
    progress: (f64, f64),
) -> Result<OperatedRun, RunError> {
    let env = &p.envelope;
    let mut q = p.clone();
    p.operated_controller.apply(&mut q);
    q.sensors = case.sensors;
    q.contact = case.contact;
    q.user.slide = false;
    q.timing.duration_s = env.max_duration_s;
    let mut scene = q.scene(&case.pose);
    scene.mismatch = case.mismatch;
    scene.seed = case.seed;
    let (spec, geometry) = rig_spec(&scene)?;
    let force_limit = spec.controller.watchdog.max_force_n;
    let eyes = Eyes::new(case.eyes, geometry.mating_world, case.seed);
    let mut operator_params = p.operator;
    operator_params.eyes = case.eyes;
    let operator = Operator::new(operator_params, task_knowledge(p), feel(&q));
    let mut hand = PerceivingHand::new(eyes, operator);
    let hold = p.success.hold_s;
    let check = env.seated_check_s;
    let mut since: Option<f64> = None;
    let mut inserted_at: Option<f64> = None;
    let gave_up = Phase::GaveUp.index();
    let mut until = |s: &Sample| {
        let both = [Lug::Front, Lug::Rear]
            .iter()
            .all(|&l| lug_state(s, &q.payload, &q.wing, l, &q.success).inserted);
        if both {
            let t0 = *since.get_or_insert(s.t);
            if inserted_at.is_none() && s.t - t0 >= hold {
                inserted_at = Some(t0);
            }
        } else {
            since = None;
        }
        let decided = inserted_at.is_some_and(|t0| s.t - t0 >= hold + check);
        stop_early && (decided || s.phase == gave_up)
    };
    let r = rig::run(spec, &mut hand, Some(&mut until), progress)?;
    let record = RunRecord {
        samples: r.samples,
        geometry,
        fault: r.fault,
        watchdog_event: r.watchdog_event,
        max_contacts: r.max_contacts,
    };
    let metrics = slot_metrics(&q, &record);
    let kind = super::slot::classify(&q, &case.pose, &record, &metrics);
    let op = hand.operator();
    let peak = metrics.max_contact_force_n;
    let failure = if record.fault.is_some() {
        Some("controller_fault")
    } else if record.watchdog_event.is_some() {
        Some("watchdog_stop")
    } else if metrics.inserted && !metrics.inserted_at_end {
        Some("fell_out")
    } else if metrics.inserted && peak > force_limit {
        Some("force_limit")
    } else if metrics.inserted {
        None
    } else {
        Some(match kind {
            Geometric::Inserted | Geometric::EnteredNotSeated => "entered_not_seated",
            Geometric::OneLugEntered => "one_lug_entered",
            Geometric::CrossedTheSlot => "crossed_the_slot",
            Geometric::DidNotReachTheSlot => "did_not_reach_the_slot",
        })
    };
    let simulated = record.samples.last().map_or(0.0, |s| s.t);
    let outcome = TrialOutcome {
        success: failure.is_none(),
        failure: failure.map(String::from),
        insertion_time_s: metrics
            .inserted
            .then_some(metrics.insertion_time_s - p.operator.start_s),
        peak_contact_force_n: peak,
        sustained_contact_force_n: metrics.max_contact_force_filtered_n,
        start_plane: [case.pose.offset_m[0], case.pose.offset_m[1]],
        simulated_s: simulated,
        note: format!(
            "operator ended in {} after {} retries; {:.1} s simulated{}{}",
            op.phase().name(),
            op.retries(),
            simulated,
            record
                .fault
                .as_deref()
                .map(|f| format!("; fault {f}"))
                .unwrap_or_default(),
            record
                .watchdog_event
                .as_deref()
                .map(|w| format!("; watchdog {w}"))
                .unwrap_or_default(),
        ),
    };
    Ok(OperatedRun {
        record,
        metrics,
        outcome,
    })
}

/// The operator's runs from the nominal start on both sides: metrics `operator.*` and
/// `operator.*.mirrored`, one note each.
pub fn record_nominal(
    out: &mut Outcome,
    p: &SlotParams,
    progress: (f64, f64),
) -> Result<OperatedRun, RunError> {
    let half = (progress.0, 0.5 * progress.1);
    let main = run_case(p, &Case::nominal(p, false), true, half)?;
    let mirrored = run_case(
        p,
        &Case::nominal(p, true),
        true,
        (progress.0 + half.1, half.1),
    )?;
    for (suffix, r) in [("", &main), (".mirrored", &mirrored)] {
        let o = &r.outcome;
        out.flag(format!("operator.inserted{suffix}"), o.success);
        out.metric(
            format!("operator.insertion_time_s{suffix}"),
            o.insertion_time_s.unwrap_or(f64::NAN),
            "s",
        );
        out.metric(
            format!("operator.peak_contact_force_n{suffix}"),
            o.peak_contact_force_n,
            "N",
        );
        out.notes.push(format!(
            "operator{}: {}; {}",
            if suffix.is_empty() {
                ""
            } else {
                " (mirrored start)"
            },
            o.failure.as_deref().unwrap_or("inserted and seated"),
            o.note
        ));
    }
    Ok(main)
}

/// A sweep trial of a slot insertion (`experiment` names the parameter defaults' source).
pub fn trial(
    config: &ExperimentConfig,
    seed: u64,
) -> Result<(BTreeMap<String, f64>, TrialOutcome), RunError> {
    let mut p: SlotParams = config.typed()?;
    p.gripper = config.gripper()?;
    p.validate()?;
    let (case, values) = Case::draw(&p, seed)?;
    let r = run_case(&p, &case, true, (0.0, 0.0))?;
    Ok((values, r.outcome))
}

/// A sweep trial in full: the drawn values and the outcome as metrics, the recorded series
/// and the lug-depth and attitude plots.
pub fn trial_detail(config: &ExperimentConfig, seed: u64) -> Result<Outcome, RunError> {
    let mut p: SlotParams = config.typed()?;
    p.gripper = config.gripper()?;
    p.validate()?;
    let (case, values) = Case::draw(&p, seed)?;
    let r = run_case(&p, &case, true, (0.0, 1.0))?;
    let mut out = crate::sweep::trial_outcome(&config.name, seed, &values, &r.outcome);
    out.series
        .push(super::plots::series_of(&r.record, "trial", 10));
    out.plots.push(super::plots::chart_plot(
        "lug_depth.svg",
        "Lug depth and wall margin",
        &super::slot::depth_chart(&p, &r.record),
    ));
    out.plots.push(super::plots::chart_plot(
        "attitude.svg",
        "Payload attitude",
        &super::slot::attitude_chart(&p, &r.record),
    ));
    Ok(out)
}
