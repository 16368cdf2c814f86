//! What the device sends unasked — periodic [`Telemetry`], [`Event`]s — as a stream of
//! [`Update`]s, with gaps made visible.
//!
//! Telemetry carries no sequence number of its own; its `tick` is one. The device
//! sends a frame every `k` control steps, and counts the ticks it missed (a late step)
//! in `loop_overruns`; so two consecutive frames should be `k` steps — `k` ticks plus
//! the overruns in between — apart. More means frames were lost between them (a bad
//! CRC, a byte dropped, the device's transmit queue full), and [`GapTracker`] reports
//! how many as an [`Update::Gap`]. A tick that goes backwards means the device
//! restarted.

use chasles_wire::{Event, Telemetry};

/// One item of the telemetry stream.
#[derive(Clone, Debug, PartialEq)]
// Telemetry is nearly every item: boxing it would allocate per frame for nothing.
#[allow(clippy::large_enum_variant)]
pub enum Update {
    /// A periodic state report.
    Telemetry(Telemetry),
    /// Something happened (a move ended, a fault).
    Event(Event),
    /// Telemetry frames were lost between two that arrived.
    Gap(Gap),
    /// The device's tick went backwards: it restarted.
    Restarted {
        /// Last tick before.
        from: u32,
        /// First tick after.
        to: u32,
    },
}

/// Frames missing between two telemetry frames that arrived.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Gap {
    /// Tick of the frame before the gap.
    pub after_tick: u32,
    /// Tick of the frame after it.
    pub before_tick: u32,
    /// Frames that should have come in between.
    pub missed: u32,
}

/// Counts of what the client saw on the link (wrapping, since connect).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct ChannelStats {
    /// Frames with a good CRC.
    pub frames_ok: u32,
    /// Frames dropped for a bad CRC.
    pub bad_crc: u32,
    /// Frames dropped as truncated or badly COBS-encoded.
    pub truncated: u32,
    /// Frames dropped as too long.
    pub oversized: u32,
    /// Good frames that did not decode as a device message.
    pub undecodable: u32,
    /// Replies to an earlier request (late or duplicated), ignored.
    pub stale_replies: u32,
    /// Requests sent again after no reply came in time.
    pub retries: u32,
    /// `FrameError`s the device sent: frames of ours it could not read.
    pub device_frame_errors: u32,
    /// Telemetry frames received.
    pub telemetry: u32,
    /// Telemetry frames lost, from tick gaps.
    pub telemetry_missed: u32,
    /// Updates dropped because nobody read the stream (oldest first).
    pub queue_dropped: u32,
}

/// Turns a sequence of telemetry ticks into gap and restart reports.
#[derive(Clone, Copy, Debug, Default)]
pub struct GapTracker {
    period: u16,
    /// Tick and overrun count of the last frame.
    last: Option<(u32, u32)>,
}

impl GapTracker {
    /// A tracker for telemetry every `period` ticks (0 = off: no gap reports).
    #[must_use]
    pub fn new(period: u16) -> Self {
        Self { period, last: None }
    }

    /// The telemetry period changed (the next frame starts a new run).
    pub fn set_period(&mut self, period: u16) {
        self.period = period;
        self.last = None;
    }

    /// The period in force.
    #[must_use]
    pub fn period(&self) -> u16 {
        self.period
    }

    /// Forgets the last tick (after a reconnect).
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// Feeds the tick and the overrun counter of a telemetry frame that arrived; a
    /// gap or restart it reveals.
    pub fn observe(&mut self, tick: u32, overruns: u32) -> Option<Update> {
        let (last, last_overruns) = self.last.replace((tick, overruns))?;
        let dt = tick.wrapping_sub(last);
        if dt >= 1 << 31 {
            return Some(Update::Restarted {
                from: last,
                to: tick,
            });
        }
        // Control steps run between the two frames (missed ticks ran no step).
        let d = dt.saturating_sub(overruns.wrapping_sub(last_overruns));
        let k = u32::from(self.period);
        if k == 0 || d <= k + k / 2 {
            return None;
        }
        // Round: a frame the device skipped for a one-tick overrun still counts once.
        let missed = (d + k / 2) / k - 1;
        (missed > 0).then_some(Update::Gap(Gap {
            after_tick: last,
            before_tick: tick,
            missed,
        }))
    }
}

/// Names of the bits set in telemetry [`flags`](chasles_wire::flags).
#[must_use]
pub fn flag_names(f: u16) -> Vec<&'static str> {
    use chasles_wire::flags;
    [
        (flags::ESTOP_LATCHED, "estop_latched"),
        (flags::VELOCITY_LIMITED, "velocity_limited"),
        (flags::POSITION_LIMITED, "position_limited"),
        (flags::DAMPED, "damped"),
        (flags::WATCHDOG_ARMED, "watchdog_armed"),
    ]
    .into_iter()
    .filter(|(b, _)| f & b != 0)
    .map(|(_, n)| n)
    .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_and_restarts() {
        let mut g = GapTracker::new(10);
        assert_eq!(g.observe(100, 0), None);
        assert_eq!(g.observe(110, 0), None);
        assert_eq!(
            g.observe(140, 0),
            Some(Update::Gap(Gap {
                after_tick: 110,
                before_tick: 140,
                missed: 2
            }))
        );
        assert_eq!(g.observe(151, 0), None, "one tick late is not a gap");
        // 30 ticks of which 20 were missed by a late step: 10 steps, no loss.
        assert_eq!(g.observe(181, 20), None);
        assert_eq!(
            g.observe(5, 0),
            Some(Update::Restarted { from: 181, to: 5 })
        );
        assert_eq!(g.observe(15, 0), None);
        // Wrapping ticks are not restarts.
        let mut g = GapTracker::new(5);
        g.observe(u32::MAX - 2, 0);
        assert_eq!(g.observe(2, 0), None);
        // Telemetry off: nothing to compare with.
        let mut g = GapTracker::new(0);
        g.observe(1, 0);
        assert_eq!(g.observe(1000, 0), None);
    }
}
