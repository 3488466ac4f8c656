//! `adept-two-lug-insertion` done by the perceiving operator ([`crate::operator`]) instead of
//! the scripted user of Figure 71 (which reads the plant's exact q, q̇ and twists towards the
//! true rail yaw; it stays as the replication): the nominal start on both sides of the
//! pockets (metrics `operator.*`), and the randomised trials of `heavylift sweep
//! adept-two-lug-insertion` drawn from the experiment's `[envelope]`.
//!
//! The operator works the rail as the full-scale one works the wing's slot: the rail's
//! mating frame is its slot frame (x across, y down into the pockets, z forward), it knows
//! the lugs, the pockets' width and depth and that the payload ends fully forward (Figure 71
//! step 6), and it feels the Adept's law (`user_admittance_m_s_n` per newton, the handle
//! torque's gain per newton-metre). The SCARA keeps the payload level, so it corrects only
//! the turn about the vertical (`operator.rotate_axes = [false, true, false]`). Its pushes
//! load the arm as a person's do (`plant.apply_handle_wrench`).
//!
//! A trial draws the start (across, up, along, yaw; either side), the plant's mismatch (joint
//! friction scale, the controller's payload mass and centre of mass on top of the 4.3.4.3
//! gravity error), the contact friction, the force sensors' noise and post-tare drift, and
//! the operator's delay. It stops once decided: inserted (both lugs in their pockets, the
//! rear at its bottom, fully forward) for `envelope.seated_check_s`, the operator given up,
//! or `envelope.max_duration_s`. Success as for the full scale: inserted, still inserted at
//! the end, no controller fault or watchdog stop, the peak contact force below the
//! controller's configured limit (`watchdog.max_force_n`).
//!
//! # Status (measured, not yet the figure)
//! `heavylift sweep adept-two-lug-insertion --trials 20 --seed 11`: 2 of 20 inserted (p50
//! 12.3 s); failures 17 `no_lug_entered`, 1 `rear_lug_only`. What stops it, from the trials'
//! series (`--trial K --out DIR`):
//! - the law makes the contact `1/contact_gain` = 5 times the push, so a 3 N press puts 15 N
//!   on the rear lug, whose friction 0.34 m from the wrist turns the payload against joint
//!   4's 5 N·m/rad by degrees (both lugs in need 0.1°); hence the 1 N slide press and the
//!   0.6 N lean of the defaults (3 N and 1.5 N, the script's: 0 of 10);
//! - joint 3 (the quill) sticks: its feed-forward is off at rest (the velocity dead band),
//!   so the PD must build ~9 cm of error (Table 9's 14.6 N at 160 N/m) to break away, and
//!   the admittance reference, wound up away from the stuck joint during contact, takes
//!   seconds to come back: the lug hovers 0.3 mm over its pocket for the rest of the trial.
//!   A controller-side fix (a leash on the insertion reference's lead over the measured
//!   joint, or the feed-forward from the desired velocity in insertion mode) is the next
//!   step; not measured yet;
//! - the seen depth of a lug 0.34 m from the middle carries the 0.5° rotation noise as ±3 mm.
//!
//! What the operator already does for the Adept: it twists by integrating its torque on the
//! compliant wrist ([`Feel::rotational_compliance_rad_per_nm`]; proportional twisting at
//! the law's gain swings the payload ±25°), steers the leading (longer) lug rather than the
//! lugs' middle, leans into the slide (`operator.slide_push_n`), and counts a lug in only
//! within the pocket's width. The scripted replication (Figure 71) is unchanged.

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::params::{in_range, invalid};
use super::rig::rig_spec;
use super::scene::load_robot;
use super::two_lug::{
    inserted_at, insertion_outcome, insertion_scene_at, lug_states, peak_contact_force,
    start_in_mating, InsertionParams, InsertionRun,
};
use crate::operator::{Eyes, Feel, Operator, PerceivingHand, Phase, TaskKnowledge};
use crate::registry::RunError;
use crate::rig::{self, SensorDrift};
use crate::sweep::TrialOutcome;
use crate::{ConfigError, ExperimentConfig, Outcome};

/// heavylift's insertion mode for the operator's runs on the AdeptOne (the replication keeps
/// the thesis's law of `[controller]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdeptOperatedController {
    /// Gain on the handle torque, k_U,r (`AdmittanceParams::user_torque_gain`), or the
    /// law's `k_U = 1/contact_gain` when absent. Range [0, 100].
    pub user_torque_gain: Option<f64>,
}

impl AdeptOperatedController {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if let Some(g) = self.user_torque_gain {
            in_range("operated_controller.user_torque_gain", g, 0.0, 100.0)?;
        }
        Ok(())
    }
}

/// One operated run's set-up.
#[derive(Clone, Debug, PartialEq)]
pub struct AdeptCase {
    /// Payload start in the rail's mating frame.
    pub payload_in_mating: Isometry3<f64>,
    /// Its yaw from the rail's line, rad.
    pub yaw0: f64,
    /// Scale of the plant's joint friction.
    pub friction_scale: f64,
    /// The controller's payload mass over the true one.
    pub payload_mass_factor: f64,
    /// The controller's payload centre-of-mass error, link-4 axes, m.
    pub payload_com_offset_m: [f64; 3],
    /// Sensor drift after the tare.
    pub drift: SensorDrift,
    /// Static and dynamic contact friction.
    pub contact_mu: [f64; 2],
    /// Sensor noise, N and N·m (1σ).
    pub noise: [f64; 2],
    /// The operator's visual delay, s.
    pub delay_s: f64,
    /// Seed of the sensor noise and of the eyes.
    pub seed: u64,
}

impl AdeptCase {
    /// The experiment's nominal start (mirrored: the other side of the pockets).
    pub fn nominal(p: &InsertionParams, mirrored: bool) -> Self {
        let mut s = p.start;
        if mirrored {
            s.rear_lug_offset_m = -s.rear_lug_offset_m;
            s.front_lug_offset_m = -s.front_lug_offset_m;
        }
        let (payload_in_mating, yaw0) = start_in_mating(p, &s);
        Self {
            payload_in_mating,
            yaw0,
            friction_scale: 1.0,
            payload_mass_factor: 1.0,
            payload_com_offset_m: [0.0; 3],
            drift: SensorDrift::default(),
            contact_mu: [p.contact.static_friction, p.contact.dynamic_friction],
            noise: [p.plant.force_noise_n, p.plant.torque_noise_nm],
            delay_s: p.operator.eyes.delay_s,
            seed: p.seed,
        }
    }

    /// The case of trial seed `seed`, drawn from `p.envelope` around the nominal start, with
    /// the drawn values by name. Across, up and along are the rail's x, −y and z; the yaw is
    /// `misalignment_deg[1]` (the SCARA cannot pitch or roll its payload).
    pub fn draw(p: &InsertionParams, seed: u64) -> (Self, BTreeMap<String, f64>) {
        let env = &p.envelope;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut sym = |a: f64| a * rng.gen_range(-1.0..=1.0);
        let (nominal, yaw_nominal) = start_in_mating(p, &p.start);
        let n = nominal.translation.vector;
        let mut across = n.x + sym(env.offset_m[0]);
        let up = sym(env.offset_m[1]);
        let along = n.z + sym(env.offset_m[2]);
        let mut yaw = yaw_nominal + sym(env.misalignment_deg[1]).to_radians();
        let com = [
            sym(env.payload_com_error_m),
            sym(env.payload_com_error_m),
            sym(env.payload_com_error_m),
        ];
        let mass = 1.0 + sym(env.payload_mass_error);
        let mut wrench = |f: f64, t: f64| heavylift_model::io::Wrench {
            force: Vector3::new(sym(f), sym(f), sym(f)),
            torque: Vector3::new(sym(t), sym(t), sym(t)),
        };
        let drift = SensorDrift {
            after_s: 0.0,
            handle: wrench(env.force_drift_n, env.torque_drift_nm),
            contact: wrench(env.force_drift_n, env.torque_drift_nm),
        };
        let mut within = |r: [f64; 2]| r[0] + (r[1] - r[0]) * rng.gen_range(0.0..=1.0);
        let friction_scale = within(env.friction_scale);
        let mu = within(env.contact_mu);
        let force_noise = within(env.force_noise_n);
        let torque_noise = within(env.torque_noise_nm);
        let delay = within(env.operator_delay_s);
        let mirrored = env.both_sides && rng.gen_bool(0.5);
        if mirrored {
            across = -across;
            yaw = -yaw;
        }
        // The rear (lowest) tip at least `min_clearance_m` above the rail (mating y is down:
        // the payload rests on the rail at `rest_y`, the nominal start is `n.y`).
        let rest_y = -p.two_lug.lug_top_y() - p.rear_lug_extra_m;
        let height = (rest_y - (n.y - up)).max(env.min_clearance_m);
        let payload_in_mating = Isometry3::from_parts(
            Translation3::new(across, rest_y - height, along),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), yaw),
        );
        let ratio = if p.contact.static_friction > 0.0 {
            p.contact.dynamic_friction / p.contact.static_friction
        } else {
            1.0
        };
        let mut values = BTreeMap::new();
        values.insert("across_m".into(), across);
        values.insert("height_m".into(), height);
        values.insert("along_m".into(), along);
        values.insert("yaw_deg".into(), yaw.to_degrees());
        values.insert("side".into(), if mirrored { -1.0 } else { 1.0 });
        for (i, a) in ["x", "y", "z"].iter().enumerate() {
            values.insert(format!("com_error_{a}_m"), com[i]);
        }
        values.insert("friction_scale".into(), friction_scale);
        values.insert("contact_mu".into(), mu);
        values.insert("force_noise_n".into(), force_noise);
        values.insert("torque_noise_nm".into(), torque_noise);
        values.insert("payload_mass_factor".into(), mass);
        values.insert("operator_delay_s".into(), delay);
        (
            Self {
                payload_in_mating,
                yaw0: yaw,
                friction_scale,
                payload_mass_factor: mass,
                payload_com_offset_m: com,
                drift,
                contact_mu: [mu, mu * ratio],
                noise: [force_noise, torque_noise],
                delay_s: delay,
                seed,
            },
            values,
        )
    }
}

/// Checks what the operated runs need beyond [`InsertionParams::validate`].
pub fn validate(p: &InsertionParams) -> Result<(), ConfigError> {
    p.operated_controller.validate()?;
    p.operator.validate("operator")?;
    p.envelope.validate()?;
    let m = p.envelope.misalignment_deg;
    if m[0] != 0.0 || m[2] != 0.0 {
        return Err(invalid(
            "envelope.misalignment_deg",
            "the SCARA keeps its payload level: only the yaw (the second entry) may vary",
        ));
    }
    if p.operator.start_s < p.timing.settle_s {
        return Err(invalid(
            "operator.start_s",
            format!(
                "{} is before the end of the tare (timing.settle_s = {})",
                p.operator.start_s, p.timing.settle_s
            ),
        ));
    }
    if p.envelope.max_duration_s > 60.0 || p.envelope.max_duration_s <= p.operator.start_s {
        return Err(invalid(
            "envelope.max_duration_s",
            "must be after operator.start_s and at most 60 s (timing.duration_s's range)",
        ));
    }
    Ok(())
}

/// What the operator knows of the rail task.
pub fn task_knowledge(p: &InsertionParams, handle_payload: Point3<f64>) -> TaskKnowledge {
    let r = &p.two_lug;
    let tips = super::two_lug::lug_tips(&p.two_lug, p.rear_lug_extra_m);
    TaskKnowledge {
        lug_tips_payload: tips,
        lug_half_width_m: 0.5 * r.lug_width_m,
        slot_half_width_m: 0.5 * (r.lug_width_m + r.x_clearance_m),
        // The rear lug is longer: at the pockets' bottom its tip is deeper than the front's.
        seat_depth_m: [r.pocket_depth_m - p.rear_lug_extra_m, r.pocket_depth_m],
        // Both lugs over their pockets: the front pocket's tolerance is the shorter one.
        along_target_m: Some(-0.5 * r.front_z_tolerance_m),
        handle_payload,
    }
}

/// The Adept's law as the operator feels it. `wrist_kp` is joint 4's position gain, N·m/rad:
/// where the push loads the arm (`plant.apply_handle_wrench`), a twist of the handle turns
/// the payload against that servo at once, `1/wrist_kp` per N·m — what a person feels first
/// when turning the Adept's handle.
pub fn feel(p: &InsertionParams, wrist_kp: f64) -> Feel {
    let c = &p.controller;
    let k = p.contact_gain;
    let kur = p.operated_controller.user_torque_gain.unwrap_or(1.0 / k);
    Feel {
        translational_m_s_per_n: c.user_admittance_m_s_n,
        rotational_rad_s_per_nm: kur * k * c.rotational_user_admittance,
        rotational_compliance_rad_per_nm: if p.plant.apply_handle_wrench && wrist_kp > 0.0 {
            1.0 / wrist_kp
        } else {
            0.0
        },
    }
}

/// An operated run and how it ended.
pub struct AdeptOperatedRun {
    /// The run.
    pub(crate) run: InsertionRun,
    /// The outcome as a sweep reports it.
    pub outcome: TrialOutcome,
}

/// Runs `case` with the operator; `stop_early` ends the run once decided.
pub fn run_case(
    p: &InsertionParams,
    case: &AdeptCase,
    stop_early: bool,
    progress: (f64, f64),
) -> Result<AdeptOperatedRun, RunError> {
    let env = &p.envelope;
    let base = load_robot(&p.robot)?;
    let mut q = p.clone();
    q.timing.duration_s = env.max_duration_s;
    q.plant.force_noise_n = case.noise[0];
    q.plant.torque_noise_nm = case.noise[1];
    q.seed = case.seed;
    let mut contact = p.contact;
    contact.static_friction = case.contact_mu[0];
    contact.dynamic_friction = case.contact_mu[1];
    let settings =
        super::params::RunSettings::new(q.seed, q.contact_gain, q.timing, q.controller, q.plant);
    let scene = insertion_scene_at(
        &q,
        &base,
        settings,
        contact,
        case.payload_in_mating,
        case.yaw0,
    )?;
    let handle_payload = Point3::from(scene.spec.payload_in_endpoint.inverse().translation.vector);
    let mating = scene.mating;
    let tips = scene.tips;
    let lumped = scene.lumped;
    let m_inv = mating.inverse();
    let mut spec = rig_spec(scene.spec)?;
    for s in spec.plant.friction.scale.iter_mut() {
        *s *= case.friction_scale;
    }
    let mut believed = spec.controller_model.payload;
    believed.mass *= case.payload_mass_factor;
    believed.com += Vector3::from(case.payload_com_offset_m);
    spec.controller_model = spec.controller_model.with_payload(believed);
    spec.sensor_drift = SensorDrift {
        after_s: p.timing.settle_s,
        ..case.drift
    };
    if let Some(g) = p.operated_controller.user_torque_gain {
        spec.controller.admittance.user_torque_gain = Some(g);
    }
    let force_limit = spec.controller.watchdog.max_force_n;
    let mut eyes_params = p.operator.eyes;
    eyes_params.delay_s = case.delay_s;
    let eyes = Eyes::new(eyes_params, mating, case.seed);
    let mut op_params = p.operator;
    op_params.eyes = eyes_params;
    let wrist_kp = spec.controller.joints.get(3).map_or(0.0, |j| j.pid.kp);
    let operator = Operator::new(
        op_params,
        task_knowledge(p, handle_payload),
        feel(p, wrist_kp),
    );
    let mut hand = PerceivingHand::new(eyes, operator);
    let probe = InsertionRun {
        rec: crate::rig::RunRecord::default(),
        starts: Vec::new(),
        mating,
        tips,
        yaw0: case.yaw0,
        lumped,
    };
    let hold = p.envelope.seated_check_s;
    let mut since: Option<f64> = None;
    let gave_up = Phase::GaveUp.index();
    let mut until = |s: &rig::Sample| {
        if inserted_at(p, &m_inv, &tips, &s.payload_world) {
            let t0 = *since.get_or_insert(s.t);
            if s.t - t0 >= hold {
                return stop_early;
            }
        } else {
            since = None;
        }
        stop_early && s.phase == gave_up
    };
    let rec = rig::run(spec, &mut hand, Some(&mut until), progress)?;
    let run = InsertionRun { rec, ..probe };
    let (inserted_at_end, t_ins) = insertion_outcome(&run, p);
    let ever = run
        .rec
        .samples
        .iter()
        .any(|s| inserted_at(p, &m_inv, &tips, &s.payload_world));
    let peak = peak_contact_force(&run);
    let op = hand.operator();
    let failure = if run.rec.fault.is_some() {
        Some("controller_fault")
    } else if run.rec.watchdog_event.is_some() {
        Some("watchdog_stop")
    } else if ever && !inserted_at_end {
        Some("fell_out")
    } else if inserted_at_end && peak > force_limit {
        Some("force_limit")
    } else if inserted_at_end {
        None
    } else {
        Some(not_inserted_kind(&run, p))
    };
    let simulated = run.rec.samples.last().map_or(0.0, |s| s.t);
    let start = p.operator.start_s;
    let x0 = case.payload_in_mating.translation.vector;
    let outcome = TrialOutcome {
        success: failure.is_none(),
        failure: failure.map(String::from),
        // insertion_outcome counts from the end of the tare; the operator starts later.
        insertion_time_s: inserted_at_end.then_some(t_ins + p.timing.settle_s - start),
        peak_contact_force_n: peak,
        sustained_contact_force_n: sustained_force(&run, 0.25),
        start_plane: [x0.x, case.yaw0.to_degrees()],
        simulated_s: simulated,
        note: format!(
            "operator ended in {} after {} retries; {:.1} s simulated{}{}",
            op.phase().name(),
            op.retries(),
            simulated,
            run.rec
                .fault
                .as_deref()
                .map(|f| format!("; fault {f}"))
                .unwrap_or_default(),
            run.rec
                .watchdog_event
                .as_deref()
                .map(|w| format!("; watchdog {w}"))
                .unwrap_or_default(),
        ),
    };
    Ok(AdeptOperatedRun { run, outcome })
}

/// How a run that did not end inserted failed, from its last sample.
fn not_inserted_kind(r: &InsertionRun, p: &InsertionParams) -> &'static str {
    let Some(x) = r.rec.samples.last() else {
        return "no_lug_entered";
    };
    let l = lug_states(r, x);
    let half = 0.5 * p.two_lug.x_clearance_m + p.success.lateral_tolerance_m;
    let inn = |k: usize| l[k].depth >= p.success.engage_depth_m && l[k].across.abs() <= half;
    match (inn(0), inn(1)) {
        (true, true) => "entered_not_seated",
        (false, true) => "rear_lug_only",
        (true, false) => "front_lug_only",
        (false, false) => "no_lug_entered",
    }
}

/// The largest contact force averaged over `window_s`, N.
fn sustained_force(r: &InsertionRun, window_s: f64) -> f64 {
    let f: Vec<f64> = r
        .rec
        .samples
        .iter()
        .map(|x| x.contact_force.norm())
        .collect();
    let dt = match r.rec.samples.as_slice() {
        [a, b, ..] => (b.t - a.t).max(1e-9),
        _ => return f.first().copied().unwrap_or(0.0),
    };
    let n = ((window_s / dt).round() as usize).clamp(1, f.len());
    let mut sum: f64 = f[..n].iter().sum();
    let mut best = sum;
    for i in n..f.len() {
        sum += f[i] - f[i - n];
        best = best.max(sum);
    }
    best / n as f64
}

/// The operator's runs from the nominal start on both sides: metrics `operator.*` and
/// `operator.*.mirrored`, one note each.
pub fn record_nominal(
    out: &mut Outcome,
    p: &InsertionParams,
    progress: (f64, f64),
) -> Result<(), RunError> {
    let half = (progress.0, 0.5 * progress.1);
    for (suffix, mirrored, prog) in [
        ("", false, half),
        (".mirrored", true, (progress.0 + half.1, half.1)),
    ] {
        let r = run_case(p, &AdeptCase::nominal(p, mirrored), true, prog)?;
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
            if mirrored { " (mirrored start)" } else { "" },
            o.failure.as_deref().unwrap_or("inserted and seated"),
            o.note
        ));
    }
    Ok(())
}

fn params(config: &ExperimentConfig) -> Result<InsertionParams, RunError> {
    let p: InsertionParams = config.typed()?;
    p.validate()?;
    Ok(p)
}

/// A sweep trial of `adept-two-lug-insertion`.
pub fn trial(
    config: &ExperimentConfig,
    seed: u64,
) -> Result<(BTreeMap<String, f64>, TrialOutcome), RunError> {
    let p = params(config)?;
    let (case, values) = AdeptCase::draw(&p, seed);
    let r = run_case(&p, &case, true, (0.0, 0.0))?;
    Ok((values, r.outcome))
}

/// A sweep trial in full: the drawn values and the outcome as metrics, and the recorded
/// series.
pub fn trial_detail(config: &ExperimentConfig, seed: u64) -> Result<Outcome, RunError> {
    let p = params(config)?;
    let (case, values) = AdeptCase::draw(&p, seed);
    let r = run_case(&p, &case, true, (0.0, 1.0))?;
    let mut out = crate::sweep::trial_outcome(&config.name, seed, &values, &r.outcome);
    out.series
        .push(super::two_lug::insertion_series(&r.run, "trial"));
    Ok(out)
}
