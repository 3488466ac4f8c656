//! The HTTP server (axum on a current-thread tokio runtime of its own thread): the page,
//! the JSON API and the WebSocket of [`crate::api`], in front of the real-time thread
//! ([`crate::realtime`]) or the replay player ([`crate::replay`]).
//!
//! Bound to 127.0.0.1 by default. There is no authentication: whoever reaches the address
//! drives the (simulated) arm, so another address is accepted with a warning.

use std::net::{IpAddr, SocketAddr};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use axum::body::Bytes;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::State as AxState;
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::Router;
use serde::de::DeserializeOwned;
use serde::Serialize;
use tokio::sync::{oneshot, watch};

use crate::api::{InputRequest, ReplayRequest, ScenarioRequest, State};
use crate::live::{live_params, LiveParam};
use crate::realtime::{Command, LoopHandle, Published};
use crate::replay::{ReplayCommand, ReplayHandle};
use crate::scenario::{ScenarioName, ScenarioSpec, SceneInfo, Start};
use crate::session::Session;
use crate::StationError;

/// A scenario the page can start.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScenarioEntry {
    /// Name.
    pub name: &'static str,
    /// Title.
    pub title: &'static str,
}

/// The replay's extent.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ReplayExtent {
    /// Recording length, s.
    pub duration_s: f64,
    /// Rows.
    pub rows: usize,
}

/// `GET /api/scene` and the WebSocket's `scene` message.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SceneMsg {
    /// The scene.
    pub scene: SceneInfo,
    /// The live parameters.
    pub live_params: Vec<LiveParam>,
    /// Every scenario.
    pub scenarios: Vec<ScenarioEntry>,
    /// `live` or `replay`.
    pub source: &'static str,
    /// The replay's extent (replay only).
    pub replay: Option<ReplayExtent>,
    /// The recording folder of the session (live, when recording), or the one replayed.
    pub recording: Option<String>,
}

impl SceneMsg {
    /// The message of a session.
    pub fn of(session: &Session, source: &'static str) -> Self {
        Self::new(session.scene().clone(), source)
    }

    /// The message of a scene.
    pub fn new(scene: SceneInfo, source: &'static str) -> Self {
        Self {
            live_params: live_params(scene.scenario).to_vec(),
            scene,
            scenarios: ScenarioName::ALL
                .iter()
                .map(|n| ScenarioEntry {
                    name: n.name(),
                    title: n.title(),
                })
                .collect(),
            source,
            replay: None,
            recording: None,
        }
    }
}

/// What serves the API: the live loop or a replay.
pub enum Backend {
    /// Live: the real-time thread.
    Live(LoopHandle),
    /// Replay: the player thread.
    Replay(ReplayHandle),
}

impl Backend {
    fn published(&self) -> Published {
        match self {
            Backend::Live(h) => h.published.clone(),
            Backend::Replay(h) => h.published.clone(),
        }
    }
}

struct App {
    live: Option<Mutex<Sender<Command>>>,
    replay: Option<Mutex<Sender<ReplayCommand>>>,
    published: Published,
    /// The running scenario (restarts start from it).
    spec: Mutex<Option<ScenarioSpec>>,
}

type Shared = Arc<App>;

#[derive(Serialize)]
struct ErrorBody {
    error: String,
    field: Option<String>,
}

fn error(e: StationError) -> Response {
    let status = StatusCode::from_u16(e.http_status()).unwrap_or(StatusCode::BAD_REQUEST);
    (
        status,
        axum::Json(ErrorBody {
            field: e.field(),
            error: e.to_string(),
        }),
    )
        .into_response()
}

/// Parses a JSON body, naming the field of a type error (`joystick.twist_base[2]: ...`).
fn parse<T: DeserializeOwned>(body: &[u8], what: &str) -> Result<T, StationError> {
    let de = &mut serde_json::Deserializer::from_slice(body);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let field = if path == "." || path.is_empty() {
            what.to_string()
        } else {
            path
        };
        StationError::invalid(&field, e.into_inner().to_string())
    })
}

#[derive(Serialize)]
struct Tagged<'a, T: Serialize> {
    #[serde(rename = "type")]
    kind: &'static str,
    #[serde(flatten)]
    body: &'a T,
}

fn json<T: Serialize>(kind: &'static str, body: &T) -> String {
    serde_json::to_string(&Tagged { kind, body }).unwrap_or_else(|e| {
        format!("{{\"type\":\"error\",\"error\":\"serialisation failed: {e}\"}}")
    })
}

async fn get_state(AxState(app): AxState<Shared>) -> Response {
    let s: Arc<State> = app.published.state.borrow().clone();
    axum::Json(&*s).into_response()
}

async fn get_scene(AxState(app): AxState<Shared>) -> Response {
    let s = app.published.scene.borrow().clone();
    axum::Json(&*s).into_response()
}

fn dof(app: &App) -> usize {
    app.published.scene.borrow().scene.joints.len()
}

fn send_input(app: &App, i: InputRequest) -> Result<(), StationError> {
    i.validate(dof(app))?;
    match &app.live {
        Some(tx) => tx
            .lock()
            .map_err(|_| StationError::Io("the real-time thread stopped".into()))?
            .send(Command::Input(i))
            .map_err(|_| StationError::Io("the real-time thread stopped".into())),
        None => Err(StationError::invalid(
            "input",
            "this is a replay: inputs are not accepted",
        )),
    }
}

async fn post_input(AxState(app): AxState<Shared>, body: Bytes) -> Response {
    match parse::<InputRequest>(&body, "input").and_then(|i| send_input(&app, i)) {
        Ok(()) => (
            StatusCode::ACCEPTED,
            axum::Json(serde_json::json!({"accepted": true})),
        )
            .into_response(),
        Err(e) => error(e),
    }
}

async fn post_scenario(AxState(app): AxState<Shared>, body: Bytes) -> Response {
    let req: ScenarioRequest = match parse(&body, "scenario") {
        Ok(r) => r,
        Err(e) => return error(e),
    };
    let Some(tx) = &app.live else {
        return error(StationError::invalid("scenario", "this is a replay"));
    };
    let current = app.spec.lock().ok().and_then(|s| s.clone());
    let spec = match scenario_spec(&req, current.as_ref()) {
        Ok(s) => s,
        Err(e) => return error(e),
    };
    let built = tokio::task::spawn_blocking({
        let spec = spec.clone();
        move || Session::new(spec)
    })
    .await;
    let session = match built {
        Ok(Ok(s)) => s,
        Ok(Err(e)) => return error(e),
        Err(e) => return error(StationError::Build(format!("building the scenario: {e}"))),
    };
    let msg = SceneMsg::of(&session, "live");
    let sent = tx
        .lock()
        .map(|t| t.send(Command::Swap(Box::new(session))).is_ok())
        .unwrap_or(false);
    if !sent {
        return error(StationError::Io("the real-time thread stopped".into()));
    }
    if let Ok(mut s) = app.spec.lock() {
        *s = Some(spec);
    }
    axum::Json(msg).into_response()
}

/// The scenario of a request: its fields, the running scenario's for those missing.
fn scenario_spec(
    req: &ScenarioRequest,
    current: Option<&ScenarioSpec>,
) -> Result<ScenarioSpec, StationError> {
    let name = match (&req.name, current) {
        (Some(n), _) => ScenarioName::parse(n)?,
        (None, Some(c)) => c.name,
        (None, None) => return Err(StationError::invalid("name", "no scenario is running")),
    };
    let same = current.filter(|c| c.name == name);
    Ok(ScenarioSpec {
        name,
        robot: req
            .robot
            .clone()
            .or_else(|| same.and_then(|c| c.robot.clone())),
        seed: req.seed.or_else(|| same.and_then(|c| c.seed)),
        start: req
            .start
            .or_else(|| same.map(|c| c.start))
            .unwrap_or(Start::Nominal),
        set: if req.set.is_empty() {
            same.map(|c| c.set.clone()).unwrap_or_default()
        } else {
            req.set.clone()
        },
    })
}

async fn post_params(AxState(app): AxState<Shared>, body: Bytes) -> Response {
    let changes: serde_json::Map<String, serde_json::Value> = match parse(&body, "params") {
        Ok(c) => c,
        Err(e) => return error(e),
    };
    let Some(tx) = &app.live else {
        return error(StationError::invalid("params", "this is a replay"));
    };
    let (reply, answer) = oneshot::channel();
    let sent = tx
        .lock()
        .map(|t| t.send(Command::Params(changes, reply)).is_ok())
        .unwrap_or(false);
    if !sent {
        return error(StationError::Io("the real-time thread stopped".into()));
    }
    match answer.await {
        Ok(Ok(values)) => axum::Json(values).into_response(),
        Ok(Err(e)) => error(e),
        Err(_) => error(StationError::Io("the real-time thread stopped".into())),
    }
}

async fn post_replay(AxState(app): AxState<Shared>, body: Bytes) -> Response {
    let req: ReplayRequest = match parse(&body, "replay") {
        Ok(r) => r,
        Err(e) => return error(e),
    };
    let Some(tx) = &app.replay else {
        return error(StationError::invalid("replay", "this is not a replay"));
    };
    if let Err(e) = req.validate() {
        return error(e);
    }
    let sent = tx
        .lock()
        .map(|t| t.send(ReplayCommand::Request(req)).is_ok())
        .unwrap_or(false);
    if !sent {
        return error(StationError::Io("the replay thread stopped".into()));
    }
    (
        StatusCode::ACCEPTED,
        axum::Json(serde_json::json!({"accepted": true})),
    )
        .into_response()
}

async fn get_series(AxState(app): AxState<Shared>) -> Response {
    let Some(tx) = &app.replay else {
        return error(StationError::invalid("replay", "this is not a replay"));
    };
    let (reply, answer) = oneshot::channel();
    let sent = tx
        .lock()
        .map(|t| t.send(ReplayCommand::Series(reply)).is_ok())
        .unwrap_or(false);
    if !sent {
        return error(StationError::Io("the replay thread stopped".into()));
    }
    match answer.await {
        Ok(series) => axum::Json(series).into_response(),
        Err(_) => error(StationError::Io("the replay thread stopped".into())),
    }
}

async fn ws(AxState(app): AxState<Shared>, up: WebSocketUpgrade) -> Response {
    up.on_upgrade(move |socket| ws_loop(socket, app))
}

async fn ws_loop(mut socket: WebSocket, app: Shared) {
    let mut state: watch::Receiver<Arc<State>> = app.published.state.clone();
    let mut scene = app.published.scene.clone();
    let first = json("scene", &**scene.borrow_and_update());
    if socket.send(Message::Text(first.into())).await.is_err() {
        return;
    }
    loop {
        tokio::select! {
            r = state.changed() => {
                if r.is_err() { break; }
                let s = state.borrow_and_update().clone();
                if socket.send(Message::Text(json("state", &*s).into())).await.is_err() { break; }
            }
            r = scene.changed() => {
                if r.is_err() { break; }
                let s = scene.borrow_and_update().clone();
                if socket.send(Message::Text(json("scene", &*s).into())).await.is_err() { break; }
            }
            m = socket.recv() => match m {
                Some(Ok(Message::Text(t))) => {
                    let r = parse::<InputRequest>(t.as_bytes(), "input").and_then(|i| send_input(&app, i));
                    if let Err(e) = r {
                        let body = ErrorBody { field: e.field(), error: e.to_string() };
                        if socket.send(Message::Text(json("error", &body).into())).await.is_err() { break; }
                    }
                }
                Some(Ok(Message::Close(_))) | None | Some(Err(_)) => break,
                Some(Ok(_)) => {}
            },
        }
    }
}

fn asset(content_type: &'static str, body: &'static [u8]) -> Response {
    (
        [
            (header::CONTENT_TYPE, content_type),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
        .into_response()
}

fn router(app: Shared) -> Router {
    use crate::page;
    Router::new()
        .route(
            "/",
            get(|| async { asset("text/html; charset=utf-8", page::INDEX_HTML.as_bytes()) }),
        )
        .route(
            "/app.js",
            get(|| async { asset("text/javascript; charset=utf-8", page::APP_JS.as_bytes()) }),
        )
        .route(
            "/style.css",
            get(|| async { asset("text/css; charset=utf-8", page::STYLE_CSS.as_bytes()) }),
        )
        .route(
            "/vendor/three.module.min.js",
            get(|| async { asset("text/javascript; charset=utf-8", page::THREE_JS) }),
        )
        .route(
            "/vendor/three-LICENSE.txt",
            get(|| async { asset("text/plain; charset=utf-8", page::THREE_LICENSE.as_bytes()) }),
        )
        .route("/api/state", get(get_state))
        .route("/api/scene", get(get_scene))
        .route("/api/input", post(post_input))
        .route("/api/scenario", post(post_scenario))
        .route("/api/params", post(post_params))
        .route("/api/replay", post(post_replay))
        .route("/api/replay/series", get(get_series))
        .route("/ws", get(ws))
        .with_state(app)
}

/// A running server.
pub struct Running {
    /// The address it listens on.
    pub addr: SocketAddr,
    stop: Option<oneshot::Sender<()>>,
    thread: Option<JoinHandle<Result<(), String>>>,
    backend: Option<Backend>,
}

impl Running {
    /// Waits until the server stops (on Ctrl-C when started with it, or an I/O error),
    /// then stops the real-time thread (the recording is finished).
    pub fn wait_for_ctrl_c(mut self) -> Result<(), StationError> {
        let r = match self.thread.take() {
            Some(t) => t
                .join()
                .map_err(|_| StationError::Io("the server thread panicked".into()))?
                .map_err(StationError::Io),
            None => Ok(()),
        };
        self.stop_backend();
        r
    }

    fn stop_backend(&mut self) {
        match self.backend.take() {
            Some(Backend::Live(mut h)) => h.shutdown(),
            Some(Backend::Replay(mut h)) => h.shutdown(),
            None => {}
        }
    }

    /// Stops the real-time thread (the recording is finished; open WebSockets close) and
    /// the server.
    pub fn shutdown(mut self) {
        self.stop_all();
    }

    fn stop_all(&mut self) {
        self.stop_backend();
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        self.stop_all();
    }
}

/// Whether an address is loopback (the default); a warning is printed otherwise.
pub fn is_loopback(ip: &IpAddr) -> bool {
    ip.is_loopback()
}

/// Serves `backend` on `addr` (port 0: any free port; see [`Running::addr`]) until
/// [`Running::shutdown`]. `spec` is the running scenario (live).
pub fn start(
    backend: Backend,
    addr: SocketAddr,
    spec: Option<ScenarioSpec>,
) -> Result<Running, StationError> {
    start_with(backend, addr, spec, false)
}

/// [`start`], also stopping on Ctrl-C when `ctrl_c` (the command line).
pub fn start_with(
    backend: Backend,
    addr: SocketAddr,
    spec: Option<ScenarioSpec>,
    ctrl_c: bool,
) -> Result<Running, StationError> {
    let listener = std::net::TcpListener::bind(addr)
        .map_err(|e| StationError::Io(format!("cannot listen on {addr}: {e}")))?;
    let local = listener
        .local_addr()
        .map_err(|e| StationError::Io(e.to_string()))?;
    listener
        .set_nonblocking(true)
        .map_err(|e| StationError::Io(e.to_string()))?;
    let (live, replay) = match &backend {
        Backend::Live(h) => (Some(Mutex::new(h.tx.clone())), None),
        Backend::Replay(h) => (None, Some(Mutex::new(h.tx.clone()))),
    };
    let app = Arc::new(App {
        live,
        replay,
        published: backend.published(),
        spec: Mutex::new(spec),
    });
    let (stop_tx, stop_rx) = oneshot::channel::<()>();
    let thread = std::thread::Builder::new()
        .name("heavylift-http".into())
        .spawn(move || -> Result<(), String> {
            let rt = tokio::runtime::Builder::new_current_thread()
                .enable_io()
                .enable_time()
                .build()
                .map_err(|e| format!("cannot start the server runtime: {e}"))?;
            rt.block_on(async move {
                let l = tokio::net::TcpListener::from_std(listener).map_err(|e| e.to_string())?;
                axum::serve(l, router(app))
                    .with_graceful_shutdown(async move {
                        if ctrl_c {
                            tokio::select! {
                                _ = stop_rx => {}
                                _ = tokio::signal::ctrl_c() => {}
                            }
                        } else {
                            let _ = stop_rx.await;
                        }
                    })
                    .await
                    .map_err(|e| e.to_string())
            })
        })
        .map_err(|e| StationError::Io(format!("cannot start the server thread: {e}")))?;
    Ok(Running {
        addr: local,
        stop: Some(stop_tx),
        thread: Some(thread),
        backend: Some(backend),
    })
}
