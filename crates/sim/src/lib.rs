//! # heavylift-sim — the plant
//!
//! [`Plant`] is the simulated manipulator behind the hardware interface
//! ([`heavylift_model::Hardware`]: `read` measurements, `write` commands), so a controller
//! cannot tell it from the robot. [`Plant::step`] is a staged pipeline (position →
//! environment and contact → actuation → acceleration → implicit joint friction with true
//! sticking → integration; see [`plant`]), allocation-free and deterministic. Its parts:
//!
//! - [`plant`]: multibody dynamics (from `heavylift-model`), heavy-lift actuation (base
//!   actuators of eq. 2.5, roller screws of eq. 2.7, actuator lag), joint friction (Tables 23,
//!   24; the AdeptOne's), sensors (encoders, load cells, both F/T sensors, accelerometer).
//! - [`ship`]: prescribed base motion (sinusoids, seeded sea state), apparent gravity and the
//!   base accelerometer's specific force; the plant integrates it whole (apparent gravity and
//!   the rotation's centrifugal, Coriolis and Euler terms on the arm and the payload).
//! - [`environment`]: static environment solids (convex block minus convex cuts, exact signed
//!   distance via parry3d), optional yielding mounts.
//! - [`flexible_mode`]: the first structural mode (5-9 Hz, 2.2.1; optional, off by default):
//!   the payload on a modal spring along a base-frame direction, coupled exactly.
//! - [`gripper`]: how link 6 holds the payload — rigidly (merged into link 6) or through the
//!   compliant gripper of Table 15 (the payload a separate 6-DOF body on a spring-damper,
//!   solved implicitly with the arm).
//! - [`payload`]: payload contact geometry (boxes, cylinders, spheres) sampled into points.
//! - [`contact`]: penalty contact (spring-damper normal, elasto-plastic Coulomb friction with
//!   sticking), the contact wrench on the payload, persistent anchors, allocation-free step.
//! - [`scenes`]: the thesis geometries (flat wing, slotted wing + 2-lug light payload, Adept peg
//!   and chamfered hole, two-lug mock-up and rail, concave corner, tipping workpiece).
//! - [`bench_scenes`]: what one simulated second of the plant contains (the scenes of
//!   `heavylift bench`, the divan benches and the MJCF export).
//! - [`mjcf`]: MJCF export of the arm, payload and a scene, so MuJoCo runs what the plant runs.
//! - [`sensors`]: seeded noise / bias / quantisation models.
//! - [`wrench`]: force/torque pairs with explicit reference point and frame changes.
//!
//! Units are SI throughout; every vector names its frame.

pub mod bench_scenes;
pub mod contact;
pub mod environment;
pub mod error;
pub mod flexible_mode;
pub mod gripper;
pub mod mjcf;
pub mod payload;
pub mod scenes;
pub mod sensors;
pub mod ship;
pub mod wrench;

pub use contact::{ContactModel, ContactOutput, ContactParams, ContactPoint, PayloadState};
pub use environment::{ConvexShape, Environment, SlidingMountParams, Solid};
pub use error::{ConfigError, StepError};
pub use flexible_mode::{FlexibleMode, FlexibleModeParams};
pub use gripper::{Gripper, GripperParams};
pub use payload::{PayloadGeometry, SamplingParams};
pub use ship::{BaseMotion, ShipMotion, ShipMotionParams};
pub use wrench::Wrench;

pub mod plant;
pub use plant::{ActuationParams, Plant, PlantFrictionParams, PlantParams, PlantSensorParams};
