//! The telemetry stream as the caller reads it: what [`Client`]'s session queued
//! while it waited for replies, then what arrives.

use std::time::{Duration, Instant};

use super::{Channel, Client, ClientError, Update};

impl<L: Channel> Client<L> {
    /// The next item of the telemetry stream, waiting up to `timeout` for one.
    ///
    /// # Errors
    /// A link error (e.g. [`ClientError::Disconnected`]).
    pub fn next_update(&mut self, timeout: Duration) -> Result<Option<Update>, ClientError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(u) = self.updates.pop_front() {
                return Ok(Some(u));
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            self.pump(deadline - now, || "reading telemetry".into())?;
            // Replies nobody waits for are stale.
            self.stats.stale_replies = self
                .stats
                .stale_replies
                .wrapping_add(u32::try_from(self.responses.len()).unwrap_or(u32::MAX));
            self.responses.clear();
        }
    }

    /// The telemetry stream for the next `duration`: an iterator that ends when the
    /// time is up, or after yielding a link error.
    pub fn updates(&mut self, duration: Duration) -> Updates<'_, L> {
        Updates {
            client: self,
            deadline: Instant::now() + duration,
            failed: false,
        }
    }

    /// Drops queued updates (e.g. before starting a recording).
    pub fn clear_updates(&mut self) {
        self.updates.clear();
        self.gaps.reset();
    }
}

/// The telemetry stream for a while ([`Client::updates`]).
pub struct Updates<'a, L: Channel> {
    client: &'a mut Client<L>,
    deadline: Instant,
    failed: bool,
}

impl<L: Channel> Iterator for Updates<'_, L> {
    type Item = Result<Update, ClientError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        let left = self.deadline.saturating_duration_since(Instant::now());
        match self.client.next_update(left) {
            Ok(Some(u)) => Some(Ok(u)),
            Ok(None) => None,
            Err(e) => {
                self.failed = true;
                Some(Err(e))
            }
        }
    }
}
