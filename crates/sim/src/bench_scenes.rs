//! The benchmark scenes: exactly what "one simulated second" of the plant contains, shared by
//! `heavylift bench`, the divan benches and the MJCF export (`heavylift model R --mjcf
//! --scene NAME`), so that MuJoCo runs the same thing.
//!
//! # One simulated second
//!
//! The plant alone, `round(1 s / physics_dt_s)` calls of [`Plant::step`] (2000 at the default
//! 0.5 ms step), from the scene's start state, with the motor commands of a trivial joint-space
//! PD + gravity law ([`PdGravity`], `τ = g(q) + K_p (q_ref − q) − K_d q̇` with `K_p = ω²·M_jj`,
//! `K_d = 2ζω·M_jj`, ω = 10 rad/s, ζ = 1, `M_jj` the effective inertias at the start pose),
//! evaluated at 1 kHz and held between updates. The PD evaluation and the sensor read are inside
//! the timing (one gravity-torque recursion per millisecond, a few % of the total); no
//! heavylift controller runs (the controller has its own benchmark). Scenes, all heavy-lift-light
//! with its light payload, the heavy-lift actuation (base actuators, roller screws, 10 ms lag on
//! the linear actuators) and the joint friction of Tables 23-24:
//!
//! | scene | contact | gripper | reference | start |
//! |---|---|---|---|---|
//! | [`Scene::FreeArm`] | none | rigid | every joint `q0 + 0.05 rad · sin(2π·0.5 Hz·t + j)` (slides, reverses, sticks) | [`FREE_ARM_Q0`], at rest, hold torques |
//! | [`Scene::SlotRigid`] | slotted wing, lugs in the slot | rigid | the start pose + 1 mm up at the endpoint (lugs pressed into the slot ceiling) | [`SLOT_Q0`] after 0.2 s of the PD pressing |
//! | [`Scene::SlotCompliant`] | the same | compliant (Table 15) | the same | the same |
//!
//! Nothing here is real-time-critical except [`SimulatedSecond::run`] (allocation-free after
//! [`SimulatedSecond::new`]).

use heavylift_model::actuation::base_actuators::BaseActuators;
use heavylift_model::{builtin, gravity_torques, Commands, Data, Hardware, Measurements, Model};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};

use crate::contact::{ContactModel, ContactParams};
use crate::environment::Environment;
use crate::plant::StepError;
use crate::scenes::{LightPayloadParams, SlottedWingParams};
use crate::{ActuationParams, Gripper, Plant, PlantParams};

/// Start pose of the free-arm scene, rad (nonsingular wrist, arm reaching forward).
pub const FREE_ARM_Q0: [f64; 6] = [0.0, -1.0, 1.05, 1.0, 0.5, 0.0];

/// Start pose of the slot scenes, rad: lugs up (link-6 y axis vertical), nonsingular wrist.
pub const SLOT_Q0: [f64; 6] = [0.0, -1.0, 1.1, 1.0, 0.5, std::f64::consts::PI];

/// Amplitude of the free-arm reference sinusoid, rad.
pub const FREE_ARM_AMPLITUDE_RAD: f64 = 0.05;

/// Frequency of the free-arm reference sinusoid, Hz.
pub const FREE_ARM_FREQUENCY_HZ: f64 = 0.5;

/// Control (PD update) period of every scene, s.
pub const PD_PERIOD_S: f64 = 1e-3;

/// One benchmark scene (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Scene {
    /// The arm in free space with joint friction, tracking a slow sinusoid on every joint.
    FreeArm,
    /// The light payload's lugs pressed into the slotted wing's slot, rigid gripper.
    SlotRigid,
    /// The same with the compliant gripper of Table 15.
    SlotCompliant,
}

impl Scene {
    /// Every scene, in the order `heavylift bench` reports them.
    pub const ALL: [Scene; 3] = [Scene::FreeArm, Scene::SlotRigid, Scene::SlotCompliant];

    /// The scene's stable name (`free-arm`, `slot-rigid`, `slot-compliant`).
    pub fn name(self) -> &'static str {
        match self {
            Scene::FreeArm => "free-arm",
            Scene::SlotRigid => "slot-rigid",
            Scene::SlotCompliant => "slot-compliant",
        }
    }

    /// The scene of a name given by [`Scene::name`].
    pub fn from_name(name: &str) -> Option<Scene> {
        Scene::ALL.into_iter().find(|s| s.name() == name)
    }

    /// The gripper of the scene.
    pub fn gripper(self) -> Gripper {
        match self {
            Scene::SlotCompliant => Gripper::Compliant(crate::GripperParams::default()),
            _ => Gripper::Rigid,
        }
    }
}

/// Pose of the payload contact body in the endpoint frame: the model's payload frame.
pub fn payload_in_endpoint(model: &Model) -> Isometry3<f64> {
    let p = model.payload_frame.pose_in_last_link;
    Isometry3::from_parts(
        Translation3::from(p.translation.vector),
        UnitQuaternion::from_rotation_matrix(&p.rotation),
    )
}

/// The slotted wing of the slot scenes (3.18 mm rear chamfer), and the lugs' mating pose in
/// the world: 20 µm into the slot ceiling, 2.2 mm towards one slot wall (the front lug touches
/// it), for the plant placed at [`SLOT_Q0`].
pub fn slot_geometry(
    model: &Model,
    params: &PlantParams,
) -> Result<(SlottedWingParams, LightPayloadParams, Isometry3<f64>), String> {
    let mut probe = Plant::new(
        model.clone(),
        params.clone(),
        None,
        payload_in_endpoint(model),
    )
    .map_err(|e| e.to_string())?;
    probe
        .set_state(&SLOT_Q0, &[0.0; 6])
        .map_err(|e| e.to_string())?;
    let payload_world = probe.payload_pose();
    let wing = SlottedWingParams {
        rear_chamfer_m: 3.18e-3,
        ..Default::default()
    };
    let lugs = LightPayloadParams::default();
    let mating = payload_world
        * Translation3::new(-0.0022, lugs.lug_top_y() - wing.slot_depth_m - 2e-5, 0.0);
    Ok((wing, lugs, mating))
}

/// Joint-space PD + gravity at 1 kHz, mapped to motor torques through the base actuators and
/// the screws (see the module doc). Allocation-free [`PdGravity::update`].
#[derive(Clone, Debug)]
pub struct PdGravity {
    model: Model,
    data: Data,
    /// Reference pose at the last update, rad.
    pub q_ref: [f64; 6],
    q0: [f64; 6],
    sinusoid: bool,
    /// Proportional gain of each joint, N·m/rad.
    pub kp: [f64; 6],
    /// Derivative gain of each joint, N·m·s/rad.
    pub kd: [f64; 6],
    tau: [f64; 6],
    base: Option<BaseActuators>,
    shaft: f64,
}

impl PdGravity {
    /// A PD around `q0` (constant reference, or the free-arm sinusoid when `sinusoid`).
    pub fn new(model: &Model, params: &PlantParams, q0: [f64; 6], sinusoid: bool) -> Self {
        let mut data = Data::new(model);
        let _ = heavylift_model::crba(model, &mut data, &q0);
        let (w, zeta) = (10.0, 1.0);
        let mut kp = [0.0; 6];
        let mut kd = [0.0; 6];
        for j in 0..6 {
            kp[j] = w * w * data.effective_inertia[j];
            kd[j] = 2.0 * zeta * w * data.effective_inertia[j];
        }
        let base = match &params.actuation {
            ActuationParams::HeavyLift { base, .. } => BaseActuators::new(*base).ok(),
            ActuationParams::Direct => None,
        };
        Self {
            model: model.clone(),
            data,
            q_ref: q0,
            q0,
            sinusoid,
            kp,
            kd,
            tau: [0.0; 6],
            base,
            shaft: params.actuation.shaft_rad_per_m(),
        }
    }

    /// The reference at time `t` (s), rad.
    pub fn reference(&self, t: f64, j: usize) -> f64 {
        if self.sinusoid {
            let phase = 2.0 * std::f64::consts::PI * FREE_ARM_FREQUENCY_HZ * t + j as f64;
            self.q0[j] + FREE_ARM_AMPLITUDE_RAD * phase.sin()
        } else {
            self.q0[j]
        }
    }

    /// One control period: measurements in, motor-torque commands out. Allocation-free.
    pub fn update(&mut self, m: &Measurements, cmd: &mut Commands) {
        let q = m.q.as_slice();
        let g = m.apparent_gravity_base();
        if q.len() != 6 || gravity_torques(&self.model, &mut self.data, q, &g).is_err() {
            cmd.brake = true;
            return;
        }
        for j in 0..6 {
            self.q_ref[j] = self.reference(m.time_s, j);
            self.tau[j] = self.data.gravity_torque[j] + self.kp[j] * (self.q_ref[j] - q[j])
                - self.kd[j] * m.qd[j];
        }
        for j in 0..6 {
            cmd.motor_torque[j] = self.tau[j];
        }
        if let Some(b) = &self.base {
            match b.forces_from_torques(q[0], q[1], [self.tau[0], self.tau[1]]) {
                Ok(f) => {
                    cmd.motor_torque[0] = f[0] / self.shaft;
                    cmd.motor_torque[1] = f[1] / self.shaft;
                }
                Err(_) => cmd.brake = true,
            }
            cmd.motor_torque[2] = self.tau[2] / self.shaft;
        }
    }
}

/// The slot scenes' reference: [`SLOT_Q0`] moved 1 mm up (base +z) at the endpoint
/// (`q_ref = q0 + J⁻¹·(0, 0, 1 mm, 0, 0, 0)`).
pub fn pressing_target(model: &Model) -> [f64; 6] {
    let mut data = Data::new(model);
    let _ = heavylift_model::jacobians(model, &mut data, &SLOT_Q0);
    let dx = nalgebra::DVector::from_column_slice(&[0.0, 0.0, 1e-3, 0.0, 0.0, 0.0]);
    let mut q = SLOT_Q0;
    if let Some(dq) = data.jacobian_base.clone().lu().solve(&dx) {
        for (a, d) in q.iter_mut().zip(dq.iter()) {
            *a += d;
        }
    }
    q
}

/// A scene ready to run: the plant at its start state, its PD, the sensor and command buffers.
#[derive(Clone, Debug)]
pub struct SimulatedSecond {
    /// The scene.
    pub scene: Scene,
    /// The plant at the start state.
    pub plant: Plant,
    /// The PD + gravity law.
    pub pd: PdGravity,
    m: Measurements,
    cmd: Commands,
}

impl SimulatedSecond {
    /// Build `scene` with the plant parameters `params` (e.g. the default for
    /// heavy-lift-light, or with another `physics_dt_s`). The slot scenes run the PD for 0.2 s
    /// to press the lugs in; it is an error if they are not in contact after it.
    pub fn with_params(scene: Scene, params: PlantParams) -> Result<Self, String> {
        let model = builtin("heavy-lift-light").map_err(|e| e.to_string())?;
        let params = PlantParams {
            gripper: scene.gripper(),
            ..params
        };
        let pie = payload_in_endpoint(&model);
        let (contact, q0, target, sinusoid) = match scene {
            Scene::FreeArm => (None, FREE_ARM_Q0, FREE_ARM_Q0, true),
            Scene::SlotRigid | Scene::SlotCompliant => {
                let (wing, lugs, mating) = slot_geometry(&model, &params)?;
                let contact = ContactModel::new(
                    Environment::new().with(wing.build(mating).map_err(|e| e.to_string())?),
                    lugs.build().map_err(|e| e.to_string())?,
                    ContactParams::default(),
                )
                .map_err(|e| e.to_string())?;
                (Some(contact), SLOT_Q0, pressing_target(&model), false)
            }
        };
        let mut plant =
            Plant::new(model.clone(), params.clone(), contact, pie).map_err(|e| e.to_string())?;
        plant.set_state(&q0, &[0.0; 6]).map_err(|e| e.to_string())?;
        let hold = plant.hold_torques();
        plant.preset_motor_torques(hold.as_slice());
        let pd = PdGravity::new(&model, &params, target, sinusoid);
        let mut s = Self {
            scene,
            plant,
            pd,
            m: Measurements::new(&model, 3),
            cmd: Commands::new(&model),
        };
        if scene != Scene::FreeArm {
            s.run_for(0.2).map_err(|e| e.to_string())?;
            let contacts = s.plant.last_contact().map(|c| c.contact_count).unwrap_or(0);
            if contacts == 0 {
                return Err(format!("{}: lugs not in contact", scene.name()));
            }
        }
        Ok(s)
    }

    /// Build `scene` with heavy-lift-light's default plant parameters (0.5 ms step).
    pub fn new(scene: Scene) -> Result<Self, String> {
        let model = builtin("heavy-lift-light").map_err(|e| e.to_string())?;
        Self::with_params(scene, PlantParams::for_model(&model))
    }

    /// Physics steps in one simulated second at the plant's step.
    pub fn steps_per_second(&self) -> usize {
        (1.0 / self.plant.params().physics_dt_s).round() as usize
    }

    /// Run `duration_s` (whole PD periods): read, PD update and write at 1 kHz, plant steps
    /// between. Allocation-free.
    pub fn run_for(&mut self, duration_s: f64) -> Result<(), StepError> {
        let dt = self.plant.params().physics_dt_s;
        let steps = (duration_s / dt).round() as usize;
        let per_period = ((PD_PERIOD_S / dt).round() as usize).max(1);
        for k in 0..steps {
            if k % per_period == 0 {
                self.plant.read(&mut self.m);
                self.pd.update(&self.m, &mut self.cmd);
                self.plant.write(&self.cmd);
            }
            self.plant.step()?;
        }
        Ok(())
    }

    /// One simulated second (see the module doc). Allocation-free.
    pub fn run(&mut self) -> Result<(), StepError> {
        self.run_for(1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every scene builds, runs a simulated second without error, and does what its row says:
    /// the free arm moves (and its friction both slides and sticks at the reversals is not
    /// asserted here: it depends on the law), the slot scenes stay in contact.
    #[test]
    fn scenes_run_and_keep_their_character() {
        for scene in Scene::ALL {
            let mut s = SimulatedSecond::new(scene).unwrap();
            let q_start = s.plant.q().to_vec();
            s.run_for(0.25).unwrap();
            let moved = s
                .plant
                .q()
                .iter()
                .zip(&q_start)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            match scene {
                Scene::FreeArm => assert!(moved > 1e-3, "free arm did not move: {moved}"),
                _ => {
                    let c = s.plant.last_contact().map(|c| c.contact_count).unwrap_or(0);
                    assert!(c > 0, "{}: contact lost", scene.name());
                    assert!(moved < 5e-3, "{}: moved {moved}", scene.name());
                }
            }
            assert_eq!(Scene::from_name(scene.name()), Some(scene));
        }
    }
}
