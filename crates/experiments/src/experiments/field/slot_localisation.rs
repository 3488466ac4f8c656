//! `slot-localisation` (thesis 5.1: "use the position of the manipulator and force feedback
//! from the contact force sensor to map the environment, and identify the position and
//! orientation of the insertion geometry"): the slot's pose estimated from contact while the
//! payload slides on the wing ([`heavylift_identify::slot`]).
//!
//! # A trial
//! `misaligned-insertion`'s scene and scripted pushes (3.3.4: the payload below and beside
//! the slot, 3° off in pitch and yaw, pushed up into the wing and across until the lugs drop
//! into the slot), with a seeded start: the across-slot offset and the pitch and yaw
//! misalignment drawn from `[start]`. The estimator does not know where the slot is: its
//! prior frame (where a drawing or a camera would put the slot) is the true slot moved by a
//! seeded error (`[prior]`: across offset, yaw, height). It gets what the arm perceives, at
//! `sample_period_s`, from the first contact (the lift presses the lugs on the underside) to
//! `slide_s` after the sideways push starts:
//! * the payload pose: forward kinematics of the measured joints (the scene's encoders plus
//!   `sensors.encoder_noise_rad`) times the robot file's payload frame;
//! * the contact wrench: the true one at the sensor plus `sensors.force_noise_n` /
//!   `torque_noise_nm` noise and a per-trial residual bias (1σ `force_bias_n`,
//!   `torque_bias_nm`: what a tare leaves), moved to the payload origin with the perceived
//!   pose.
//!
//! The estimate's error against the truth is measured after every second of sliding.
//!
//! # Not done here
//! The estimate is not yet offered to the perceiving operator model or drawn in the station
//! (both exist; the hook would be a `Perception` field of the estimated slot pose).

use heavylift_identify::slot::{
    slot_truth, LugGeometry, SlotContact, SlotEstimate, SlotLocaliser, SlotLocaliserParams,
};
use heavylift_model::{forward_kinematics, Data};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::Deserialize;

use super::super::insertion::setup::{run_scene, RunRecord};
use super::super::insertion::slot::{slot_metrics, SlotParams, MISALIGNED_TOML};
use super::{in_range, invalid};
use crate::plot::{Chart, PlotSeries};
use crate::registry::{ExperimentEntry, RunError};
use crate::{ConfigError, ExperimentConfig, Outcome, Series};

/// The embedded TOML.
pub const TOML: &str = include_str!("../../../../../experiments/slot-localisation.toml");

/// Registry entry.
pub const ENTRY: ExperimentEntry = ExperimentEntry {
    name: "slot-localisation",
    section: "5.1",
    title: "Contact-based slot localisation: the slot's position and orientation from the contact wrench and the payload pose while the payload slides on the wing",
    toml: TOML,
    run,
};

/// Seeded start of the slide.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartCfg {
    /// |Across-slot offset| of the start, [lo, hi], m (the side is drawn too). Each in
    /// [0.06, 0.2].
    pub offset_m: [f64; 2],
    /// Largest |pitch| and |yaw| misalignment of the start, deg. Range [0, 5].
    pub misalignment_deg: f64,
}

/// Seeded error of the estimator's prior (the true slot in the prior frame).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PriorCfg {
    /// Largest |across-slot offset|, m. Range [0, 0.05].
    pub offset_m: f64,
    /// Largest |yaw|, deg. Range [0, 10].
    pub yaw_deg: f64,
    /// Largest |height|, m. Range [0, 0.05].
    pub height_m: f64,
}

/// What the estimator perceives.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseCfg {
    /// Joint-angle noise added to the measured joints, 1σ, rad (m on joint 3). Range [0, 0.01].
    pub encoder_noise_rad: f64,
    /// Contact force noise per sample, 1σ per axis, N. Range [0, 50].
    pub force_noise_n: f64,
    /// Contact torque noise per sample, 1σ per axis, N·m. Range [0, 20].
    pub torque_noise_nm: f64,
    /// Residual force bias per trial, 1σ per axis, N. Range [0, 50].
    pub force_bias_n: f64,
    /// Residual torque bias per trial, 1σ per axis, N·m. Range [0, 20].
    pub torque_bias_nm: f64,
}

/// Goals.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChecksCfg {
    /// Largest across-slot position error after `slide_s`, m. Default 0.005 (issue #19).
    pub max_offset_error_m: f64,
    /// Largest yaw error after `slide_s`, deg. Default 1 (issue #19).
    pub max_yaw_error_deg: f64,
}

/// Every parameter (see the TOML for units, ranges and defaults).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// Seed of the trials.
    pub seed: u64,
    /// Trials. Range [1, 1000].
    pub trials: usize,
    /// Sliding time used, s, from the start of the sideways push (the samples from the first
    /// contact on reach the estimator). Range (0, 15].
    pub slide_s: f64,
    /// Period at which samples reach the estimator, s. Range [0.001, 1].
    pub sample_period_s: f64,
    /// Seeded start.
    pub start: StartCfg,
    /// Seeded prior error.
    pub prior: PriorCfg,
    /// Perception.
    pub sensors: NoiseCfg,
    /// The estimator's settings.
    #[serde(default)]
    pub localiser: SlotLocaliserParams,
    /// Goals.
    pub checks: ChecksCfg,
}

impl Params {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        in_range("trials", self.trials as f64, 1.0, 1000.0)?;
        in_range("slide_s", self.slide_s, 1e-3, 15.0)?;
        in_range("sample_period_s", self.sample_period_s, 1e-3, 1.0)?;
        in_range("start.offset_m[0]", self.start.offset_m[0], 0.06, 0.2)?;
        in_range(
            "start.offset_m[1]",
            self.start.offset_m[1],
            self.start.offset_m[0],
            0.2,
        )?;
        in_range(
            "start.misalignment_deg",
            self.start.misalignment_deg,
            0.0,
            5.0,
        )?;
        in_range("prior.offset_m", self.prior.offset_m, 0.0, 0.05)?;
        in_range("prior.yaw_deg", self.prior.yaw_deg, 0.0, 10.0)?;
        in_range("prior.height_m", self.prior.height_m, 0.0, 0.05)?;
        let s = &self.sensors;
        in_range("sensors.encoder_noise_rad", s.encoder_noise_rad, 0.0, 0.01)?;
        in_range("sensors.force_noise_n", s.force_noise_n, 0.0, 50.0)?;
        in_range("sensors.torque_noise_nm", s.torque_noise_nm, 0.0, 20.0)?;
        in_range("sensors.force_bias_n", s.force_bias_n, 0.0, 50.0)?;
        in_range("sensors.torque_bias_nm", s.torque_bias_nm, 0.0, 20.0)?;
        self.localiser
            .validate()
            .map_err(|e| invalid("localiser", e))?;
        in_range(
            "checks.max_offset_error_m",
            self.checks.max_offset_error_m,
            0.0,
            1.0,
        )?;
        in_range(
            "checks.max_yaw_error_deg",
            self.checks.max_yaw_error_deg,
            0.0,
            90.0,
        )?;
        Ok(())
    }
}

/// One trial's result.
struct Trial {
    /// A lug entered the slot within the sliding time (the run's geometry: the truth).
    reached: bool,
    /// (sliding time s, estimate) after every second and at the end.
    history: Vec<(f64, Option<SlotEstimate>)>,
    truth: (f64, f64, f64),
    final_estimate: Option<SlotEstimate>,
}

fn gauss(rng: &mut ChaCha8Rng, sigma: f64) -> f64 {
    if sigma > 0.0 {
        Normal::new(0.0, sigma).map_or(0.0, |d| d.sample(rng))
    } else {
        0.0
    }
}

fn gauss3(rng: &mut ChaCha8Rng, sigma: f64) -> Vector3<f64> {
    Vector3::new(gauss(rng, sigma), gauss(rng, sigma), gauss(rng, sigma))
}

/// The lugs of the scene's payload (front +Z, rear −Z), payload frame.
fn lugs(slot: &SlotParams) -> [LugGeometry; 2] {
    let pl = &slot.payload;
    let top = pl.lug_top_y();
    let half = 0.5 * pl.lug_spacing_m;
    [
        LugGeometry {
            top_center_payload: [0.0, top, half],
            width_m: pl.front_lug_width_m,
            length_m: pl.lug_length_m,
        },
        LugGeometry {
            top_center_payload: [0.0, top, -half],
            width_m: pl.rear_lug_width_m,
            length_m: pl.lug_length_m,
        },
    ]
}

/// Feeds one run's samples to a localiser as the arm perceives them.
fn localise(
    p: &Params,
    slot: &SlotParams,
    r: &RunRecord,
    prior_world: &Isometry3<f64>,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<(f64, Option<SlotEstimate>)>, RunError> {
    let model = heavylift_model::load(&slot.robot).map_err(|e| invalid("robot", e))?;
    let mut data = Data::new(&model);
    let mut est = SlotLocaliser::new(lugs(slot), p.localiser)
        .map_err(|e| RunError::Config(invalid("localiser", e)))?;
    let s = &p.sensors;
    let force_bias = gauss3(rng, s.force_bias_n);
    let torque_bias = gauss3(rng, s.torque_bias_nm);
    let prior_inv = prior_world.inverse();
    let first = r
        .samples
        .iter()
        .position(|x| x.contact_force.norm() > p.localiser.min_force_n);
    let Some(first) = first else {
        return Err(RunError::Failed(
            "the payload never touched the wing".into(),
        ));
    };
    // Sliding time counts from the start of the sideways push.
    let t0 = slot.user.approach_start_s;
    let mut next_t = r.samples[first].t;
    let mut next_report = 1.0;
    let mut history = Vec::new();
    for x in &r.samples[first..] {
        let tau = x.t - t0;
        if tau > p.slide_s + 1e-9 {
            break;
        }
        if tau > 0.0 && tau + 1e-9 >= next_report {
            history.push((next_report, est.estimate()));
            next_report += 1.0;
        }
        if x.t + 1e-9 < next_t {
            continue;
        }
        next_t += p.sample_period_s;
        let mut q = x.q;
        for v in q.iter_mut().take(model.dof()) {
            *v += gauss(rng, s.encoder_noise_rad);
        }
        forward_kinematics(&model, &mut data, &q[..model.dof()])
            .map_err(|e| RunError::Failed(format!("kinematics: {e}")))?;
        let endpoint = Isometry3::from_parts(
            Translation3::from(data.endpoint.translation.vector),
            UnitQuaternion::from_rotation_matrix(&data.endpoint.rotation),
        );
        let payload = endpoint * r.geometry.payload_in_endpoint;
        let f_e = x.contact_force_endpoint + force_bias + gauss3(rng, s.force_noise_n);
        let t_e = x.contact_torque_endpoint + torque_bias + gauss3(rng, s.torque_noise_nm);
        let f_w = endpoint.rotation * f_e;
        let t_w = endpoint.rotation * t_e
            + (endpoint.translation.vector - payload.translation.vector).cross(&f_w);
        est.push(&SlotContact {
            payload_in_prior: prior_inv * payload,
            force: prior_inv.rotation * f_w,
            torque: prior_inv.rotation * t_w,
        });
    }
    history.push((p.slide_s, est.estimate()));
    Ok(history)
}

/// Runs the experiment.
pub fn run(cfg: &ExperimentConfig) -> Result<Outcome, RunError> {
    let p: Params = cfg.typed()?;
    p.validate()?;
    let mut slot: SlotParams =
        ExperimentConfig::parse("misaligned-insertion", MISALIGNED_TOML)?.typed()?;
    slot.gripper = heavylift_sim::Gripper::Rigid;
    // The run ends when the sliding time is used up.
    // (misaligned-insertion has no slide along the slot; its slide time is kept in range.)
    slot.timing.duration_s = slot.user.approach_start_s + p.slide_s + 0.05;
    slot.user.slide_start_s = slot.user.slide_start_s.min(slot.timing.duration_s);
    slot.validate()?;
    let mut trials = Vec::with_capacity(p.trials);
    for i in 0..p.trials {
        // One stream per trial: trial k is the same whatever the other settings.
        let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
        rng.set_stream(i as u64);
        let mut pose = slot.pose.clone();
        let side = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
        pose.offset_m[0] = side * rng.gen_range(p.start.offset_m[0]..=p.start.offset_m[1]);
        let m = p.start.misalignment_deg;
        pose.misalignment_deg[0] = rng.gen_range(-m..=m);
        pose.misalignment_deg[1] = rng.gen_range(-m..=m);
        let progress = (i as f64 / p.trials as f64, 1.0 / p.trials as f64);
        let r = run_scene(&slot.scene(&pose), &|t| slot.user_force(&pose, t), progress)?;
        if let Some(f) = &r.fault {
            return Err(RunError::Failed(format!("trial {i}: controller fault {f}")));
        }
        // The true slot in the prior frame.
        let pr = &p.prior;
        let delta = Isometry3::from_parts(
            Translation3::new(
                rng.gen_range(-pr.offset_m..=pr.offset_m),
                rng.gen_range(-pr.height_m..=pr.height_m),
                0.0,
            ),
            UnitQuaternion::from_axis_angle(
                &Vector3::y_axis(),
                rng.gen_range(-pr.yaw_deg..=pr.yaw_deg).to_radians(),
            ),
        );
        let prior_world = r.geometry.mating_world * delta.inverse();
        let history = localise(&p, &slot, &r, &prior_world, &mut rng)?;
        let final_estimate = history.last().and_then(|h| h.1);
        let sm = slot_metrics(&slot, &r);
        let end = slot.user.approach_start_s + p.slide_s;
        let reached = [sm.front_entry_s, sm.rear_entry_s]
            .iter()
            .any(|t| t.is_finite() && *t <= end);
        trials.push(Trial {
            reached,
            history,
            truth: slot_truth(&delta),
            final_estimate,
        });
    }
    crate::progress::report(1.0);

    let mut out = Outcome::new(ENTRY.name);
    let mut series = Series::new(
        "errors",
        &[
            "trial",
            "sliding_s",
            "offset_error_m",
            "offset_sigma_m",
            "yaw_error_deg",
            "yaw_sigma_deg",
            "height_error_m",
        ],
    );
    let (mut worst_off, mut worst_yaw, mut worst_h) = (0.0f64, 0.0f64, 0.0f64);
    let mut within = 0usize;
    let mut located = 0usize;
    let mut reached = 0usize;
    let mut walls = 0usize;
    let mut plot_off = Vec::new();
    for (i, tr) in trials.iter().enumerate() {
        let mut line = Vec::new();
        for (ts, e) in &tr.history {
            if let Some(e) = e {
                let de = e.offset_m - tr.truth.0;
                let dy = (e.yaw_rad - tr.truth.1).to_degrees();
                let dh = e.height_m - tr.truth.2;
                series.push(&[
                    i as f64 + 1.0,
                    *ts,
                    de,
                    e.offset_sigma_m,
                    dy,
                    e.yaw_sigma_rad.to_degrees(),
                    dh,
                ]);
                line.push((*ts, de.abs() * 1e3));
            }
        }
        plot_off.push(PlotSeries::line(&format!("trial {}", i + 1), line));
        match tr.final_estimate {
            Some(e) => {
                located += 1;
                let de = (e.offset_m - tr.truth.0).abs();
                let dy = (e.yaw_rad - tr.truth.1).abs();
                let dh = (e.height_m - tr.truth.2).abs();
                worst_off = worst_off.max(de);
                worst_yaw = worst_yaw.max(dy.to_degrees());
                if dh.is_finite() {
                    worst_h = worst_h.max(dh);
                }
                if de <= 3.0 * e.offset_sigma_m && dy <= 3.0 * e.yaw_sigma_rad {
                    within += 1;
                }
                walls += e.wall_points[0] + e.wall_points[1];
                let k = i + 1;
                out.metric(format!("offset_error_m.t{k}"), e.offset_m - tr.truth.0, "m");
                out.metric(
                    format!("yaw_error_deg.t{k}"),
                    (e.yaw_rad - tr.truth.1).to_degrees(),
                    "deg",
                );
                out.metric(format!("offset_sigma_m.t{k}"), e.offset_sigma_m, "m");
                out.metric(
                    format!("yaw_sigma_deg.t{k}"),
                    e.yaw_sigma_rad.to_degrees(),
                    "deg",
                );
            }
            None if tr.reached => worst_off = f64::INFINITY,
            None => {}
        }
        if tr.reached {
            reached += 1;
        }
    }
    out.series.push(series);
    let n = p.trials as f64;
    out.metric("trials", n, "count");
    out.metric("reached_fraction", reached as f64 / n, "1");
    out.metric("located_fraction", located as f64 / n, "1");
    out.metric(
        "located_of_reached_fraction",
        located as f64 / (reached.max(1)) as f64,
        "1",
    );
    out.metric("max_offset_error_m", worst_off, "m");
    out.metric("max_yaw_error_deg", worst_yaw, "deg");
    out.metric("max_height_error_m", worst_h, "m");
    out.metric(
        "within_3_sigma_fraction",
        within as f64 / located.max(1) as f64,
        "1",
    );
    out.metric("mean_wall_points", walls as f64 / n, "count");
    out.check("reached_fraction", ">", 0.0);
    out.check("located_of_reached_fraction", ">=", 1.0);
    out.check("max_offset_error_m", "<=", p.checks.max_offset_error_m);
    out.check("max_yaw_error_deg", "<=", p.checks.max_yaw_error_deg);
    out.plots.push(super::super::common::plot(
        "offset_error.svg",
        "Across-slot position error of the contact-based slot estimate against the sliding time, per seeded trial",
        &Chart {
            title: "Slot localisation: |offset error| while sliding".into(),
            x_label: "sliding time since the sideways push started (s)".into(),
            y_label: "|across-slot position error| (mm)".into(),
            series: plot_off,
            ..Chart::default()
        },
    ));
    out.notes.push(format!(
        "{} seeded trials of misaligned-insertion's scripted slide (start offset {:.0}-{:.0} mm, \
         misalignment up to {:.1}°), the prior off by up to {:.0} mm, {:.1}°, {:.0} mm; the \
         estimator sees the encoders (+{:.0e} rad noise) and the contact sensor (+{} N noise, \
         {} N residual bias 1σ) at {:.0} Hz from the first contact to {} s after the sideways push starts. The slot's \
         position along its length is not observable (a uniform slot) and not estimated.",
        p.trials,
        p.start.offset_m[0] * 1e3,
        p.start.offset_m[1] * 1e3,
        p.start.misalignment_deg,
        p.prior.offset_m * 1e3,
        p.prior.yaw_deg,
        p.prior.height_m * 1e3,
        p.sensors.encoder_noise_rad,
        p.sensors.force_noise_n,
        p.sensors.force_bias_n,
        1.0 / p.sample_period_s,
        p.slide_s,
    ));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> Params {
        ExperimentConfig::parse(ENTRY.name, TOML)
            .unwrap()
            .typed()
            .unwrap()
    }

    #[test]
    fn the_toml_parses_and_validates() {
        params().validate().unwrap();
    }

    #[test]
    fn bad_parameters_are_refused() {
        let mut p = params();
        p.trials = 0;
        assert!(p.validate().is_err());
        let mut p = params();
        p.start.offset_m = [0.1, 0.07];
        assert!(p.validate().is_err());
        let mut p = params();
        p.localiser.slot_width_m = -1.0;
        assert!(p.validate().is_err());
    }
}
