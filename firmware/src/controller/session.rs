//! The link session: bytes in, frames decoded into requests, replies remembered for
//! exactly-once execution, output queued with room always kept for replies and handed
//! to the link, the telemetry timing, and the command watchdog's feed.
//!
//! [`ChannelSession`] owns all of the link's state and needs nothing of the controller:
//! it decodes, answers decode errors and queues bytes on its own, and hands each
//! decoded request out ([`ChannelSession::next_request`]) for whoever executes commands
//! to answer ([`ChannelSession::answer`]). It can therefore be served from another
//! context (a receive interrupt at its own priority) than the control step.

use chasles_wire::{
    self as wire, ChannelError, Command, Counters, DeviceMsg, Refusal, Reply, Response, MAX_FRAME,
};
use heapless::Deque;

use super::config::{RX_BUDGET, TX_CAPACITY};
use super::replies::{changes_state, ReplyCache};
use crate::hardware::ByteChannel;

/// How much room to leave in the transmit queue when queueing a message: periodic
/// output must never crowd out a reply.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Priority {
    /// A reply or an event: may use the whole queue.
    Reply,
    /// Telemetry and frame-error reports: leave a frame's room for a reply.
    Periodic,
}

/// A decoded request: what it asks, and the [`Ticket`] its answer goes out with.
#[derive(Clone, Debug)]
pub(super) struct Incoming {
    /// What it asks.
    pub command: Command,
    /// Who to answer.
    pub ticket: Ticket,
}

/// What answering a request needs to know of it: its sequence number, the payload's
/// checksum that tells a retry (the same bytes) from another request reusing the
/// number, and whether its command changes state (is executed at most once).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Ticket {
    seq: u32,
    digest: u32,
    changes_state: bool,
}

/// Bytes read from the link per read call.
const CHUNK: usize = 64;

/// The link's state (see the module docs).
#[derive(Clone, Debug)]
pub(super) struct ChannelSession {
    /// The frame decoder (its statistics count CRC errors, truncated and oversized
    /// frames).
    rx: wire::Decoder,
    /// Bytes read from the link and not yet pushed through the decoder.
    chunk: [u8; CHUNK],
    /// Valid bytes in `chunk`.
    chunk_len: usize,
    /// The next byte of `chunk` to decode.
    chunk_pos: usize,
    /// Bytes the current receive may still read ([`RX_BUDGET`] per receive).
    budget: usize,
    /// The replies of recent state-changing requests.
    replies: ReplyCache,
    /// Output waiting for the link.
    tx: Deque<u8, TX_CAPACITY>,
    /// Ticks to the next telemetry frame.
    telemetry_countdown: u16,
    /// A dropped frame was reported this tick (at most one report per tick).
    frame_error_sent: bool,
    /// The tick of the controlling host's last frame (a command or heartbeat, not a
    /// query): what the command watchdog times.
    last_rx: u32,
    /// Requests decoded.
    frames_ok: u32,
    /// Frames whose payload was not a request.
    undecodable: u32,
    /// Messages that did not fit the transmit queue (or a frame).
    tx_dropped: u32,
    /// The board's receive overruns, as its link last reported them.
    rx_overruns: u32,
    /// The board's receive errors, as its link last reported them.
    link_errors: u32,
}

impl ChannelSession {
    /// A session with nothing received, telemetry due in `telemetry_period` ticks.
    pub(super) fn new(telemetry_period: u16) -> Self {
        Self {
            rx: wire::Decoder::new(),
            chunk: [0; CHUNK],
            chunk_len: 0,
            chunk_pos: 0,
            budget: 0,
            replies: ReplyCache::default(),
            tx: Deque::new(),
            telemetry_countdown: telemetry_period,
            frame_error_sent: false,
            last_rx: 0,
            frames_ok: 0,
            undecodable: 0,
            tx_dropped: 0,
            rx_overruns: 0,
            link_errors: 0,
        }
    }

    /// A new control tick: a dropped frame may be reported again.
    pub(super) fn begin_tick(&mut self) {
        self.frame_error_sent = false;
    }

    /// Feeds the command watchdog: the controlling host was heard at `now`.
    pub(super) fn feed_watchdog(&mut self, now: u32) {
        self.last_rx = now;
    }

    /// Ticks since the controlling host was last heard.
    pub(super) fn silent_for(&self, now: u32) -> u32 {
        now.wrapping_sub(self.last_rx)
    }

    /// Starts a receive: up to [`RX_BUDGET`] bytes will be read.
    pub(super) fn begin_receive(&mut self) {
        self.budget = RX_BUDGET;
    }

    /// The next request completed by the bytes of this receive (at `now`), or `None`
    /// once the link has nothing more or the budget is spent (the link's overrun and
    /// error counts are then taken for telemetry). Frame and decode errors are
    /// answered here. A frame from the controlling host (not a query) feeds the
    /// watchdog: an observer polling the state must not keep a dead host's move alive.
    pub(super) fn next_request<L: ByteChannel>(
        &mut self,
        channel: &mut L,
        now: u32,
    ) -> Option<Incoming> {
        loop {
            if self.chunk_pos >= self.chunk_len {
                let want = self.budget.min(CHUNK);
                let n = if want == 0 {
                    0
                } else {
                    channel.read(self.chunk.get_mut(..want).unwrap_or(&mut []))
                };
                if n == 0 {
                    let stats = channel.stats();
                    self.rx_overruns = stats.rx_overruns;
                    self.link_errors = stats.errors;
                    return None;
                }
                self.budget = self.budget.saturating_sub(n);
                self.chunk_len = n.min(want);
                self.chunk_pos = 0;
            }
            let b = self.chunk.get(self.chunk_pos).copied().unwrap_or(0);
            self.chunk_pos += 1;
            if let Some(req) = self.on_byte(b, now) {
                return Some(req);
            }
        }
    }

    fn on_byte(&mut self, b: u8, now: u32) -> Option<Incoming> {
        let got = match self.rx.push(b) {
            None => return None,
            Some(Ok(payload)) => Ok((
                wire::decode_request(payload),
                wire::frame::CRC32C.checksum(payload),
            )),
            Some(Err(e)) => Err(e.to_channel()),
        };
        match got {
            Ok((Ok(req), digest)) => {
                self.frames_ok = self.frames_ok.wrapping_add(1);
                if !req.command.is_query() {
                    self.feed_watchdog(now);
                }
                let ticket = Ticket {
                    seq: req.seq,
                    digest,
                    changes_state: changes_state(&req.command),
                };
                Some(Incoming {
                    command: req.command,
                    ticket,
                })
            }
            Ok((Err((seq, e)), _)) => {
                self.undecodable = self.undecodable.wrapping_add(1);
                match seq {
                    Some(seq) => {
                        let r = DeviceMsg::Response(Response {
                            seq,
                            result: Err(e),
                        });
                        self.send(&r, Priority::Reply);
                    }
                    None => self.frame_error(ChannelError::Undecodable),
                }
                None
            }
            Err(e) => {
                self.frame_error(e);
                None
            }
        }
    }

    /// What a retry of `req` gets instead of being executed (exactly once: a
    /// state-changing request served within `ttl` ticks of `now` gets its first reply;
    /// one served earlier is refused `StaleRetry`); `None` when `req` is to be executed.
    pub(super) fn kept(&self, req: &Ticket, now: u32, ttl: u32) -> Option<Result<Reply, Refusal>> {
        if req.changes_state {
            self.replies.get(req.seq, req.digest, now, ttl)
        } else {
            None
        }
    }

    /// Queues the response to `req`; a state-changing request's first result (not a
    /// kept one) is remembered for its retries.
    pub(super) fn answer(
        &mut self,
        req: &Ticket,
        result: Result<Reply, Refusal>,
        now: u32,
        fresh: bool,
    ) {
        if fresh && req.changes_state {
            self.replies.put(req.seq, req.digest, now, &result);
        }
        let r = DeviceMsg::Response(Response {
            seq: req.seq,
            result,
        });
        self.send(&r, Priority::Reply);
    }

    /// Reports a dropped frame, at most once per tick (a garbage burst must not flood
    /// the link).
    fn frame_error(&mut self, e: ChannelError) {
        if !self.frame_error_sent {
            self.frame_error_sent = true;
            self.send(&DeviceMsg::FrameDropped(e), Priority::Periodic);
        }
    }

    /// Queues `msg` as a frame; false (and counted) when it does not fit.
    // Out of line: inlined at several call sites its frame buffer would add to the
    // tick's stack.
    #[inline(never)]
    pub(super) fn send(&mut self, msg: &DeviceMsg, priority: Priority) -> bool {
        let mut buf = [0u8; MAX_FRAME];
        let Ok(frame) = wire::encode_to_slice(msg, &mut buf) else {
            self.tx_dropped = self.tx_dropped.wrapping_add(1);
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
            self.tx_dropped = self.tx_dropped.wrapping_add(1);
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

    /// Hands queued output to the link, as much as it takes.
    pub(super) fn flush<L: ByteChannel>(&mut self, channel: &mut L) {
        loop {
            let (front, _) = self.tx.as_slices();
            if front.is_empty() {
                return;
            }
            let len = front.len();
            let n = channel.write(front).min(len);
            for _ in 0..n {
                let _ = self.tx.pop_front();
            }
            if n < len {
                return;
            }
        }
    }

    /// Counts a control tick toward telemetry every `period` ticks (0: off); true
    /// when a frame is due now.
    pub(super) fn telemetry_due(&mut self, period: u16) -> bool {
        if period == 0 {
            return false;
        }
        self.telemetry_countdown = self.telemetry_countdown.saturating_sub(1);
        if self.telemetry_countdown == 0 {
            self.telemetry_countdown = period;
            true
        } else {
            false
        }
    }

    /// The next telemetry frame is due in `period` ticks.
    pub(super) fn restart_telemetry(&mut self, period: u16) {
        self.telemetry_countdown = period;
    }

    /// `c` with the link's counters filled in.
    pub(super) fn counters(&self, c: Counters) -> Counters {
        let s = self.rx.stats();
        Counters {
            frames_ok: self.frames_ok,
            crc_errors: s.bad_crc,
            truncated: s.truncated,
            oversized: s.oversized,
            undecodable: self.undecodable,
            tx_dropped: self.tx_dropped,
            rx_overruns: self.rx_overruns,
            link_errors: self.link_errors,
            ..c
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use chasles_wire::{decode, Request};
    use heapless::Vec;

    /// A link that yields its input in reads of at most `step` bytes and keeps what
    /// is written.
    struct Pipe {
        input: Vec<u8, 4096>,
        at: usize,
        step: usize,
        out: Vec<u8, 8192>,
        room: usize,
    }

    impl Pipe {
        fn new(step: usize) -> Self {
            Self {
                input: Vec::new(),
                at: 0,
                step,
                out: Vec::new(),
                room: usize::MAX,
            }
        }

        fn request(&mut self, seq: u32, command: Command) {
            let f = wire::encode(&Request { seq, command }).unwrap();
            self.input.push(0).unwrap();
            self.input.extend_from_slice(&f).unwrap();
        }

        /// The messages written so far.
        fn messages(&self) -> std::vec::Vec<DeviceMsg> {
            let mut out = std::vec::Vec::new();
            let mut d = wire::Decoder::new();
            for &b in &self.out {
                if let Some(Ok(p)) = d.push(b) {
                    out.push(decode::<DeviceMsg>(p).unwrap());
                }
            }
            out
        }
    }

    impl ByteChannel for Pipe {
        fn read(&mut self, buf: &mut [u8]) -> usize {
            let n = buf.len().min(self.step).min(self.input.len() - self.at);
            buf[..n].copy_from_slice(&self.input[self.at..self.at + n]);
            self.at += n;
            n
        }
        fn write(&mut self, b: &[u8]) -> usize {
            let n = b.len().min(self.room);
            self.out.extend_from_slice(&b[..n]).unwrap();
            n
        }
    }

    fn serve(s: &mut ChannelSession, channel: &mut Pipe, now: u32) -> std::vec::Vec<Command> {
        let mut got = std::vec::Vec::new();
        s.begin_receive();
        while let Some(req) = s.next_request(channel, now) {
            let (result, fresh) = match s.kept(&req.ticket, now, 2000) {
                Some(r) => (r, false),
                None => (Ok(Reply::Done), true),
            };
            got.push(req.command);
            s.answer(&req.ticket, result, now, fresh);
        }
        s.flush(channel);
        got
    }

    #[test]
    fn requests_split_across_reads_come_out_whole_and_in_order() {
        let mut channel = Pipe::new(3);
        channel.request(1, Command::Ping { nonce: 7 });
        channel.request(2, Command::Stop);
        let mut s = ChannelSession::new(20);
        let got = serve(&mut s, &mut channel, 5);
        assert_eq!(got, [Command::Ping { nonce: 7 }, Command::Stop]);
        let c = s.counters(Counters::default());
        assert_eq!(c.frames_ok, 2);
        let seqs: std::vec::Vec<u32> = channel
            .messages()
            .iter()
            .filter_map(|m| match m {
                DeviceMsg::Response(r) => Some(r.seq),
                _ => None,
            })
            .collect();
        assert_eq!(seqs, [1, 2]);
    }

    #[test]
    fn one_receive_reads_at_most_its_budget() {
        let mut channel = Pipe::new(64);
        while channel.input.len() < RX_BUDGET + 200 {
            channel.request(9, Command::Ping { nonce: 1 });
        }
        let mut s = ChannelSession::new(20);
        serve(&mut s, &mut channel, 0);
        assert_eq!(channel.at, RX_BUDGET);
    }

    #[test]
    fn queries_do_not_feed_the_watchdog_commands_do() {
        let mut channel = Pipe::new(64);
        channel.request(1, Command::GetState);
        let mut s = ChannelSession::new(20);
        s.feed_watchdog(10);
        serve(&mut s, &mut channel, 50);
        assert_eq!(s.silent_for(60), 50);
        channel.request(2, Command::Heartbeat);
        serve(&mut s, &mut channel, 55);
        assert_eq!(s.silent_for(60), 5);
    }

    #[test]
    fn a_retried_command_gets_its_first_reply_and_is_not_handed_out_again() {
        let mut s = ChannelSession::new(20);
        let req = Ticket {
            seq: 4,
            digest: 99,
            changes_state: true,
        };
        assert_eq!(s.kept(&req, 0, 100), None);
        s.answer(&req, Err(Refusal::Busy), 0, true);
        assert_eq!(s.kept(&req, 50, 100), Some(Err(Refusal::Busy)));
        assert_eq!(s.kept(&req, 500, 100), Some(Err(Refusal::StaleRetry)));
        let other = Ticket { digest: 98, ..req };
        let query = Ticket {
            changes_state: false,
            ..req
        };
        assert_eq!(s.kept(&query, 50, 100), None);
        assert_eq!(s.kept(&other, 50, 100), None);
    }

    #[test]
    fn garbage_is_reported_once_per_tick() {
        let mut channel = Pipe::new(64);
        for _ in 0..5 {
            channel
                .input
                .extend_from_slice(&[0, 1, 2, 3, 4, 0])
                .unwrap();
        }
        let mut s = ChannelSession::new(20);
        s.begin_tick();
        serve(&mut s, &mut channel, 0);
        let dropped = |l: &Pipe| {
            l.messages()
                .iter()
                .filter(|m| matches!(m, DeviceMsg::FrameDropped(_)))
                .count()
        };
        assert_eq!(dropped(&channel), 1);
        channel
            .input
            .extend_from_slice(&[0, 1, 2, 3, 4, 0])
            .unwrap();
        s.begin_tick();
        serve(&mut s, &mut channel, 1);
        assert_eq!(dropped(&channel), 2);
    }

    #[test]
    fn periodic_output_leaves_room_for_a_reply() {
        let mut channel = Pipe::new(64);
        channel.room = 0;
        let mut s = ChannelSession::new(20);
        let msg = DeviceMsg::Event(wire::Event::Faulted {
            fault: wire::Fault::EStop,
        });
        while s.send(&msg, Priority::Periodic) {}
        assert!(s.send(&msg, Priority::Reply));
        assert!(s.counters(Counters::default()).tx_dropped >= 1);
        s.flush(&mut channel);
        assert!(channel.out.is_empty());
    }

    #[test]
    fn telemetry_is_due_every_period_and_never_when_off() {
        let mut s = ChannelSession::new(3);
        let due: std::vec::Vec<bool> = (0..6).map(|_| s.telemetry_due(3)).collect();
        assert_eq!(due, [false, false, true, false, false, true]);
        assert!((0..10).all(|_| !s.telemetry_due(0)));
    }
}
