//! The real-time [`Controller`]: the position mode of Figures 9-10 (resolved rate, joint
//! PID, gravity and base-motion compensation, load-cell force loops on joints 1-3,
//! Friedland-Park observers on the direct-drive joints) and the insertion mode of Figures
//! 13-14 (two-sensor admittance law, endpoint Jacobian, feed-forward friction model),
//! behind a ros2_control-style lifecycle.
//!
//! # Lifecycle
//! * [`Controller::configure`] validates the configuration against the controller's own
//!   [`Model`] (which may differ from the plant's: payload errors) and allocates every
//!   buffer (two [`Data`] workspaces, recorders).
//! * [`Controller::activate`] takes the measured state as the reference: `q_des := q`,
//!   integrators reset, observers reset to their initial estimates (zero by default),
//!   force-loop integrators set so that the first command is the gravity hold (bumpless).
//! * [`Controller::update`] runs one sample: no allocation, no panic, no I/O, time passed
//!   in. [`Controller::deactivate`] stops; an inactive controller commands the brakes.
//!
//! # One sample ([`Controller::update`]): a pipeline of stages
//! `update` is a short pipeline; each stage is a file of this module, reads what the stages
//! before it produced (plain structs: `Sample`, `Estimates`, `LawOutput`) and either
//! passes its result on or latches a fault and writes the brake command (`Err(Braked)`:
//! the sample ends, the status is finished).
//! 1. **validate** (`validate.rs`): period, buffer lengths, joint positions/velocities
//!    (finite, in range, no encoder jump), sequence counter and timestamp, load cells,
//!    accelerometer, joystick and — in insertion mode — both force sensors. A fault latches
//!    and selects a [`SafeAction`]: *hold* (q_des frozen, PID + gravity, no friction
//!    compensation, force loops bypassed) or *brake* (joint state untrustworthy).
//!    Acknowledge clears it when the measurements are valid again.
//! 2. **estimate** (`estimate.rs`): measured-state dynamics on the controller model at the
//!    measured `q` — gravity and base-motion torques by RNEA with the apparent gravity
//!    `−base_specific_force` (2.2.2), the effective inertias (the mass-matrix diagonal, for
//!    the observers, 2.8), the measured endpoint pose; the contact estimate (weight removed
//!    with that orientation and the apparent gravity, tare) and the handle reading (tare).
//! 3. **law** (`law.rs`, resolved-rate helpers in `motion.rs`): the mode switch on request
//!    (refused near a singularity or while faulted; otherwise bumpless: `q_des` re-seeded,
//!    the proportional torque carried over as a decaying transfer torque, observers
//!    frozen/unfrozen, friction compensation cross-faded; entering insertion mode raises a
//!    feed-forward refit request, [`Controller::refit_pending`] /
//!    [`Controller::service_refit`], [`crate::refit`] has the real-time contract); the
//!    desired motion — position mode: joystick joint rates, or a base-frame twist through
//!    `J_task⁻¹` of the base Jacobian at `q_des` (2.3); insertion mode: the admittance twist
//!    of the dead-banded handle and contact wrenches through the endpoint Jacobian (2.13,
//!    2.15-2.18), stopped by the jam watchdog; speed limits scale the whole command, joint
//!    limits and software bands scale a joystick's Cartesian step (direction kept), stop
//!    only the motion toward them in insertion mode (`limit_projection.rs`) or clip a joint
//!    step, so `q_des` never leaves its limits; `q_des += q̇_des·dt` — and the joint torques
//!    PID + gravity + friction compensation (observer in position mode, feed-forward model
//!    on `sgn(q̇)` with its gain < 1 in insertion) + transfer torque.
//! 4. **supervise** (`supervise.rs`): the safety supervisor, apart from the law: it sees
//!    the measurements, the estimates and the law's joint torques before anything reaches
//!    the actuators.
//! 5. **output** (`output.rs`): joint torques onto the actuators — joints with load-cell
//!    loops: `τ → F` by `J_base⁻ᵀ` (2.5) and the joint-3 force, PI force loops on the load
//!    cells (Table 13), motor torque through the roller screw (2.7); direct-drive joints:
//!    motor torque = joint torque; clipped to the limits, a non-finite command brakes. Then
//!    the observer record (position mode, observers adapting: `(t, q, q̇, â, τ_motor, q2)`
//!    per observed joint) and the desired kinematics at the new `q_des` (Jacobians,
//!    singularity measure, desired endpoint pose) for the next sample.
//!
//! A new stage or block goes in its own file here (a child module reaches the controller's
//! private fields) with one call in [`Controller::update`]'s pipeline; what it needs from
//! earlier stages is added to their output structs. It must stay allocation-free,
//! panic-free and deterministic (`tests/no_alloc*.rs`).
//!
//! Written by hand around the blocks of this crate; the only linear algebra beyond the
//! model crate's is the n ≤ 6 resolved-rate solve (`linsolve.rs`).

use heavylift_identify::feedforward::FeedForward;
use heavylift_model::friction::FrictionLaw;
use heavylift_model::io::{Commands, Measurements};
use heavylift_model::{gravity_torques, jacobians, singularity_measure, Data, Model, Pose};
use nalgebra::{Rotation3, Vector3};

use crate::admittance::{Admittance, AdmittanceParams, SensorMount};
use crate::base_actuators::{BaseActuatorError, BaseActuators};
use crate::config::{ActuationConfig, ControllerConfig};
use crate::contact_estimate::{
    ContactEstimator, ContactEstimatorParams, ContactOutput, PayloadParams,
};
use crate::contact_feedforward::ContactFeedForward;
use crate::faults::{EncoderJumpDetector, Fault, FaultLatch, Signal, StaleDetector};
use crate::friction_observer::{FrictionObserver, FrictionObserverOutput};
use crate::linsolve::SmallSystem;
use crate::mode::{Lifecycle, Mode, OperatorInput, SafeAction, Status, Telemetry, MAX_JOINTS};
use crate::pid::Pid;
use crate::recorder::Recorder;
use crate::refit::{JointRefitJob, RefitJob, RefitOutcome, RefitTrigger};
use crate::structural_filter::StructuralFilter;
use crate::torque_loop::{RollerScrewParams, TorqueLoop};
use crate::watchdog::JamWatchdog;
use crate::ParamError;

mod estimate;
mod law;
mod live;
mod motion;
mod output;
mod payload;
mod supervise;
mod validate;

pub use live::LiveTuning;

/// A stage braked: it latched its fault and wrote the brake command; the sample ends.
#[derive(Debug)]
struct Braked;

/// What the validate stage passes on.
#[derive(Clone, Copy, Debug)]
struct Sample {
    /// The period used this sample, s: `period_s` when finite and positive, else nominal.
    dt: f64,
    /// [`SafeAction::Hold`] in effect (q_des frozen, no friction compensation); set by the
    /// supervisor's `stops_and_acknowledge` after the acknowledge.
    hold: bool,
    /// A sensor problem the current mode does not latch (reported in the status).
    warning: Option<Fault>,
    /// Rising edge of the tare input.
    tare: bool,
    /// Rising edge of the acknowledge input.
    ack: bool,
    /// No fault was found in this sample's measurements, period and clock.
    valid: bool,
}

/// What the estimate stage passes on (the dynamics themselves are in `Controller::data`).
#[derive(Clone, Copy, Debug)]
struct Estimates {
    /// Orientation of the contact sensor (endpoint) frame in the base frame, measured `q`.
    rot_base_sensor: Rotation3<f64>,
    /// Position of the endpoint origin in the base frame, m, measured `q`.
    p_meas: Vector3<f64>,
    /// The contact-sensor estimate (payload load removed, tare).
    contact: ContactOutput,
    /// The handle-sensor estimate (tare).
    handle: ContactOutput,
}

/// What the law stage passes on.
#[derive(Clone, Copy, Debug)]
struct LawOutput {
    /// Desired joint torques, N·m (N prismatic), joint order.
    tau: [f64; MAX_JOINTS],
    /// The observers adapted this sample (their data is recorded).
    adapt: bool,
}

/// The configuration could not be used with this model.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A parameter failed validation (the field is named).
    #[error(transparent)]
    Param(#[from] ParamError),
}

/// Activation was refused: the measurements cannot be taken as the reference.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("cannot activate: {0:?}")]
pub struct ActivateError(pub Fault);

/// The heavy-lift linear actuators: geometry, screw and the three force loops.
#[derive(Clone, Copy, Debug)]
struct LinearDrive {
    base: BaseActuators,
    screw: RollerScrewParams,
    loops: [TorqueLoop; 3],
}

/// The real-time controller. See the module documentation.
#[derive(Debug)]
pub struct Controller {
    model: Model,
    config: ControllerConfig,
    n: usize,
    /// Workspace at the measured state.
    data: Data,
    /// Workspace at the desired state (q_des): Jacobians, singularity, desired pose.
    data_des: Data,
    lifecycle: Lifecycle,
    mode: Mode,
    q_des: [f64; MAX_JOINTS],
    qd_des: [f64; MAX_JOINTS],
    q_lo: [f64; MAX_JOINTS],
    q_hi: [f64; MAX_JOINTS],
    speed: [f64; MAX_JOINTS],
    effort: [f64; MAX_JOINTS],
    pids: Vec<Pid>,
    observers: Vec<Option<FrictionObserver>>,
    observer_out: [FrictionObserverOutput; MAX_JOINTS],
    feedforward: Vec<Option<FeedForward>>,
    recorders: Vec<Option<Recorder>>,
    /// A feed-forward refit was requested by the switch into insertion mode (crate::refit).
    refit_pending: bool,
    /// The last refit installed (non-real-time data).
    last_refit: Option<RefitOutcome>,
    linear: Option<LinearDrive>,
    admittance: Admittance,
    contact: ContactEstimator,
    handle: ContactEstimator,
    watchdog: JamWatchdog,
    /// Contact-load feed-forward of insertion mode (opt-in, crate::contact_feedforward).
    contact_ff: ContactFeedForward,
    /// Structural-mode filter on the admittance law's contact wrench (opt-in,
    /// crate::structural_filter).
    structural_filter: StructuralFilter,
    encoders: Vec<EncoderJumpDetector>,
    stale: StaleDetector,
    latch: FaultLatch,
    safe: SafeAction,
    transfer: [f64; MAX_JOINTS],
    /// Friction cross-fade: 0 = observer (position), 1 = feed-forward (insertion).
    blend: f64,
    singular: bool,
    measure: f64,
    const_gravity: [f64; MAX_JOINTS],
    /// Last gyro reading (base frame, rad/s) and the low-passed deck angular acceleration
    /// (rad/s²) for [`GravityMode::AccelerometerAndGyro`].
    gyro_prev: Option<Vector3<f64>>,
    gyro_accel: Vector3<f64>,
    prev_motor: [f64; MAX_JOINTS],
    prev_tare: bool,
    prev_ack: bool,
    /// The force loops must be re-initialised (after a brake).
    reinit_loops: bool,
    status: Status,
    telemetry: Telemetry,
    measured_pose: Pose,
    sys: SmallSystem,
    nominal_dt: f64,
    /// The safety supervisor's state (`supervise.rs`).
    sup: supervise::SupervisorState,
}

/// Severity of a fault: what the controller does about it.
fn action_for(f: &Fault) -> SafeAction {
    let by_signal = |s: &Signal| match s {
        Signal::JointPosition(_)
        | Signal::JointVelocity(_)
        | Signal::Measurement
        | Signal::MotorCommand(_) => SafeAction::Brake,
        _ => SafeAction::Hold,
    };
    match f {
        Fault::NonFinite { signal }
        | Fault::OutOfRange { signal, .. }
        | Fault::Saturated { signal, .. }
        | Fault::Stale { signal, .. }
        | Fault::Frozen { signal, .. }
        | Fault::OutOfOrder { signal }
        | Fault::Implausible { signal, .. } => by_signal(signal),
        Fault::ChannelDisagreement { .. } => SafeAction::Hold,
        Fault::EncoderJump { .. }
        | Fault::WrongLength { .. }
        | Fault::ActuatorsNearSingular { .. } => SafeAction::Brake,
    }
}

fn worse(a: SafeAction, b: SafeAction) -> SafeAction {
    match (a, b) {
        (SafeAction::Brake, _) | (_, SafeAction::Brake) => SafeAction::Brake,
        (SafeAction::Hold, _) | (_, SafeAction::Hold) => SafeAction::Hold,
        _ => SafeAction::None,
    }
}

/// Sensor mounting of a frame given as a pose in the endpoint frame.
fn mount_from_pose(p: &Pose) -> SensorMount {
    let (r, pi, y) = p.rotation.euler_angles();
    SensorMount {
        origin_in_endpoint_m: [
            p.translation.vector.x,
            p.translation.vector.y,
            p.translation.vector.z,
        ],
        rpy_rad: [r, pi, y],
    }
}

impl Controller {
    /// Validates `config` against `model` (the controller's own model — it may differ from
    /// the plant's, e.g. by a payload error) and allocates everything. Not real-time.
    pub fn configure(model: Model, config: ControllerConfig) -> Result<Self, ConfigError> {
        config.validate(&model)?;
        let n = model.dof();
        let mut q_lo = [0.0; MAX_JOINTS];
        let mut q_hi = [0.0; MAX_JOINTS];
        let mut speed = [0.0; MAX_JOINTS];
        let mut effort = [0.0; MAX_JOINTS];
        for (j, (jc, mj)) in config.joints.iter().zip(&model.joints).enumerate() {
            q_lo[j] = mj.lower + jc.limit_margin;
            q_hi[j] = mj.upper - jc.limit_margin;
            speed[j] = jc.speed_limit.min(mj.velocity_limit);
            // Direct drives: the robot file's actuator rating (default its effort limit).
            effort[j] = mj
                .effort_limit
                .min(mj.actuator_rating.unwrap_or(f64::INFINITY));
        }
        let pids = config
            .joints
            .iter()
            .map(|j| Pid::new(j.pid))
            .collect::<Result<Vec<_>, _>>()?;
        let observers = config
            .joints
            .iter()
            .map(|j| j.observer.map(FrictionObserver::new).transpose())
            .collect::<Result<Vec<_>, _>>()?;
        let recorders = config
            .joints
            .iter()
            .map(|j| {
                j.observer
                    .map(|_| Recorder::new(config.recorder, config.rate_hz))
                    .transpose()
            })
            .collect::<Result<Vec<_>, _>>()?;
        let feedforward = config.joints.iter().map(|j| j.feedforward).collect();
        let linear = match &config.actuation {
            ActuationConfig::Direct => None,
            ActuationConfig::HeavyLift {
                screw,
                base,
                torque_loops,
            } => {
                // The force command never exceeds the linear actuator's rating in the robot
                // file (the loop's integrator is clamped there too).
                let mk = |k: usize| {
                    let mut p = torque_loops[k];
                    p.screw = *screw;
                    if let Some(r) = model.joints.get(k).and_then(|j| j.actuator_rating) {
                        p.force_limit_n = p.force_limit_n.min(r);
                    }
                    TorqueLoop::new(p)
                };
                Some(LinearDrive {
                    base: BaseActuators::new(*base)?,
                    screw: *screw,
                    loops: [mk(0)?, mk(1)?, mk(2)?],
                })
            }
        };
        // Sensor mountings and payload from the model (the endpoint is the contact sensor).
        let mut adm: AdmittanceParams = config.admittance;
        let endpoint_in_last = model.endpoint.pose_in_last_link;
        if config.sensor_mounts_from_model {
            let handle_in_endpoint = endpoint_in_last.inverse() * model.handle.pose_in_last_link;
            adm.user_sensor = mount_from_pose(&handle_in_endpoint);
            adm.contact_sensor = SensorMount::default();
        }
        let mut cparams: ContactEstimatorParams = config.contact;
        if config.payload_from_model {
            let com = endpoint_in_last.inverse() * nalgebra::Point3::from(model.payload.com);
            cparams.payload = PayloadParams {
                mass_kg: model.payload.mass,
                com_in_sensor_m: [com.x, com.y, com.z],
            };
        }
        let handle_params = ContactEstimatorParams {
            payload: PayloadParams {
                mass_kg: 0.0,
                com_in_sensor_m: [0.0; 3],
            },
            include_inertial: false,
            tare_samples: cparams.tare_samples,
        };
        let encoders = (0..n)
            .map(|j| EncoderJumpDetector::new(config.faults.encoder_jump, j as u8))
            .collect::<Result<Vec<_>, _>>()?;
        let stale = StaleDetector::new(config.faults.stale, Signal::Measurement)?;
        let data = Data::new(&model);
        let data_des = Data::new(&model);
        let nominal_dt = 1.0 / config.rate_hz;
        Ok(Self {
            n,
            data,
            data_des,
            lifecycle: Lifecycle::Inactive,
            mode: Mode::Position,
            q_des: [0.0; MAX_JOINTS],
            qd_des: [0.0; MAX_JOINTS],
            q_lo,
            q_hi,
            speed,
            effort,
            pids,
            observers,
            observer_out: [FrictionObserverOutput::default(); MAX_JOINTS],
            feedforward,
            recorders,
            refit_pending: false,
            last_refit: None,
            linear,
            admittance: Admittance::new(adm)?,
            contact: ContactEstimator::new(cparams)?,
            handle: ContactEstimator::new(handle_params)?,
            watchdog: JamWatchdog::new(config.watchdog)?,
            contact_ff: ContactFeedForward::new(config.contact_feedforward)?,
            structural_filter: StructuralFilter::new(config.structural_filter, nominal_dt)?,
            encoders,
            stale,
            latch: FaultLatch::new(),
            safe: SafeAction::None,
            transfer: [0.0; MAX_JOINTS],
            blend: 0.0,
            singular: false,
            measure: 0.0,
            const_gravity: [0.0; MAX_JOINTS],
            gyro_prev: None,
            gyro_accel: Vector3::zeros(),
            prev_motor: [0.0; MAX_JOINTS],
            prev_tare: false,
            prev_ack: false,
            reinit_loops: false,
            status: Status::default(),
            telemetry: Telemetry::default(),
            measured_pose: Pose::identity(),
            sys: SmallSystem::default(),
            nominal_dt,
            sup: supervise::SupervisorState::default(),
            model,
            config,
        })
    }

    // ------------------------------------------------------------------ accessors

    /// The controller's model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The configuration in use.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// The status of the last `update`.
    pub fn status(&self) -> &Status {
        &self.status
    }

    /// Per-joint terms of the last `update`.
    pub fn telemetry(&self) -> &Telemetry {
        &self.telemetry
    }

    /// The mode in effect.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Whether the controller is active.
    pub fn is_active(&self) -> bool {
        self.lifecycle == Lifecycle::Active
    }

    /// Desired joint positions `q_des`, rad (m), one per joint.
    pub fn q_des(&self) -> &[f64] {
        &self.q_des[..self.n]
    }

    /// Desired joint velocities of the last sample, rad/s (m/s).
    pub fn qd_des(&self) -> &[f64] {
        &self.qd_des[..self.n]
    }

    /// Forward kinematics of `q_des`: the desired endpoint (contact sensor) pose in the
    /// base frame (kept in a preallocated [`Data`]; current after every `update`).
    pub fn desired_endpoint_pose(&self) -> &Pose {
        &self.data_des.endpoint
    }

    /// The endpoint pose at the measured `q` of the last `update` (controller model).
    pub fn measured_endpoint_pose(&self) -> &Pose {
        &self.measured_pose
    }

    /// The observer data recorder of joint `joint` (0-based), when it has an observer.
    pub fn recorder(&self, joint: usize) -> Option<&Recorder> {
        self.recorders.get(joint).and_then(|r| r.as_ref())
    }

    /// The observer of joint `joint`, when it has one (its `[â⁺, â⁻]` estimates, ...).
    pub fn observer(&self, joint: usize) -> Option<&FrictionObserver> {
        self.observers.get(joint).and_then(|o| o.as_ref())
    }

    /// Friction-magnitude estimate of every joint's observer for its current direction of
    /// motion, N·m (0 where there is no observer).
    pub fn observer_estimates(&self) -> [f64; MAX_JOINTS] {
        self.telemetry.observer_estimate
    }

    /// The estimates `[â⁺, â⁻]` of every joint's observer, N·m (`[0, 0]` where there is
    /// none): what a controller saves at shutdown to start from at the next activation
    /// ([`ControllerConfig::set_observer_initial_estimates`]).
    pub fn observer_state(&self) -> [[f64; 2]; MAX_JOINTS] {
        let mut out = [[0.0; 2]; MAX_JOINTS];
        for (slot, o) in out.iter_mut().zip(&self.observers) {
            if let Some(o) = o {
                *slot = o.estimates();
            }
        }
        out
    }

    /// The last output of joint `joint`'s observer (estimate, velocity, torque).
    pub fn observer_output(&self, joint: usize) -> Option<FrictionObserverOutput> {
        self.observers
            .get(joint)
            .and_then(|o| o.as_ref())
            .and_then(|_| self.observer_out.get(joint).copied())
    }

    /// The contact-load feed-forward torques of the last sample, N·m per joint, before the
    /// mode cross-fade (zero unless `contact_feedforward.enabled`,
    /// [`crate::contact_feedforward`]).
    pub fn contact_feedforward_torque(&self) -> &[f64; MAX_JOINTS] {
        self.contact_ff.torque()
    }

    /// The feed-forward compensator of joint `joint`, when it has one.
    pub fn feedforward(&self, joint: usize) -> Option<&FeedForward> {
        self.feedforward.get(joint).and_then(|f| f.as_ref())
    }

    // ------------------------------------------------------------------ non-real-time setters

    /// Installs a (fitted) feed-forward friction model on joint `joint` for insertion mode:
    /// `τ_ff = gain·|law(q̇, τ_motor, …)|·sgn(q̇)` (2.3.2, 4.4.1). The gain must be in
    /// [0, 1]. Not allowed on the joints driven by load-cell force loops. Takes effect at
    /// the next `update` (allocation-free, but meant for the non-real-time side).
    pub fn set_feedforward(
        &mut self,
        joint: usize,
        law: FrictionLaw,
        gain: f64,
    ) -> Result<(), ConfigError> {
        if joint >= self.n {
            return Err(ParamError::new("joint", format!("must be < {}", self.n)).into());
        }
        if self.config.actuation.is_force_loop_joint(joint) {
            return Err(ParamError::new(
                "joint",
                "joints driven by the load-cell force loops take no feed-forward",
            )
            .into());
        }
        let deadband = self
            .feedforward(joint)
            .map(|f| f.velocity_deadband)
            .unwrap_or(0.0);
        let ff = FeedForward {
            law,
            gain,
            velocity_deadband: deadband,
        };
        ff.validate()
            .map_err(|e| ParamError::new("feedforward", e.to_string()))?;
        if let Some(slot) = self.feedforward.get_mut(joint) {
            *slot = Some(ff);
        }
        if let Some(j) = self.config.joints.get_mut(joint) {
            j.feedforward = Some(ff);
        }
        Ok(())
    }

    // ------------------------------------------------------------------ feed-forward refit
    // (non-real-time; crate::refit documents the real-time contract)

    /// A feed-forward refit was requested by the switch into insertion mode and has not been
    /// taken yet ([`Self::take_pending_refit`] / [`Self::service_refit`]).
    pub fn refit_pending(&self) -> bool {
        self.refit_pending
    }

    /// Not real-time (allocates): a refit job for every joint with a recorder and a
    /// feed-forward law — a copy of its recorder, the law in use and its
    /// [`crate::JointConfig::refit`] settings. The job runs without the controller
    /// ([`RefitJob::run`], any thread); install its outcome with [`Self::install_refit`].
    pub fn refit_job(&self, trigger: RefitTrigger) -> RefitJob {
        let joints = (0..self.n)
            .filter_map(|j| {
                let rec = self.recorders.get(j)?.as_ref()?;
                let ff = self.feedforward.get(j)?.as_ref()?;
                let config = self.config.joints.get(j)?.refit;
                Some(JointRefitJob {
                    joint: j,
                    samples: rec.iter().map(|s| (*s).into()).collect(),
                    previous: ff.law,
                    config,
                })
            })
            .collect();
        RefitJob {
            trigger,
            time_s: self.status.time_s,
            joints,
        }
    }

    /// Not real-time: the job of the pending insertion-mode refit request, clearing the
    /// request; `None` when nothing is pending.
    pub fn take_pending_refit(&mut self) -> Option<RefitJob> {
        if !core::mem::take(&mut self.refit_pending) {
            return None;
        }
        Some(self.refit_job(RefitTrigger::Insertion))
    }

    /// Not real-time: installs the refitted laws of `outcome` (each joint keeps its gain and
    /// velocity dead band). A joint is left alone when its result is an error, when nothing
    /// was refitted (the reasons say why), or when its law changed after the job was taken
    /// (`install_note`). Every installed law has been validated. Takes effect at the next
    /// `update`; the outcome, with its `installed` flags set, is kept as
    /// [`Self::last_refit`] and returned.
    pub fn install_refit(&mut self, mut outcome: RefitOutcome) -> &RefitOutcome {
        for jr in &mut outcome.joints {
            jr.installed = false;
            let law = match &jr.result {
                Ok(r) if r.law != jr.previous => r.law,
                _ => continue,
            };
            let current = self.feedforward(jr.joint).map(|f| f.law);
            if current != Some(jr.previous) {
                jr.install_note =
                    Some("the joint's law changed after the job was taken; left as it is".into());
                continue;
            }
            let gain = self
                .feedforward(jr.joint)
                .map_or(heavylift_identify::feedforward::GAIN_FULL_SCALE, |f| f.gain);
            match self.set_feedforward(jr.joint, law, gain) {
                Ok(()) => jr.installed = true,
                Err(e) => jr.install_note = Some(e.to_string()),
            }
        }
        self.last_refit.insert(outcome)
    }

    /// Not real-time: refits every joint's feed-forward law now, on its recorder's recent
    /// window ("triggered on demand", 2.3.2), and installs what the data determines; see
    /// [`Self::install_refit`].
    pub fn refit_feedforward(&mut self) -> &RefitOutcome {
        let out = self.refit_job(RefitTrigger::OnDemand).run();
        self.install_refit(out)
    }

    /// Not real-time: services a pending insertion-mode refit request (snapshot, fit,
    /// install); returns at once with `None` when nothing is pending, so a single-threaded
    /// loop may call it after every `update`.
    pub fn service_refit(&mut self) -> Option<&RefitOutcome> {
        let job = self.take_pending_refit()?;
        let out = job.run();
        Some(self.install_refit(out))
    }

    /// The last refit outcome installed, if any.
    pub fn last_refit(&self) -> Option<&RefitOutcome> {
        self.last_refit.as_ref()
    }

    /// Clears a latched fault and watchdog event (as `OperatorInput::acknowledge` does, but
    /// without checking the measurements: the next `update` latches again if they are
    /// still bad). `q_des` is re-seeded from `m`.
    pub fn clear_faults(&mut self, m: &Measurements) {
        self.latch.clear();
        self.safe = SafeAction::None;
        self.watchdog.acknowledge();
        let prev_time = self.sup.prev_time_s;
        self.sup.reset();
        self.sup.prev_time_s = prev_time;
        if m.q.len() == self.n {
            self.reseed(m);
        }
    }

    // ------------------------------------------------------------------ lifecycle

    /// Takes the measured state as the reference: `q_des := q`, `q̇_des := 0`, PID
    /// integrals reset, observers reset to their `initial_estimate_nm` (default zero, as in
    /// the thesis), admittance and watchdog reset, faults cleared, the
    /// load-cell loops' integrators set so that the first command equals the gravity hold
    /// (bumpless). Position mode. Errors when the measurements are unusable.
    pub fn activate(&mut self, m: &Measurements) -> Result<(), ActivateError> {
        let n = self.n;
        for e in &mut self.encoders {
            e.reset();
        }
        self.stale.reset();
        if let Some(f) = self.probe(m) {
            return Err(ActivateError(f));
        }
        self.latch.clear();
        self.safe = SafeAction::None;
        self.mode = Mode::Position;
        for j in 0..n {
            self.q_des[j] = m.q[j];
            self.qd_des[j] = 0.0;
            self.transfer[j] = 0.0;
        }
        for p in &mut self.pids {
            p.reset(0.0);
            p.set_integral_enabled(true);
        }
        for o in self.observers.iter_mut().flatten() {
            o.reset(o.params().initial_estimate_nm);
            o.set_frozen(false);
        }
        self.observer_out = [FrictionObserverOutput::default(); MAX_JOINTS];
        for r in self.recorders.iter_mut().flatten() {
            r.clear();
        }
        self.refit_pending = false;
        self.sup.reset();
        self.gyro_prev = None;
        self.gyro_accel = Vector3::zeros();
        self.blend = 0.0;
        self.admittance.reset();
        self.watchdog.acknowledge();
        // Constant gravity compensation: at this pose with the model's gravity.
        let q = m.q.as_slice();
        if gravity_torques(&self.model, &mut self.data, q, &self.model.gravity).is_ok() {
            for j in 0..n {
                self.const_gravity[j] = self.data.gravity_torque[j];
            }
        }
        // The gravity hold and bumpless force loops.
        let g = self.apparent_gravity(m);
        if gravity_torques(&self.model, &mut self.data, q, &g).is_err() {
            return Err(ActivateError(Fault::WrongLength {
                signal: Signal::JointPosition(0),
                got: m.q.len() as u32,
                expected: n as u32,
            }));
        }
        let mut tau = [0.0; MAX_JOINTS];
        for j in 0..n {
            tau[j] = self.gravity_term(j);
        }
        if let Some(lin) = &mut self.linear {
            let f = match lin.base.forces_from_torques(q[0], q[1], [tau[0], tau[1]]) {
                Ok(f) => f,
                Err(e) => return Err(ActivateError(actuator_fault(e))),
            };
            let f_des = [f[0], f[1], tau[2]];
            for k in 0..3 {
                let meas = m.load_cell_force[k];
                lin.loops[k].reset_bumpless(f_des[k], f_des[k], meas);
                self.prev_motor[k] = lin.screw.motor_torque_from_force(f_des[k]);
            }
            self.prev_motor[3..n].copy_from_slice(&tau[3..n]);
        } else {
            self.prev_motor[..n].copy_from_slice(&tau[..n]);
        }
        for e in &mut self.encoders {
            e.reset();
        }
        self.stale.reset();
        self.prev_tare = false;
        self.prev_ack = false;
        self.reinit_loops = false;
        self.singular = false;
        self.update_desired_kinematics();
        self.lifecycle = Lifecycle::Active;
        self.status = Status {
            lifecycle: Lifecycle::Active,
            singularity_measure: self.measure,
            singular: self.singular,
            ..Status::default()
        };
        Ok(())
    }

    /// Stops: the next `update`s command zero torque with the brakes engaged until
    /// [`Self::activate`] is called again.
    pub fn deactivate(&mut self) {
        self.lifecycle = Lifecycle::Inactive;
        self.status.lifecycle = Lifecycle::Inactive;
    }

    // ------------------------------------------------------------------ shared helpers

    /// Re-seeds `q_des` from the measured `q`, carrying the proportional torque over as a
    /// decaying transfer torque (bumpless), and recomputes the desired kinematics.
    fn reseed(&mut self, m: &Measurements) {
        for j in 0..self.n {
            let kp = self.pids[j].params().kp;
            let t = self.transfer[j] + kp * (self.q_des[j] - m.q[j]);
            self.transfer[j] = if t.is_finite() { t } else { 0.0 };
            self.q_des[j] = m.q[j];
            self.qd_des[j] = 0.0;
        }
        self.update_desired_kinematics();
    }

    fn update_desired_kinematics(&mut self) {
        let n = self.n;
        if jacobians(&self.model, &mut self.data_des, &self.q_des[..n]).is_ok() {
            let s = singularity_measure(&self.model, &mut self.data_des);
            self.measure = if s.is_finite() { s } else { 0.0 };
        } else {
            self.measure = 0.0;
        }
        let th = self.model.singularity_threshold;
        self.singular = if self.singular {
            self.measure <= th * self.config.singularity_hysteresis
        } else {
            self.measure < th
        };
    }

    fn latch_fault(&mut self, f: Fault) {
        self.latch.latch(f);
        self.safe = worse(self.safe, action_for(&f));
    }

    /// Latches `f` and writes the brake command: the sample ends.
    fn brake_with(&mut self, f: Fault, cmd: &mut Commands) -> Braked {
        self.latch_fault(f);
        self.write_brake(cmd);
        Braked
    }

    // ------------------------------------------------------------------ the real-time step

    /// One control sample at time `time_s` (s, the clock of `m.time_s`) with period
    /// `period_s` (s): reads `m` and `input`, writes `cmd`, returns the status. Real-time:
    /// allocation-free, panic-free, no I/O. `cmd` must have one motor torque per joint (a
    /// wrong length brakes).
    ///
    /// Each sample needs a fresh reading: `m.seq` must advance and `m.time_s` stay within
    /// the stale limits of [`crate::FaultConfig`] of `time_s`, or a fault latches; the
    /// period and the clock's advance must be within the timing limits of
    /// [`crate::supervisor::TimingParams`] of the configured rate. Here on synthetic
    /// measurements — joints that do not follow the torques and a silent contact sensor,
    /// which the supervisor's channel rules would rightly call implausible, so they are off
    /// (the crate documentation runs the controller against the plant with everything on):
    ///
    /// ```
    /// use heavylift_control::{Controller, ControllerConfig, Joystick, OperatorInput};
    /// use heavylift_model::{builtin, Commands, Measurements};
    ///
    /// let model = builtin("heavy-lift-light")?;
    /// let mut config = ControllerConfig::heavy_lift_light();
    /// config.supervisor.enabled = false;
    /// let mut controller = Controller::configure(model.clone(), config)?;
    /// let mut m = Measurements::new(&model, 3); // the heavy-lift robot has 3 load cells
    /// m.q.copy_from_slice(&[0.0, -1.0, 1.05, 1.0, 0.5, 0.0]);
    /// controller.activate(&m)?; // q_des := q
    /// let mut cmd = Commands::new(&model);
    /// // The operator turns joint 6 at 0.1 rad/s (joystick in joint mode).
    /// let turn = OperatorInput {
    ///     joystick: Joystick::Joint([0.0, 0.0, 0.0, 0.0, 0.0, 0.1]),
    ///     ..OperatorInput::default()
    /// };
    /// let dt = 1e-3;
    /// for k in 1..=100 {
    ///     (m.seq, m.time_s) = (k, k as f64 * dt); // a new reading each period
    ///     let status = controller.update(m.time_s, dt, &m, &turn, &mut cmd);
    ///     assert!(status.fault.is_none());
    /// }
    /// // q_des of joint 6 advanced 0.1 rad/s × 0.1 s; the (synthetic) joint has not
    /// // followed, so its PID pushes it forward on top of the gravity hold.
    /// assert!((controller.q_des()[5] - 0.01).abs() < 1e-12);
    /// assert!(controller.telemetry().tau_pid[5] > 0.0);
    /// assert!(!cmd.brake && cmd.motor_torque.iter().all(|t| t.is_finite()));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn update(
        &mut self,
        time_s: f64,
        period_s: f64,
        m: &Measurements,
        input: &OperatorInput,
        cmd: &mut Commands,
    ) -> &Status {
        self.status.time_s = time_s;
        self.status.cartesian_refused = None;
        self.status.joint_limit_active = false;
        self.status.speed_limited = false;
        self.status.torque_saturated = false;
        self.status.sensor_warning = None;
        self.status.desired_twist = [0.0; 6];
        if self.lifecycle != Lifecycle::Active {
            self.write_brake(cmd);
            self.status.lifecycle = Lifecycle::Inactive;
            return &self.status;
        }
        // A stage that brakes has latched its fault and written the brake command; the
        // sample ends there and only the status is finished.
        let _ = self.pipeline(time_s, period_s, m, input, cmd);
        self.finish_status();
        &self.status
    }

    /// The stages of one sample, in order (module documentation, "One sample").
    fn pipeline(
        &mut self,
        time_s: f64,
        period_s: f64,
        m: &Measurements,
        input: &OperatorInput,
        cmd: &mut Commands,
    ) -> Result<(), Braked> {
        let mut sample = self.validate(time_s, period_s, m, input, cmd);
        self.stops_and_acknowledge(&mut sample, m, input, cmd)?;
        let est = self.estimate(&sample, period_s, m, cmd)?;
        let law = self.law(&sample, &est, m, input);
        let law = self.supervise(&sample, &est, law, m, cmd)?;
        self.output(time_s, &sample, &law, m, cmd)
    }
}

fn actuator_fault(e: BaseActuatorError) -> Fault {
    match e {
        BaseActuatorError::NearSingular { min_lever_arm_m } => Fault::ActuatorsNearSingular {
            lever_arm_m: min_lever_arm_m,
        },
        _ => Fault::NonFinite {
            signal: Signal::MotorCommand(0),
        },
    }
}
