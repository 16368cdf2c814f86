//! The dashboard's event stream read by the test itself (`GET /events`), to see what
//! the device reported independently of the page: each message with when it arrived.

use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use serde_json::Value;

/// Messages of one event stream, as they come; the reader stops when dropped.
pub struct Events {
    seen: Arc<Mutex<Vec<(Instant, Value)>>>,
    stop: Arc<AtomicBool>,
}

impl Drop for Events {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
    }
}

impl Events {
    /// Subscribes to the dashboard at `addr` (`127.0.0.1:PORT`) with its access
    /// `token`.
    ///
    /// # Panics
    /// When the stream cannot be opened.
    #[must_use]
    pub fn open(addr: &str, token: &str) -> Self {
        let mut s = TcpStream::connect(addr).unwrap_or_else(|e| panic!("connect {addr}: {e}"));
        write!(
            s,
            "GET /events?token={token} HTTP/1.1\r\nHost: {addr}\r\n\r\n"
        )
        .expect("request");
        s.set_read_timeout(Some(Duration::from_millis(200)))
            .expect("timeout");
        let seen = Arc::new(Mutex::new(Vec::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let (seen2, stop2) = (seen.clone(), stop.clone());
        std::thread::spawn(move || {
            let mut r = BufReader::new(s);
            let mut line = String::new();
            while !stop2.load(Ordering::SeqCst) {
                line.clear();
                match r.read_line(&mut line) {
                    Ok(0) => return,
                    Ok(_) => {}
                    Err(e)
                        if matches!(
                            e.kind(),
                            std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                        ) =>
                    {
                        continue
                    }
                    Err(_) => return,
                }
                if let Some(data) = line.trim_end().strip_prefix("data: ") {
                    if let Ok(v) = serde_json::from_str::<Value>(data) {
                        if let Ok(mut l) = seen2.lock() {
                            l.push((Instant::now(), v));
                        }
                    }
                }
            }
        });
        Self { seen, stop }
    }

    /// The link messages so far (`connected` of each), in order.
    #[must_use]
    pub fn links(&self) -> Vec<bool> {
        self.seen
            .lock()
            .map(|l| {
                l.iter()
                    .filter(|(_, v)| v["type"] == "link")
                    .filter_map(|(_, v)| v["connected"].as_bool())
                    .collect()
            })
            .unwrap_or_default()
    }

    /// The first state after `since` that satisfies `pred` (looked at under the lock,
    /// only the hit is copied: the stream runs at 50 Hz and the test polls often).
    #[must_use]
    pub fn find_state(
        &self,
        since: Instant,
        pred: impl Fn(&Value) -> bool,
    ) -> Option<(Instant, Value)> {
        let l = self.seen.lock().ok()?;
        let start = l.partition_point(|(t, _)| *t < since);
        l.get(start..)?
            .iter()
            .find(|(_, v)| v["type"] == "state" && pred(v))
            .cloned()
    }

    /// How many states arrived in `[from, to)`, and the device ticks they span.
    #[must_use]
    pub fn count_states(&self, from: Instant, to: Instant) -> (usize, u64) {
        self.seen.lock().map_or((0, 0), |l| {
            let ticks: Vec<u64> = l
                .iter()
                .filter(|(t, v)| *t >= from && *t < to && v["type"] == "state")
                .filter_map(|(_, v)| v["tick"].as_u64())
                .collect();
            let span = match (ticks.first(), ticks.last()) {
                (Some(a), Some(b)) => b.saturating_sub(*a),
                _ => 0,
            };
            (ticks.len(), span)
        })
    }

    /// The newest state.
    #[must_use]
    pub fn latest_state(&self) -> Option<(Instant, Value)> {
        let l = self.seen.lock().ok()?;
        l.iter().rev().find(|(_, v)| v["type"] == "state").cloned()
    }

    /// Waits up to `timeout` for a state after `since` that satisfies `pred`.
    #[must_use]
    pub fn wait_state(
        &self,
        since: Instant,
        timeout: Duration,
        pred: impl Fn(&Value) -> bool,
    ) -> Option<(Instant, Value)> {
        let end = Instant::now() + timeout;
        loop {
            if let Some(hit) = self.find_state(since, &pred) {
                return Some(hit);
            }
            if Instant::now() >= end {
                return None;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

/// The numbers of a JSON array (empty when it is not one).
#[must_use]
pub fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .map(|a| a.iter().filter_map(Value::as_f64).collect())
        .unwrap_or_default()
}
