//! Helpers of the station's tests: a server on a free port and a minimal HTTP/1.1 client.

#![allow(dead_code)]

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use heavylift_station::record::Recorder;
use heavylift_station::server::{self, Backend, Running};
use heavylift_station::{ScenarioName, ScenarioSpec, Session};

/// A live station on 127.0.0.1 (any free port), recording under `record` when given.
pub fn station(name: ScenarioName, record: Option<PathBuf>) -> Running {
    let spec = ScenarioSpec::new(name);
    let session = Session::new(spec.clone()).unwrap();
    let recorder = record.map(|d| Recorder::new(&d).unwrap());
    let handle = heavylift_station::realtime::spawn(session, 1.0, recorder).unwrap();
    server::start(
        Backend::Live(handle),
        "127.0.0.1:0".parse().unwrap(),
        Some(spec),
    )
    .unwrap()
}

/// One request; returns the status and the JSON body (Null when not JSON).
pub fn http(addr: SocketAddr, method: &str, path: &str, body: &str) -> (u16, serde_json::Value) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut out = Vec::new();
    s.read_to_end(&mut out).unwrap();
    let text = String::from_utf8_lossy(&out);
    let (head, rest) = text.split_once("\r\n\r\n").unwrap_or((&text, ""));
    let status: u16 = head.split_whitespace().nth(1).unwrap().parse().unwrap();
    let body = if head
        .to_ascii_lowercase()
        .contains("transfer-encoding: chunked")
    {
        dechunk(rest)
    } else {
        rest.to_string()
    };
    (
        status,
        serde_json::from_str(&body).unwrap_or(serde_json::Value::Null),
    )
}

fn dechunk(s: &str) -> String {
    let mut out = String::new();
    let mut rest = s;
    while let Some((len, tail)) = rest.split_once("\r\n") {
        let n = usize::from_str_radix(len.trim(), 16).unwrap_or(0);
        if n == 0 {
            break;
        }
        out.push_str(&tail[..n]);
        rest = &tail[n + 2..];
    }
    out
}

/// `GET /api/state`.
pub fn state(addr: SocketAddr) -> serde_json::Value {
    let (code, v) = http(addr, "GET", "/api/state", "");
    assert_eq!(code, 200);
    v
}

/// Polls the state until `f` holds (panics after `timeout`).
pub fn wait_for(
    addr: SocketAddr,
    timeout: Duration,
    what: &str,
    f: impl Fn(&serde_json::Value) -> bool,
) -> serde_json::Value {
    let t0 = Instant::now();
    loop {
        let s = state(addr);
        if f(&s) {
            return s;
        }
        if t0.elapsed() > timeout {
            panic!(
                "timed out waiting for {what}; last state: t = {}, {}",
                s["t_s"], s["supervisor"]["words"]
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Element `i` of a 4×4 row-major pose's translation.
pub fn pos(pose: &serde_json::Value, i: usize) -> f64 {
    pose[4 * i + 3].as_f64().unwrap()
}

/// A fresh folder under the test output.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
