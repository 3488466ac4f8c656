//! The contact rig: one closed loop of "robot + plant + controller + hand + recorder" for every
//! contact experiment, full scale and AdeptOne.
//!
//! A run ([`run`]) takes a [`RigSpec`] — the plant's true robot and the controller's model of
//! it (they differ when an experiment gives the controller a payload-mass or centre-of-mass
//! error), the plant and controller parameters already filled in by the experiment, the
//! contact model, the start configuration, the timing and the tare — and a [`Hand`]: whatever
//! acts on the handle, an open-loop push of the thesis or the perceiving
//! operator model (issue 13). Each control period the rig
//!
//! 1. shows the hand the [`View`] of the period (time and the true endpoint and payload
//!    poses: an open-loop push reads only the time; the operator's eyes turn the poses into
//!    the noisy, delayed `Perception` that is all its decisions see) and sets the wrench it
//!    returns on the plant's handle (in handle axes, converted from the base frame with the
//!    true handle rotation when the hand pushes in base axes: a person's push is a force in
//!    the world that the handle sensor measures in its own axes);
//! 2. reads the plant's sensors into `Measurements`, runs `Controller::update` in the spec's
//!    mode (tare as the spec says), writes the commands;
//! 3. steps the plant `substeps` times (optionally recording the physics-rate contact force);
//! 4. records a [`Sample`] (true contact wrench, poses, contact counts, joint states, the
//!    controller's flags) and asks the optional `until` callback whether the run is decided
//!    (a sweep trial stops there: [`RunRecord::stopped_at_s`]).
//!
//! The rig makes no scene: the insertion and AdeptOne families build their scenes (wing or
//! rail, payload geometry, start pose by [`solve_ik`]) and their controller configuration,
//! then hand them here. Metrics use the plant's truth from the samples; the hand never sees
//! the samples.

mod kinematics;

pub use kinematics::{solve_ik, to_isometry, wrap_angle, yaw_of};

use heavylift_control::config::ControllerConfig;
use heavylift_control::mode::{Mode, OperatorInput};
use heavylift_control::Controller;
use heavylift_model::io::{Commands, Hardware, Measurements, Wrench};
use heavylift_model::Model;
use heavylift_sim::{ContactModel, Plant, PlantParams};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use crate::registry::RunError;

/// A run error from a failing step: `what: error`.
pub fn failed(what: &str, e: impl std::fmt::Display) -> RunError {
    RunError::Failed(format!("{what}: {e}"))
}

/// The axes of a hand's wrench.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum HandFrame {
    /// The handle's own axes (= the endpoint's): the thesis's chapter-3 user input, "a 6-axis
    /// force and torque in the coordinate frame of the endpoint" (3.3).
    #[default]
    Handle,
    /// The base frame: a push fixed in the world, measured by the handle sensor in its axes.
    Base,
}

/// The wrench a hand applies this control period: force (N) and torque about the handle
/// origin (N·m), in `frame`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HandWrench {
    /// Force, N, in `frame`.
    pub force: Vector3<f64>,
    /// Torque about the handle origin, N·m, in `frame`.
    pub torque: Vector3<f64>,
    /// The axes of both.
    pub frame: HandFrame,
}

impl HandWrench {
    /// A force in handle axes, no torque.
    pub fn handle_force(force: Vector3<f64>) -> Self {
        Self {
            force,
            ..Self::default()
        }
    }

    /// A wrench in base axes.
    pub fn base(force: Vector3<f64>, torque: Vector3<f64>) -> Self {
        Self {
            force,
            torque,
            frame: HandFrame::Base,
        }
    }
}

/// What the rig shows a hand at the start of a control period: the plant's truth. A hand that
/// models a person must not read it directly: the operator model passes it
/// through its eyes, and its operator decides on the resulting `Perception` alone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Time, s.
    pub t: f64,
    /// True endpoint (contact sensor) pose, base frame.
    pub endpoint_world: Isometry3<f64>,
    /// True pose of the payload contact body, base frame.
    pub payload_world: Isometry3<f64>,
    /// True joint positions, rad (m); entries beyond the joint count are 0.
    pub q: [f64; 6],
    /// True joint velocities, rad/s (m/s).
    pub qd: [f64; 6],
}

/// Whatever acts on the handle: an open-loop push or an operator.
pub trait Hand {
    /// The handle wrench for this control period.
    fn act(&mut self, view: &View) -> HandWrench;
    /// The hand's phase (recorded; 0 when it has none).
    fn phase(&self) -> usize {
        0
    }
}

/// A hand given by a function of time (handle axes): the thesis's scripted pushes.
pub struct TimedPush<F: FnMut(f64) -> HandWrench>(pub F);

impl<F: FnMut(f64) -> HandWrench> Hand for TimedPush<F> {
    fn act(&mut self, view: &View) -> HandWrench {
        (self.0)(view.t)
    }
}

/// When the sensors are tared (the payload free of contact, the handle untouched).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tare {
    /// Never.
    Never,
    /// During the first `n` control periods.
    FirstSamples(usize),
    /// While the time is below this, s (a tare still running after it is reported as
    /// [`RunRecord::tare_late`]).
    Until(f64),
}

/// Everything one run needs.
pub struct RigSpec {
    /// The plant's true robot (with its payload).
    pub plant_model: Model,
    /// The controller's model of it (differs from `plant_model` by a payload model error).
    pub controller_model: Model,
    /// The plant parameters (friction, sensors, gripper, physics step).
    pub plant: PlantParams,
    /// The controller configuration.
    pub controller: ControllerConfig,
    /// The contact model (environment and payload geometry); `None` for free space.
    pub contact: Option<ContactModel>,
    /// Endpoint ← payload contact body.
    pub payload_in_endpoint: Isometry3<f64>,
    /// The task frame the samples' [`Sample::payload_in_task`] is expressed in (the wing's or
    /// rail's mating frame; identity for none), base frame.
    pub task_frame: Isometry3<f64>,
    /// Start configuration (at rest, motors preset to the holding torques).
    pub q0: Vec<f64>,
    /// Control period, s.
    pub control_period_s: f64,
    /// Plant steps per control period.
    pub substeps: usize,
    /// Control periods of the run (at most: `until` may stop it earlier).
    pub samples: usize,
    /// The controller's mode.
    pub mode: Mode,
    /// The tare.
    pub tare: Tare,
    /// Record the physics-rate contact force ([`RunRecord::physics`]).
    pub record_physics: bool,
    /// Sensor offsets that appear after the tare (a drift the tare cannot remove).
    pub sensor_drift: SensorDrift,
}

/// Offsets added to the force/torque sensors' readings from `after_s` on: a bias that
/// drifts in after the tare (sensor axes, force N, torque N·m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorDrift {
    /// From this time on, s.
    pub after_s: f64,
    /// Added to the handle sensor's reading.
    pub handle: Wrench,
    /// Added to the contact sensor's reading.
    pub contact: Wrench,
}

impl Default for SensorDrift {
    fn default() -> Self {
        let zero = Wrench {
            force: Vector3::zeros(),
            torque: Vector3::zeros(),
        };
        Self {
            after_s: 0.0,
            handle: zero,
            contact: zero,
        }
    }
}

/// One control sample (recorded after the plant steps of that period).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// The hand's wrench on the handle, handle axes (what the handle sensor is given).
    pub user_handle: Wrench,
    /// The same wrench in base axes.
    pub user_base: Wrench,
    /// The hand's phase.
    pub phase: usize,
    /// True contact force of the environment on the payload, base frame, N.
    pub contact_force: Vector3<f64>,
    /// True contact torque on the payload about the contact's reference point, base frame,
    /// N·m.
    pub contact_torque: Vector3<f64>,
    /// True contact force, endpoint axes, N.
    pub contact_force_endpoint: Vector3<f64>,
    /// True contact torque about the endpoint, endpoint axes, N·m.
    pub contact_torque_endpoint: Vector3<f64>,
    /// Endpoint position, base frame, m.
    pub endpoint: Vector3<f64>,
    /// Endpoint rotation, base frame.
    pub endpoint_rotation: UnitQuaternion<f64>,
    /// The controller's reference endpoint position (forward kinematics of q_des), base
    /// frame, m.
    pub desired: Vector3<f64>,
    /// The reference endpoint rotation, base frame.
    pub desired_rotation: UnitQuaternion<f64>,
    /// Pose of the payload contact body, base frame (carried by the endpoint, or sagging on
    /// the compliant gripper).
    pub payload_world: Isometry3<f64>,
    /// The same in the spec's task frame.
    pub payload_in_task: Isometry3<f64>,
    /// Active contact points per payload primitive (the last entry counts primitive 3 and
    /// beyond).
    pub contacts_per_primitive: [u16; 4],
    /// Active contact points per environment solid (first four solids).
    pub contacts_per_solid: [u16; 4],
    /// Deepest penetration, m.
    pub max_depth_m: f64,
    /// Displacement of solid 0's yielding mount, m (0 without a mount).
    pub mount_displacement_m: f64,
    /// The controller's jam watchdog has an event latched.
    pub watchdog: bool,
    /// The controller is in insertion mode.
    pub insertion_mode: bool,
    /// A joint limit or software band scaled the desired motion.
    pub joint_limit_active: bool,
    /// Measured joint positions, rad (m); entries beyond the joint count are 0.
    pub q: [f64; 6],
    /// Desired joint positions, rad (m).
    pub q_des: [f64; 6],
    /// Desired endpoint twist of the admittance law, endpoint frame `[v; ω]`.
    pub desired_twist: [f64; 6],
}

impl Sample {
    /// A sample at rest at `t` with the payload at `payload_in_task` (identity task frame):
    /// for tests of metric code.
    pub fn at(t: f64, payload_in_task: Isometry3<f64>) -> Self {
        let zero = Wrench {
            force: Vector3::zeros(),
            torque: Vector3::zeros(),
        };
        Self {
            t,
            user_handle: zero,
            user_base: zero,
            phase: 0,
            contact_force: Vector3::zeros(),
            contact_torque: Vector3::zeros(),
            contact_force_endpoint: Vector3::zeros(),
            contact_torque_endpoint: Vector3::zeros(),
            endpoint: payload_in_task.translation.vector,
            endpoint_rotation: payload_in_task.rotation,
            desired: payload_in_task.translation.vector,
            desired_rotation: payload_in_task.rotation,
            payload_world: payload_in_task,
            payload_in_task,
            contacts_per_primitive: [0; 4],
            contacts_per_solid: [0; 4],
            max_depth_m: 0.0,
            mount_displacement_m: 0.0,
            watchdog: false,
            insertion_mode: true,
            joint_limit_active: false,
            q: [0.0; 6],
            q_des: [0.0; 6],
            desired_twist: [0.0; 6],
        }
    }

    /// Endpoint yaw about base z, rad ([`yaw_of`]).
    pub fn yaw(&self) -> f64 {
        yaw_of(&self.endpoint_rotation.to_rotation_matrix())
    }

    /// Reference yaw about base z, rad.
    pub fn desired_yaw(&self) -> f64 {
        yaw_of(&self.desired_rotation.to_rotation_matrix())
    }
}

/// A finished run.
#[derive(Clone, Debug, Default)]
pub struct RunRecord {
    /// One sample per control period.
    pub samples: Vec<Sample>,
    /// Physics-rate true contact force on the payload, base frame: `(t, F)`. Empty unless
    /// the spec asks for it.
    pub physics: Vec<(f64, Vector3<f64>)>,
    /// The first controller fault (debug text with its time), if any.
    pub fault: Option<String>,
    /// The first jam-watchdog event, if any.
    pub watchdog_event: Option<String>,
    /// The first mode-switch refusal, if any.
    pub mode_refused: Option<String>,
    /// Largest contact count of one plant step.
    pub max_contacts: usize,
    /// Samples during which a joint limit or band scaled the desired motion.
    pub joint_limit_samples: usize,
    /// Samples whose Cartesian command was refused.
    pub refused_samples: usize,
    /// A tare was still running after the spec's tare window.
    pub tare_late: bool,
    /// The time the `until` callback ended the run, if it did, s.
    pub stopped_at_s: Option<f64>,
}

impl RunRecord {
    /// The samples at or after `t`.
    pub fn from_time(&self, t: f64) -> impl Iterator<Item = &Sample> {
        self.samples.iter().filter(move |s| s.t >= t)
    }
}

/// A rig built and ready to step: the plant at the start configuration holding its weight,
/// the controller configured and active, the hardware buffers. [`run`] steps it with a
/// [`Hand`]; the operator station (`heavylift-station`) steps it one control period at a
/// time with a person's input.
#[derive(Debug)]
pub struct Rig {
    plant: Plant,
    controller: Controller,
    meas: Measurements,
    cmd: Commands,
    control_period_s: f64,
    substeps: usize,
    task_inv: Isometry3<f64>,
    record_physics: bool,
    /// The endpoint rotation (base ← endpoint) after the last step: the base-to-handle
    /// conversion of a hand's wrench uses it.
    r: nalgebra::Rotation3<f64>,
    view: View,
    status: heavylift_control::Status,
    physics: Vec<(f64, Vector3<f64>)>,
    max_contacts: usize,
    /// Wall time of the last `Controller::update`, ns (real-time accounting only).
    update_ns: u64,
    /// Sensor offsets added after the tare ([`RigSpec::sensor_drift`]).
    sensor_drift: SensorDrift,
}

impl Rig {
    /// Builds the plant and the controller of `spec` (the spec's contact model moves into
    /// the plant).
    pub fn new(spec: RigSpec) -> Result<Self, RunError> {
        let (plant, ctrl, meas, cmd) = activated_plant_and_controller(
            spec.plant_model,
            spec.plant,
            spec.contact,
            spec.payload_in_endpoint,
            &spec.q0,
            spec.controller_model,
            spec.controller,
        )?;
        let mut rig = Self::from_parts(
            plant,
            ctrl,
            meas,
            cmd,
            (spec.control_period_s, spec.substeps),
            spec.task_frame,
        );
        rig.sensor_drift = spec.sensor_drift;
        if spec.record_physics {
            rig.record_physics = true;
            rig.physics = Vec::with_capacity(spec.samples * spec.substeps);
        }
        Ok(rig)
    }

    /// A rig from a plant and an active controller built elsewhere (e.g. the free-space
    /// representative task), stepped every `timing.0` s with `timing.1` plant steps;
    /// `task_frame` as [`RigSpec::task_frame`].
    pub fn from_parts(
        mut plant: Plant,
        controller: Controller,
        meas: Measurements,
        cmd: Commands,
        timing: (f64, usize),
        task_frame: Isometry3<f64>,
    ) -> Self {
        let pose0 = plant.endpoint_pose();
        let view = View {
            t: plant.time_s(),
            endpoint_world: to_isometry(&pose0),
            payload_world: plant.payload_pose(),
            q: joints(plant.q()),
            qd: joints(plant.qd()),
        };
        Self {
            status: *controller.status(),
            plant,
            controller,
            meas,
            cmd,
            control_period_s: timing.0,
            substeps: timing.1,
            task_inv: task_frame.inverse(),
            record_physics: false,
            r: pose0.rotation,
            view,
            physics: Vec::new(),
            max_contacts: 0,
            update_ns: 0,
            sensor_drift: SensorDrift::default(),
        }
    }

    /// What a hand sees at the start of the next control period.
    pub fn view(&self) -> &View {
        &self.view
    }

    /// The plant.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The plant, mutable (sensor faults, state changes between periods).
    pub fn plant_mut(&mut self) -> &mut Plant {
        &mut self.plant
    }

    /// The controller.
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// The controller, mutable (deactivate, activate, live retuning between periods).
    pub fn controller_mut(&mut self) -> &mut Controller {
        &mut self.controller
    }

    /// Reads the plant's sensors now (e.g. to re-activate the controller between periods)
    /// and returns the measurements.
    pub fn read(&mut self) -> &Measurements {
        self.plant.read(&mut self.meas);
        &self.meas
    }

    /// The measurements of the last period.
    pub fn measurements(&self) -> &Measurements {
        &self.meas
    }

    /// The controller with the last measurements (activation and live retuning between
    /// periods).
    pub fn controller_with_measurements(&mut self) -> (&mut Controller, &Measurements) {
        (&mut self.controller, &self.meas)
    }

    /// Wall time the last `Controller::update` took, ns (for real-time accounting; not part
    /// of any result).
    pub fn update_ns(&self) -> u64 {
        self.update_ns
    }

    /// The commands of the last period.
    pub fn commands(&self) -> &Commands {
        &self.cmd
    }

    /// The controller's status after the last period.
    pub fn status(&self) -> &heavylift_control::Status {
        &self.status
    }

    /// Control period, s.
    pub fn control_period_s(&self) -> f64 {
        self.control_period_s
    }

    /// Largest contact count of one plant step so far.
    pub fn max_contacts(&self) -> usize {
        self.max_contacts
    }

    /// One control period: `hand` on the handle (converted to handle axes with the endpoint
    /// rotation after the previous period), the sensors read, `Controller::update` with
    /// `input`, the commands written, the plant's substeps; the sample after them.
    /// Allocation-free (unless recording the physics-rate force).
    pub fn step(
        &mut self,
        hand: HandWrench,
        phase: usize,
        input: &OperatorInput,
    ) -> Result<Sample, RunError> {
        let r = self.r;
        let plant = &mut self.plant;
        let time = plant.time_s();
        let (user_handle, user_base) = match hand.frame {
            HandFrame::Handle => (
                Wrench {
                    force: hand.force,
                    torque: hand.torque,
                },
                Wrench {
                    force: r * hand.force,
                    torque: r * hand.torque,
                },
            ),
            HandFrame::Base => (
                Wrench {
                    force: r.inverse() * hand.force,
                    torque: r.inverse() * hand.torque,
                },
                Wrench {
                    force: hand.force,
                    torque: hand.torque,
                },
            ),
        };
        plant.set_handle_wrench(user_handle);
        plant.read(&mut self.meas);
        let d = &self.sensor_drift;
        if time >= d.after_s {
            self.meas.handle_wrench.force += d.handle.force;
            self.meas.handle_wrench.torque += d.handle.torque;
            self.meas.contact_wrench.force += d.contact.force;
            self.meas.contact_wrench.torque += d.contact.torque;
        }
        let started = std::time::Instant::now();
        let status = *self.controller.update(
            time,
            self.control_period_s,
            &self.meas,
            input,
            &mut self.cmd,
        );
        self.update_ns = started.elapsed().as_nanos() as u64;
        self.status = status;
        plant.write(&self.cmd);
        for _ in 0..self.substeps {
            plant
                .step()
                .map_err(|e| failed(&format!("plant step at t = {:.5} s", plant.time_s()), e))?;
            if let Some(c) = plant.last_contact() {
                self.max_contacts = self.max_contacts.max(c.contact_count);
                if self.record_physics {
                    self.physics.push((plant.time_s(), c.wrench_world.force));
                }
            } else if self.record_physics {
                self.physics.push((plant.time_s(), Vector3::zeros()));
            }
        }
        let pose = plant.endpoint_pose();
        self.r = pose.rotation;
        let endpoint = to_isometry(&pose);
        let payload_world = plant.payload_pose();
        // The view of the next period (it starts at the plant's time now).
        self.view.t = plant.time_s();
        self.view.endpoint_world = endpoint;
        self.view.payload_world = payload_world;
        self.view.q = joints(plant.q());
        self.view.qd = joints(plant.qd());
        let (cf, ct, cfe, cte) = match plant.last_contact() {
            Some(c) => {
                let w = c.wrench_in_frame(&endpoint);
                (
                    c.wrench_world.force,
                    c.wrench_world.torque,
                    w.force,
                    w.torque,
                )
            }
            None => (
                Vector3::zeros(),
                Vector3::zeros(),
                Vector3::zeros(),
                Vector3::zeros(),
            ),
        };
        let mut per_solid = [0u16; 4];
        let mut per_prim = [0u16; 4];
        let mut depth = 0.0f64;
        let mut mount = 0.0;
        if let Some(cm) = plant.contact_model() {
            for c in cm.contacts() {
                if let Some(v) = per_solid.get_mut(c.solid as usize) {
                    *v = v.saturating_add(1);
                }
                let p = &mut per_prim[(c.primitive as usize).min(3)];
                *p = p.saturating_add(1);
                depth = depth.max(c.depth_m);
            }
            mount = cm.mount_state(0).map(|m| m.displacement_m).unwrap_or(0.0);
        }
        let des = to_isometry(self.controller.desired_endpoint_pose());
        Ok(Sample {
            t: plant.time_s(),
            user_handle,
            user_base,
            phase,
            contact_force: cf,
            contact_torque: ct,
            contact_force_endpoint: cfe,
            contact_torque_endpoint: cte,
            endpoint: endpoint.translation.vector,
            endpoint_rotation: endpoint.rotation,
            desired: des.translation.vector,
            desired_rotation: des.rotation,
            payload_world,
            payload_in_task: self.task_inv * payload_world,
            contacts_per_primitive: per_prim,
            contacts_per_solid: per_solid,
            max_depth_m: depth,
            mount_displacement_m: mount,
            watchdog: status.watchdog.is_some(),
            insertion_mode: status.mode == Mode::Insertion,
            joint_limit_active: status.joint_limit_active,
            q: self.view.q,
            q_des: joints(self.controller.q_des()),
            desired_twist: status.desired_twist,
        })
    }
}

/// Runs one closed loop: `hand` acts on the handle; `until(sample)` returning true ends the
/// run after that sample (a decided sweep trial). Progress is reported as
/// `progress.0 + progress.1·fraction`.
pub fn run(
    spec: RigSpec,
    hand: &mut dyn Hand,
    until: Option<&mut dyn FnMut(&Sample) -> bool>,
    progress: (f64, f64),
) -> Result<RunRecord, RunError> {
    let mut until = until;
    let samples = spec.samples;
    let tare_rule = spec.tare;
    let mut input = OperatorInput {
        mode: spec.mode,
        ..OperatorInput::default()
    };
    let mut rig = Rig::new(spec)?;
    let mut rec = RunRecord {
        samples: Vec::with_capacity(samples),
        ..RunRecord::default()
    };
    for k in 0..samples {
        let time = rig.plant().time_s();
        let u = hand.act(rig.view());
        let (tare, window_over) = match tare_rule {
            Tare::Never => (false, true),
            Tare::FirstSamples(m) => (k < m, k >= m),
            Tare::Until(t_end) => (time < t_end, time >= t_end),
        };
        input.tare = tare;
        let sample = rig.step(u, hand.phase(), &input)?;
        let status = *rig.status();
        if status.taring && window_over && tare_rule != Tare::Never {
            rec.tare_late = true;
        }
        if rec.fault.is_none() {
            if let Some(f) = status.fault {
                rec.fault = Some(format!("t = {time:.3} s: {f:?}"));
            }
        }
        if rec.watchdog_event.is_none() {
            if let Some(w) = status.watchdog {
                rec.watchdog_event = Some(format!("t = {time:.3} s: {w:?}"));
            }
        }
        if rec.mode_refused.is_none() {
            if let Some(f) = status.mode_refused {
                rec.mode_refused = Some(format!("t = {time:.3} s: {f:?}"));
            }
        }
        rec.joint_limit_samples += status.joint_limit_active as usize;
        rec.refused_samples += status.cartesian_refused.is_some() as usize;
        rec.samples.push(sample);
        if k % 200 == 0 {
            crate::progress::report(progress.0 + progress.1 * k as f64 / samples as f64);
        }
        if let Some(stop) = until.as_mut() {
            if stop(&sample) {
                rec.stopped_at_s = Some(sample.t);
                break;
            }
        }
    }
    rec.max_contacts = rig.max_contacts();
    rec.physics = std::mem::take(&mut rig.physics);
    crate::progress::report(progress.0 + progress.1);
    Ok(rec)
}

fn joints(v: &[f64]) -> [f64; 6] {
    let mut a = [0.0; 6];
    for (x, y) in a.iter_mut().zip(v) {
        *x = *y;
    }
    a
}

/// The plant at rest at `q0` with its motors preset to the holding torques, and the
/// controller activated on the plant's first reading, with their buffers: where
/// [`Rig::new`] and a caller that drives the loop itself
/// (`insertion::setup::build_scene`, the fault campaign) both start.
pub(crate) fn activated_plant_and_controller(
    plant_model: Model,
    plant_params: PlantParams,
    contact: Option<ContactModel>,
    payload_in_endpoint: Isometry3<f64>,
    q0: &[f64],
    controller_model: Model,
    controller: ControllerConfig,
) -> Result<(Plant, Controller, Measurements, Commands), RunError> {
    let n = plant_model.dof();
    let mut plant = Plant::new(
        plant_model.clone(),
        plant_params,
        contact,
        payload_in_endpoint,
    )
    .map_err(|e| failed("plant", e))?;
    plant
        .set_state(q0, &vec![0.0; n])
        .map_err(|e| failed("initial state", e))?;
    let hold = plant.hold_torques();
    plant.preset_motor_torques(hold.as_slice());
    let load_cells = controller.actuation.load_cells();
    let mut ctrl =
        Controller::configure(controller_model, controller).map_err(|e| failed("controller", e))?;
    let mut meas = Measurements::new(&plant_model, load_cells);
    let cmd = Commands::new(&plant_model);
    plant.read(&mut meas);
    ctrl.activate(&meas)
        .map_err(|e| failed("controller activation", e))?;
    Ok((plant, ctrl, meas, cmd))
}
