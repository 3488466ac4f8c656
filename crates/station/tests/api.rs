//! The station's HTTP/JSON API and WebSocket, against a real server on a free port: the
//! state moves after an input, invalid input is refused with a 4xx naming the field, a
//! parameter change is applied (its bumplessness is tested step by step in
//! `tests/session.rs`), an e-stop brakes, the WebSocket streams at ≥ 30 Hz, a session is
//! recorded and replays.

mod common;

use std::time::{Duration, Instant};

use common::{http, pos, state, station, temp_dir, wait_for};
use heavylift_station::ScenarioName;

#[test]
fn the_state_moves_after_a_joystick_input() {
    let s = station(ScenarioName::FreeTransport, None);
    let a = s.addr;
    let before = wait_for(a, Duration::from_secs(20), "the loop to run", |v| {
        v["t_s"].as_f64().unwrap() > 0.05
    });
    assert_eq!(before["mode"], "position");
    let z0 = pos(&before["endpoint_pose"], 2);
    // 5 cm/s straight up (base frame), held for 1 s of wall time.
    let (code, _) = http(
        a,
        "POST",
        "/api/input",
        r#"{"joystick": {"twist_base": [0, 0, 0.05, 0, 0, 0]}, "hold_s": 1.0}"#,
    );
    assert_eq!(code, 202);
    let moved = wait_for(
        a,
        Duration::from_secs(20),
        "the endpoint to rise 1 cm",
        |v| pos(&v["endpoint_pose"], 2) - z0 > 0.01,
    );
    assert!(
        moved["joystick_twist_base"][2].as_f64().unwrap() > 0.0
            || pos(&moved["endpoint_pose"], 2) > z0
    );
    assert!(
        moved["status"]["elapsed_s"].as_f64().is_some(),
        "{}",
        moved["status"]
    );
    // After the hold the joystick returns to zero by itself (deadman) and the arm stops.
    let stopped = wait_for(a, Duration::from_secs(20), "the joystick to expire", |v| {
        v["joystick_twist_base"][2].as_f64() == Some(0.0)
    });
    let z1 = pos(&stopped["desired_endpoint_pose"], 2);
    std::thread::sleep(Duration::from_millis(300));
    let later = state(a);
    assert!(
        (pos(&later["desired_endpoint_pose"], 2) - z1).abs() < 1e-9,
        "the desired endpoint kept moving after the input expired"
    );
    s.shutdown();
}

#[test]
fn invalid_input_is_refused_naming_the_field() {
    let s = station(ScenarioName::ForceImpact, None);
    let a = s.addr;
    let cases: &[(&str, &str, &str, u16)] = &[
        // A value of the wrong type: serde's message, with the path of the field.
        (
            "/api/input",
            r#"{"joystick": {"twist_base": [0, 0, "up", 0, 0, 0]}}"#,
            "joystick.twist_base",
            400,
        ),
        // Out of range.
        (
            "/api/input",
            r#"{"joystick": {"twist_base": [0, 0, 9, 0, 0, 0]}}"#,
            "joystick.twist_base[2]",
            400,
        ),
        (
            "/api/input",
            r#"{"joystick": {"twist_base": [0, 0, 0, 0, 0, 7]}}"#,
            "joystick.twist_base[5]",
            400,
        ),
        (
            "/api/input",
            r#"{"handle": {"force_n": [0, 1e9, 0]}}"#,
            "handle.force_n[1]",
            400,
        ),
        ("/api/input", r#"{"hold_s": -1}"#, "hold_s", 400),
        (
            "/api/input",
            r#"{"joystick": {"joint_rates": [0, 0]}}"#,
            "joystick.joint_rates",
            400,
        ),
        // An unknown field.
        (
            "/api/input",
            r#"{"handle": {"force": [0, 0, 1]}}"#,
            "handle",
            400,
        ),
        ("/api/input", r#"{"mode": "hover"}"#, "mode", 400),
        ("/api/input", r#"{"stop": "category3"}"#, "stop", 400),
        (
            "/api/input",
            r#"{"estop": true, "stop": "release"}"#,
            "stop",
            400,
        ),
        // Parameters: --set's errors (unknown key, bad value), the experiment's range check,
        // and a parameter that exists but cannot change while running.
        (
            "/api/params",
            r#"{"controller.user_gian": 3}"#,
            "controller.user_gian",
            400,
        ),
        (
            "/api/params",
            r#"{"controller.user_gain": "high"}"#,
            "controller.user_gain",
            400,
        ),
        (
            "/api/params",
            r#"{"controller.user_gain": 500}"#,
            "controller.user_gain",
            422,
        ),
        (
            "/api/params",
            r#"{"controller.translational_admittance": [1, 0, 0]}"#,
            "controller.translational_admittance",
            422,
        ),
        (
            "/api/params",
            r#"{"compensation.feedforward": 2}"#,
            "compensation.feedforward",
            400,
        ),
        (
            "/api/params",
            r#"{"push.force_n": 50}"#,
            "push.force_n",
            400,
        ),
        // Scenarios.
        (
            "/api/scenario",
            r#"{"name": "moon-landing"}"#,
            "scenario",
            400,
        ),
        (
            "/api/scenario",
            r#"{"name": "force-impact", "set": ["pose.offset_m=[0, 5, 0]"]}"#,
            "pose.offset_m",
            422,
        ),
        (
            "/api/scenario",
            r#"{"name": "force-impact", "set": ["controller.nope=1"]}"#,
            "controller.nope",
            400,
        ),
    ];
    for (path, body, field, status) in cases {
        let (code, v) = http(a, "POST", path, body);
        assert_eq!(code, *status, "{path} {body}: {v}");
        let msg = v["error"].as_str().unwrap_or_default();
        let f = v["field"].as_str().unwrap_or_default();
        assert!(
            f.starts_with(field) || msg.contains(field),
            "{path} {body}: the answer `{msg}` (field `{f}`) does not name `{field}`"
        );
    }
    // Nothing was applied: the gain is still the experiment's.
    let st = state(a);
    assert_eq!(st["params"]["controller.user_gain"], 5.0);
    s.shutdown();
}

#[test]
fn a_parameter_change_is_applied_and_reported() {
    let s = station(ScenarioName::ForceImpact, None);
    let a = s.addr;
    let (code, v) = http(
        a,
        "POST",
        "/api/params",
        r#"{"controller.user_gain": 3, "controller.force_deadband_n": 2, "compensation.feedforward": true}"#,
    );
    assert_eq!(code, 200, "{v}");
    assert_eq!(v["controller.user_gain"], 3.0);
    assert_eq!(v["compensation.feedforward"], true);
    let st = wait_for(
        a,
        Duration::from_secs(10),
        "the new values in the state",
        |v| v["params"]["controller.user_gain"] == 3.0,
    );
    assert_eq!(st["params"]["controller.force_deadband_n"], 2.0);
    s.shutdown();
}

#[test]
fn an_estop_brakes_until_acknowledged() {
    let s = station(ScenarioName::FreeTransport, None);
    let a = s.addr;
    wait_for(a, Duration::from_secs(20), "the loop to run", |v| {
        v["t_s"].as_f64().unwrap() > 0.05
    });
    let (code, _) = http(a, "POST", "/api/input", r#"{"estop": true}"#);
    assert_eq!(code, 202);
    let st = wait_for(a, Duration::from_secs(10), "the e-stop", |v| {
        v["supervisor"]["estop"] == true
    });
    // Category 0 through the controller's supervisor: braked, in words.
    assert_eq!(st["supervisor"]["stop"], "category0");
    assert_eq!(st["supervisor"]["safe_state"], "braked");
    assert_eq!(
        st["supervisor"]["safety_event"],
        "emergency stop, category 0"
    );
    assert!(st["supervisor"]["words"]
        .as_str()
        .unwrap()
        .contains("E-STOP"));
    // A joystick input while stopped moves nothing.
    let q_des0 = st["q_des"].clone();
    http(
        a,
        "POST",
        "/api/input",
        r#"{"joystick": {"twist_base": [0, 0, 0.05, 0, 0, 0]}, "hold_s": 1}"#,
    );
    std::thread::sleep(Duration::from_millis(400));
    assert_eq!(state(a)["q_des"], q_des0);
    // Acknowledge: active again, from where the arm is.
    http(a, "POST", "/api/input", r#"{"acknowledge": true}"#);
    let st = wait_for(a, Duration::from_secs(10), "the release", |v| {
        v["supervisor"]["estop"] == false
    });
    assert_eq!(st["supervisor"]["lifecycle"], "active");
    let st = wait_for(a, Duration::from_secs(10), "the restart", |v| {
        v["supervisor"]["safe_state"] == "normal"
    });
    assert_eq!(st["supervisor"]["safety_event"], serde_json::Value::Null);
    s.shutdown();
}

#[test]
fn a_protective_stop_holds_until_released_and_acknowledged() {
    let s = station(ScenarioName::FreeTransport, None);
    let a = s.addr;
    wait_for(a, Duration::from_secs(20), "the loop to run", |v| {
        v["t_s"].as_f64().unwrap() > 0.05
    });
    let (code, _) = http(a, "POST", "/api/input", r#"{"stop": "category2"}"#);
    assert_eq!(code, 202);
    let st = wait_for(a, Duration::from_secs(10), "the hold", |v| {
        v["supervisor"]["safe_state"] == "holding"
    });
    assert_eq!(st["supervisor"]["stop"], "category2");
    assert_eq!(st["supervisor"]["estop"], false);
    assert!(st["supervisor"]["words"]
        .as_str()
        .unwrap()
        .starts_with("PROTECTIVE STOP (category 2): holding position with power on"));
    // The supervisor's numbers are in the state.
    assert!(
        st["supervisor"]["safety"]["force_limit_n"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    // Released: still holding (latched) until acknowledged, and the words say so.
    http(a, "POST", "/api/input", r#"{"stop": "release"}"#);
    let st = wait_for(a, Duration::from_secs(10), "the release", |v| {
        v["supervisor"]["stop"].is_null()
    });
    assert_eq!(st["supervisor"]["safe_state"], "holding");
    assert!(st["supervisor"]["words"]
        .as_str()
        .unwrap()
        .contains("button released"));
    http(a, "POST", "/api/input", r#"{"acknowledge": true}"#);
    wait_for(a, Duration::from_secs(10), "the restart", |v| {
        v["supervisor"]["safe_state"] == "normal"
    });
    s.shutdown();
}

#[test]
fn the_websocket_streams_the_state_at_30_hz_or_more_and_takes_input() {
    let s = station(ScenarioName::ForceImpact, None);
    let url = format!("ws://{}/ws", s.addr);
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let (first, count, after_input) = rt.block_on(async move {
        use futures_util::{SinkExt, StreamExt};
        let (mut ws, _) = tokio_tungstenite::connect_async(url).await.unwrap();
        let next = |m: tokio_tungstenite::tungstenite::Message| -> serde_json::Value {
            serde_json::from_str(m.to_text().unwrap()).unwrap()
        };
        let first = next(ws.next().await.unwrap().unwrap());
        let t0 = Instant::now();
        let mut n = 0;
        while t0.elapsed() < Duration::from_secs(2) {
            let m = next(ws.next().await.unwrap().unwrap());
            if m["type"] == "state" {
                n += 1;
            }
        }
        // An input over the socket: 80 N up on the handle.
        ws.send(tokio_tungstenite::tungstenite::Message::text(
            r#"{"handle": {"force_n": [0, 0, 80], "frame": "base"}, "hold_s": 2}"#,
        ))
        .await
        .unwrap();
        let mut seen = serde_json::Value::Null;
        let t1 = Instant::now();
        while t1.elapsed() < Duration::from_secs(10) {
            let m = next(ws.next().await.unwrap().unwrap());
            if m["type"] == "state" && m["handle_force_base_n"][2].as_f64().unwrap_or(0.0) > 79.0 {
                seen = m;
                break;
            }
        }
        (first, n, seen)
    });
    assert_eq!(first["type"], "scene");
    assert_eq!(first["scene"]["scenario"], "force-impact");
    let rate = count as f64 / 2.0;
    assert!(rate >= 30.0, "{rate} states per second");
    assert!(
        after_input.is_object(),
        "the socket's input never showed in the state"
    );
    s.shutdown();
}

#[test]
fn a_session_is_recorded_and_replays() {
    let dir = temp_dir("station-record");
    let s = station(ScenarioName::ForceImpact, Some(dir.clone()));
    let a = s.addr;
    http(
        a,
        "POST",
        "/api/input",
        r#"{"handle": {"force_n": [0, 60, 0]}, "hold_s": 5}"#,
    );
    wait_for(a, Duration::from_secs(30), "0.6 s of session", |v| {
        v["t_s"].as_f64().unwrap() > 0.6
    });
    http(a, "POST", "/api/params", r#"{"controller.user_gain": 4}"#);
    std::thread::sleep(Duration::from_millis(200));
    s.shutdown();
    let sessions: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(sessions.len(), 1, "{sessions:?}");
    let rec = heavylift_station::record::Recording::load(&sessions[0]).unwrap();
    assert!(rec.summary.finished);
    assert_eq!(rec.summary.scene.scenario, ScenarioName::ForceImpact);
    assert_eq!(rec.columns, rec.summary.columns);
    assert!(rec.rows.len() >= 60, "{} rows", rec.rows.len());
    assert_eq!(rec.summary.rows as usize, rec.rows.len());
    assert_eq!(rec.summary.params["controller.user_gain"], 4.0);
    assert!(rec
        .summary
        .events
        .iter()
        .any(|e| e.what.contains("controller.user_gain=4")));
    // Rows every 10 ms of simulated time, the handle force recorded in the handle frame.
    let t = rec.column("t_s").unwrap();
    let dt = rec.rows[11][t] - rec.rows[10][t];
    assert!((dt - 0.01).abs() < 1e-9, "{dt}");
    let fy = rec.column("handle_force_y_handle_n").unwrap();
    assert!(rec.rows.iter().any(|r| r[fy] == 60.0));
    // The CSV is the experiments' series format (Series::to_csv of the same rows).
    let text = std::fs::read_to_string(sessions[0].join("signals.csv")).unwrap();
    let cols: Vec<&str> = rec.columns.iter().map(String::as_str).collect();
    let mut series = heavylift_experiments::Series::new("signals", &cols);
    for r in &rec.rows {
        series.push(r);
    }
    assert_eq!(series.to_csv(), text);

    // Replay: the same page and API, states from the recording.
    let handle = heavylift_station::replay::spawn(rec.clone()).unwrap();
    let r = heavylift_station::server::start(
        heavylift_station::server::Backend::Replay(handle),
        "127.0.0.1:0".parse().unwrap(),
        None,
    )
    .unwrap();
    let (code, scene) = http(r.addr, "GET", "/api/scene", "");
    assert_eq!(code, 200);
    assert_eq!(scene["source"], "replay");
    let k = rec.rows.len() / 2;
    let tk = rec.rows[k][t];
    let (code, _) = http(
        r.addr,
        "POST",
        "/api/replay",
        &format!(r#"{{"t_s": {tk}}}"#),
    );
    assert_eq!(code, 202);
    let q1 = rec.column("q1_rad").unwrap();
    let st = wait_for(r.addr, Duration::from_secs(10), "the seek", |v| {
        (v["t_s"].as_f64().unwrap() - tk).abs() < 1e-9
    });
    assert_eq!(st["q"][0].as_f64().unwrap(), rec.rows[k][q1]);
    assert_eq!(st["source"], "replay");
    assert!(st["skeleton_base_m"].as_array().unwrap().len() > 4);
    let (code, v) = http(r.addr, "POST", "/api/input", r#"{"tare": true}"#);
    assert_eq!(code, 400, "{v}");
    let (code, series) = http(r.addr, "GET", "/api/replay/series", "");
    assert_eq!(code, 200);
    assert_eq!(series["t_s"].as_array().unwrap().len(), rec.rows.len());
    r.shutdown();
}

#[test]
fn the_page_and_three_js_are_served() {
    let s = station(ScenarioName::AdeptTwoLug, None);
    let a = s.addr;
    let get = |p: &str| {
        let mut st = std::net::TcpStream::connect(a).unwrap();
        use std::io::{Read, Write};
        write!(
            st,
            "GET {p} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n"
        )
        .unwrap();
        let mut v = Vec::new();
        st.read_to_end(&mut v).unwrap();
        String::from_utf8_lossy(&v).to_string()
    };
    let index = get("/");
    assert!(index.starts_with("HTTP/1.1 200"), "{index}");
    assert!(index.contains("<script type=\"module\" src=\"/app.js\">"));
    assert!(get("/app.js").contains("/vendor/three.module.min.js"));
    assert!(get("/vendor/three.module.min.js").contains("Three.js Authors"));
    assert!(get("/vendor/three-LICENSE.txt").contains("MIT"));
    let (code, scene) = http(a, "GET", "/api/scene", "");
    assert_eq!(code, 200);
    assert_eq!(scene["scene"]["robot"], "adept-one");
    assert_eq!(scene["scenarios"].as_array().unwrap().len(), 5);
    assert!(!scene["scene"]["environment"].as_array().unwrap().is_empty());
    assert!(!scene["scene"]["payload"].as_array().unwrap().is_empty());
    s.shutdown();
}
