//! The server's rate limit on the page's commands. A page (or a script posting to the
//! server) cannot flood the device: each kind of command has a shortest interval, and
//! a command that comes sooner is refused and says so. The e-stop and stop are never
//! limited: stopping must always get through.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use super::protocol::PageCommand;

/// The shortest interval between two commands of `cmd`'s kind; `None`: unlimited.
#[must_use]
pub fn min_interval(cmd: &PageCommand) -> Option<Duration> {
    match cmd {
        PageCommand::Estop {} | PageCommand::Stop {} => None,
        // Renewals come every 100 ms (motion::JOG_RENEW) while a button is held.
        PageCommand::Jog { .. } => Some(Duration::from_millis(40)),
        PageCommand::MoveJoints { .. } | PageCommand::Clear {} => Some(Duration::from_millis(250)),
        PageCommand::SetJoints { .. } => Some(Duration::from_millis(10)),
    }
}

/// Remembers when each kind of command last went through.
#[derive(Debug, Default)]
pub struct RateLimiter {
    last: HashMap<&'static str, Instant>,
}

impl RateLimiter {
    /// A limiter that has let nothing through yet.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Lets `cmd` through at `now`, or says how soon it came.
    ///
    /// # Errors
    /// A message for the page when `cmd` came sooner than its interval allows.
    pub fn check(&mut self, cmd: &PageCommand, now: Instant) -> Result<(), String> {
        let Some(min) = min_interval(cmd) else {
            return Ok(());
        };
        let name = cmd.name();
        if let Some(last) = self.last.get(name) {
            let since = now.saturating_duration_since(*last);
            if since < min {
                return Err(format!(
                    "rate limited: {name} {} ms after the last one (at most one every {} ms)",
                    since.as_millis(),
                    min.as_millis()
                ));
            }
        }
        self.last.insert(name, now);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bursts_are_refused_and_stops_never() {
        let mut l = RateLimiter::new();
        let t = Instant::now();
        let clear = PageCommand::Clear {};
        assert!(l.check(&clear, t).is_ok());
        let e = l.check(&clear, t + Duration::from_millis(10)).unwrap_err();
        assert!(e.contains("rate limited: clear 10 ms"), "{e}");
        assert!(l.check(&clear, t + Duration::from_millis(260)).is_ok());
        for i in 0..100 {
            assert!(l
                .check(&PageCommand::Estop {}, t + Duration::from_micros(i))
                .is_ok());
            assert!(l
                .check(&PageCommand::Stop {}, t + Duration::from_micros(i))
                .is_ok());
        }
    }
}
