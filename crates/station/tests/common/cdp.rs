//! A minimal Chrome DevTools Protocol driver for the browser test (and the screenshot
//! example): launch headless Chromium, open a page, evaluate JavaScript, press keys, take a
//! screenshot. Hand-written because it is a few JSON commands over a WebSocket: the
//! crates that wrap the whole protocol (chromiumoxide, headless_chrome) bring far more than
//! these needs, and some download a browser.

#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{json, Value};
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

/// The Chromium to use: `$HEAVYLIFT_CHROMIUM`, else the first of Debian's and Google's
/// usual names on the `PATH`.
pub fn find_chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("HEAVYLIFT_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    for name in [
        "chromium",
        "chromium-browser",
        "google-chrome",
        "google-chrome-stable",
    ] {
        for dir in std::env::split_paths(&path) {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// A headless Chromium (killed on drop).
pub struct Browser {
    child: Child,
    /// host:port of its DevTools endpoint.
    pub devtools: String,
    profile: PathBuf,
}

impl Browser {
    /// Starts `exe` headless with a fresh profile under `profile` and a `w`×`h` window.
    pub fn launch(exe: &PathBuf, profile: PathBuf, w: u32, h: u32) -> std::io::Result<Self> {
        let _ = std::fs::remove_dir_all(&profile);
        std::fs::create_dir_all(&profile)?;
        let mut child = Command::new(exe)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader",
                "--disable-quic",
                "--no-first-run",
                "--no-default-browser-check",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--disable-extensions",
                "--remote-debugging-port=0",
                "--remote-allow-origins=*",
                &format!("--window-size={w},{h}"),
                &format!("--user-data-dir={}", profile.display()),
                "about:blank",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()?;
        // Chromium writes its DevTools port into the profile when it is ready.
        let port_file = profile.join("DevToolsActivePort");
        let t0 = Instant::now();
        let devtools = loop {
            if let Ok(t) = std::fs::read_to_string(&port_file) {
                if let Some(port) = t.lines().next().filter(|l| !l.is_empty()) {
                    break format!("127.0.0.1:{port}");
                }
            }
            if let Ok(Some(status)) = child.try_wait() {
                return Err(std::io::Error::other(format!("Chromium exited: {status}")));
            }
            if t0.elapsed() > Duration::from_secs(30) {
                let _ = child.kill();
                return Err(std::io::Error::other(
                    "Chromium did not open its DevTools port",
                ));
            }
            std::thread::sleep(Duration::from_millis(50));
        };
        Ok(Self {
            child,
            devtools,
            profile,
        })
    }

    /// Opens a new tab on `about:blank` and connects to it.
    pub fn new_page(&self) -> Page {
        let mut s = TcpStream::connect(&self.devtools).unwrap();
        write!(
            s,
            "PUT /json/new?about:blank HTTP/1.1\r\nHost: {}\r\n\r\n",
            self.devtools
        )
        .unwrap();
        // The DevTools server keeps the connection open: read the headers, then the body
        // by its Content-Length.
        let mut r = BufReader::new(s);
        let mut len = 0usize;
        loop {
            let mut line = String::new();
            r.read_line(&mut line).unwrap();
            let l = line.trim_end();
            if l.is_empty() {
                break;
            }
            if let Some((k, v)) = l.split_once(':') {
                if k.eq_ignore_ascii_case("content-length") {
                    len = v.trim().parse().unwrap();
                }
            }
        }
        let mut body = vec![0u8; len];
        r.read_exact(&mut body).unwrap();
        let v: Value = serde_json::from_slice(&body).unwrap();
        let url = v["webSocketDebuggerUrl"].as_str().unwrap().to_string();
        let (ws, _) = tungstenite::connect(url).unwrap();
        if let MaybeTlsStream::Plain(t) = ws.get_ref() {
            t.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
        }
        Page { ws, id: 0 }
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.profile);
    }
}

/// A tab.
pub struct Page {
    ws: WebSocket<MaybeTlsStream<TcpStream>>,
    id: u64,
}

impl Page {
    /// Calls a DevTools method and returns its result (panics on a protocol error).
    pub fn call(&mut self, method: &str, params: Value) -> Value {
        self.id += 1;
        let id = self.id;
        let msg = json!({"id": id, "method": method, "params": params});
        self.ws.send(Message::text(msg.to_string())).unwrap();
        loop {
            let m = self.ws.read().unwrap();
            let Ok(text) = m.to_text() else { continue };
            let v: Value = serde_json::from_str(text).unwrap_or(Value::Null);
            if v["id"].as_u64() == Some(id) {
                if let Some(e) = v.get("error") {
                    panic!("{method}: {e}");
                }
                return v["result"].clone();
            }
        }
    }

    /// Evaluates `expr` (awaiting a promise) and returns its value.
    pub fn eval(&mut self, expr: &str) -> Value {
        let r = self.call(
            "Runtime.evaluate",
            json!({"expression": expr, "returnByValue": true, "awaitPromise": true}),
        );
        if let Some(e) = r.get("exceptionDetails") {
            panic!("{expr}: {e}");
        }
        r["result"]["value"].clone()
    }

    /// Waits until `expr` is true (panics after `timeout`).
    pub fn wait_for(&mut self, expr: &str, timeout: Duration) {
        let t0 = Instant::now();
        while self.eval(expr) != Value::Bool(true) {
            if t0.elapsed() > timeout {
                panic!("timed out waiting for `{expr}`");
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Presses (`down`) or releases a key: `code` as `KeyR`, `key` as `r`, `vk` the
    /// Windows virtual key code.
    pub fn key(&mut self, code: &str, key: &str, vk: u32, down: bool) {
        self.call(
            "Input.dispatchKeyEvent",
            json!({
                "type": if down { "keyDown" } else { "keyUp" },
                "code": code, "key": key,
                "windowsVirtualKeyCode": vk, "nativeVirtualKeyCode": vk,
            }),
        );
    }

    /// A PNG of the viewport.
    pub fn screenshot(&mut self) -> Vec<u8> {
        use base64::Engine;
        let r = self.call("Page.captureScreenshot", json!({"format": "png"}));
        base64::engine::general_purpose::STANDARD
            .decode(r["data"].as_str().unwrap())
            .unwrap()
    }
}
