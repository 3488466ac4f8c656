//! Screenshot of a running station (or replay) page in headless Chromium:
//! `cargo run -p heavylift-station --example screenshot -- URL OUT.png [WIDTH HEIGHT] [JS]`.
//! The optional JavaScript runs once the page has its first state (e.g. to drive it).

#[path = "../tests/common/cdp.rs"]
mod cdp;

use std::time::Duration;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let url = a
        .get(1)
        .cloned()
        .unwrap_or_else(|| "http://127.0.0.1:8080/".into());
    let out = a.get(2).cloned().unwrap_or_else(|| "station.png".into());
    let w: u32 = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(1600);
    let h: u32 = a.get(4).and_then(|s| s.parse().ok()).unwrap_or(1000);
    let exe = cdp::find_chromium().expect("no Chromium found (set HEAVYLIFT_CHROMIUM)");
    let b = cdp::Browser::launch(
        &exe,
        std::env::temp_dir().join("heavylift-shot-profile"),
        w,
        h,
    )
    .expect("Chromium");
    let mut p = b.new_page();
    p.call("Page.enable", serde_json::json!({}));
    p.call("Page.navigate", serde_json::json!({"url": url}));
    p.wait_for(
        "!!(window.heavylift && window.heavylift.state)",
        Duration::from_secs(30),
    );
    if let Some(js) = a.get(5) {
        p.eval(js);
    }
    std::thread::sleep(Duration::from_millis(1500));
    std::fs::write(&out, p.screenshot()).expect("write");
    eprintln!("wrote {out}");
}
