//! Scene helpers shared by the AdeptOne experiments: the single-peg payload on the robot,
//! metric helpers on recorded runs, and plot/series helpers.

use heavylift_model::{jacobians, Data, Model};
use heavylift_sim::scenes::PegHoleParams;
use heavylift_sim::{ContactModel, ContactParams, Environment, PayloadGeometry};
use nalgebra::{Isometry3, Vector3};

use super::params::{keyed, PayloadMass, PlacementParams, RunSettings};
use super::rig::{
    extreme_points, failed, lump, model_with_payload, payload_in_endpoint, start_configuration,
    to_isometry, RigSpec, RunRecord, Sample,
};
use crate::metrics;
use crate::plot::{Chart, PlotSeries};
use crate::registry::RunError;
use crate::Series;

/// The robot, start configuration and payload geometry of a run.
#[derive(Clone, Debug)]
pub struct PayloadRig {
    /// The robot with the payload's mass properties.
    pub model: Model,
    /// Start configuration.
    pub q0: Vec<f64>,
    /// Endpoint ← payload geometry frame.
    pub payload_in_endpoint: Isometry3<f64>,
    /// Payload geometry frame at the start, base frame.
    pub payload_start: Isometry3<f64>,
    /// Endpoint at the start, base frame.
    pub endpoint_start: Isometry3<f64>,
    /// Sample points making the lumped stiffness (`1/n` each).
    pub lumped_points: usize,
}

/// Builds the robot with `mass`, solves the start pose of `placement`, and lumps the
/// geometry's point weights: `1/mass.lumped_points`, or, when that is 0, `1/n` with `n` the
/// points of the geometry's extreme face along `main_contact_base` (the direction, in the
/// base frame, in which the payload presses on the environment in the experiment's main
/// contact).
pub fn payload_rig(
    base: &Model,
    mass: &PayloadMass,
    placement: &PlacementParams,
    geometry: &mut PayloadGeometry,
    main_contact_base: &Vector3<f64>,
) -> Result<PayloadRig, RunError> {
    mass.validate()?;
    let model = model_with_payload(base, mass);
    let q0 = start_configuration(&model, placement)?;
    let mut data = Data::new(&model);
    jacobians(&model, &mut data, &q0).map_err(|e| failed("kinematics", e))?;
    let endpoint_start = to_isometry(&data.endpoint);
    let pie = payload_in_endpoint(mass.mount_offset_m);
    let payload_start = endpoint_start * pie;
    let n = if mass.lumped_points > 0 {
        mass.lumped_points as usize
    } else {
        let d = payload_start.rotation.inverse() * main_contact_base;
        extreme_points(geometry, &d)
    };
    lump(geometry, n)?;
    Ok(PayloadRig {
        model,
        q0,
        payload_in_endpoint: pie,
        payload_start,
        endpoint_start,
        lumped_points: n,
    })
}

impl PayloadRig {
    /// The run of this rig in `contact` with `settings`; `record_physics` keeps the
    /// physics-rate contact force too.
    pub fn spec(
        &self,
        contact: ContactModel,
        settings: RunSettings,
        record_physics: bool,
    ) -> RigSpec {
        RigSpec {
            model: self.model.clone(),
            plant: settings.plant,
            seed: settings.seed,
            contact,
            payload_in_endpoint: self.payload_in_endpoint,
            q0: self.q0.clone(),
            controller: settings.controller,
            contact_gain: settings.contact_gain,
            timing: settings.timing,
            record_physics,
        }
    }
}

/// [`payload_rig`] for a payload whose main contact is its side (payload +X, e.g. the two
/// lugs' side faces against a slot wall): a first solve finds where that side points in the
/// base frame at the start; the lumping of `geometry` uses that direction.
pub fn side_contact_rig(
    base: &Model,
    mass: &PayloadMass,
    placement: &PlacementParams,
    geometry: &mut PayloadGeometry,
) -> Result<PayloadRig, RunError> {
    let probe = payload_rig(base, mass, placement, &mut geometry.clone(), &Vector3::x())?;
    let side = probe.payload_start.rotation * Vector3::x();
    payload_rig(base, mass, placement, geometry, &side)
}

/// The robot file `name` (error under the key `robot`).
pub fn load_robot(name: &str) -> Result<Model, crate::ConfigError> {
    keyed("robot", heavylift_model::load(name))
}

/// The contact model of `environment` and the payload `geometry` (error under the key
/// `contact`).
pub fn contact_model(
    environment: Environment,
    geometry: PayloadGeometry,
    params: ContactParams,
) -> Result<ContactModel, crate::ConfigError> {
    keyed("contact", ContactModel::new(environment, geometry, params))
}

/// The peg geometry of `peg` (payload frame: root at the origin, tip at +Y = peg length).
pub fn peg_geometry(peg: &PegHoleParams) -> Result<PayloadGeometry, RunError> {
    Ok(keyed("peg", peg.build_peg())?)
}

/// Mean of `f(s)` over the samples with `t ≥ from`.
pub fn mean_from(rec: &RunRecord, from: f64, f: impl Fn(&Sample) -> f64) -> f64 {
    let v: Vec<f64> = rec.from_time(from).map(f).collect();
    metrics::mean(&v)
}

/// Time of the first sample with `f(s) > threshold` (NaN if none).
pub fn first_time(rec: &RunRecord, threshold: f64, f: impl Fn(&Sample) -> f64) -> f64 {
    rec.samples
        .iter()
        .find(|s| f(s) > threshold)
        .map(|s| s.t)
        .unwrap_or(f64::NAN)
}

/// Time of the first sample of the final stretch over which `holds(s)` is true through the
/// end of the run (`None` if it is false at the last sample or the run is empty).
pub fn holds_from(rec: &RunRecord, holds: impl Fn(&Sample) -> bool) -> Option<f64> {
    let flags: Vec<bool> = rec.samples.iter().map(holds).collect();
    if !flags.last().copied().unwrap_or(false) {
        return None;
    }
    let i = flags.iter().rposition(|f| !f).map(|i| i + 1).unwrap_or(0);
    rec.samples.get(i).map(|s| s.t)
}

/// |value − expected| / expected, %.
pub fn error_pct(value: f64, expected: f64) -> f64 {
    100.0 * (value - expected).abs() / expected
}

/// Oscillation index of a force record that should rise from 0 to `steady`: total
/// variation over the record divided by `steady`, minus 1. A monotone rise gives 0; every
/// overshoot adds twice its size relative to `steady`; every bounce (loss and regain of
/// contact) adds at least 2.
pub fn oscillation_index(force: &[f64], steady: f64) -> f64 {
    if !(steady.is_finite() && steady > 0.0) || force.is_empty() {
        return f64::NAN;
    }
    let tv: f64 = force.windows(2).map(|w| (w[1] - w[0]).abs()).sum();
    (tv + force[0].abs()) / steady - 1.0
}

/// Largest decrease of `x` below its running maximum, m (0 for a non-decreasing `x`).
pub fn max_drawdown(x: &[f64]) -> f64 {
    let mut peak = f64::NEG_INFINITY;
    let mut worst: f64 = 0.0;
    for &v in x {
        peak = peak.max(v);
        worst = worst.max(peak - v);
    }
    worst
}

/// A line chart from columns.
pub fn chart(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: Vec<PlotSeries>,
    hlines: Vec<(String, f64)>,
) -> Chart {
    Chart {
        title: title.into(),
        x_label: x_label.into(),
        y_label: y_label.into(),
        series,
        hlines,
        ..Default::default()
    }
}

/// Endpoint positions (base x, y) of the samples within half a control period of a whole
/// second: the "1 Hz sampled position" of the thesis's top views.
pub fn sampled_each_second(rec: &RunRecord, control_period_s: f64) -> Vec<(f64, f64)> {
    let half = 0.5 * control_period_s;
    rec.samples
        .iter()
        .filter(|s| {
            let f = s.t.fract();
            f < half || f > 1.0 - half
        })
        .map(|s| (s.endpoint.x, s.endpoint.y))
        .collect()
}

/// The top view of a run (Figures 69 and 73): the actual and the desired (FK of `q_des`)
/// endpoint paths in the base xy plane, the 1 Hz samples of the actual one, then `scene`
/// (walls and the like), at equal aspect.
pub fn top_view_chart(
    title: &str,
    rec: &RunRecord,
    control_period_s: f64,
    scene: Vec<PlotSeries>,
) -> Chart {
    let actual = rec
        .samples
        .iter()
        .map(|s| (s.endpoint.x, s.endpoint.y))
        .collect();
    let desired = rec
        .samples
        .iter()
        .map(|s| (s.desired.x, s.desired.y))
        .collect();
    let mut series = vec![
        PlotSeries::line("actual trajectory", actual),
        PlotSeries::line("desired trajectory (FK of q_des)", desired),
        PlotSeries::points(
            "1 Hz sampled position",
            sampled_each_second(rec, control_period_s),
        ),
    ];
    series.extend(scene);
    Chart {
        title: title.into(),
        x_label: "endpoint x, base (m)".into(),
        y_label: "endpoint y, base (m)".into(),
        series,
        equal_aspect: true,
        ..Default::default()
    }
}

/// The user and contact force magnitudes of a run against time, with the law's steady
/// contact force `f_user / k` (`k` the contact gain) marked (Figures 70 and 74).
pub fn force_magnitudes_chart(title: &str, rec: &RunRecord, f_user: f64, k: f64) -> Chart {
    chart(
        title,
        "time (s)",
        "force (N)",
        vec![
            PlotSeries::line("user force", over_time(rec, |s| s.user_base.force.norm())),
            PlotSeries::line("contact force", over_time(rec, |s| s.contact_force.norm())),
        ],
        vec![(format!("{} × user force", 1.0 / k), f_user / k)],
    )
}

pub use crate::experiments::common::plot;

/// `(t, f(s))` for every sample.
pub fn over_time(rec: &RunRecord, f: impl Fn(&Sample) -> f64) -> Vec<(f64, f64)> {
    rec.samples.iter().map(|s| (s.t, f(s))).collect()
}

/// The common columns of a run's CSV plus the experiment's own (`extra` headers and a
/// row function of the sample index and the sample).
pub fn series(
    name: &str,
    rec: &RunRecord,
    extra: &[&str],
    mut row: impl FnMut(usize, &Sample) -> Vec<f64>,
) -> Series {
    let mut cols = vec![
        "t_s",
        "user_force_x_base_n",
        "user_force_y_base_n",
        "user_force_z_base_n",
        "user_torque_z_base_nm",
        "contact_force_x_base_n",
        "contact_force_y_base_n",
        "contact_force_z_base_n",
        "contact_torque_z_base_nm",
        "endpoint_x_base_m",
        "endpoint_y_base_m",
        "endpoint_z_base_m",
        "endpoint_yaw_rad",
        "reference_x_base_m",
        "reference_y_base_m",
        "reference_z_base_m",
        "reference_yaw_rad",
        "q1_rad",
        "q2_rad",
        "q3_m",
        "q4_rad",
        "q1_des_rad",
        "q2_des_rad",
        "q3_des_m",
        "q4_des_rad",
        "user_phase",
    ];
    cols.extend_from_slice(extra);
    let mut s = Series::new(name, &cols);
    for (i, x) in rec.samples.iter().enumerate() {
        let mut r = vec![
            x.t,
            x.user_base.force.x,
            x.user_base.force.y,
            x.user_base.force.z,
            x.user_base.torque.z,
            x.contact_force.x,
            x.contact_force.y,
            x.contact_force.z,
            x.contact_torque.z,
            x.endpoint.x,
            x.endpoint.y,
            x.endpoint.z,
            x.yaw(),
            x.desired.x,
            x.desired.y,
            x.desired.z,
            x.desired_yaw(),
            x.q[0],
            x.q[1],
            x.q[2],
            x.q[3],
            x.q_des[0],
            x.q_des[1],
            x.q_des[2],
            x.q_des[3],
            x.phase as f64,
        ];
        r.extend(row(i, x));
        s.push(&r);
    }
    s
}

/// Notes every experiment adds about the run's controller events.
pub fn run_notes(label: &str, rec: &RunRecord) -> Vec<String> {
    let mut n = Vec::new();
    if let Some(f) = &rec.fault {
        n.push(format!("{label}: controller fault {f}"));
    }
    if let Some(f) = &rec.mode_refused {
        n.push(format!("{label}: insertion mode refused {f}"));
    }
    if rec.joint_limit_samples > 0 {
        n.push(format!(
            "{label}: a joint limit or the joint-2 software band scaled the desired motion in {} of {} samples",
            rec.joint_limit_samples,
            rec.samples.len()
        ));
    }
    if rec.tare_late {
        n.push(format!(
            "{label}: the sensor tare was still running when the user acted"
        ));
    }
    if rec.refused_samples > 0 {
        n.push(format!(
            "{label}: {} samples had their Cartesian command refused",
            rec.refused_samples
        ));
    }
    n
}
