//! The dashboard's access token, from another process than the dashboard (this test,
//! over raw TCP: what another account on the machine can do, since loopback TCP says
//! nothing about who connects). `chasles dashboard` prints its page's address with a
//! per-launch token; without it, or with a wrong one, every request is refused with
//! 403 — commands (starting a move, clearing a latched e-stop), the event stream, the
//! page and its scripts — and the device is left as it was. With it, all works.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use chasles_tests::cli_harness::{serve, start_sim, Background, Chasles};
use chasles_tests::events::{numbers, Events};
use serde_json::Value;

/// `chasles dashboard --port PORT --listen 127.0.0.1:0`: the address it serves and the
/// token in the page's address it prints (`None` when it prints none).
fn dashboard(port: &str) -> (Background, String, Option<String>) {
    let mut bg = Chasles::new(["dashboard", "--listen", "127.0.0.1:0", "--port", port]).spawn();
    let line = bg.first_line();
    let url = line
        .split_whitespace()
        .find(|w| w.starts_with("http://"))
        .unwrap_or_else(|| panic!("no address in the dashboard's first line: {line:?}"));
    let rest = url.strip_prefix("http://").unwrap_or_default();
    let (addr, query) = rest.split_once('/').unwrap_or((rest, ""));
    let token = query.strip_prefix("?token=").map(str::to_owned);
    (bg, addr.to_owned(), token)
}

/// One HTTP request on its own connection: the status and the body.
fn request(
    addr: &str,
    method: &str,
    target: &str,
    headers: &[(&str, &str)],
    body: &str,
) -> (u16, String) {
    let mut s = TcpStream::connect(addr).unwrap_or_else(|e| panic!("connect {addr}: {e}"));
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let mut req = format!("{method} {target} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n");
    for (k, v) in headers {
        req.push_str(&format!("{k}: {v}\r\n"));
    }
    if !body.is_empty() {
        req.push_str(&format!(
            "Content-Type: application/json\r\nContent-Length: {}\r\n",
            body.len()
        ));
    }
    req.push_str("\r\n");
    req.push_str(body);
    s.write_all(req.as_bytes()).unwrap();
    let mut out = Vec::new();
    // An event stream does not end: what came within the timeout is enough.
    let _ = s.read_to_end(&mut out);
    let text = String::from_utf8_lossy(&out).into_owned();
    let status = text
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or_else(|| panic!("{method} {target}: no status in {text:?}"));
    let body = text
        .split_once("\r\n\r\n")
        .map(|(_, b)| b.to_owned())
        .unwrap_or_default();
    (status, body)
}

fn post(addr: &str, target: &str, headers: &[(&str, &str)], command: &str) -> (u16, String) {
    request(addr, "POST", target, headers, command)
}

fn flagged(v: &Value, flag: &str) -> bool {
    v["flags"]
        .as_array()
        .is_some_and(|a| a.iter().any(|f| f == flag))
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

const MOVE: &str = r#"{"type":"move_joints","q":[1.5,0,0,0,0,0],"speed":1,"accel":1}"#;
const CLEAR: &str = r#"{"type":"clear"}"#;

#[test]
fn without_the_token_nothing_is_served_and_the_arm_is_left_alone() {
    let sim = start_sim();
    let (_dash, addr, token) = dashboard(sim.port());
    let wrong = "0".repeat(64);
    let forged = [
        vec![],
        vec![("X-Chasles-Token", wrong.as_str())],
        vec![("X-Chasles-Token", "")],
    ];

    // A full-speed move without the token, with a wrong one, or one in the query:
    // refused, and the arm does not move.
    for h in &forged {
        let (status, body) = post(&addr, "/api/command", h, MOVE);
        assert_eq!(
            status, 403,
            "a move with {h:?} was answered {status}: {body}"
        );
    }
    let (status, _) = post(&addr, &format!("/api/command?token={wrong}"), &[], MOVE);
    assert_eq!(status, 403);

    // What the page and the stream need is refused alike.
    for target in [
        "/",
        "/index.html",
        "/app.js",
        "/vendor/three.module.min.js",
        "/events",
        &format!("/?token={wrong}"),
        &format!("/events?token={wrong}"),
        "/?token=",
    ] {
        let (status, body) = request(&addr, "GET", target, &[], "");
        assert_eq!(status, 403, "GET {target}: {status} {body}");
        assert!(body.contains("access token"), "GET {target}: {body}");
    }

    let token = token.expect("the dashboard's address carries an access token (?token=)");
    assert!(token.len() >= 32, "{token}: fewer than 128 bits");
    assert!(token.bytes().all(|b| b.is_ascii_hexdigit()), "{token}");
    let with = [("X-Chasles-Token", token.as_str())];
    let events = Events::open(&addr, &token);
    let idle = events
        .wait_state(Instant::now(), Duration::from_secs(5), |_| true)
        .expect("telemetry through the token's event stream");
    assert_ne!(idle.1["mode"], "JointMove", "{}", idle.1);
    std::thread::sleep(Duration::from_millis(300));
    let still = events.latest_state().expect("telemetry");
    assert_ne!(still.1["mode"], "JointMove", "{}", still.1);
    assert_eq!(
        max_abs(&numbers(&still.1["velocities"])),
        0.0,
        "{}",
        still.1
    );

    // The operator latches the e-stop (with the token).
    let (status, body) = post(&addr, "/api/command", &with, r#"{"type":"estop"}"#);
    assert_eq!(status, 200, "{body}");
    events
        .wait_state(Instant::now(), Duration::from_secs(2), |v| {
            flagged(v, "estop_latched")
        })
        .expect("the e-stop latches");
    // Another account's clear, without the token or with a wrong one: refused, and the
    // e-stop stays latched.
    for h in &forged {
        let (status, body) = post(&addr, "/api/command", h, CLEAR);
        assert_eq!(
            status, 403,
            "a clear with {h:?} was answered {status}: {body}"
        );
    }
    let after = Instant::now();
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        events
            .find_state(after, |v| !flagged(v, "estop_latched"))
            .is_none(),
        "the e-stop was released by a request without the token"
    );
    assert!(events.latest_state().is_some_and(|s| s.0 > after));

    // With the token: the page, its files, the clear and the move all work.
    let (status, page) = request(&addr, "GET", &format!("/?token={token}"), &[], "");
    assert_eq!(status, 200);
    assert!(page.contains(&format!("app.js?token={token}")), "{page}");
    let (status, _) = request(&addr, "GET", &format!("/app.js?token={token}"), &[], "");
    assert_eq!(status, 200);
    let (status, _) = request(&addr, "GET", "/style.css", &with, "");
    assert_eq!(status, 200);
    let (status, body) = post(&addr, "/api/command", &with, CLEAR);
    assert_eq!(status, 200, "{body}");
    events
        .wait_state(Instant::now(), Duration::from_secs(2), |v| {
            !flagged(v, "estop_latched") && v["fault"].is_null()
        })
        .expect("the clear with the token releases the e-stop");
    // (Moves and clears are rate-limited to one per 250 ms.)
    std::thread::sleep(Duration::from_millis(300));
    let (status, body) = post(&addr, "/api/command", &with, MOVE);
    assert_eq!(status, 200, "{body}");
    events
        .wait_state(Instant::now(), Duration::from_secs(2), |v| {
            v["mode"] == "JointMove"
        })
        .expect("the move with the token runs");
    let (status, body) = post(&addr, "/api/command", &with, r#"{"type":"estop"}"#);
    assert_eq!(status, 200, "{body}");
    sim.stop();
}

/// A jog held on the page (its renewal every 100 ms) that someone stops from another
/// session: the page's renewals are refused, the arm comes to rest and stays there
/// while the button is still held; released and pressed again, it jogs. Before, the
/// next renewal started the jog again within 100 ms, for as long as it was held.
#[test]
fn a_held_jog_someone_else_stops_stays_stopped_until_pressed_again() {
    let sim = start_sim();
    let (_broker, socket) = serve(sim.port(), "dashboard-jog");
    let device = format!("unix:{socket}");
    let (_dash, addr, token) = dashboard(&device);
    let token = token.expect("a token");
    let with = [("X-Chasles-Token", token.as_str())];
    let events = Events::open(&addr, &token);
    const JOG: &str = r#"{"type":"jog","frame":"base","twist":[0.02,0,0,0,0,0]}"#;
    let hold = |ms: u64| -> Vec<String> {
        let mut bodies = Vec::new();
        let t = Instant::now();
        while t.elapsed() < Duration::from_millis(ms) {
            let (status, body) = post(&addr, "/api/command", &with, JOG);
            assert_eq!(status, 200, "{body}");
            bodies.push(body);
            std::thread::sleep(Duration::from_millis(100));
        }
        bodies
    };
    let held = hold(500);
    assert!(held.iter().all(|b| b.contains("\"ok\":true")), "{held:?}");
    events
        .wait_state(Instant::now(), Duration::from_secs(2), |v| {
            v["mode"] == "Jog"
        })
        .expect("the held jog moves");
    // Another terminal stops the arm; the button stays down for 1.5 s more.
    Chasles::on(&device, &["stop"]).run().ok();
    let stopped = Instant::now();
    let after = hold(1500);
    assert!(
        after.iter().all(|b| b.contains("was stopped")),
        "a renewal after the stop was taken: {after:?}"
    );
    let rest = events
        .wait_state(stopped, Duration::from_secs(2), |v| {
            v["mode"] == "Hold" && max_abs(&numbers(&v["velocities"])) == 0.0
        })
        .expect("the arm comes to rest");
    assert!(
        events.find_state(rest.0, |v| v["mode"] == "Jog").is_none(),
        "the arm jogged again after the stop while the button was held"
    );
    // Released (no renewal for longer than the page's keep-alive), pressed again.
    std::thread::sleep(Duration::from_millis(600));
    let again = hold(300);
    assert!(again[0].contains("\"ok\":true"), "{again:?}");
    events
        .wait_state(
            Instant::now() - Duration::from_millis(300),
            Duration::from_secs(2),
            |v| v["mode"] == "Jog",
        )
        .expect("a new press jogs");
    sim.stop();
}
