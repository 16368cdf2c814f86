//! Exactly-once execution: the replies of the last [`REPLY_SLOTS`] requests that change
//! something, by sequence number. A request whose sequence number is among them (the
//! host retrying after a lost reply) gets the stored reply and is not executed again —
//! a retried `ClearFault` cannot clear a fault that latched in between, a retried move
//! does not preempt itself. Queries (ping, info, model, state, gains, FK) are executed
//! again, harmlessly; the e-stop always executes. A retry is the same request bytes
//! under the same sequence number: an entry matches only when the payload's CRC-32C
//! matches too, so another request that reuses the number (a new host session
//! counting from the same start) is executed.
//!
//! A reply is kept for [`REPLY_TTL_MS`] (the host's retry window plus margin). Beyond
//! that, or once [`REPLY_SLOTS`] newer requests have pushed it out, the reply is gone
//! but the request is not forgotten: the last [`SEEN_SLOTS`] executed requests are
//! remembered by sequence number and checksum, and a late copy of one of them is
//! refused with [`Refusal::StaleRetry`] — never executed again, at any age within
//! that memory.

use chasles_wire::{Command, Refusal, Reply, REPLY_TTL_MS};

/// Requests whose replies are remembered.
pub const REPLY_SLOTS: usize = 8;
/// Requests remembered as executed (sequence number and checksum only), so a copy that
/// comes too late for its reply is refused rather than run again.
pub const SEEN_SLOTS: usize = 64;
/// Ticks a remembered reply stays valid at the default 1 kHz ([`REPLY_TTL_MS`]).
pub const REPLY_TTL_TICKS: u32 = REPLY_TTL_MS;

/// The reply of a state-changing command, small enough to keep.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kept {
    Done,
    MoveStarted(u32),
    MovePlanned(u32, f32),
    StreamTarget(u32, f32, u16),
    ProgramOpened(u32),
    ProgramAppended(u8),
    ProgramStarted(u32, u8, f32),
    Refused(Refusal),
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Entry {
    seq: u32,
    digest: u32,
    at: u32,
    reply: Kept,
}

/// The remembered replies (a ring of [`REPLY_SLOTS`]) and executed requests (a ring of
/// [`SEEN_SLOTS`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct ReplyCache {
    slots: [Option<Entry>; REPLY_SLOTS],
    next: usize,
    seen: [Option<(u32, u32)>; SEEN_SLOTS],
    next_seen: usize,
}

impl Default for ReplyCache {
    fn default() -> Self {
        Self {
            slots: [None; REPLY_SLOTS],
            next: 0,
            seen: [None; SEEN_SLOTS],
            next_seen: 0,
        }
    }
}

/// True for the commands whose second execution would differ from the first: every
/// control command but the e-stop (which always executes) and the heartbeat (which
/// only feeds the watchdog; kept, a stream of them would push real replies out).
pub(super) fn changes_state(c: &Command) -> bool {
    !(c.is_query() || matches!(c, Command::EStop | Command::Heartbeat))
}

impl ReplyCache {
    /// What a copy of the request `seq` with payload checksum `digest` gets instead of
    /// being executed: its stored reply if it was served within `ttl` ticks of `now`,
    /// [`Refusal::StaleRetry`] if it was executed earlier than that (or its reply was
    /// pushed out), nothing for a request not seen.
    pub(super) fn get(
        &self,
        seq: u32,
        digest: u32,
        now: u32,
        ttl: u32,
    ) -> Option<Result<Reply, Refusal>> {
        let kept = self.slots.iter().flatten().find_map(|e| {
            let same = e.seq == seq && e.digest == digest;
            (same && now.wrapping_sub(e.at) <= ttl).then_some(match e.reply {
                Kept::Done => Ok(Reply::Done),
                Kept::MoveStarted(move_id) => Ok(Reply::MoveStarted { move_id }),
                Kept::MovePlanned(move_id, duration) => {
                    Ok(Reply::MovePlanned { move_id, duration })
                }
                Kept::StreamTarget(move_id, duration, clamped) => Ok(Reply::StreamTarget {
                    move_id,
                    duration,
                    clamped,
                }),
                Kept::ProgramOpened(program) => Ok(Reply::ProgramOpened { program }),
                Kept::ProgramAppended(count) => Ok(Reply::ProgramAppended { count }),
                Kept::ProgramStarted(move_id, segments, duration) => Ok(Reply::ProgramStarted {
                    move_id,
                    segments,
                    duration,
                }),
                Kept::Refused(e) => Err(e),
            })
        });
        kept.or_else(|| {
            self.seen
                .iter()
                .flatten()
                .any(|&(q, d)| q == seq && d == digest)
                .then_some(Err(Refusal::StaleRetry))
        })
    }

    /// Remembers the reply to `seq` (replies too big to keep are not remembered: only
    /// queries give them, and queries are not looked up).
    pub(super) fn put(&mut self, seq: u32, digest: u32, now: u32, result: &Result<Reply, Refusal>) {
        if let Some(slot) = self.seen.get_mut(self.next_seen) {
            *slot = Some((seq, digest));
        }
        self.next_seen = (self.next_seen + 1) % SEEN_SLOTS;
        let reply = match result {
            Ok(Reply::Done) => Kept::Done,
            Ok(Reply::MoveStarted { move_id }) => Kept::MoveStarted(*move_id),
            Ok(Reply::MovePlanned { move_id, duration }) => Kept::MovePlanned(*move_id, *duration),
            Ok(Reply::StreamTarget {
                move_id,
                duration,
                clamped,
            }) => Kept::StreamTarget(*move_id, *duration, *clamped),
            Ok(Reply::ProgramOpened { program }) => Kept::ProgramOpened(*program),
            Ok(Reply::ProgramAppended { count }) => Kept::ProgramAppended(*count),
            Ok(Reply::ProgramStarted {
                move_id,
                segments,
                duration,
            }) => Kept::ProgramStarted(*move_id, *segments, *duration),
            Err(e) => Kept::Refused(*e),
            Ok(_) => return,
        };
        if let Some(slot) = self.slots.get_mut(self.next) {
            *slot = Some(Entry {
                seq,
                digest,
                at: now,
                reply,
            });
        }
        self.next = (self.next + 1) % REPLY_SLOTS;
    }
}
