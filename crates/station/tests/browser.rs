//! The page in headless Chromium, driven over the DevTools protocol: it loads, the held
//! key pushes the payload up into the wing in the force-impact scenario (checked through
//! `/api/state`), the force chart fills, a fake gamepad (`navigator.getGamepads`) moves
//! the arm, and a screenshot is saved under the test output
//! (`target/tmp/station-browser/station.png`).
//!
//! Needs Chromium (Debian's `chromium`; `.ci/run` installs it). Without one the test says
//! so and passes, unless `HEAVYLIFT_REQUIRE_BROWSER=1` (set by `.ci/run`), which makes a
//! missing browser a failure.

mod common;

#[path = "common/cdp.rs"]
mod cdp;

use std::time::Duration;

use common::{http, pos, state, station, temp_dir, wait_for};
use heavylift_station::ScenarioName;
use serde_json::json;

/// The fake gamepad: `window.__pads` is what `navigator.getGamepads()` returns.
const FAKE_GAMEPAD: &str = r#"
window.__pads = [null];
Object.defineProperty(Navigator.prototype, "getGamepads", {
  value: function () { return window.__pads; }, configurable: true,
});
window.__pad = (axes, pressedValues) => {
  const buttons = [];
  for (let i = 0; i < 17; i++) {
    const v = pressedValues[i] || 0;
    buttons.push({ pressed: v > 0.5, touched: v > 0, value: v });
  }
  window.__pads = [{ id: "heavylift test pad", index: 0, connected: true, mapping: "standard",
                     timestamp: performance.now(), axes, buttons }];
};
"#;

#[test]
fn the_page_drives_the_force_impact_and_a_gamepad_moves_the_arm() {
    let Some(exe) = cdp::find_chromium() else {
        if std::env::var_os("HEAVYLIFT_REQUIRE_BROWSER").is_some() {
            panic!("HEAVYLIFT_REQUIRE_BROWSER is set but no Chromium was found (install Debian's `chromium`, or set HEAVYLIFT_CHROMIUM)");
        }
        eprintln!("browser test skipped: no Chromium found (set HEAVYLIFT_REQUIRE_BROWSER=1 to make this a failure)");
        return;
    };
    let t0 = std::time::Instant::now();
    let phase = |w: &str| eprintln!("{:6.2} s  {w}", t0.elapsed().as_secs_f64());
    let out = temp_dir("station-browser");
    let s = station(ScenarioName::ForceImpact, Some(out.join("recordings")));
    let a = s.addr;
    let browser =
        cdp::Browser::launch(&exe, out.join("profile"), 1200, 800).expect("Chromium starts");
    phase("browser up");
    let mut page = browser.new_page();
    page.call("Page.enable", json!({}));
    page.call(
        "Page.addScriptToEvaluateOnNewDocument",
        json!({"source": FAKE_GAMEPAD}),
    );
    page.call("Page.navigate", json!({"url": format!("http://{a}/")}));
    page.wait_for(
        "!!(window.heavylift && window.heavylift.scene && window.heavylift.state)",
        Duration::from_secs(60),
    );
    phase("page loaded");
    assert_eq!(
        page.eval("window.heavylift.scene.scene.scenario"),
        "force-impact"
    );
    assert_eq!(
        page.eval("document.getElementById('mode').textContent"),
        "insertion"
    );
    // After the start's tare (100 samples), hold R: "up" on the handle, 100 N.
    wait_for(a, Duration::from_secs(60), "the tare", |v| {
        v["t_s"].as_f64().unwrap() > 0.3
    });
    page.call("Runtime.evaluate", json!({"expression": "window.focus()"}));
    page.key("KeyR", "r", 82, true);
    let hit = wait_for(a, Duration::from_secs(60), "both lugs on the wing", |v| {
        v["status"]["inserted"] == true
    });
    phase("lugs on the wing");
    assert!(hit["contact_count"].as_u64().unwrap() > 0);
    assert!(
        hit["status"]["peak_contact_force_n"].as_f64().unwrap() > 50.0,
        "{}",
        hit["status"]
    );
    // The force chart has the contact force in it.
    page.wait_for(
        "window.heavylift.charts.contact.series[0].v.length > 20 && \
         Math.max(...window.heavylift.charts.contact.series[0].v) > 100",
        Duration::from_secs(60),
    );
    phase("chart filled");
    page.key("KeyR", "r", 82, false);
    // Position mode (key M), then the fake gamepad's left trigger: down.
    page.key("KeyM", "m", 77, true);
    page.key("KeyM", "m", 77, false);
    wait_for(a, Duration::from_secs(60), "position mode", |v| {
        v["mode"] == "position"
    });
    phase("position mode");
    let z0 = pos(&state(a)["endpoint_pose"], 2);
    page.eval("window.__pad([0, 0, 0, 0], {6: 1.0})");
    assert_eq!(page.eval("window.heavylift.sent > 0"), true);
    let down = wait_for(
        a,
        Duration::from_secs(60),
        "the gamepad to lower the arm 5 mm",
        |v| z0 - pos(&v["endpoint_pose"], 2) > 0.005,
    );
    assert!(down["joystick_twist_base"][2].as_f64().unwrap() < 0.0);
    assert!(page
        .eval("document.getElementById('in-pad').textContent")
        .as_str()
        .unwrap()
        .contains("heavylift test pad"));
    phase("gamepad moved the arm");
    page.eval("window.__pad([0, 0, 0, 0], {})");
    std::thread::sleep(Duration::from_millis(300));
    let png = page.screenshot();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let shot = out.join("station.png");
    std::fs::write(&shot, &png).unwrap();
    eprintln!("screenshot: {}", shot.display());
    // The page's E-STOP button brakes.
    page.eval("document.getElementById('b-estop').click()");
    wait_for(a, Duration::from_secs(60), "the e-stop", |v| {
        v["supervisor"]["estop"] == true
    });
    // The page shows the stop in words.
    wait_for(a, Duration::from_secs(60), "the braked state", |v| {
        v["supervisor"]["safe_state"] == "braked"
    });
    std::thread::sleep(Duration::from_millis(300));
    let shown = page.eval("document.getElementById('words').textContent");
    assert!(
        shown
            .as_str()
            .unwrap_or_default()
            .starts_with("E-STOP (category 0)"),
        "the page shows {shown}"
    );
    let (code, _) = http(a, "POST", "/api/input", r#"{"acknowledge": true}"#);
    assert_eq!(code, 202);
    wait_for(a, Duration::from_secs(60), "the restart", |v| {
        v["supervisor"]["safe_state"] == "normal"
    });
    phase("e-stop");
    // The protective-stop button (category 2) holds with power; the page's state line says so.
    page.eval("document.getElementById('b-stop2').click()");
    wait_for(a, Duration::from_secs(60), "the protective stop", |v| {
        v["supervisor"]["safe_state"] == "holding"
    });
    std::thread::sleep(Duration::from_millis(300));
    let shown = page.eval("document.getElementById('safe-state').textContent");
    assert!(
        shown.as_str().unwrap_or_default().starts_with("holding"),
        "the page shows {shown}"
    );
    let png = page.screenshot();
    std::fs::write(out.join("station-protective-stop.png"), &png).unwrap();
    page.eval("document.getElementById('b-ack').click()");
    wait_for(a, Duration::from_secs(60), "the restart", |v| {
        v["supervisor"]["safe_state"] == "normal"
    });
    phase("protective stop");
    eprintln!(
        "page frames rendered: {}",
        page.eval("window.heavylift.frames")
    );
    drop(page);
    drop(browser);
    s.shutdown();
}
