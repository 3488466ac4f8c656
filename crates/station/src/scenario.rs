//! The scenarios the station runs, and how each one is built from its experiment.
//!
//! A scenario is an experiment of `heavylift-experiments` with the scripted user taken out:
//! the station parses the experiment's embedded TOML (with the same `--set key=value`
//! overrides as `heavylift run`), builds the plant, the scene and the controller with the
//! experiment's own functions, and tracks success with the experiment's own definitions
//! ([`crate::task`]). Nothing about the scene is re-implemented here: this module is the
//! thin adapter from the experiments' builders to a rig that is stepped one control period
//! at a time.
//!
//! | scenario | experiment | robot | start mode |
//! |---|---|---|---|
//! | `free-transport` | `representative-task` (3.2.1) | heavy-lift-light | position |
//! | `force-impact` | `force-impact` (3.3.1) | heavy-lift-light | insertion |
//! | `aligned-insertion` | `aligned-insertion` (3.3.3) | heavy-lift-light | insertion |
//! | `misaligned-insertion` | `misaligned-insertion` (3.3.4) | heavy-lift-light | insertion |
//! | `adept-two-lug` | `adept-two-lug-insertion` (4.4.5.1) | adept-one | insertion |

use heavylift_control::Mode;
use heavylift_experiments::experiments::{insertion, representative_task};
use heavylift_experiments::rig::Tare;
use heavylift_experiments::{ConfigError, ExperimentConfig, RunError};
use heavylift_model::{jacobians, Data, Model};
use heavylift_sim::environment::{ConvexShape, Solid};
use heavylift_sim::payload::{PayloadGeometry, PrimitiveShape};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::task::{ImpactTask, SlotTask, Task, TransportTask, Waypoint};
use crate::StationError;

/// The scenarios, by their stable kebab-case names.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ScenarioName {
    /// Position control through the waypoints of the representative task (3.2.1).
    FreeTransport,
    /// Push the payload up into the flat wing (3.3.1).
    ForceImpact,
    /// Insert the aligned two-lug payload into the wing's slot (3.3.3).
    AlignedInsertion,
    /// Insert the misaligned payload (3.3.4).
    MisalignedInsertion,
    /// AdeptOne two-lug insertion into the rail (4.4.5.1).
    AdeptTwoLug,
}

impl ScenarioName {
    /// Every scenario, in the order the page lists them.
    pub const ALL: [ScenarioName; 5] = [
        ScenarioName::FreeTransport,
        ScenarioName::ForceImpact,
        ScenarioName::AlignedInsertion,
        ScenarioName::MisalignedInsertion,
        ScenarioName::AdeptTwoLug,
    ];

    /// The stable name (`free-transport`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Self::FreeTransport => "free-transport",
            Self::ForceImpact => "force-impact",
            Self::AlignedInsertion => "aligned-insertion",
            Self::MisalignedInsertion => "misaligned-insertion",
            Self::AdeptTwoLug => "adept-two-lug",
        }
    }

    /// The experiment the scenario is built from (`heavylift show NAME` lists its
    /// parameters).
    pub fn experiment(self) -> &'static str {
        match self {
            Self::FreeTransport => "representative-task",
            Self::ForceImpact => "force-impact",
            Self::AlignedInsertion => "aligned-insertion",
            Self::MisalignedInsertion => "misaligned-insertion",
            Self::AdeptTwoLug => "adept-two-lug-insertion",
        }
    }

    /// One line for the page and `--help`.
    pub fn title(self) -> &'static str {
        match self {
            Self::FreeTransport => {
                "Free transport: drive the light payload through waypoints A-F (thesis 3.2.1)"
            }
            Self::ForceImpact => {
                "Force impact: push the payload up into the flat wing (thesis 3.3.1)"
            }
            Self::AlignedInsertion => {
                "Aligned insertion: lift the two lugs into the wing's slot (thesis 3.3.3)"
            }
            Self::MisalignedInsertion => {
                "Misaligned insertion: the payload starts pitched and yawed (thesis 3.3.4)"
            }
            Self::AdeptTwoLug => {
                "AdeptOne two-lug insertion into the rail's pockets (thesis 4.4.5.1)"
            }
        }
    }

    /// Parses a stable name.
    pub fn parse(s: &str) -> Result<Self, StationError> {
        Self::ALL
            .into_iter()
            .find(|n| n.name() == s)
            .ok_or_else(|| {
                StationError::invalid(
                    "scenario",
                    format!(
                        "unknown scenario `{s}`; known: {}",
                        Self::ALL.map(|n| n.name()).join(", ")
                    ),
                )
            })
    }
}

/// Where a scenario starts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Start {
    /// The experiment's own start pose.
    #[default]
    Nominal,
    /// A start drawn (with the seed) from the experiment's randomised-start envelope
    /// (the `[envelope]` of the slot insertions, as `heavylift sweep` draws a trial;
    /// `trials.*_jitter_m` of the AdeptOne insertion). Scenarios without an envelope start
    /// at the nominal pose.
    Random,
}

/// Everything that selects a scenario run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScenarioSpec {
    /// The scenario.
    pub name: ScenarioName,
    /// Robot override (built-in name or path), `None` for the experiment's robot.
    pub robot: Option<String>,
    /// Seed (sensor noise and the random start), `None` for the experiment's.
    pub seed: Option<u64>,
    /// Nominal or random start.
    pub start: Start,
    /// `key=value` overrides of the experiment's parameters (as `heavylift run --set`).
    pub set: Vec<String>,
}

impl ScenarioSpec {
    /// The scenario with the experiment's defaults.
    pub fn new(name: ScenarioName) -> Self {
        Self {
            name,
            robot: None,
            seed: None,
            start: Start::Nominal,
            set: Vec::new(),
        }
    }

    /// The experiment's configuration with the robot, seed and overrides applied (the
    /// errors are `heavylift run --set`'s).
    pub fn config(&self) -> Result<ExperimentConfig, StationError> {
        let entry = heavylift_experiments::find(self.name.experiment())
            .map_err(|e| StationError::invalid("scenario", e.to_string()))?;
        let mut c = ExperimentConfig::parse(entry.name, entry.toml)?;
        if let Some(r) = &self.robot {
            c.set(&format!("robot={}", toml_string(r)))?;
        }
        if let Some(s) = self.seed {
            c.set(&format!("seed={s}"))?;
        }
        for a in &self.set {
            c.set(a)?;
        }
        Ok(c)
    }
}

/// A TOML basic string of `s`.
fn toml_string(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// A convex shape for the page (three.js): boxes by half extents, cylinders and cones along
/// their local `y` axis (parry's convention), spheres by radius; metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ShapeInfo {
    /// Box.
    Box {
        /// Half extents, m.
        half_extents_m: [f64; 3],
    },
    /// Cylinder along local y.
    Cylinder {
        /// Half height, m.
        half_height_m: f64,
        /// Radius, m.
        radius_m: f64,
    },
    /// Cone along local y, apex at +half height.
    Cone {
        /// Half height, m.
        half_height_m: f64,
        /// Radius, m.
        radius_m: f64,
    },
    /// Sphere.
    Sphere {
        /// Radius, m.
        radius_m: f64,
    },
}

impl ShapeInfo {
    fn from_convex(s: &ConvexShape) -> Self {
        match s {
            ConvexShape::Cuboid(c) => Self::Box {
                half_extents_m: c.half_extents.into(),
            },
            ConvexShape::Cylinder(c) => Self::Cylinder {
                half_height_m: c.half_height,
                radius_m: c.radius,
            },
            ConvexShape::Cone(c) => Self::Cone {
                half_height_m: c.half_height,
                radius_m: c.radius,
            },
            ConvexShape::Ball(b) => Self::Sphere { radius_m: b.radius },
        }
    }

    fn from_primitive(s: &PrimitiveShape) -> Self {
        match s {
            PrimitiveShape::Box { half_extents, .. } => Self::Box {
                half_extents_m: (*half_extents).into(),
            },
            PrimitiveShape::Cylinder {
                half_height,
                radius,
                ..
            } => Self::Cylinder {
                half_height_m: *half_height,
                radius_m: *radius,
            },
            PrimitiveShape::Sphere { radius } => Self::Sphere { radius_m: *radius },
        }
    }
}

/// A shape with its pose (4×4, row-major, in the frame the owner states).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PosedShape {
    /// Label (`front-lug`, `slotted-wing`, `cut`, ...).
    pub label: String,
    /// The shape.
    pub shape: ShapeInfo,
    /// Pose, 4×4 row-major.
    pub pose: [f64; 16],
}

/// A solid of the environment: its block and the regions cut out of it, in the base frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolidInfo {
    /// The solid's name.
    pub name: String,
    /// The block, base frame.
    pub block: PosedShape,
    /// The cuts (slot, pockets, chamfers), base frame.
    pub cuts: Vec<PosedShape>,
}

/// How far the page's inputs go at full deflection (a stick, a held key), per scenario.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct InputScale {
    /// Joystick linear speed, m/s.
    pub speed_m_s: f64,
    /// Joystick angular rate, rad/s.
    pub rate_rad_s: f64,
    /// Handle force, N.
    pub force_n: f64,
    /// Handle torque, N·m.
    pub torque_nm: f64,
    /// Mouse force handle: force per metre of drag, N/m.
    pub drag_n_per_m: f64,
}

/// One joint, for the page.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointInfo {
    /// Name.
    pub name: String,
    /// `revolute` (rad) or `prismatic` (m).
    pub kind: String,
    /// Lower limit.
    pub lower: f64,
    /// Upper limit.
    pub upper: f64,
}

/// Everything static about a running scenario (sent once to the page, kept in the
/// recording's summary).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneInfo {
    /// Scenario name.
    pub scenario: ScenarioName,
    /// One-line title.
    pub title: String,
    /// The experiment it is built from.
    pub experiment: String,
    /// Robot name.
    pub robot: String,
    /// Seed.
    pub seed: u64,
    /// Start.
    pub start: Start,
    /// Joints.
    pub joints: Vec<JointInfo>,
    /// Radius of the drawn links, m.
    pub link_radius_m: f64,
    /// Environment solids, base frame.
    pub environment: Vec<SolidInfo>,
    /// The payload's shapes, payload frame.
    pub payload: Vec<PosedShape>,
    /// The targets (waypoints or the inserted pose), base frame.
    pub targets: Vec<PosedShape>,
    /// Input scales.
    pub input_scale: InputScale,
    /// The mode the scenario starts in.
    pub start_mode: Mode,
    /// How success is defined, in plain words (the experiment's definition).
    pub success: String,
    /// Control period, s.
    pub control_period_s: f64,
    /// Physics step, s.
    pub physics_dt_s: f64,
}

/// A built scenario, ready to be stepped (owned by [`crate::session::Session`]).
pub(crate) struct Rig {
    /// The experiments' contact rig (plant, controller, hardware buffers), stepped one
    /// control period at a time.
    pub rig: heavylift_experiments::rig::Rig,
    /// The plant's model (forward kinematics for drawing).
    pub model: Model,
    /// Mode requested from the first sample.
    pub start_mode: Mode,
    /// The experiment's tare at the start.
    pub tare: Tare,
    /// Success tracking.
    pub task: Task,
    /// Static description.
    pub scene: SceneInfo,
    /// The configuration (after overrides): the base of live parameter changes.
    pub config: ExperimentConfig,
}

impl From<RunError> for StationError {
    fn from(e: RunError) -> Self {
        match e {
            RunError::Config(c) => StationError::Config(c),
            other => StationError::Build(other.to_string()),
        }
    }
}

impl From<ConfigError> for StationError {
    fn from(e: ConfigError) -> Self {
        StationError::Config(e)
    }
}

/// 4×4 row-major matrix of an isometry.
pub fn pose16(p: &Isometry3<f64>) -> [f64; 16] {
    let m = p.to_homogeneous();
    let mut out = [0.0; 16];
    for r in 0..4 {
        for c in 0..4 {
            out[4 * r + c] = m[(r, c)];
        }
    }
    out
}

pub(crate) fn info_of_solid(s: &Solid) -> SolidInfo {
    let world = s.pose_world;
    SolidInfo {
        name: s.name.clone(),
        block: PosedShape {
            label: s.name.clone(),
            shape: ShapeInfo::from_convex(&s.block),
            pose: pose16(&(world * s.block_pose)),
        },
        cuts: s
            .cuts
            .iter()
            .map(|c| PosedShape {
                label: "cut".into(),
                shape: ShapeInfo::from_convex(&c.shape),
                pose: pose16(&(world * c.pose)),
            })
            .collect(),
    }
}

pub(crate) fn shapes_of_payload(g: &PayloadGeometry) -> Vec<PosedShape> {
    g.primitives()
        .iter()
        .map(|p| PosedShape {
            label: p.label.to_string(),
            shape: ShapeInfo::from_primitive(&p.shape),
            pose: pose16(&p.pose),
        })
        .collect()
}

fn joints(model: &Model) -> Vec<JointInfo> {
    model
        .joints
        .iter()
        .map(|j| JointInfo {
            name: j.name.clone(),
            kind: format!("{:?}", j.kind).to_lowercase(),
            lower: j.lower,
            upper: j.upper,
        })
        .collect()
}

fn to_isometry(p: &heavylift_model::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(p.translation.vector),
        UnitQuaternion::from_rotation_matrix(&p.rotation),
    )
}

const HEAVY_SCALE: InputScale = InputScale {
    speed_m_s: 0.1,
    rate_rad_s: 0.1,
    force_n: 100.0,
    torque_nm: 50.0,
    drag_n_per_m: 1000.0,
};

const ADEPT_SCALE: InputScale = InputScale {
    speed_m_s: 0.05,
    rate_rad_s: 0.3,
    force_n: 4.0,
    torque_nm: 2.0,
    drag_n_per_m: 200.0,
};

/// Builds a scenario (not real-time: IK, contact model, allocation).
pub(crate) fn build(spec: &ScenarioSpec) -> Result<Rig, StationError> {
    let config = spec.config()?;
    match spec.name {
        ScenarioName::FreeTransport => build_transport(spec, config),
        ScenarioName::ForceImpact => build_impact(spec, config),
        ScenarioName::AlignedInsertion | ScenarioName::MisalignedInsertion => {
            build_slot(spec, config)
        }
        ScenarioName::AdeptTwoLug => crate::adept::build(spec, config),
    }
}

fn scene_info(
    spec: &ScenarioSpec,
    model: &Model,
    seed: u64,
    start_mode: Mode,
    (dt, physics_dt): (f64, f64),
    success: String,
    input_scale: InputScale,
) -> SceneInfo {
    SceneInfo {
        scenario: spec.name,
        title: spec.name.title().into(),
        experiment: spec.name.experiment().into(),
        robot: model.name.clone(),
        seed,
        start: spec.start,
        joints: joints(model),
        link_radius_m: (0.04 * model.characteristic_length).clamp(0.01, 0.08),
        environment: Vec::new(),
        payload: Vec::new(),
        targets: Vec::new(),
        input_scale,
        start_mode,
        success,
        control_period_s: dt,
        physics_dt_s: physics_dt,
    }
}

/// The representative task's waypoints A-F: the endpoint pose at the end of each segment
/// of the scripted joystick (Cartesian segments move the pose by their displacement;
/// the joint segment turns the joints, solved by inverse kinematics from the previous
/// waypoint).
fn waypoints(
    p: &representative_task::Params,
    model: &Model,
) -> Result<Vec<Waypoint>, StationError> {
    let (_, _, segments) = p.validate(model)?;
    let mut data = Data::new(model);
    jacobians(model, &mut data, &p.q_a).map_err(|e| StationError::Build(e.to_string()))?;
    let mut pose = to_isometry(&data.endpoint);
    let mut q = p.q_a.clone();
    let names = ["A", "B", "C", "D", "E", "F", "G", "H", "I", "J"];
    let mut out = vec![Waypoint {
        name: "A".into(),
        pose,
    }];
    for (i, s) in segments.iter().enumerate() {
        let d = s.displacement;
        match s.mode {
            representative_task::SegmentMode::Cartesian => {
                let r = UnitQuaternion::from_scaled_axis(Vector3::new(d[3], d[4], d[5]));
                pose = Isometry3::from_parts(
                    Translation3::from(pose.translation.vector + Vector3::new(d[0], d[1], d[2])),
                    r * pose.rotation,
                );
                q = heavylift_experiments::rig::solve_ik(model, &q, &pose).map_err(|e| {
                    StationError::Build(format!("waypoint {}: {e}", names[(i + 1).min(9)]))
                })?;
            }
            representative_task::SegmentMode::Joint => {
                for (qj, dj) in q.iter_mut().zip(d) {
                    *qj += dj;
                }
                jacobians(model, &mut data, &q).map_err(|e| StationError::Build(e.to_string()))?;
                pose = to_isometry(&data.endpoint);
            }
        }
        out.push(Waypoint {
            name: names[(i + 1).min(9)].into(),
            pose,
        });
    }
    Ok(out)
}

fn build_transport(spec: &ScenarioSpec, config: ExperimentConfig) -> Result<Rig, StationError> {
    let p: representative_task::Params = config.typed()?;
    let gripper = config.gripper()?;
    let model = heavylift_model::load(&p.robot)
        .map_err(|e| StationError::invalid("robot", e.to_string()))?;
    let (sub, _, _) = p.validate(&model)?;
    let ctrl_model = representative_task::controller_model(&p, &model)?;
    // The compensated run: friction in the plant, force loops and observers on (the
    // operator can switch the compensations live).
    let (plant, controller, meas, cmd) = representative_task::build_run(
        &p,
        &model,
        &ctrl_model,
        p.runs.compensated,
        &|pp| pp.gripper = gripper,
        None,
    )?;
    let wps = waypoints(&p, &model)?;
    let goal = p.metric.goal_m;
    let mut scene = scene_info(
        spec,
        &model,
        p.seed,
        Mode::Position,
        (p.timing.control_period_s, p.timing.physics_dt_s),
        format!(
            "a waypoint is reached when the endpoint is within {:.1} cm of it, in order A to {}; \
             the tracking error is the experiment's: the endpoint's distance to the desired path \
             (the last {:.1} s to {:.1} s ahead of each sample; lag does not count), goal {:.1} cm",
            100.0 * goal,
            wps.last().map(|w| w.name.as_str()).unwrap_or("A"),
            p.metric.window_back_s,
            p.metric.window_ahead_s,
            100.0 * goal
        ),
        HEAVY_SCALE,
    );
    let look = insertion::default_payload()
        .build()
        .map_err(|e| StationError::Build(e.to_string()))?;
    scene.payload = shapes_of_payload(&look);
    scene.targets = wps
        .iter()
        .map(|w| PosedShape {
            label: w.name.clone(),
            shape: ShapeInfo::Sphere { radius_m: goal },
            pose: pose16(&w.pose),
        })
        .collect();
    let task = Task::Transport(TransportTask::new(
        wps,
        goal,
        p.metric.window_back_s,
        p.metric.window_ahead_s,
    ));
    Ok(Rig {
        rig: heavylift_experiments::rig::Rig::from_parts(
            plant,
            controller,
            meas,
            cmd,
            (p.timing.control_period_s, sub),
            Isometry3::identity(),
        ),
        model,
        start_mode: Mode::Position,
        tare: Tare::Never,
        task,
        scene,
        config,
    })
}

/// The built heavy-lift insertion scene as a rig.
fn heavy_rig(
    spec: &ScenarioSpec,
    config: ExperimentConfig,
    scene_params: &insertion::setup::SceneParams<'_>,
    task: impl FnOnce(&insertion::setup::SceneGeometry) -> (Task, String, Vec<PosedShape>),
) -> Result<Rig, StationError> {
    let (rig_spec, geometry) = insertion::setup::rig_spec(scene_params)?;
    let model = rig_spec.plant_model.clone();
    let (task, success, targets) = task(&geometry);
    let t = scene_params.timing;
    let mut scene = scene_info(
        spec,
        &model,
        scene_params.seed,
        Mode::Insertion,
        (t.control_period_s, t.physics_dt_s),
        success,
        HEAVY_SCALE,
    );
    if let Some(cm) = &rig_spec.contact {
        scene.environment = cm.environment().solids.iter().map(info_of_solid).collect();
        scene.payload = shapes_of_payload(cm.payload());
    }
    scene.targets = targets;
    let tare = rig_spec.tare;
    let start_mode = rig_spec.mode;
    Ok(Rig {
        rig: heavylift_experiments::rig::Rig::new(rig_spec)?,
        model,
        start_mode,
        tare,
        task,
        scene,
        config,
    })
}

fn build_impact(spec: &ScenarioSpec, config: ExperimentConfig) -> Result<Rig, StationError> {
    let mut p: insertion::force_impact::ForceImpactParams = config.typed()?;
    p.gripper = config.gripper()?;
    p.validate()?;
    let scene = p.scene(p.friction);
    let k_u = p.controller.user_gain;
    let m = p.metrics;
    heavy_rig(spec, config.clone(), &scene, |g| {
        let target = PosedShape {
            label: "wing contact".into(),
            shape: ShapeInfo::Box {
                half_extents_m: [0.3, 0.002, 0.8],
            },
            pose: pose16(&g.mating_world),
        };
        (
            Task::Impact(ImpactTask::new(m.settle_band_pct, m.steady_window_s)),
            format!(
                "both lugs touch the wing, and the contact force holds within {} % of k_U × your \
                 upward handle force (k_U = {k_u}: the manipulator amplifies your push) for {} s",
                m.settle_band_pct, m.steady_window_s
            ),
            vec![target],
        )
    })
}

fn build_slot(spec: &ScenarioSpec, config: ExperimentConfig) -> Result<Rig, StationError> {
    let mut p: insertion::slot::SlotParams = config.typed()?;
    p.gripper = config.gripper()?;
    p.validate()?;
    let pose = match spec.start {
        Start::Nominal => p.pose.clone(),
        // A start drawn from the experiment's sweep envelope (PLAN §4: the station's random
        // starts reuse the sweep's), seeded by the experiment's seed.
        Start::Random => insertion::operated::Case::draw(&p, p.seed)
            .map(|(case, _)| case.pose)
            .unwrap_or_else(|_| p.pose.clone()),
    };
    let scene = p.scene(&pose);
    let (payload, wing, success) = (p.payload, p.wing, p.success);
    heavy_rig(spec, config.clone(), &scene, |g| {
        // The fully inserted pose: the reference payload raised by the slot depth.
        let top = payload.lug_top_y();
        let inserted = g.mating_world * Isometry3::translation(0.0, wing.slot_depth_m - top, 0.0);
        let target = PosedShape {
            label: "inserted".into(),
            shape: ShapeInfo::Box {
                half_extents_m: [
                    0.5 * wing.slot_width_m,
                    0.5 * payload.lug_height_m,
                    0.5 * payload.lug_spacing_m + 0.5 * payload.lug_length_m,
                ],
            },
            pose: pose16(
                &(inserted * Isometry3::translation(0.0, top - 0.5 * payload.lug_height_m, 0.0)),
            ),
        };
        (
            Task::Slot(SlotTask::new(
                payload,
                wing,
                success,
                (success.hold_s / scene.timing.control_period_s).round() as usize,
            )),
            format!(
                "by geometry only, as the experiment: both lugs between the slot walls (within \
                 {} mm plus the contact penetration) and within {} mm of the slot bottom, \
                 together for {} s; time to insert counts from your first push",
                1e3 * success.wall_tolerance_m,
                1e3 * success.depth_tolerance_m,
                success.hold_s
            ),
            vec![target],
        )
    })
}

/// Used by the AdeptOne adapter.
pub(crate) fn adept_scene(
    spec: &ScenarioSpec,
    model: &Model,
    seed: u64,
    timing: (f64, f64),
    success: String,
) -> SceneInfo {
    scene_info(
        spec,
        model,
        seed,
        Mode::Insertion,
        timing,
        success,
        ADEPT_SCALE,
    )
}
