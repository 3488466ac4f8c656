//! # heavylift-sim — the plant (phase 1: the parts that do not need the multibody model)
//!
//! - [`ship`]: prescribed base motion (sinusoids, seeded sea state), apparent gravity and the
//!   base accelerometer's specific force.
//! - [`environment`]: static environment solids (convex block minus convex cuts, exact signed
//!   distance via parry3d), optional yielding mounts.
//! - [`payload`]: payload contact geometry (boxes, cylinders, spheres) sampled into points.
//! - [`contact`]: penalty contact (spring-damper normal, elasto-plastic Coulomb friction with
//!   sticking), the contact wrench on the payload, persistent anchors, allocation-free step.
//! - [`scenes`]: the thesis geometries (flat wing, slotted wing + 2-lug light payload, Adept peg
//!   and chamfered hole, two-lug mock-up and rail, concave corner, tipping workpiece).
//! - [`sensors`]: seeded noise / bias / quantisation models.
//! - [`wrench`]: force/torque pairs with explicit reference point and frame changes.
//!
//! Units are SI throughout; every vector names its frame.

pub mod contact;
pub mod environment;
pub mod error;
pub mod payload;
pub mod scenes;
pub mod sensors;
pub mod ship;
pub mod wrench;

pub use contact::{ContactModel, ContactOutput, ContactParams, ContactPoint, PayloadState};
pub use environment::{ConvexShape, Environment, SlidingMountParams, Solid};
pub use error::{ConfigError, StepError};
pub use payload::{PayloadGeometry, SamplingParams};
pub use ship::{BaseMotion, ShipMotion, ShipMotionParams};
pub use wrench::Wrench;

pub mod plant;
pub use plant::{ActuationParams, Plant, PlantFrictionParams, PlantParams, PlantSensorParams};
