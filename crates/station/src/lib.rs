//! # heavylift-station
//!
//! The operator station: drive the simulated full-scale heavy-lift manipulator and the
//! AdeptOne in real time from a browser — gamepad, keyboard, or the mouse dragging the
//! payload as a force handle — tune the controller live, and keep a recording of every
//! session. `heavylift station` starts it, `heavylift replay FILE` plays a recording back.
//!
//! ```text
//!  browser (page: three.js view, charts, inputs)
//!     │  HTTP JSON (/api/*) and WebSocket (/ws: state at 50 Hz, input messages)
//!  server (axum on a current-thread tokio runtime)            [server.rs]
//!     │  commands (std mpsc)             ▲ state (tokio watch)
//!  real-time thread: 1 kHz control, the plant's substeps     [realtime.rs]
//!     │  Session::step = plant.read → Controller::update → plant.write → plant steps
//!     │                                                       [session.rs]
//!     └─ rows (bounded channel) → recorder thread: CSV + JSON summary  [record.rs]
//! ```
//!
//! * [`scenario`]: the scenarios, each built from its experiment of
//!   `heavylift-experiments` (scene, start pose, controller settings, `--set` overrides);
//!   [`task`] and [`adept`]: success detection and the score line with the experiments'
//!   definitions.
//! * [`session`]: one run stepped a control period at a time; inputs, the stop buttons
//!   (e-stop category 0/1, protective stop: the controller's supervisor stops), live
//!   parameters ([`live`]: the same keys and errors as `--set`, applied bumplessly).
//! * [`realtime`]: the dedicated thread, its period accounting (jitter, overruns, worst
//!   update) and the speed factor.
//! * [`api`]: the JSON of the HTTP API and the WebSocket; [`server`]: the routes;
//!   [`page`]: the embedded page and the vendored three.js.
//! * [`record`]: recordings (the experiments' CSV series format) and [`replay`].
//!
//! Hand-written only where no crate does it: the page's orbit camera (three.js's
//! OrbitControls is a second module file; the vendored build is one file) and the
//! DevTools-protocol driver of the browser test (a few JSON commands over the WebSocket
//! client the server's stack already brings).

pub mod adept;
pub mod api;
pub mod cli;
pub mod live;
pub mod page;
pub mod realtime;
pub mod record;
pub mod replay;
pub mod scenario;
pub mod server;
pub mod session;
pub mod task;

pub use scenario::{ScenarioName, ScenarioSpec, Start};
pub use session::Session;

/// An error of the station: a refused request (naming the field), a configuration error
/// (`--set`'s), a scenario that could not be built, or an I/O problem.
#[derive(Debug, thiserror::Error)]
pub enum StationError {
    /// A request field is invalid.
    #[error("`{field}`: {problem}")]
    Invalid {
        /// The field (dotted path).
        field: String,
        /// What is wrong.
        problem: String,
    },
    /// An experiment parameter or override was refused (the error of `heavylift run --set`).
    #[error(transparent)]
    Config(heavylift_experiments::ConfigError),
    /// The scenario could not be built or run.
    #[error("{0}")]
    Build(String),
    /// Reading or writing a file.
    #[error("{0}")]
    Io(String),
}

impl StationError {
    /// An invalid field.
    pub fn invalid(field: &str, problem: impl Into<String>) -> Self {
        Self::Invalid {
            field: field.to_string(),
            problem: problem.into(),
        }
    }

    /// The field or parameter key the error is about, if any.
    pub fn field(&self) -> Option<String> {
        use heavylift_experiments::ConfigError as C;
        match self {
            Self::Invalid { field, .. } => Some(field.clone()),
            Self::Config(C::UnknownKey { key, .. })
            | Self::Config(C::BadValue { key, .. })
            | Self::Config(C::Invalid { key, .. }) => Some(key.clone()),
            _ => None,
        }
    }

    /// The HTTP status of the error: 400 for a request that is malformed or names an
    /// unknown field or a value of the wrong type, 422 for a value the experiment's
    /// validation refuses or a scenario that cannot be built, 500 for I/O.
    pub fn http_status(&self) -> u16 {
        use heavylift_experiments::ConfigError as C;
        match self {
            Self::Invalid { .. }
            | Self::Config(C::UnknownKey { .. })
            | Self::Config(C::BadValue { .. })
            | Self::Config(C::Malformed(_)) => 400,
            Self::Config(_) | Self::Build(_) => 422,
            Self::Io(_) => 500,
        }
    }
}
