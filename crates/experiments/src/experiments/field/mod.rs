//! The thesis's future work (5.1), built and measured: `payload-identification`,
//! `disturbance-study` (and, in their own modules, autonomous transport and contact-based slot
//! localisation).
//!
//! Both experiments here evaluate the position-control representative task the way
//! `friction-extraction` records it (the compensated task of 3.2.1 followed by the wrist
//! training motion, [`fe::task_params`]) under conditions the thesis's
//! simulations assumed away (3.1: exact models, perfect sensors, no ship motion), and report
//! the two figures 5.1 asks about: the representative task's tracking error and the
//! friction-extraction range errors of joints 4-6 ([`evaluate_task`]).
//!
//! Sensor errors the plant does not model itself (biases) are added to the measurements
//! between the plant's `read` and the controller's `update` ([`SensorErrors::apply_bias`]);
//! noise and quantisation are the plant's own ([`SensorErrors::apply_plant`]).

pub mod autonomous_transport;
pub mod disturbance_study;
pub mod payload_identification;
pub mod slot_localisation;

use heavylift_control::Controller;
use heavylift_model::io::Measurements;
use heavylift_model::Model;
use heavylift_sim::{Gripper, Plant, PlantParams, ShipMotionParams};
use nalgebra::Vector3;
use serde::Deserialize;

use super::friction_extraction::{self as fe, JointExtraction};
use super::representative_task::{self as rt, CustomRun, Tracking};
use crate::registry::RunError;
use crate::{ConfigError, ExperimentConfig};

pub(crate) fn invalid(key: &str, problem: impl std::fmt::Display) -> ConfigError {
    ConfigError::Invalid {
        key: key.into(),
        problem: problem.to_string(),
    }
}

pub(crate) fn in_range(key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(invalid(key, format!("{v} is outside [{lo}, {hi}]")))
    }
}

/// Sensor errors of a run (every field 0 = the ideal sensor of 3.1, assumption 2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorErrors {
    /// White noise of each force channel of both force/torque sensors, N (σ per sample).
    /// Range [0, 100].
    pub force_noise_n: f64,
    /// White noise of each torque channel, N·m. Range [0, 100].
    pub torque_noise_nm: f64,
    /// Constant bias of the payload contact sensor's force, sensor axes, N. |·| ≤ 1000.
    pub contact_force_bias_n: [f64; 3],
    /// Constant bias of the contact sensor's torque, sensor axes, N·m. |·| ≤ 1000.
    pub contact_torque_bias_nm: [f64; 3],
    /// White noise of each accelerometer axis, m/s². Range [0, 1].
    pub accelerometer_noise: f64,
    /// Constant bias of the base accelerometer, base axes, m/s². |·| ≤ 1.
    pub accelerometer_bias: [f64; 3],
    /// Encoder resolution of every joint, rad (m for the prismatic joint 3) per count; 0 =
    /// ideal. Range [0, 0.01].
    pub encoder_resolution: f64,
}

impl SensorErrors {
    /// Checks every field; `key` prefixes the names in errors.
    pub fn validate(&self, key: &str) -> Result<(), ConfigError> {
        let k = |f: &str| format!("{key}.{f}");
        in_range(&k("force_noise_n"), self.force_noise_n, 0.0, 100.0)?;
        in_range(&k("torque_noise_nm"), self.torque_noise_nm, 0.0, 100.0)?;
        in_range(
            &k("accelerometer_noise"),
            self.accelerometer_noise,
            0.0,
            1.0,
        )?;
        in_range(&k("encoder_resolution"), self.encoder_resolution, 0.0, 0.01)?;
        for i in 0..3 {
            in_range(
                &format!("{}[{i}]", k("contact_force_bias_n")),
                self.contact_force_bias_n[i],
                -1000.0,
                1000.0,
            )?;
            in_range(
                &format!("{}[{i}]", k("contact_torque_bias_nm")),
                self.contact_torque_bias_nm[i],
                -1000.0,
                1000.0,
            )?;
            in_range(
                &format!("{}[{i}]", k("accelerometer_bias")),
                self.accelerometer_bias[i],
                -1.0,
                1.0,
            )?;
        }
        Ok(())
    }

    /// The noise and quantisation, set on the plant's own sensor model.
    pub fn apply_plant(&self, pp: &mut PlantParams) {
        pp.sensors.force_noise_n = self.force_noise_n;
        pp.sensors.torque_noise_nm = self.torque_noise_nm;
        pp.sensors.accelerometer_noise = self.accelerometer_noise;
        pp.sensors.encoder_resolution = self.encoder_resolution;
    }

    /// The biases, added to a reading.
    pub fn apply_bias(&self, m: &mut Measurements) {
        m.contact_wrench.force += Vector3::from(self.contact_force_bias_n);
        m.contact_wrench.torque += Vector3::from(self.contact_torque_bias_nm);
        m.base_specific_force += Vector3::from(self.accelerometer_bias);
    }

    /// The same errors scaled by `k` (noise, biases; the encoder resolution is kept).
    pub fn scaled(&self, k: f64) -> Self {
        let s3 = |v: [f64; 3]| v.map(|x| x * k);
        Self {
            force_noise_n: self.force_noise_n * k,
            torque_noise_nm: self.torque_noise_nm * k,
            contact_force_bias_n: s3(self.contact_force_bias_n),
            contact_torque_bias_nm: s3(self.contact_torque_bias_nm),
            accelerometer_noise: self.accelerometer_noise * k,
            accelerometer_bias: s3(self.accelerometer_bias),
            encoder_resolution: self.encoder_resolution,
        }
    }
}

/// The recorded run of `friction-extraction` (its embedded TOML with `seed` and `overrides`
/// applied): its parameters, the task they build and the gripper.
pub fn extraction_setup(
    seed: u64,
    overrides: &[String],
    key: &str,
) -> Result<(fe::Params, rt::Params, Gripper), ConfigError> {
    let mut cfg = ExperimentConfig::parse(fe::ENTRY.name, fe::TOML)?;
    cfg.set(&format!("seed={seed}"))
        .map_err(|e| invalid("seed", e))?;
    for o in overrides {
        cfg.set(o).map_err(|e| invalid(key, e))?;
    }
    let p: fe::Params = cfg.typed().map_err(|e| invalid(key, e))?;
    p.validate().map_err(|e| invalid(key, e))?;
    let gripper = cfg.gripper().map_err(|e| invalid(key, e))?;
    let task = fe::task_params(&p).map_err(|e| invalid(key, e))?;
    Ok((p, task, gripper))
}

/// The task with `preroll_s` of hold before its first segment (the ship's ramp-in and the
/// observers' start on a moving deck, as `ship-motion` does).
pub fn with_preroll(task: &rt::Params, preroll_s: f64) -> rt::Params {
    let mut t = task.clone();
    for s in t.segments.values_mut() {
        s.start_s += preroll_s;
        s.end_s += preroll_s;
    }
    t.duration_s += preroll_s;
    t
}

/// What one evaluated run changes (the rest is `friction-extraction`'s recorded run).
pub struct TaskConditions<'a> {
    /// The plant's robot (its payload may be off-nominal).
    pub plant_model: &'a Model,
    /// The controller's model (its payload is what it believes).
    pub controller_model: &'a Model,
    /// How link 6 holds the payload.
    pub gripper: Gripper,
    /// Ship motion (None: a still deck).
    pub ship: Option<ShipMotionParams>,
    /// Sensor errors.
    pub sensors: SensorErrors,
    /// Hold before the task, s (tracking is measured from its end).
    pub preroll_s: f64,
    /// Called after each reading (after the biases are added), before the controller.
    pub on_measure: Option<rt::MeasureHook<'a>>,
    /// (start, share) of the progress bar.
    pub progress: (f64, f64),
}

/// The two figures of one evaluated run.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskEval {
    /// Tracking error over the representative task (its first `task_duration_s`, after the
    /// preroll).
    pub tracking: Tracking,
    /// The extraction of joints 4-6.
    pub joints: Vec<JointExtraction>,
}

impl TaskEval {
    /// The most negative range error over joints 4-6 (NaN if a joint was not fitted), %.
    pub fn worst_range_error_pct(&self) -> f64 {
        self.joints
            .iter()
            .map(|j| j.range_error_pct_min)
            .fold(f64::INFINITY, |a, b| {
                if b.is_nan() || a.is_nan() {
                    f64::NAN
                } else {
                    a.min(b)
                }
            })
    }

    /// The largest |range error| over joints 4-6 (either sign; NaN if a joint was not
    /// fitted), %.
    pub fn worst_abs_range_error_pct(&self) -> f64 {
        self.joints
            .iter()
            .map(|j| j.range_error_pct_min.abs().max(j.range_error_pct_max.abs()))
            .fold(0.0, |a: f64, b| {
                if b.is_nan() || a.is_nan() {
                    f64::NAN
                } else {
                    a.max(b)
                }
            })
    }
}

/// Runs `task` (the recorded run of `fe`, whose representative-task part lasts
/// `task_duration_s`) under `c`, then extracts and evaluates the friction models.
pub fn evaluate_task(
    fe_params: &fe::Params,
    task: &rt::Params,
    task_duration_s: f64,
    c: TaskConditions<'_>,
) -> Result<TaskEval, RunError> {
    let task = with_preroll(task, c.preroll_s);
    let sensors = c.sensors;
    let ship = c.ship;
    let gripper = c.gripper;
    let hook = move |pp: &mut PlantParams| {
        pp.gripper = gripper;
        pp.ship = ship;
        sensors.apply_plant(pp);
    };
    let mut inner = c.on_measure;
    let mut measure = |t: f64, m: &mut Measurements, plant: &mut Plant, ctrl: &mut Controller| {
        sensors.apply_bias(m);
        if let Some(h) = inner.as_mut() {
            h(t, m, plant, ctrl);
        }
    };
    let (mut controller, tracking) = rt::simulate_custom(
        &task,
        task.runs.compensated,
        CustomRun {
            plant_model: Some(c.plant_model),
            controller_model: Some(c.controller_model),
            plant_hook: &hook,
            on_measure: Some(&mut measure),
            progress: c.progress,
            metric_window_s: (c.preroll_s, c.preroll_s + task_duration_s),
        },
    )?;
    let joints = fe::evaluate_extraction(
        fe_params,
        &mut controller,
        c.plant_model,
        &task.plant.friction_scale,
    )?;
    Ok(TaskEval { tracking, joints })
}
