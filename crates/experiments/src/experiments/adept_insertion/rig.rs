//! The AdeptOne side of the contact rig ([`crate::rig`]) shared by the six experiments: the
//! robot with the experiment's payload, the start pose, the controller configuration of
//! `ControllerConfig::adept_one` in insertion mode with the Table 10 law, the plant options,
//! and the spec ([`RigSpec`]) the rig runs with a hand on the handle.

use heavylift_control::config::ControllerConfig;
use heavylift_control::mode::Mode;
use heavylift_model::{jacobians, Data, Inertia, Model};
use heavylift_sim::{ContactModel, PayloadGeometry, PlantFrictionParams, PlantParams};
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

use super::params::{
    invalid, ControllerParams, PayloadMass, PlacementParams, PlantOptions, TimingParams,
};
use crate::registry::RunError;
use crate::rig::{self, solve_ik, Hand, HandWrench, Tare, View};
pub use crate::rig::{failed, to_isometry, yaw_of, RunRecord, Sample};

/// Rotation of a mating frame whose +y points down (into the Adept's hole, rail or plate)
/// and whose z axis is the base direction at angle `heading` (rad) from base +y in the
/// horizontal plane (x = z × y completes it): `heading = 0` gives x = base x, y = −base z,
/// z = base y.
pub fn mating_rotation_down(heading: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), heading)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -std::f64::consts::FRAC_PI_2)
}

/// Endpoint ← payload geometry frame: origin `mount_offset` below the contact sensor on the
/// joint-4 axis, payload +Y along the endpoint +z (down), payload X = endpoint x, payload Z
/// = −endpoint y. At endpoint yaw 0 (endpoint = `Rx(π)` in the base) the payload frame is
/// [`mating_rotation_down`]`(0)`.
pub fn payload_in_endpoint(mount_offset: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.0, 0.0, mount_offset),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
    )
}

/// The robot with the experiment's payload (plant and controller share it: no payload
/// model error).
pub fn model_with_payload(base: &Model, p: &PayloadMass) -> Model {
    let e = base.endpoint.pose_in_last_link.translation.vector;
    // Link-4 axes: z points down the quill (alpha2 = π), so "below the sensor" is +z.
    let com = e + Vector3::new(0.0, 0.0, p.com_below_sensor_m);
    base.with_payload(Inertia {
        mass: p.mass_kg,
        com,
        inertia_com: Matrix3::from_diagonal(&Vector3::new(
            p.lateral_inertia_kg_m2,
            p.lateral_inertia_kg_m2,
            p.axial_inertia_kg_m2,
        )),
    })
}

/// Joint positions putting the endpoint at `position` (base frame) with yaw `yaw` (the
/// SCARA endpoint `Rz(yaw)·Rx(π)`), by [`solve_ik`] on the task rows (vx, vy, vz, ωz). Not
/// real-time.
pub fn solve_ik_yaw(
    model: &Model,
    q_guess: &[f64],
    position: &Vector3<f64>,
    yaw: f64,
) -> Result<Vec<f64>, String> {
    if model.task_rows() != [0, 1, 2, 5] || model.dof() != 4 {
        return Err(
            "the AdeptOne experiments need a 4-joint SCARA (task axes vx, vy, vz, wz)".into(),
        );
    }
    let target = Isometry3::from_parts(
        Translation3::from(*position),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
    );
    solve_ik(model, q_guess, &target)
}

/// The start configuration of `placement`.
pub fn start_configuration(
    model: &Model,
    placement: &PlacementParams,
) -> Result<Vec<f64>, RunError> {
    placement.validate_for(model)?;
    let target = Vector3::from(placement.endpoint_start_m);
    solve_ik_yaw(model, &placement.q_guess, &target, placement.yaw_start_rad).map_err(|e| {
        invalid(
            "placement.endpoint_start_m",
            format!("inverse kinematics of the start pose: {e}"),
        )
        .into()
    })
}

/// What the scripted user of `adept-slot-sliding` and the old two-lug script knew: the
/// payload's true motion, from the rig's [`View`] (see [`Observation::of`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Observation {
    /// Time, s.
    pub t: f64,
    /// Endpoint (contact sensor) position, base frame, m.
    pub endpoint: Vector3<f64>,
    /// Endpoint velocity, base frame, m/s.
    pub velocity: Vector3<f64>,
    /// Endpoint yaw, rad.
    pub yaw: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
}

impl Observation {
    /// The true endpoint motion of `view` (kinematics of the plant's `q`, `q̇`).
    pub fn of(model: &Model, data: &mut Data, view: &View) -> Self {
        let n = model.dof().min(6);
        let q = &view.q[..n];
        let qd = &view.qd[..n];
        let _ = jacobians(model, data, q);
        let j = &data.jacobian_base;
        let mut v = Vector3::zeros();
        let mut w = 0.0;
        for c in 0..n {
            for k in 0..3 {
                v[k] += j[(k, c)] * qd[c];
            }
            w += j[(5, c)] * qd[c];
        }
        Observation {
            t: view.t,
            endpoint: data.endpoint.translation.vector,
            velocity: v,
            yaw: yaw_of(&data.endpoint.rotation),
            yaw_rate: w,
        }
    }
}

/// A constant handle force (base frame) from `start_s` on, ramped over `ramp_s`.
#[derive(Clone, Copy, Debug)]
pub struct ConstantPush {
    /// Start, s.
    pub start_s: f64,
    /// Ramp, s (0 = step).
    pub ramp_s: f64,
    /// The force, base frame, N.
    pub force: Vector3<f64>,
}

impl Hand for ConstantPush {
    fn act(&mut self, view: &View) -> HandWrench {
        let s = if view.t < self.start_s {
            0.0
        } else if self.ramp_s > 0.0 {
            ((view.t - self.start_s) / self.ramp_s).min(1.0)
        } else {
            1.0
        };
        HandWrench::base(self.force * s, Vector3::zeros())
    }
}

/// The controller's model: `model` with the payload mass changed so that the constant
/// joint-3 gravity compensation at `q0` is off by `delta` N (controller's minus the true
/// holding force). Returns the model and the error obtained.
pub fn controller_model(model: &Model, q0: &[f64], delta: f64) -> Result<(Model, f64), RunError> {
    let hold3 = |m: &Model| -> Result<f64, RunError> {
        let mut d = Data::new(m);
        heavylift_model::gravity_torques(m, &mut d, q0, &m.gravity)
            .map_err(|e| failed("gravity", e))?;
        Ok(d.gravity_torque[2])
    };
    if delta == 0.0 {
        return Ok((model.clone(), 0.0));
    }
    let true_hold = hold3(model)?;
    let mut probe = model.payload;
    probe.mass += 1.0;
    let slope = hold3(&model.with_payload(probe))? - true_hold;
    if !(slope.is_finite() && slope.abs() > 1e-9) {
        return Err(failed(
            "controller.gravity_error_j3_n",
            "joint-3 gravity does not depend on the payload mass",
        ));
    }
    let mut payload = model.payload;
    payload.mass += delta / slope;
    if payload.mass < 0.0 {
        return Err(invalid(
            "controller.gravity_error_j3_n",
            format!("{delta} N needs a payload mass of {} kg", payload.mass),
        )
        .into());
    }
    let m = model.with_payload(payload);
    let got = hold3(&m)? - true_hold;
    Ok((m, got))
}

/// Everything one run needs.
pub struct RigSpec {
    /// The robot with the experiment's payload (the plant's true robot; the controller's
    /// model differs by `controller.gravity_error_j3_n`).
    pub model: Model,
    /// Plant options.
    pub plant: PlantOptions,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// The contact model (environment and payload geometry).
    pub contact: ContactModel,
    /// Endpoint ← payload geometry frame.
    pub payload_in_endpoint: Isometry3<f64>,
    /// Start configuration.
    pub q0: Vec<f64>,
    /// The law.
    pub controller: ControllerParams,
    /// Contact gain `k_contact` of Table 10.
    pub contact_gain: f64,
    /// Timing.
    pub timing: TimingParams,
    /// Record the physics-rate contact force.
    pub record_physics: bool,
}

/// The controller configuration of a run: `ControllerConfig::adept_one` with the Table 10
/// law, the dead bands and the speed limits of `law`.
pub fn controller_config(law: &ControllerParams, k: f64) -> ControllerConfig {
    let mut c = ControllerConfig::adept_one();
    let ka = law.user_admittance_m_s_n * k;
    let kr = law.rotational_user_admittance * k;
    c.admittance.translational = [ka; 3];
    c.admittance.rotational = [kr; 3];
    c.admittance.user_gain = 1.0 / k;
    c.admittance.max_linear_speed_m_s = [law.max_linear_speed_m_s; 3];
    c.admittance.max_angular_speed_rad_s = [law.max_angular_speed_rad_s; 3];
    for db in [&mut c.handle_deadband, &mut c.contact_deadband] {
        db.force.width = law.force_deadband_n;
        db.force.transition = law.force_deadband_transition_n;
        db.torque.width = law.torque_deadband_nm;
        db.torque.transition = law.torque_deadband_transition_nm;
    }
    c.compensation.feedforward = law.feedforward;
    for j in c.joints.iter_mut() {
        if let Some(ff) = j.feedforward.as_mut() {
            ff.velocity_deadband = law.feedforward_velocity_deadband;
        }
    }
    c
}

/// The plant parameters of a run.
pub fn plant_params(model: &Model, o: &PlantOptions, seed: u64, dt: f64) -> PlantParams {
    let mut p = PlantParams::for_model(model);
    p.physics_dt_s = dt;
    if !o.friction {
        p.friction = PlantFrictionParams::none(model.dof());
    }
    p.apply_handle_wrench = o.apply_handle_wrench;
    p.sensors.seed = seed;
    p.sensors.force_noise_n = o.force_noise_n;
    p.sensors.torque_noise_nm = o.torque_noise_nm;
    p
}

/// Number of sample points of `g` on its extreme face along `direction_payload` (payload
/// frame): the points within 0.1 mm of the largest `p·d`. The automatic `lumped_points`.
pub fn extreme_points(g: &PayloadGeometry, direction_payload: &Vector3<f64>) -> usize {
    let d = direction_payload.normalize();
    let proj: Vec<f64> = g
        .points()
        .iter()
        .map(|p| p.position_payload.coords.dot(&d) + p.radius)
        .collect();
    let max = proj.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    proj.iter().filter(|v| **v >= max - 1e-4).count()
}

/// Sets every primitive's point weight to `1/n`.
pub fn lump(g: &mut PayloadGeometry, n: usize) -> Result<(), RunError> {
    let w = 1.0 / n.max(1) as f64;
    for i in 0..g.primitives().len() {
        g.set_primitive_weight(i, w)
            .map_err(|e| invalid("payload.lumped_points", e.to_string()))?;
    }
    Ok(())
}

/// The contact rig's spec of an AdeptOne run: the plant of [`plant_params`], the controller
/// of [`controller_config`] on [`controller_model`] (the joint-3 gravity-compensation
/// error), insertion mode, the sensors tared until `timing.settle_s`.
pub fn rig_spec(spec: RigSpec) -> Result<rig::RigSpec, RunError> {
    let t = spec.timing;
    let params = plant_params(&spec.model, &spec.plant, spec.seed, t.physics_dt_s);
    let config = controller_config(&spec.controller, spec.contact_gain);
    let (ctrl_model, _) =
        controller_model(&spec.model, &spec.q0, spec.controller.gravity_error_j3_n)?;
    Ok(rig::RigSpec {
        plant_model: spec.model,
        controller_model: ctrl_model,
        plant: params,
        controller: config,
        contact: Some(spec.contact),
        payload_in_endpoint: spec.payload_in_endpoint,
        task_frame: Isometry3::identity(),
        q0: spec.q0,
        control_period_s: t.control_period_s,
        substeps: t.substeps(),
        samples: t.samples(),
        mode: Mode::Insertion,
        tare: if spec.controller.tare_at_start {
            Tare::Until(t.settle_s)
        } else {
            Tare::Never
        },
        record_physics: spec.record_physics,
        sensor_drift: Default::default(),
    })
}

/// Runs one closed loop of the contact rig ([`rig_spec`]): `hand` acts on the handle;
/// progress is reported as `progress.0 + progress.1·fraction`.
pub fn run(
    spec: RigSpec,
    hand: &mut dyn Hand,
    progress: (f64, f64),
) -> Result<RunRecord, RunError> {
    rig::run(rig_spec(spec)?, hand, None, progress)
}
