//! `endpoint-spiral` (thesis 3.3.2, Figures 30-33): the payload is pushed up into the flat
//! wing, the upward force is reduced to 25 N, and for 15 s an in-plane force (payload Z-X
//! plane) grows linearly from 0 to 120 N while its direction turns once every 4 s: the
//! endpoint should trace an expanding spiral in the commanded directions, covering the
//! 2.5 cm disk a blind search needs. Run frictionless and with 20 % of the joint 4-6
//! friction uncompensated.

use heavylift_sim::scenes::{FlatWingParams, LightPayloadParams};
use heavylift_sim::ContactParams;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::params::{
    in_range, invalid, ramp, ContactWeightParams, ControllerParams, FrictionParams, PoseParams,
    SensorParams, TimingParams,
};
use super::plots::{self, desired_in_mating, endpoint_in_mating};
use super::setup::{run_scene, RunRecord, SceneParams, Wing};
use crate::metrics;
use crate::plot::{Chart, PlotSeries};
use crate::registry::{ExperimentEntry, RunError};
use crate::{ConfigError, ExperimentConfig, Outcome};

/// The embedded TOML (repository `experiments/endpoint-spiral.toml`).
pub const TOML: &str = include_str!("../../../../../experiments/endpoint-spiral.toml");

/// Registry entry.
pub const ENTRY: ExperimentEntry = ExperimentEntry {
    name: "endpoint-spiral",
    section: "3.3.2",
    title: "Endpoint spiral in contact: a growing, turning in-plane push covers a 2.5 cm disk",
    toml: TOML,
    run,
};

/// The upward push that brings and keeps the payload in contact.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiftParams {
    /// Start of the upward push, s. Range [0, duration). Default 0.5.
    pub start_s: f64,
    /// Upward (payload +Y) force that lifts the payload into the wing, N. Range (0, 1000].
    /// Default 100 (as in 3.3.1).
    pub force_n: f64,
    /// Time at which the upward force is reduced, s. Range (start_s, duration). Default 3.0.
    pub reduce_s: f64,
    /// The reduced upward force kept for the rest of the run, N. Range [0, 1000]. Default 25
    /// (3.3.2).
    pub reduced_force_n: f64,
    /// Ramp of each change, s. Range [0, 5]. Default 0.2.
    pub ramp_s: f64,
}

/// The spiral force in the payload Z-X plane.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpiralParams {
    /// Start, s. Range [reduce_s, duration). Default 4.0.
    pub start_s: f64,
    /// Length, s. Range (0, 60]. Default 15 (3.3.2).
    pub duration_s: f64,
    /// Force magnitude at the end (growing linearly from 0), N. Range (0, 1000]. Default 120
    /// (3.3.2).
    pub max_force_n: f64,
    /// Period of one turn of the direction, s. Range (0, 60]. Default 4 (3.3.2: "the
    /// direction of the force rotates within the Z-X plane every 4 seconds").
    pub period_s: f64,
    /// Direction at the start, measured from payload +X towards payload +Z, deg. Range
    /// [−360, 360]. Default 0.
    pub start_angle_deg: f64,
}

/// How the metrics are read.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricParams {
    /// Tolerance band around the path for the covered area, m (3.3.2: the chamfered slot's
    /// ~5 mm). Range (0, 0.05]. Default 0.005.
    pub coverage_radius_m: f64,
    /// Raster cell of the covered-area computation, m. Range [1e-4, coverage_radius_m].
    /// Default 0.0005.
    pub coverage_cell_m: f64,
    /// The check: covered area at least that of a disk of this radius, m (3.3.2: "within
    /// 2.5 cm of the initial point"). Range (0, 0.5]. Default 0.025.
    pub goal_radius_m: f64,
    /// Velocity samples slower than this are left out of the direction error, m/s. Range
    /// [0, 0.1]. Default 0.002.
    pub direction_min_speed_m_s: f64,
    /// Central-difference span of the velocity for the direction error, s. Range
    /// [2·control_period, 1]. Default 0.05.
    pub direction_window_s: f64,
}

/// Which runs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunsParams {
    /// Also run the frictionless manipulator (Figures 30-31; metrics `.frictionless`).
    /// Default true.
    pub frictionless: bool,
}

/// Every parameter of `endpoint-spiral`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpiralExperimentParams {
    /// Seed of the sensor noise (inert while the noise levels are 0). Default 1.
    pub seed: u64,
    /// How the plant's link 6 holds the payload: `plant.gripper` of the TOML, read by
    /// [`crate::ExperimentConfig::gripper`] (not part of this schema).
    #[serde(skip)]
    pub gripper: heavylift_sim::Gripper,
    /// Robot. Default `heavy-lift-light`.
    pub robot: String,
    /// Timing.
    pub timing: TimingParams,
    /// Poses.
    pub pose: PoseParams,
    /// Joint friction of the friction run (suffix `.fricN`, N = 100·fraction).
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
    /// Wing.
    pub wing: FlatWingParams,
    /// Lift.
    pub lift: LiftParams,
    /// Spiral.
    pub spiral: SpiralParams,
    /// Metrics.
    pub metrics: MetricParams,
    /// Runs.
    pub runs: RunsParams,
}

impl Default for SpiralExperimentParams {
    fn default() -> Self {
        Self {
            seed: 1,
            gripper: heavylift_sim::Gripper::Rigid,
            robot: "heavy-lift-light".into(),
            timing: TimingParams {
                duration_s: 19.5,
                ..TimingParams::default()
            },
            pose: PoseParams {
                q_ref: super::default_q_ref(),
                offset_m: [0.0, -0.01, 0.0],
                misalignment_deg: [0.0; 3],
            },
            friction: FrictionParams::default(),
            controller: ControllerParams::default(),
            sensors: SensorParams::default(),
            contact: ContactParams::default(),
            payload: super::default_payload(),
            contact_weights: ContactWeightParams::default(),
            wing: FlatWingParams::default(),
            lift: LiftParams {
                start_s: 0.5,
                force_n: 100.0,
                reduce_s: 3.0,
                reduced_force_n: 25.0,
                ramp_s: 0.2,
            },
            spiral: SpiralParams {
                start_s: 4.0,
                duration_s: 15.0,
                max_force_n: 120.0,
                period_s: 4.0,
                start_angle_deg: 0.0,
            },
            metrics: MetricParams {
                coverage_radius_m: 0.005,
                coverage_cell_m: 0.0005,
                goal_radius_m: 0.025,
                direction_min_speed_m_s: 0.002,
                direction_window_s: 0.05,
            },
            runs: RunsParams { frictionless: true },
        }
    }
}

impl SpiralExperimentParams {
    /// Checks every field that does not need the robot.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.timing.validate()?;
        self.friction.validate()?;
        self.controller.validate()?;
        self.sensors.validate()?;
        self.contact_weights.validate()?;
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
        let l = &self.lift;
        in_range("lift.start_s", l.start_s, 0.0, d)?;
        in_range("lift.force_n", l.force_n, 1e-9, 1000.0)?;
        in_range("lift.reduce_s", l.reduce_s, l.start_s, d)?;
        in_range("lift.reduced_force_n", l.reduced_force_n, 0.0, 1000.0)?;
        in_range("lift.ramp_s", l.ramp_s, 0.0, 5.0)?;
        let s = &self.spiral;
        in_range("spiral.start_s", s.start_s, l.reduce_s, d)?;
        in_range("spiral.duration_s", s.duration_s, 1e-3, 60.0)?;
        in_range("spiral.max_force_n", s.max_force_n, 1e-9, 1000.0)?;
        in_range("spiral.period_s", s.period_s, 1e-3, 60.0)?;
        in_range("spiral.start_angle_deg", s.start_angle_deg, -360.0, 360.0)?;
        let m = &self.metrics;
        in_range("metrics.coverage_radius_m", m.coverage_radius_m, 1e-6, 0.05)?;
        in_range(
            "metrics.coverage_cell_m",
            m.coverage_cell_m,
            1e-4,
            m.coverage_radius_m,
        )?;
        in_range("metrics.goal_radius_m", m.goal_radius_m, 1e-6, 0.5)?;
        in_range(
            "metrics.direction_min_speed_m_s",
            m.direction_min_speed_m_s,
            0.0,
            0.1,
        )?;
        in_range(
            "metrics.direction_window_s",
            m.direction_window_s,
            2.0 * self.timing.control_period_s,
            1.0,
        )
    }

    fn scene(&self, friction: FrictionParams) -> SceneParams<'_> {
        SceneParams {
            robot: &self.robot,
            seed: self.seed,
            timing: self.timing,
            pose: &self.pose,
            friction,
            controller: self.controller,
            sensors: self.sensors,
            contact: self.contact,
            payload: self.payload,
            lug_point_weight: self.contact_weights.lug_point_weight,
            wing: Wing::Flat(self.wing),
            gripper: self.gripper,
            mismatch: Default::default(),
        }
    }

    /// Direction (unit, payload X-Z plane) and magnitude of the spiral force at `t`.
    pub fn spiral_force(&self, t: f64) -> (Vector3<f64>, f64) {
        let s = &self.spiral;
        let u = t - s.start_s;
        if !(0.0..=s.duration_s).contains(&u) {
            return (Vector3::x(), 0.0);
        }
        let a = s.start_angle_deg.to_radians() + std::f64::consts::TAU * u / s.period_s;
        (
            Vector3::new(a.cos(), 0.0, a.sin()),
            s.max_force_n * u / s.duration_s,
        )
    }

    /// The in-plane path (payload X, Z) the admittance law alone would command for the
    /// spiral push, `∫ k_U·K_At·F_user dt` over the spiral: no contact force (no wing
    /// friction), no dead band, perfect tracking, sampled at the control period, m.
    pub fn ideal_path(&self) -> Vec<(f64, f64)> {
        let s = &self.spiral;
        let dt = self.timing.control_period_s;
        let k = &self.controller.translational_admittance;
        let g = self.controller.user_gain;
        let n = (s.duration_s / dt).round() as usize;
        let mut p = (0.0, 0.0);
        let mut out = Vec::with_capacity(n + 1);
        out.push(p);
        for i in 0..n {
            // Midpoint rule on each control period.
            let (dir, mag) = self.spiral_force(s.start_s + (i as f64 + 0.5) * dt);
            p.0 += g * k[0] * mag * dir.x * dt;
            p.1 += g * k[2] * mag * dir.z * dt;
            out.push(p);
        }
        out
    }

    /// Covered area of [`Self::ideal_path`] with `metrics.coverage_radius_m`, m²: the loss
    /// budget's top line (the desired path loses the wing friction, the actual path the
    /// tracking on top).
    pub fn ideal_covered_area_m2(&self) -> f64 {
        let m = &self.metrics;
        metrics::covered_area(&self.ideal_path(), m.coverage_radius_m, m.coverage_cell_m)
    }

    /// The handle force at `t` (handle axes).
    pub fn user_force(&self, t: f64) -> Vector3<f64> {
        let l = &self.lift;
        let up = l.force_n * ramp(t, l.start_s, l.ramp_s)
            + (l.reduced_force_n - l.force_n) * ramp(t, l.reduce_s, l.ramp_s);
        let (dir, mag) = self.spiral_force(t);
        Vector3::y() * up + dir * mag
    }
}

/// Metrics of one spiral run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpiralMetrics {
    /// Area within the tolerance of the actual endpoint path (wing plane), m².
    pub covered_area_m2: f64,
    /// Same for the desired endpoint path, m².
    pub desired_area_m2: f64,
    /// Mean |angle| between the endpoint's in-plane velocity and the commanded force
    /// direction, deg.
    pub direction_error_deg_mean: f64,
    /// Largest distance of the endpoint from where the spiral started (wing plane), m.
    pub max_radius_m: f64,
    /// Largest in-plane distance between desired and actual endpoint at the same instant
    /// (lag included), m.
    pub max_lag_error_m: f64,
    /// Largest distance of the actual endpoint from the desired path (3.2.1's tracking
    /// error: lag not counted), m.
    pub max_tracking_error_m: f64,
    /// Covered area of the front lug's top centre path (the point that must find the
    /// slot), m².
    pub lug_covered_area_m2: f64,
    /// Smallest normal force during the spiral, N (contact kept when > 0).
    pub min_normal_force_n: f64,
}

/// Reads the metrics of a run.
pub fn spiral_metrics(p: &SpiralExperimentParams, r: &RunRecord) -> SpiralMetrics {
    let s0 = p.spiral.start_s;
    let s1 = s0 + p.spiral.duration_s;
    let window: Vec<usize> = (0..r.samples.len())
        .filter(|&i| r.samples[i].t >= s0 && r.samples[i].t <= s1)
        .collect();
    let plane = |v: Vector3<f64>| (v.x, v.z);
    let actual: Vec<(f64, f64)> = window
        .iter()
        .map(|&i| plane(endpoint_in_mating(r, &r.samples[i])))
        .collect();
    let desired: Vec<(f64, f64)> = window
        .iter()
        .map(|&i| plane(desired_in_mating(r, &r.samples[i])))
        .collect();
    let m = &p.metrics;
    let covered = metrics::covered_area(&actual, m.coverage_radius_m, m.coverage_cell_m);
    let covered_des = metrics::covered_area(&desired, m.coverage_radius_m, m.coverage_cell_m);
    let origin = actual.first().copied().unwrap_or((0.0, 0.0));
    let max_radius = actual
        .iter()
        .map(|a| ((a.0 - origin.0).powi(2) + (a.1 - origin.1).powi(2)).sqrt())
        .fold(0.0, f64::max);
    let max_err = actual
        .iter()
        .zip(&desired)
        .map(|(a, d)| ((a.0 - d.0).powi(2) + (a.1 - d.1).powi(2)).sqrt())
        .fold(0.0, f64::max);
    // Tracking error as 3.2.1 defines it: distance to the desired path, lag not counted
    // (desired samples searched from 1 s behind to 0.1 s ahead).
    let v3 = |v: &[(f64, f64)]| -> Vec<Vector3<f64>> {
        v.iter().map(|a| Vector3::new(a.0, 0.0, a.1)).collect()
    };
    let back = (1.0 / p.timing.control_period_s).round() as usize;
    let ahead = (0.1 / p.timing.control_period_s).round() as usize;
    let perp = metrics::perpendicular_tracking_error(&v3(&actual), &v3(&desired), back, ahead);
    // The front lug's top centre: where the payload actually searches for the slot.
    let (front, _) = plots::lug_tops(r);
    let lug: Vec<(f64, f64)> = window
        .iter()
        .map(|&i| {
            let v = super::setup::in_mating(&r.samples[i], &front);
            (v.x, v.z)
        })
        .collect();
    let lug_area = metrics::covered_area(&lug, m.coverage_radius_m, m.coverage_cell_m);
    // Direction error: central difference over ±half the window.
    let half = ((m.direction_window_s / p.timing.control_period_s) / 2.0)
        .round()
        .max(1.0) as usize;
    let mut errs = Vec::new();
    for (k, &i) in window.iter().enumerate() {
        if k < half || k + half >= window.len() {
            continue;
        }
        let (a, b) = (&r.samples[window[k - half]], &r.samples[window[k + half]]);
        let pa = endpoint_in_mating(r, a);
        let pb = endpoint_in_mating(r, b);
        let v = (pb - pa) / (b.t - a.t);
        let v2 = (v.x, v.z);
        let speed = (v2.0 * v2.0 + v2.1 * v2.1).sqrt();
        let s = &r.samples[i];
        // Commanded direction: the in-plane user force, turned into the wing axes.
        let f = s.payload_in_task.rotation
            * Vector3::new(s.user_handle.force.x, 0.0, s.user_handle.force.z);
        let fm = (f.x * f.x + f.z * f.z).sqrt();
        if speed < m.direction_min_speed_m_s || fm <= 0.0 {
            continue;
        }
        let cos = ((v2.0 * f.x + v2.1 * f.z) / (speed * fm)).clamp(-1.0, 1.0);
        errs.push(cos.acos().to_degrees());
    }
    let normal: Vec<f64> = window
        .iter()
        .map(|&i| -r.samples[i].contact_force_endpoint.y)
        .collect();
    SpiralMetrics {
        covered_area_m2: covered,
        desired_area_m2: covered_des,
        direction_error_deg_mean: metrics::mean(&errs),
        max_radius_m: max_radius,
        max_lag_error_m: max_err,
        max_tracking_error_m: metrics::max(&perp),
        lug_covered_area_m2: lug_area,
        min_normal_force_n: metrics::min(&normal),
    }
}

fn record(out: &mut Outcome, sfx: &str, m: &SpiralMetrics, r: &RunRecord) {
    out.metric(format!("covered_area_m2.{sfx}"), m.covered_area_m2, "m²");
    out.metric(
        format!("desired_covered_area_m2.{sfx}"),
        m.desired_area_m2,
        "m²",
    );
    out.metric(
        format!("direction_error_deg_mean.{sfx}"),
        m.direction_error_deg_mean,
        "deg",
    );
    out.metric(format!("max_radius_m.{sfx}"), m.max_radius_m, "m");
    out.metric(
        format!("max_tracking_error_m.{sfx}"),
        m.max_tracking_error_m,
        "m",
    );
    out.metric(format!("max_lag_error_m.{sfx}"), m.max_lag_error_m, "m");
    out.metric(
        format!("lug_covered_area_m2.{sfx}"),
        m.lug_covered_area_m2,
        "m²",
    );
    out.metric(
        format!("min_normal_force_n.{sfx}"),
        m.min_normal_force_n,
        "N",
    );
    out.flag(
        format!("watchdog_tripped.{sfx}"),
        r.watchdog_event.is_some(),
    );
    if let Some(e) = &r.watchdog_event {
        out.notes.push(format!("{sfx}: jam watchdog event {e}"));
    }
    if let Some(e) = &r.fault {
        out.notes.push(format!("{sfx}: controller fault {e}"));
    }
}

fn trajectory_plot(p: &SpiralExperimentParams, r: &RunRecord, which: &str, figure: &str) -> Chart {
    let s0 = p.spiral.start_s;
    let s1 = s0 + p.spiral.duration_s;
    let window: Vec<&super::setup::Sample> = r
        .samples
        .iter()
        .filter(|s| s.t >= s0 && s.t <= s1)
        .collect();
    let e0 = window
        .first()
        .map(|s| endpoint_in_mating(r, s))
        .unwrap_or_else(Vector3::zeros);
    let every = (window.len() / 2000).max(1);
    let pts = |f: &dyn Fn(&super::setup::Sample) -> Vector3<f64>| -> Vec<(f64, f64)> {
        window
            .iter()
            .step_by(every)
            .map(|s| {
                let v = f(s);
                (v.x - e0.x, v.z - e0.z)
            })
            .collect()
    };
    Chart {
        title: format!(
            "Endpoint spiral, {which} (cf. {figure}): wing plane, from the spiral start"
        ),
        x_label: "across, payload X (m)".into(),
        y_label: "along, payload Z (m)".into(),
        series: vec![
            PlotSeries::line("desired", pts(&|s| desired_in_mating(r, s))),
            PlotSeries::line("actual", pts(&|s| endpoint_in_mating(r, s))),
        ],
        equal_aspect: true,
        ..Default::default()
    }
}

/// Figures 31/33: the cells of a 1 mm raster within the tolerance of the actual path
/// (for display; the metric uses `metrics.coverage_cell_m`), and the goal disk around the
/// spiral's start.
fn coverage_plot(p: &SpiralExperimentParams, r: &RunRecord, which: &str, figure: &str) -> Chart {
    let s0 = p.spiral.start_s;
    let s1 = s0 + p.spiral.duration_s;
    let path: Vec<(f64, f64)> = r
        .samples
        .iter()
        .filter(|s| s.t >= s0 && s.t <= s1)
        .step_by(10)
        .map(|s| {
            let e = endpoint_in_mating(r, s);
            (e.x, e.z)
        })
        .collect();
    let Some(&o) = path.first() else {
        return Chart::default();
    };
    let rad = p.metrics.coverage_radius_m;
    let cell = 0.001;
    let (mut x0, mut x1, mut z0, mut z1) = (o.0, o.0, o.1, o.1);
    for q in &path {
        x0 = x0.min(q.0);
        x1 = x1.max(q.0);
        z0 = z0.min(q.1);
        z1 = z1.max(q.1);
    }
    let mut cells = Vec::new();
    let nx = ((x1 - x0 + 2.0 * rad) / cell).ceil() as usize + 1;
    let nz = ((z1 - z0 + 2.0 * rad) / cell).ceil() as usize + 1;
    for i in 0..nx {
        for k in 0..nz {
            let c = (x0 - rad + i as f64 * cell, z0 - rad + k as f64 * cell);
            if path
                .iter()
                .any(|q| (q.0 - c.0).powi(2) + (q.1 - c.1).powi(2) <= rad * rad)
            {
                cells.push((c.0 - o.0, c.1 - o.1));
            }
        }
    }
    let g = p.metrics.goal_radius_m;
    let circle: Vec<(f64, f64)> = (0..=100)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 100.0;
            (g * a.cos(), g * a.sin())
        })
        .collect();
    Chart {
        title: format!(
            "Area within {} mm of the endpoint path, {which} (cf. {figure})",
            rad * 1e3
        ),
        x_label: "across, payload X (m)".into(),
        y_label: "along, payload Z (m)".into(),
        series: vec![
            PlotSeries::points("covered (1 mm raster)", cells),
            PlotSeries::line(&format!("{} cm around the start", g * 100.0), circle),
        ],
        equal_aspect: true,
        ..Default::default()
    }
}

/// Runs the experiment.
pub fn run(config: &ExperimentConfig) -> Result<Outcome, RunError> {
    let mut p: SpiralExperimentParams = config.typed()?;
    p.gripper = config.gripper()?;
    p.validate()?;
    let user = |t: f64| p.user_force(t);
    let span = if p.runs.frictionless { 0.5 } else { 1.0 };
    let fric = run_scene(&p.scene(p.friction), &user, (0.0, span))?;
    let sfx = if p.friction.enabled {
        format!(
            "fric{}",
            (100.0 * p.friction.uncompensated_fraction).round() as i64
        )
    } else {
        "frictionless".to_string()
    };
    let mf = spiral_metrics(&p, &fric);
    let goal = std::f64::consts::PI * p.metrics.goal_radius_m.powi(2);
    let mut out = Outcome::new("endpoint-spiral");
    out.metric("covered_area_m2", mf.covered_area_m2, "m²");
    out.metric(
        "direction_error_deg_mean",
        mf.direction_error_deg_mean,
        "deg",
    );
    out.metric("goal_area_m2", goal, "m²");
    out.metric("ideal_covered_area_m2", p.ideal_covered_area_m2(), "m²");
    record(&mut out, &sfx, &mf, &fric);
    let mut plots_out = vec![plots::chart_plot(
        "spiral_friction.svg",
        "Desired and actual endpoint, 20 % uncompensated friction (Figure 32)",
        &trajectory_plot(&p, &fric, &sfx, "Figure 32"),
    )];
    plots_out.push(plots::chart_plot(
        "coverage_friction.svg",
        "Area covered with a 5 mm tolerance, with friction (Figure 33)",
        &coverage_plot(&p, &fric, &sfx, "Figure 33"),
    ));
    let mut series = vec![plots::series_of(
        &fric,
        &format!("spiral_{sfx}"),
        p.timing.record_every(),
    )];
    if p.runs.frictionless {
        let free = FrictionParams {
            enabled: false,
            ..p.friction
        };
        let r = run_scene(&p.scene(free), &user, (0.5, 0.5))?;
        let m = spiral_metrics(&p, &r);
        record(&mut out, "frictionless", &m, &r);
        out.check("covered_area_m2.frictionless", ">=", goal);
        plots_out.insert(
            0,
            plots::chart_plot(
                "spiral_frictionless.svg",
                "Desired and actual endpoint, frictionless manipulator (Figure 30)",
                &trajectory_plot(&p, &r, "frictionless", "Figure 30"),
            ),
        );
        plots_out.push(plots::chart_plot(
            "coverage_frictionless.svg",
            "Area covered with a 5 mm tolerance, frictionless (Figure 31)",
            &coverage_plot(&p, &r, "frictionless", "Figure 31"),
        ));
        series.push(plots::series_of(
            &r,
            "spiral_frictionless",
            p.timing.record_every(),
        ));
    }
    out.check(&format!("covered_area_m2.{sfx}"), ">=", goal);
    let force = Chart {
        title: "Spiral input: user force on the handle".into(),
        x_label: "time (s)".into(),
        y_label: "force (N)".into(),
        series: vec![
            PlotSeries::line("user X", plots::trace(&fric, |s| s.user_handle.force.x)),
            PlotSeries::line(
                "user Y (up)",
                plots::trace(&fric, |s| s.user_handle.force.y),
            ),
            PlotSeries::line("user Z", plots::trace(&fric, |s| s.user_handle.force.z)),
            PlotSeries::line(
                "contact normal (−Y)",
                plots::trace(&fric, |s| -s.contact_force_endpoint.y),
            ),
        ],
        ..Default::default()
    };
    plots_out.push(plots::chart_plot(
        "spiral_forces.svg",
        "User and contact forces",
        &force,
    ));
    out.notes.push(format!(
        "covered area: points within {} m of the actual endpoint path in the wing plane during \
         the spiral, rasterised at {} m; goal π·{}² = {goal:.5} m²",
        p.metrics.coverage_radius_m, p.metrics.coverage_cell_m, p.metrics.goal_radius_m
    ));
    out.notes.push(format!(
        "loss budget: the admittance law alone would sweep {:.5} m² (ideal_covered_area_m2: \
         no contact force, perfect tracking); the desired path sweeps less because the wing's \
         sliding friction (μd = {} of the ≈ k_U·{} N normal force) is part of the contact \
         force the law feeds back, and the actual path less again because the arm's joint \
         loops (Table 11, integral off) lag the turning command and yield to that friction",
        p.ideal_covered_area_m2(),
        p.contact.dynamic_friction,
        p.lift.reduced_force_n
    ));
    out.plots = plots_out;
    out.series = series;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_toml_matches_the_parameter_type_and_defaults() {
        let c = ExperimentConfig::parse("endpoint-spiral", TOML).unwrap();
        let p: SpiralExperimentParams = c.typed().unwrap();
        p.validate().unwrap();
        assert_eq!(p, SpiralExperimentParams::default());
        crate::thesis::thesis_section(&c).unwrap();
    }

    #[test]
    fn the_spiral_force_grows_linearly_and_turns_once_per_period() {
        let p = SpiralExperimentParams::default();
        let s = &p.spiral;
        // Before and after: no in-plane force; upward 25 N after the reduction.
        let f = p.user_force(s.start_s - 0.1);
        assert!((f - Vector3::new(0.0, 25.0, 0.0)).norm() < 1e-12);
        for k in 1..15 {
            let t = s.start_s + k as f64;
            let (dir, mag) = p.spiral_force(t);
            assert!((mag - s.max_force_n * k as f64 / s.duration_s).abs() < 1e-9);
            let angle = std::f64::consts::TAU * k as f64 / s.period_s;
            assert!((dir - Vector3::new(angle.cos(), 0.0, angle.sin())).norm() < 1e-9);
        }
        // One period later the direction is the same.
        let (a, _) = p.spiral_force(s.start_s + 1.3);
        let (b, _) = p.spiral_force(s.start_s + 1.3 + s.period_s);
        assert!((a - b).norm() < 1e-9);
        assert_eq!(p.spiral_force(s.start_s + s.duration_s + 0.01).1, 0.0);
    }

    #[test]
    fn ideal_path_matches_the_closed_form_spiral() {
        // v(t) = k_U·K·(F_max·u/T)·e^{iωu}: p(u) = a·[u·e^{iωu}/(iω) + (e^{iωu} − 1)/ω²],
        // a = k_U·K·F_max/T.
        let p = SpiralExperimentParams::default();
        let s = &p.spiral;
        let a = p.controller.user_gain * 7.0e-5 * s.max_force_n / s.duration_s;
        let w = std::f64::consts::TAU / s.period_s;
        let path = p.ideal_path();
        let n = path.len() - 1;
        for k in [n / 7, n / 2, n] {
            let u = s.duration_s * k as f64 / n as f64;
            let (c, sn) = ((w * u).cos(), (w * u).sin());
            // x + i·z with u·e^{iωu}/(iω) = u·(sin ωu − i·cos ωu)/ω.
            let x = a * (u * sn / w + (c - 1.0) / (w * w));
            let z = a * (-u * c / w + sn / (w * w));
            let (px, pz) = path[k];
            assert!(
                (px - x).abs() < 1e-6 && (pz - z).abs() < 1e-6,
                "u = {u}: ({px}, {pz}) vs ({x}, {z})"
            );
        }
        // The final radius about the spiral's centre −a/ω² is a·√(u²/ω² + 1/ω⁴) ≈ 26.8 mm,
        // so the ideal area is at least that disk's and above the 2.5 cm goal.
        let area = p.ideal_covered_area_m2();
        assert!(area > std::f64::consts::PI * 0.025f64.powi(2), "{area}");
    }

    #[test]
    fn validation_names_the_key() {
        let mut p = SpiralExperimentParams::default();
        p.metrics.coverage_cell_m = 0.01;
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .contains("metrics.coverage_cell_m"));
        let mut p = SpiralExperimentParams::default();
        p.spiral.start_s = 1.0;
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .contains("spiral.start_s"));
    }
}
