//! Building and running one insertion scene: wing placement from the reference pose, the
//! start pose by inverse kinematics, the plant with the 2-lug payload, the controller in
//! insertion mode, and the closed loop with per-sample recording.

use heavylift_control::config::ControllerConfig;
use heavylift_control::mode::Mode;
use heavylift_control::Controller;
use heavylift_identify::feedforward::FeedForward;
use heavylift_model::io::{Commands, Measurements};
use heavylift_model::{jacobians, Data, Model};
use heavylift_sim::scenes::{FlatWingParams, LightPayloadParams, SlottedWingParams};
use heavylift_sim::{
    ContactModel, ContactParams, Environment, Gripper, Plant, PlantFrictionParams, PlantParams,
};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use super::params::{
    invalid, ControllerParams, FrictionMethod, FrictionParams, PoseParams, SensorParams,
    TimingParams,
};
use crate::registry::RunError;
use crate::rig::{self, failed, solve_ik, to_isometry, HandWrench, RigSpec, Tare, TimedPush};

/// The wing of a scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Wing {
    /// The flat underside (3.3.1, 3.3.2).
    Flat(FlatWingParams),
    /// The slotted wing (3.3.3, 3.3.4).
    Slotted(SlottedWingParams),
}

/// Everything a run needs (borrowed from an experiment's parameters).
#[derive(Clone, Debug)]
pub struct SceneParams<'a> {
    /// Robot name or path.
    pub robot: &'a str,
    /// Seed of the sensor noise (inert with the default noise-free sensors).
    pub seed: u64,
    /// Timing.
    pub timing: TimingParams,
    /// Poses.
    pub pose: &'a PoseParams,
    /// Friction.
    pub friction: FrictionParams,
    /// Controller settings.
    pub controller: ControllerParams,
    /// Sensors.
    pub sensors: SensorParams,
    /// Contact model.
    pub contact: ContactParams,
    /// Payload geometry.
    pub payload: LightPayloadParams,
    /// Contact weight of every lug sample point (see [`super::params::ContactWeightParams`]).
    pub lug_point_weight: f64,
    /// Wing.
    pub wing: Wing,
    /// How the plant's link 6 holds the payload (`plant.gripper`).
    pub gripper: Gripper,
    /// Differences between the plant and what the controller knows of it (none for the
    /// thesis's runs; a sweep draws them from the envelope).
    pub mismatch: Mismatch,
}

/// Differences between the true plant and the controller's model, and sensor drift.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mismatch {
    /// Scale of every joint's true friction (the controller's compensation is unchanged).
    pub friction_scale: f64,
    /// The controller's payload mass over the true one.
    pub payload_mass_factor: f64,
    /// Offset of the controller's payload centre of mass from the true one, link-6 axes, m.
    pub payload_com_offset_m: [f64; 3],
    /// Sensor drift after the tare.
    pub drift: crate::rig::SensorDrift,
}

impl Default for Mismatch {
    fn default() -> Self {
        Self {
            friction_scale: 1.0,
            payload_mass_factor: 1.0,
            payload_com_offset_m: [0.0; 3],
            drift: crate::rig::SensorDrift::default(),
        }
    }
}

/// The geometry of a built scene (for metrics and plots).
#[derive(Clone, Debug)]
pub struct SceneGeometry {
    /// World ← mating frame of the wing (origin on the underside at the slot centre; +y up
    /// into the wing, x across the slot, z along it).
    pub mating_world: Isometry3<f64>,
    /// Endpoint ← payload contact body (the robot file's payload frame).
    pub payload_in_endpoint: Isometry3<f64>,
    /// The payload geometry parameters.
    pub payload: LightPayloadParams,
    /// The wing.
    pub wing: Wing,
    /// Start configuration (inverse kinematics of the offset pose).
    pub q0: Vec<f64>,
    /// Endpoint position at the start, base frame, m.
    pub endpoint0: Vector3<f64>,
}

/// One control sample of a run (the contact rig's; the task frame is the wing's mating
/// frame, so [`Sample::payload_in_task`] is the payload pose in the mating frame).
pub type Sample = crate::rig::Sample;

/// A finished run.
#[derive(Clone, Debug)]
pub struct RunRecord {
    /// One sample per control period.
    pub samples: Vec<Sample>,
    /// Scene geometry.
    pub geometry: SceneGeometry,
    /// A controller fault latched during the run (its debug text), if any.
    pub fault: Option<String>,
    /// The first watchdog event (debug text), if any.
    pub watchdog_event: Option<String>,
    /// Largest contact count of one step.
    pub max_contacts: usize,
}

/// Rotation about the reference payload axes X, Y, Z by the angles (deg), `Rx·Ry·Rz`.
pub fn misalignment_rotation(deg: &[f64; 3]) -> UnitQuaternion<f64> {
    let [a, b, c] = deg.map(f64::to_radians);
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), a)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), b)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), c)
}

/// Builds the geometry: wing placed from `q_ref`, start configuration by IK.
pub fn build_geometry(p: &SceneParams<'_>, model: &Model) -> Result<SceneGeometry, RunError> {
    let payload_in_endpoint = to_isometry(&model.endpoint.pose_in_last_link).inverse()
        * to_isometry(&model.payload_frame.pose_in_last_link);
    let mut data = Data::new(model);
    jacobians(model, &mut data, &p.pose.q_ref).map_err(|e| failed("kinematics at q_ref", e))?;
    let endpoint_ref = to_isometry(&data.endpoint);
    let payload_ref = endpoint_ref * payload_in_endpoint;
    let up = payload_ref.rotation * Vector3::y();
    if up.z < 0.999 {
        return Err(invalid(
            "pose.q_ref",
            format!(
                "the payload must be level at q_ref (payload +Y up): its +Y is {:.4?} in the base frame",
                up
            ),
        )
        .into());
    }
    // Mating frame = the reference payload frame raised to the lug tops (aligned: same axes).
    let mating_world = payload_ref * Isometry3::translation(0.0, p.payload.lug_top_y(), 0.0);
    let o = p.pose.offset_m;
    let start_payload = payload_ref
        * Isometry3::from_parts(
            Translation3::new(o[0], o[1], o[2]),
            misalignment_rotation(&p.pose.misalignment_deg),
        );
    let start_endpoint = start_payload * payload_in_endpoint.inverse();
    let q0 = solve_ik(model, &p.pose.q_ref, &start_endpoint)
        .map_err(|e| invalid("pose", format!("inverse kinematics of the start pose: {e}")))?;
    Ok(SceneGeometry {
        mating_world,
        payload_in_endpoint,
        payload: p.payload,
        wing: p.wing,
        q0,
        endpoint0: start_endpoint.translation.vector,
    })
}

/// The controller configuration of a scene: the robot's built-in one with the scene's
/// admittance, dead bands and friction split (the operator station maps live changes
/// through it too).
pub fn controller_config(p: &SceneParams<'_>, model: &Model) -> Result<ControllerConfig, RunError> {
    let mut c = ControllerConfig::for_robot(&model.name).ok_or_else(|| {
        invalid(
            "robot",
            format!("no built-in controller configuration for `{}`", model.name),
        )
    })?;
    let cp = &p.controller;
    c.admittance.translational = cp.translational_admittance;
    c.admittance.rotational = cp.rotational_admittance;
    c.admittance.user_gain = cp.user_gain;
    c.admittance.user_torque_gain =
        (cp.user_torque_gain != cp.user_gain).then_some(cp.user_torque_gain);
    c.contact_feedforward = cp.contact_feedforward;
    for db in [&mut c.handle_deadband, &mut c.contact_deadband] {
        db.force.width = cp.force_deadband_n;
        db.force.transition = db.force.transition.min(2.0 * cp.force_deadband_n);
        db.torque.width = cp.torque_deadband_nm;
        db.torque.transition = db.torque.transition.min(2.0 * cp.torque_deadband_nm);
    }
    let f = &p.friction;
    match (f.enabled, f.method) {
        // No friction to compensate on joints 4-6 (frictionless plant, or the plant's
        // friction already scaled to what is left uncompensated).
        (false, _) | (true, FrictionMethod::PlantScaled) => c.compensation.feedforward = false,
        (true, FrictionMethod::Feedforward) => {
            c.compensation.feedforward = true;
            let plant = PlantParams::for_model(model);
            for j in 3..model.dof().min(c.joints.len()) {
                c.joints[j].feedforward = Some(FeedForward::new(
                    plant.friction.laws[j],
                    1.0 - f.uncompensated_fraction,
                ));
            }
        }
    }
    Ok(c)
}

fn plant_params(p: &SceneParams<'_>, model: &Model) -> PlantParams {
    let n = model.dof();
    let mut params = PlantParams::for_model(model);
    params.gripper = p.gripper;
    params.physics_dt_s = p.timing.physics_dt_s;
    if !p.friction.enabled {
        params.friction = PlantFrictionParams::none(n);
    } else if p.friction.method == FrictionMethod::PlantScaled {
        for k in 3..n {
            params.friction.scale[k] = p.friction.uncompensated_fraction;
        }
    }
    params.sensors.seed = p.seed;
    params.sensors.force_noise_n = p.sensors.force_noise_n;
    params.sensors.torque_noise_nm = p.sensors.torque_noise_nm;
    params.sensors.encoder_resolution = p.sensors.encoder_resolution;
    params
}

/// The contact rig's spec of a scene (plant, controller, contact, start) and its geometry.
pub fn rig_spec(p: &SceneParams<'_>) -> Result<(RigSpec, SceneGeometry), RunError> {
    let model = heavylift_model::load(p.robot).map_err(|e| invalid("robot", e.to_string()))?;
    p.pose.validate_for(&model)?;
    let geometry = build_geometry(p, &model)?;
    let solid = match &p.wing {
        Wing::Flat(w) => w.build(geometry.mating_world),
        Wing::Slotted(w) => w.build(geometry.mating_world),
    }
    .map_err(|e| invalid("wing", e.to_string()))?;
    let mut payload_geometry = p
        .payload
        .build()
        .map_err(|e| invalid("payload", e.to_string()))?;
    // Primitives 0 and 1 are the front and rear lugs (LightPayloadParams::build).
    for lug in 0..2 {
        payload_geometry
            .set_primitive_weight(lug, p.lug_point_weight)
            .map_err(|e| invalid("contact_weights.lug_point_weight", e.to_string()))?;
    }
    let contact = ContactModel::new(Environment::new().with(solid), payload_geometry, p.contact)
        .map_err(|e| invalid("contact", e.to_string()))?;
    let t = p.timing;
    let mut plant = plant_params(p, &model);
    let m = &p.mismatch;
    for s in plant.friction.scale.iter_mut() {
        *s *= m.friction_scale;
    }
    let mut believed = model.payload;
    believed.mass *= m.payload_mass_factor;
    believed.com += Vector3::from(m.payload_com_offset_m);
    let controller_model = if m.payload_mass_factor == 1.0 && m.payload_com_offset_m == [0.0; 3] {
        model.clone()
    } else {
        model.with_payload(believed)
    };
    let spec = RigSpec {
        plant_model: model.clone(),
        controller_model,
        plant,
        controller: controller_config(p, &model)?,
        contact: Some(contact),
        payload_in_endpoint: geometry.payload_in_endpoint,
        task_frame: geometry.mating_world,
        q0: geometry.q0.clone(),
        control_period_s: t.control_period_s,
        substeps: t.substeps(),
        samples: t.samples(),
        mode: Mode::Insertion,
        tare: if p.controller.tare_at_start {
            Tare::FirstSamples(2)
        } else {
            Tare::Never
        },
        record_physics: false,
        sensor_drift: m.drift,
    };
    Ok((spec, geometry))
}

/// A built scene, activated at its start configuration: the plant with the payload and
/// the wing, the controller in its built-in configuration for the scene, and their buffers.
/// For a caller that drives the loop itself (the fault campaign injects faults between the
/// plant's `read` and the controller's `update`); [`run_scene`] uses the contact rig.
pub struct Scene {
    /// The robot.
    pub model: Model,
    /// The plant (payload, wing contact).
    pub plant: Plant,
    /// The controller, active in position mode.
    pub ctrl: Controller,
    /// Measurement buffer (read once at activation).
    pub meas: Measurements,
    /// Command buffer.
    pub cmd: Commands,
    /// Scene geometry.
    pub geometry: SceneGeometry,
}

/// Builds a scene from its [`rig_spec`] (wing from `q_ref`, start pose by IK, plant,
/// controller) and activates the controller. `adjust` may change the controller
/// configuration and the plant parameters before they are used (e.g. the fault campaign's
/// realistic sensors).
pub fn build_scene(
    p: &SceneParams<'_>,
    adjust: impl FnOnce(&mut ControllerConfig, &mut PlantParams),
) -> Result<Scene, RunError> {
    let (mut spec, geometry) = rig_spec(p)?;
    adjust(&mut spec.controller, &mut spec.plant);
    let model = spec.plant_model.clone();
    let (plant, ctrl, meas, cmd) = crate::rig::activated_plant_and_controller(
        spec.plant_model,
        spec.plant,
        spec.contact,
        spec.payload_in_endpoint,
        &spec.q0,
        spec.controller_model,
        spec.controller,
    )?;
    Ok(Scene {
        model,
        plant,
        ctrl,
        meas,
        cmd,
        geometry,
    })
}

/// Runs one scene: `user(t)` is the user's force on the handle (handle axes, N). Progress
/// is reported as `progress.0 + progress.1·fraction`.
pub fn run_scene(
    p: &SceneParams<'_>,
    user: &dyn Fn(f64) -> Vector3<f64>,
    progress: (f64, f64),
) -> Result<RunRecord, RunError> {
    let (spec, geometry) = rig_spec(p)?;
    let mut hand = TimedPush(|t| HandWrench::handle_force(user(t)));
    let r = rig::run(spec, &mut hand, None, progress)?;
    Ok(RunRecord {
        samples: r.samples,
        geometry,
        fault: r.fault,
        watchdog_event: r.watchdog_event,
        max_contacts: r.max_contacts,
    })
}

/// A point of the payload frame in the mating frame at sample `s`.
pub fn in_mating(s: &Sample, p_payload: &Vector3<f64>) -> Vector3<f64> {
    (s.payload_in_task * Point3::from(*p_payload)).coords
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::insertion::params::{PoseParams, SensorParams};

    fn scene(pose: &PoseParams) -> SceneParams<'_> {
        SceneParams {
            robot: "heavy-lift-light",
            seed: 1,
            timing: TimingParams::default(),
            pose,
            friction: FrictionParams::default(),
            controller: ControllerParams::default(),
            sensors: SensorParams::default(),
            contact: ContactParams::default(),
            payload: LightPayloadParams::default(),
            lug_point_weight: 1.0 / 12.0,
            wing: Wing::Slotted(SlottedWingParams::default()),
            gripper: Gripper::Rigid,
            mismatch: Mismatch::default(),
        }
    }

    #[test]
    fn reference_pose_is_level_and_the_start_pose_is_exact() {
        let model = heavylift_model::builtin("heavy-lift-light").unwrap();
        let pose = PoseParams {
            q_ref: super::super::default_q_ref(),
            offset_m: [-0.1, -0.08, 0.02],
            misalignment_deg: [3.0, -3.0, 1.0],
        };
        let g = build_geometry(&scene(&pose), &model).unwrap();
        // The mating frame is the level reference payload frame raised to the lug tops.
        let up = g.mating_world.rotation * Vector3::y();
        assert!((up - Vector3::z()).norm() < 1e-12, "{up:?}");
        // The start configuration puts the payload exactly at the offset pose.
        let mut data = Data::new(&model);
        heavylift_model::forward_kinematics(&model, &mut data, &g.q0).unwrap();
        let payload = to_isometry(&data.endpoint) * g.payload_in_endpoint;
        let rel = g.mating_world.inverse() * payload;
        let top = LightPayloadParams::default().lug_top_y();
        let expect = Vector3::new(-0.1, -0.08 - top, 0.02);
        assert!(
            (rel.translation.vector - expect).norm() < 1e-9,
            "{:?}",
            rel.translation
        );
        let r = misalignment_rotation(&pose.misalignment_deg);
        assert!((rel.rotation.inverse() * r).angle() < 1e-9);
        // A non-level reference pose is refused, naming the key.
        let mut bad = pose.clone();
        bad.q_ref[3] += 0.2;
        let e = build_geometry(&scene(&bad), &model)
            .unwrap_err()
            .to_string();
        assert!(e.contains("pose.q_ref"), "{e}");
    }

    #[test]
    fn plant_and_controller_share_the_friction_split() {
        let model = heavylift_model::builtin("heavy-lift-light").unwrap();
        let pose = PoseParams {
            q_ref: super::super::default_q_ref(),
            offset_m: [0.0; 3],
            misalignment_deg: [0.0; 3],
        };
        let mut p = scene(&pose);
        let scaled = plant_params(&p, &model);
        assert_eq!(&scaled.friction.scale[3..], &[0.2, 0.2, 0.2]);
        assert_eq!(&scaled.friction.scale[..3], &[1.0, 1.0, 1.0]);
        assert!(
            !controller_config(&p, &model)
                .unwrap()
                .compensation
                .feedforward
        );
        p.friction.method = FrictionMethod::Feedforward;
        let full = plant_params(&p, &model);
        assert!(full.friction.scale.iter().all(|s| *s == 1.0));
        let c = controller_config(&p, &model).unwrap();
        assert!(c.compensation.feedforward);
        for j in 3..6 {
            let ff = c.joints[j].feedforward.unwrap();
            assert!((ff.gain - 0.8).abs() < 1e-12);
            assert_eq!(ff.law, full.friction.laws[j]);
        }
        p.friction.enabled = false;
        assert!(!plant_params(&p, &model).friction.enabled);
        assert!(
            !controller_config(&p, &model)
                .unwrap()
                .compensation
                .feedforward
        );
    }
}
