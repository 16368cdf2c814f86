//! `chasles dashboard` in a real browser: Debian's headless Chromium, driven through
//! chromedriver, against the host simulator (and, for the viewer, a URDF alone).
//!
//! - the page loads, the 3D view and the plots draw and change (pixels differ between
//!   two screenshots), the page's update counter advances;
//! - a jog button held down moves the arm, released it stops it (the device's
//!   velocities return to zero);
//! - the e-stop button latches the device's e-stop within 100 ms of the click;
//! - a device that goes away shows "disconnected" and, started again, comes back;
//! - without a device, the joint sliders drive the offline forward kinematics.
//!
//! The browser tests run one at a time (one Chromium on a 2-core machine); with no
//! browser they print SKIPPED, except in CI (`CI=true`), where they fail.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use chasles_host::emulator::{Emulator, EmulatorKind, EmulatorOptions};
use chasles_tests::browser::{browser_bins, distinct_colours, pixels_differing, Driver};
use chasles_tests::cli_harness::{root, scratch, sim_bin, ur5_urdf, Background, Chasles};
use chasles_tests::events::{numbers, Events};
use fantoccini::actions::{InputSource, MouseActions, PointerAction, MOUSE_BUTTON_LEFT};
use fantoccini::{Client, ClientBuilder, Locator};
use serde_json::Value;
use tokio::sync::Mutex;

/// One browser at a time.
static SERIAL: Mutex<()> = Mutex::const_new(());

/// Where the screenshots and figures of a run go.
fn out_dir() -> PathBuf {
    let d = root().join("target/dashboard-browser");
    std::fs::create_dir_all(&d).expect("output directory");
    d
}

fn sim_at(link: &std::path::Path) -> Emulator {
    let mut o = EmulatorOptions::default();
    o.kind = Some(EmulatorKind::Host);
    o.sim_bin = Some(sim_bin().to_path_buf());
    o.link = Some(link.to_path_buf());
    Emulator::start(&o).expect("chasles-sim starts")
}

/// `chasles dashboard <args> --listen 127.0.0.1:0`: the address it serves, and its
/// access token (in the page's address it prints: `http://ADDR/?token=HEX`).
fn dashboard(args: &[&str]) -> (Background, String, String) {
    let mut v = vec!["dashboard", "--listen", "127.0.0.1:0"];
    v.extend_from_slice(args);
    let mut bg = Chasles::new(v).spawn();
    let line = bg.first_line();
    let url = line
        .split_whitespace()
        .find(|w| w.starts_with("http://"))
        .unwrap_or_else(|| panic!("no address in the dashboard's first line: {line:?}"));
    let (addr, token) = url
        .strip_prefix("http://")
        .and_then(|r| r.split_once("/?token="))
        .unwrap_or_else(|| panic!("no token in the dashboard's address: {line:?}"));
    (bg, addr.to_owned(), token.to_owned())
}

/// The page's own `fetch` of a command, with the token from its address, as the page
/// sends it: the reply's JSON.
fn fetch_command(body: &str) -> String {
    format!(
        "return fetch('/api/command', {{method: 'POST', headers: {{'Content-Type': 'application/json', \
         'X-Chasles-Token': new URLSearchParams(location.search).get('token')}}, body: '{body}'}}).then(r => r.json())"
    )
}

async fn browser(driver: &Driver) -> Client {
    let mut b = ClientBuilder::new(hyper_util::client::legacy::connect::HttpConnector::new());
    b.capabilities(driver.capabilities());
    b.connect(&driver.url).await.expect("a Chromium session")
}

async fn js(c: &Client, script: &str) -> Value {
    c.execute(script, Vec::new())
        .await
        .unwrap_or_else(|e| panic!("{script}: {e}"))
}

/// The page's element `#id`.
async fn element(c: &Client, id: &str) -> fantoccini::elements::Element {
    c.find(Locator::Id(id))
        .await
        .unwrap_or_else(|e| panic!("#{id}: {e}"))
}

/// Clicks the page's element `#id`.
async fn click(c: &Client, id: &str) {
    element(c, id)
        .await
        .click()
        .await
        .unwrap_or_else(|e| panic!("click #{id}: {e}"));
}

/// The number the script returns.
async fn number(c: &Client, script: &str) -> f64 {
    let v = js(c, script).await;
    v.as_f64()
        .unwrap_or_else(|| panic!("{script}: not a number: {v}"))
}

async fn text(c: &Client, id: &str) -> String {
    element(c, id).await.text().await.unwrap_or_default()
}

/// Waits (up to `timeout`) until the script returns `true`.
async fn until(c: &Client, timeout: Duration, script: &str) {
    let t = Instant::now();
    loop {
        if js(c, script).await == Value::Bool(true) {
            return;
        }
        assert!(
            t.elapsed() < timeout,
            "not true within {timeout:?}: {script}"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// The page's log of commands and refusals, newest first.
async fn page_log(c: &Client) -> String {
    text(c, "log").await.replace('\n', " | ")
}

async fn element_png(c: &Client, id: &str) -> Vec<u8> {
    element(c, id)
        .await
        .screenshot()
        .await
        .unwrap_or_else(|e| panic!("screenshot of #{id}: {e}"))
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

fn flagged(v: &Value, flag: &str) -> bool {
    v["flags"]
        .as_array()
        .is_some_and(|a| a.iter().any(|f| f == flag))
}

#[tokio::test(flavor = "current_thread")]
async fn dashboard_drives_the_simulator_in_a_real_browser() {
    let Some(bins) = browser_bins() else { return };
    let _one = SERIAL.lock().await;
    // Built (if need be) before the clock starts.
    let _ = sim_bin();
    let t_all = Instant::now();
    let dir = scratch("dashboard-browser");
    let link = dir.join("port");
    let sim = sim_at(&link);
    let (_dash, addr, token) = dashboard(&["--port", link.to_str().unwrap()]);
    let events = Events::open(&addr, &token);
    let driver = Driver::start(&bins, &dir);
    let c = browser(&driver).await;

    // --- the page loads (at the address with the token) and the stream runs ---
    c.goto(&format!("http://{addr}/?token={token}"))
        .await
        .expect("page loads");
    until(&c, Duration::from_secs(10), "return document.getElementById('link').textContent === 'connected' && window.dashboard.seqSeen > 3").await;
    let note = text(&c, "view-note").await;
    assert!(note.is_empty(), "the 3D view did not start: {note}");
    // The server streams at >= 30 Hz (counted on the test's own event stream), and
    // the page's counter advances with it.
    let seq_a: u64 = text(&c, "seq").await.parse().expect("a counter");
    let t_a = Instant::now();
    tokio::time::sleep(Duration::from_millis(1000)).await;
    let (streamed, ticks) = events.count_states(t_a, t_a + Duration::from_millis(1000));
    let seq_b: u64 = text(&c, "seq").await.parse().expect("a counter");
    let page_hz = js(
        &c,
        "return Number(document.getElementById('rate').textContent)",
    )
    .await;
    // The sim sends telemetry every 20 ticks of 1 ms: 50 Hz. On a loaded machine it
    // misses ticks, and frames that arrive in a burst are merged (at most 60 states a
    // second go to the pages): at least 30 a second, or 3/4 of what the device sent.
    let frames = ticks / 20;
    eprintln!(
        "dashboard: {streamed} states streamed in a second, for {frames} telemetry frames ({ticks} device ticks); the page counts {page_hz} Hz"
    );
    let need = 30.min(usize::try_from(frames * 3 / 4).unwrap());
    assert!(
        streamed >= need,
        "{streamed} states streamed in a second for {frames} telemetry frames"
    );
    assert!(
        seq_b > seq_a + 10,
        "the page's update counter advanced only {seq_a} -> {seq_b} in a second"
    );
    // Plots with nothing to show say so (no pose move: no pose error), the others
    // draw; no legend entry overlaps another or the plot area.
    until(
        &c,
        Duration::from_secs(2),
        "const p = window.dashboard.plots; return p.pose.note !== null && p.pose.note !== undefined && p.q.note === null",
    )
    .await;
    let overlaps = js(
        &c,
        "const out = []; for (const [name, p] of Object.entries(window.dashboard.plots)) { \
           const b = p.legendBoxes || []; \
           if (b.length !== p.names.length) out.push(`${name}: ${b.length} legend entries for ${p.names.length} names`); \
           for (let i = 0; i < b.length; i++) { \
             if (b[i].y + b[i].h > p.plotTop) out.push(`${name}: ${b[i].name} over the plot`); \
             for (let j = i + 1; j < b.length; j++) { \
               const [a, c] = [b[i], b[j]]; \
               if (a.x < c.x + c.w && c.x < a.x + a.w && a.y < c.y + c.h && c.y < a.y + a.h) out.push(`${name}: ${a.name} over ${c.name}`); \
             } } } return out.join('; ')",
    )
    .await;
    assert_eq!(overlaps, Value::String(String::new()), "legends overlap");
    // The tool pose is printed.
    until(
        &c,
        Duration::from_secs(2),
        "return /^xyz -?\\d+\\.\\d{4} .* m · rpy .* rad$/.test(document.getElementById('state-tool').textContent)",
    )
    .await;
    let view_idle = element_png(&c, "view").await;
    let plots_idle = element_png(&c, "plots").await;
    assert!(distinct_colours(&view_idle) > 20, "the 3D view is blank");

    // --- a held jog button moves the arm; releasing it stops it ---
    let before = events
        .wait_state(Instant::now(), Duration::from_secs(2), |_| true)
        .expect("telemetry");
    let q0 = numbers(&before.1["positions"]);
    let jog = c.find(Locator::Id("jogpZ")).await.expect("+Z jog button");
    let press = MouseActions::new("mouse".into())
        .then(PointerAction::MoveToElement {
            element: jog.clone(),
            duration: None,
            x: 0.0,
            y: 0.0,
        })
        .then(PointerAction::Down {
            button: MOUSE_BUTTON_LEFT,
        });
    let pressed_at = Instant::now();
    c.perform_actions(press)
        .await
        .expect("press the jog button");
    let Some(moving) = events.wait_state(pressed_at, Duration::from_secs(2), |v| {
        v["mode"] == "Jog" && max_abs(&numbers(&v["velocities"])) > 1e-3
    }) else {
        panic!(
            "the device does not jog while the button is held; the page's log: {}",
            page_log(&c).await
        )
    };
    eprintln!(
        "dashboard: jog seen moving {:.0} ms after the press",
        moving.0.duration_since(pressed_at).as_secs_f64() * 1e3
    );
    // Held for a second: renewed by the page, the jog goes on past its 400 ms lease.
    tokio::time::sleep(Duration::from_millis(1000)).await;
    let held = events.latest_state().expect("telemetry while held");
    if held.1["mode"] != "Jog" {
        panic!(
            "the jog stopped while the button was held (mode {}); the page's log: {}",
            held.1["mode"],
            page_log(&c).await
        );
    }
    let q1 = numbers(&held.1["positions"]);
    let moved = q0
        .iter()
        .zip(&q1)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        moved > 0.01,
        "the joints moved only {moved} rad in a held jog"
    );
    let view_moving = element_png(&c, "view").await;
    let plots_moving = element_png(&c, "plots").await;
    let shot = c.screenshot().await.expect("page screenshot");
    std::fs::write(out_dir().join("dashboard.png"), &shot).expect("write the screenshot");
    let release = MouseActions::new("mouse".into()).then(PointerAction::Up {
        button: MOUSE_BUTTON_LEFT,
    });
    let released_at = Instant::now();
    c.perform_actions(release)
        .await
        .expect("release the jog button");
    let stopped = events
        .wait_state(released_at, Duration::from_secs(3), |v| {
            v["mode"] != "Jog" && max_abs(&numbers(&v["velocities"])) == 0.0
        })
        .expect("the arm stops when the button is released");
    eprintln!(
        "dashboard: velocities zero {:.0} ms after the release (mode {})",
        stopped.0.duration_since(released_at).as_secs_f64() * 1e3,
        stopped.1["mode"]
    );
    let dv = pixels_differing(&view_idle, &view_moving).expect("same-size 3D screenshots");
    let dp = pixels_differing(&plots_idle, &plots_moving).expect("same-size plot screenshots");
    eprintln!("dashboard: {dv} pixels of the 3D view and {dp} of the plots changed");
    assert!(dv > 200, "the 3D view did not change ({dv} pixels)");
    assert!(dp > 200, "the plots did not change ({dp} pixels)");

    // --- a joint move from the form, then the e-stop button ---
    js(
        &c,
        "document.getElementById('move-q0').value = '1.5'; return true",
    )
    .await;
    click(&c, "move-go").await;
    let started = Instant::now();
    events
        .wait_state(started, Duration::from_secs(2), |v| {
            v["mode"] == "JointMove" && max_abs(&numbers(&v["velocities"])) > 0.05
        })
        .expect("the joint move from the form runs");
    let lt0 = js(&c, "return JSON.stringify(window.dashboard.longTasks)").await;
    tokio::time::sleep(Duration::from_millis(1000)).await;
    let lt1 = js(&c, "return JSON.stringify(window.dashboard.longTasks)").await;
    eprintln!("dashboard: long tasks {lt0} -> {lt1} over a quiet second of the move");
    let button = c.find(Locator::Id("estop")).await.expect("e-stop button");
    let clicked = Instant::now();
    button.click().await.expect("click e-stop");
    eprintln!(
        "dashboard: the WebDriver click took {:.0} ms; page long tasks so far: {}",
        clicked.elapsed().as_secs_f64() * 1e3,
        js(&c, "return JSON.stringify(window.dashboard.longTasks)").await
    );
    let latched = events
        .wait_state(
            clicked - Duration::from_millis(50),
            Duration::from_secs(2),
            |v| flagged(v, "estop_latched"),
        )
        .expect("the device reports the e-stop latched");
    assert_eq!(
        max_abs(&numbers(&latched.1["velocities"])),
        0.0,
        "{}",
        latched.1
    );
    assert_eq!(latched.1["fault"], "EStop", "{}", latched.1);
    // The header turns red and says so (not a green "connected").
    until(
        &c,
        Duration::from_secs(2),
        "const b = document.getElementById('link'); \
         return b.classList.contains('estop') && /E-STOP LATCHED/.test(b.textContent) \
           && getComputedStyle(document.querySelector('header')).backgroundColor === 'rgb(161, 29, 29)'",
    )
    .await;
    until(
        &c,
        Duration::from_secs(2),
        "return window.dashboard.estopLatencyMs !== null && window.dashboard.estopAckMs !== null",
    )
    .await;
    let page_ms = number(&c, "return window.dashboard.estopLatencyMs").await;
    let ack_ms = number(&c, "return window.dashboard.estopAckMs").await;
    let outside_ms = latched.0.saturating_duration_since(clicked).as_secs_f64() * 1e3;
    eprintln!(
        "dashboard: e-stop click -> device's telemetry shows it latched, in the page: {page_ms:.1} ms \
         (reply to the page's command {ack_ms:.1} ms; WebDriver click sent -> the test's own event stream: {outside_ms:.1} ms)"
    );
    assert!(
        page_ms <= 100.0,
        "e-stop took {page_ms:.1} ms from the click to latched telemetry"
    );
    std::fs::write(
        out_dir().join("estop.txt"),
        format!("estop_click_to_latched_telemetry_ms {page_ms:.1}\nestop_command_reply_ms {ack_ms:.1}\n"),
    )
    .expect("write the figures");
    // The page shows the device's refusal of a move while e-stopped.
    click(&c, "move-go").await;
    until(
        &c,
        Duration::from_secs(2),
        "return /faulted: e-stop/.test(document.getElementById('refusal').textContent)",
    )
    .await;
    // Space is the keyboard shortcut (the e-stop is latched already: it is acknowledged again).
    js(&c, "window.dashboard.estopAckMs = null; return true").await;
    c.find(Locator::Css("body"))
        .await
        .expect("body")
        .send_keys(" ")
        .await
        .expect("press Space");
    until(
        &c,
        Duration::from_secs(2),
        "return window.dashboard.estopAckMs !== null",
    )
    .await;
    click(&c, "clear").await;
    events
        .wait_state(Instant::now(), Duration::from_secs(2), |v| {
            !flagged(v, "estop_latched") && v["fault"].is_null()
        })
        .expect("clear releases the e-stop");
    until(
        &c,
        Duration::from_secs(2),
        "const b = document.getElementById('link'); \
         return b.textContent === 'connected' && b.classList.contains('ok') \
           && getComputedStyle(document.querySelector('header')).backgroundColor !== 'rgb(161, 29, 29)'",
    )
    .await;

    // --- a page opened with the arm away from zero: its joint move form starts at the
    // arm's position (one click on "move" must not send it to all zeros) ---
    c.refresh().await.expect("reload the page");
    until(&c, Duration::from_secs(10), "return document.getElementById('link').textContent === 'connected' && window.dashboard.seqSeen > 3").await;
    let form = js(
        &c,
        "return window.dashboard.names.map((_, i) => Number(document.getElementById(`move-q${i}`).value))",
    )
    .await;
    let now = js(&c, "return window.dashboard.latest.positions").await;
    let (form, now) = (numbers(&form), numbers(&now));
    assert_eq!(form.len(), now.len(), "{form:?} {now:?}");
    assert!(max_abs(&now) > 0.01, "the arm is at zero: {now:?}");
    for (f, q) in form.iter().zip(&now) {
        assert!(
            (f - q).abs() < 1e-3,
            "the form starts at {form:?}, the arm is at {now:?}"
        );
    }

    // --- the device goes away and comes back ---
    sim.stop();
    until(
        &c,
        Duration::from_secs(5),
        "return document.getElementById('link').textContent === 'disconnected'",
    )
    .await;
    let refused = js(&c, &fetch_command(r#"{"type":"stop"}"#)).await;
    assert!(
        refused["error"]
            .as_str()
            .is_some_and(|s| s.contains("disconnected")),
        "{refused}"
    );
    // The same request without the token, from the page: refused by the server.
    let status = js(&c, "return fetch('/api/command', {method: 'POST', headers: {'Content-Type': 'application/json'}, body: '{\"type\":\"stop\"}'}).then(r => r.status)").await;
    assert_eq!(status, 403);
    let sim2 = sim_at(&link);
    until(
        &c,
        Duration::from_secs(10),
        "return document.getElementById('link').textContent === 'connected'",
    )
    .await;
    let seq_c: u64 = text(&c, "seq").await.parse().expect("a counter");
    tokio::time::sleep(Duration::from_millis(300)).await;
    let seq_d: u64 = text(&c, "seq").await.parse().expect("a counter");
    assert!(
        seq_d > seq_c + 3,
        "no updates after the device came back ({seq_c} -> {seq_d})"
    );
    let links = events.links();
    assert!(
        links.windows(2).any(|w| w == [false, true]),
        "link messages: {links:?}"
    );

    c.close().await.expect("close the browser");
    sim2.stop();
    eprintln!(
        "dashboard: browser test took {:.1} s",
        t_all.elapsed().as_secs_f64()
    );
}

#[tokio::test(flavor = "current_thread")]
async fn viewer_sliders_drive_offline_fk_without_a_device() {
    let Some(bins) = browser_bins() else { return };
    let _one = SERIAL.lock().await;
    let dir = scratch("dashboard-viewer");
    let urdf = ur5_urdf();
    let (_dash, addr, token) = dashboard(&[
        "--urdf",
        urdf.to_str().unwrap(),
        "--base",
        "base_link",
        "--tip",
        "tool0",
    ]);
    let events = Events::open(&addr, &token);
    let driver = Driver::start(&bins, &dir);
    let c = browser(&driver).await;
    c.goto(&format!("http://{addr}/?token={token}"))
        .await
        .expect("page loads");
    until(
        &c,
        Duration::from_secs(10),
        "return window.dashboard.source === 'viewer' && window.dashboard.seqSeen > 2",
    )
    .await;
    let view_a = element_png(&c, "view").await;
    // Drag the second joint's slider: the server's FK moves the tool.
    let since = Instant::now();
    // (The slider snaps the value to its step; the page sends what it shows.)
    let set = js(&c, "const s = document.getElementById('slider1'); s.value = '-1.2'; s.dispatchEvent(new Event('input')); return Number(s.value)").await.as_f64().expect("the slider's value");
    assert!((set + 1.2).abs() < 0.01, "slider at {set}");
    let (_, moved) = events
        .wait_state(since, Duration::from_secs(3), |v| {
            numbers(&v["positions"])
                .get(1)
                .is_some_and(|q| (q - set).abs() < 1e-12)
        })
        .expect("the slider's value reaches the server");
    // Offline FK of the bundled UR5 at that configuration, from the CLI.
    let q = numbers(&moved["positions"]);
    let qs: Vec<String> = q.iter().map(|x| x.to_string()).collect();
    let fk = Chasles::new([
        "fk",
        "--urdf",
        urdf.to_str().unwrap(),
        "--base",
        "base_link",
        "--tip",
        "tool0",
        "--q",
        &qs.join(","),
        "--json",
    ])
    .run()
    .json();
    let tool = numbers(&moved["frames"]["tool"]);
    for (i, row) in fk["pose"]
        .as_array()
        .expect("pose rows")
        .iter()
        .take(3)
        .enumerate()
    {
        let want = row[3].as_f64().expect("a number");
        // Column-major 4x4: the translation is at 12, 13, 14.
        assert!(
            (tool[12 + i] - want).abs() < 1e-9,
            "tool {i}: {} vs fk {want}",
            tool[12 + i]
        );
    }
    let radii = numbers(&moved["frames"]["ellipsoid"]["radii"]);
    assert_eq!(radii.len(), 3);
    assert!(
        radii.iter().all(|r| *r >= 0.0) && max_abs(&radii) > 0.01,
        "{radii:?}"
    );
    tokio::time::sleep(Duration::from_millis(200)).await;
    let view_b = element_png(&c, "view").await;
    let d = pixels_differing(&view_a, &view_b).expect("same-size screenshots");
    assert!(
        d > 200,
        "the 3D view did not follow the slider ({d} pixels)"
    );
    // Device commands are refused, and the page says why.
    let r = js(&c, &fetch_command(r#"{"type":"clear"}"#)).await;
    assert_eq!(r["ok"], false);
    assert!(
        r["error"].as_str().is_some_and(|e| e.contains("no device")),
        "{r}"
    );
    let shot = c.screenshot().await.expect("page screenshot");
    std::fs::write(out_dir().join("viewer.png"), &shot).expect("write the screenshot");
    c.close().await.expect("close the browser");
}
