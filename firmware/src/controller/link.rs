//! The link side of the controller: bytes in, frames decoded and answered at once,
//! output queued with room always kept for replies, and handed to the link.

use chasles_wire::{self as wire, DeviceMsg, Fault, LinkError, Response, MAX_FRAME};

use super::config::RX_BUDGET;
use super::replies;
use super::Controller;
use crate::hal::{ByteLink, JointIo};

/// How much room to leave in the transmit queue when queueing a message: periodic
/// output must never crowd out a reply.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Priority {
    Reply,
    Periodic,
}

impl<const N: usize> Controller<N> {
    /// Serves the link between ticks: decodes and answers every frame that has
    /// completed, and hands queued output to the link — so a request is answered as
    /// soon as it arrives, not at the next tick. The run loop calls it while it waits
    /// for the next tick (on an MCU, after each receive interrupt); the control step
    /// itself runs only in [`tick`](Self::tick).
    ///
    /// An e-stop served here zeroes the drives at once, not at the next tick.
    pub fn serve<J: JointIo<N>, L: ByteLink>(&mut self, joints: &mut J, link: &mut L) {
        let latched = self.fault() == Some(Fault::EStop);
        self.receive(link);
        if !latched && self.fault() == Some(Fault::EStop) {
            // Stop category 0: the drives get zero now. A drive that refuses is
            // reported by the next tick, which commands zero again.
            let _ = joints.command_velocities(&[0.0; N]);
        }
        self.flush(link);
    }

    /// Reads up to [`RX_BUDGET`] bytes and serves every frame they complete.
    pub(super) fn receive<L: ByteLink>(&mut self, link: &mut L) {
        let mut buf = [0u8; 64];
        let mut budget = RX_BUDGET;
        while budget > 0 {
            let want = budget.min(buf.len());
            let n = link.read(buf.get_mut(..want).unwrap_or(&mut []));
            if n == 0 {
                break;
            }
            budget = budget.saturating_sub(n);
            for &b in buf.get(..n.min(want)).unwrap_or(&[]) {
                self.on_byte(b);
            }
        }
        // What the board's receive path lost or saw fail, for telemetry.
        let stats = link.stats();
        self.counters.rx_overruns = stats.rx_overruns;
        self.counters.link_errors = stats.errors;
    }

    fn on_byte(&mut self, b: u8) {
        let got = match self.rx.push(b) {
            None => return,
            // The payload's checksum tells a retry (the same bytes) from another
            // request that happens to reuse the sequence number.
            Some(Ok(payload)) => Ok((
                wire::decode_request(payload),
                wire::frame::CRC32C.checksum(payload),
            )),
            Some(Err(e)) => Err(e.to_link()),
        };
        match got {
            Ok((Ok(req), digest)) => {
                self.counters.frames_ok = self.counters.frames_ok.wrapping_add(1);
                // The motion watchdog is fed by the controlling host's frames — its
                // commands and heartbeats — not by anyone's queries: an observer
                // polling the state must not keep a dead host's move alive.
                if !req.command.is_query() {
                    self.last_rx = self.now;
                }
                // Exactly once: a retried state-changing request gets its first reply.
                let result = if replies::changes_state(&req.command) {
                    let ttl = self.ms_to_ticks_u32(wire::REPLY_TTL_MS);
                    if let Some(kept) = self.replies.get(req.seq, digest, self.now, ttl) {
                        kept
                    } else {
                        let r = self.handle(req.command);
                        self.replies.put(req.seq, digest, self.now, &r);
                        r
                    }
                } else {
                    self.handle(req.command)
                };
                self.send(
                    &DeviceMsg::Response(Response {
                        seq: req.seq,
                        result,
                    }),
                    Priority::Reply,
                );
            }
            Ok((Err((seq, e)), _)) => {
                self.counters.undecodable = self.counters.undecodable.wrapping_add(1);
                match seq {
                    Some(seq) => {
                        self.send(
                            &DeviceMsg::Response(Response {
                                seq,
                                result: Err(e),
                            }),
                            Priority::Reply,
                        );
                    }
                    None => self.frame_error(LinkError::Undecodable),
                }
            }
            Err(e) => self.frame_error(e),
        }
    }

    /// Reports a dropped frame, at most once per tick (a garbage burst must not flood
    /// the link).
    fn frame_error(&mut self, e: LinkError) {
        if !self.frame_error_sent {
            self.frame_error_sent = true;
            self.send(&DeviceMsg::FrameDropped(e), Priority::Periodic);
        }
    }

    // Out of line: inlined at several call sites its frame buffer would add to the
    // tick's stack.
    #[inline(never)]
    pub(super) fn send(&mut self, msg: &DeviceMsg, priority: Priority) -> bool {
        let mut buf = [0u8; MAX_FRAME];
        let Ok(frame) = wire::encode_to_slice(msg, &mut buf) else {
            self.counters.tx_dropped = self.counters.tx_dropped.wrapping_add(1);
            return false;
        };
        // A delimiter first when the line was idle: it flushes whatever partial frame
        // the receiver may hold (e.g. bytes lost while the port was being opened).
        let lead = self.tx.is_empty();
        let reserve = match priority {
            Priority::Reply => 0,
            Priority::Periodic => MAX_FRAME,
        };
        let free = self.tx.capacity() - self.tx.len();
        if free < frame.len() + usize::from(lead) + reserve {
            self.counters.tx_dropped = self.counters.tx_dropped.wrapping_add(1);
            return false;
        }
        if lead {
            let _ = self.tx.push_back(0);
        }
        for &b in frame.iter() {
            let _ = self.tx.push_back(b);
        }
        true
    }

    pub(super) fn flush<L: ByteLink>(&mut self, link: &mut L) {
        loop {
            let (front, _) = self.tx.as_slices();
            if front.is_empty() {
                return;
            }
            let len = front.len();
            let n = link.write(front).min(len);
            for _ in 0..n {
                let _ = self.tx.pop_front();
            }
            if n < len {
                return;
            }
        }
    }
}
