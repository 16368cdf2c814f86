//! Exactly-once execution: the replies of the last [`REPLY_SLOTS`] requests that change
//! something, by sequence number. A request whose sequence number is among them (the
//! host retrying after a lost reply) gets the stored reply and is not executed again —
//! a retried `ClearFault` cannot clear a fault that latched in between, a retried move
//! does not preempt itself. Queries (ping, info, model, state, gains, FK) are executed
//! again, harmlessly; the e-stop always executes. A retry is the same request bytes
//! under the same sequence number: an entry matches only when the payload's CRC-32C
//! matches too, so another request that reuses the number (a new host session
//! counting from the same start) is executed; and an entry expires after
//! [`REPLY_TTL_TICKS`].

use chasles_core::wire::{Command, Refusal, Reply};

/// Requests remembered.
pub const REPLY_SLOTS: usize = 8;
/// Ticks a remembered reply stays valid (2 s at 1 kHz; the host's retries come within
/// a few reply timeouts).
pub const REPLY_TTL_TICKS: u32 = 2000;

/// The reply of a state-changing command, small enough to keep.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kept {
    Done,
    MoveStarted(u32),
    MovePlanned(u32, f32),
    Refused(Refusal),
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Entry {
    seq: u32,
    digest: u32,
    at: u32,
    reply: Kept,
}

/// The remembered replies (a ring of [`REPLY_SLOTS`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct ReplyCache {
    slots: [Option<Entry>; REPLY_SLOTS],
    next: usize,
}

/// True for the commands whose second execution would differ from the first: every
/// control command but the e-stop (which always executes) and the heartbeat (which
/// only feeds the watchdog; kept, a stream of them would push real replies out).
pub(super) fn changes_state(c: &Command) -> bool {
    !(c.is_query() || matches!(c, Command::EStop | Command::Heartbeat))
}

impl ReplyCache {
    /// The stored reply to the request `seq` with payload checksum `digest`, if it was
    /// served within the last [`REPLY_TTL_TICKS`] of `now`.
    pub(super) fn get(&self, seq: u32, digest: u32, now: u32) -> Option<Result<Reply, Refusal>> {
        self.slots.iter().flatten().find_map(|e| {
            let same = e.seq == seq && e.digest == digest;
            (same && now.wrapping_sub(e.at) <= REPLY_TTL_TICKS).then_some(match e.reply {
                Kept::Done => Ok(Reply::Done),
                Kept::MoveStarted(move_id) => Ok(Reply::MoveStarted { move_id }),
                Kept::MovePlanned(move_id, duration) => {
                    Ok(Reply::MovePlanned { move_id, duration })
                }
                Kept::Refused(e) => Err(e),
            })
        })
    }

    /// Remembers the reply to `seq` (replies too big to keep are not remembered: only
    /// queries give them, and queries are not looked up).
    pub(super) fn put(&mut self, seq: u32, digest: u32, now: u32, result: &Result<Reply, Refusal>) {
        let reply = match result {
            Ok(Reply::Done) => Kept::Done,
            Ok(Reply::MoveStarted { move_id }) => Kept::MoveStarted(*move_id),
            Ok(Reply::MovePlanned { move_id, duration }) => Kept::MovePlanned(*move_id, *duration),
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
