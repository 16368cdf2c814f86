//! Framing: `COBS(payload ‖ crc32c_le(payload)) ‖ 0x00`.
//!
//! - `payload` is the postcard encoding of one message, at most [`MAX_PAYLOAD`] bytes;
//! - the CRC is CRC-32C (Castagnoli, `CRC_32_ISCSI`) over the payload, little-endian;
//! - COBS removes every zero byte, so `0x00` only ever delimits frames, and a receiver
//!   that joins mid-stream or sees garbage resynchronises at the next `0x00`;
//! - an encoded frame is at most [`MAX_FRAME`] bytes including its delimiter.
//!
//! Senders may also put a `0x00` *before* a frame (empty frames are ignored): it ends
//! any line noise the receiver has collected, so the frame itself is not lost with it.
//!
//! [`Decoder`] is the streaming receiver: feed it bytes one at a time; it returns a
//! payload for each good frame and an error (and counts it) for each bad one. It never
//! holds more than one frame, so garbage costs at most the frame it is glued to.

use crc::{Crc, CRC_32_ISCSI};
use heapless::Vec;
use serde::{Deserialize, Serialize};

use super::messages::{ChannelError, Command, Refusal, Request};

/// Largest postcard payload of one frame.
pub const MAX_PAYLOAD: usize = 512;
/// Bytes of CRC after the payload.
pub const CRC_LEN: usize = 4;
/// Largest unencoded frame (payload + CRC).
pub const MAX_RAW: usize = MAX_PAYLOAD + CRC_LEN;
/// Largest encoded frame, delimiter included.
pub const MAX_FRAME: usize = cobs_max_len(MAX_RAW) + 1;

/// The CRC of a frame.
pub const CRC32C: Crc<u32> = Crc::<u32>::new(&CRC_32_ISCSI);

/// The longest COBS encoding of `n` bytes.
#[must_use]
pub const fn cobs_max_len(n: usize) -> usize {
    n + n / 254 + 1
}

/// An encoded frame.
pub type FrameBuf = Vec<u8, MAX_FRAME>;

/// Why a frame could not be made or read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum FrameError {
    /// The message does not fit in [`MAX_PAYLOAD`] bytes (encoding side).
    PayloadTooLong,
    /// The output buffer is too small for the encoded frame.
    BufferTooSmall,
    /// More than [`MAX_FRAME`] bytes arrived without a delimiter.
    Oversized,
    /// The COBS structure was broken, or the frame was shorter than its CRC.
    Truncated,
    /// The CRC did not match.
    BadCrc,
    /// The payload is not a valid message (or has trailing bytes).
    Undecodable,
}

impl FrameError {
    /// The link error reported for a frame dropped for this reason.
    #[must_use]
    pub fn to_channel(self) -> ChannelError {
        match self {
            Self::PayloadTooLong | Self::BufferTooSmall | Self::Oversized => ChannelError::TooLong,
            Self::Truncated => ChannelError::Truncated,
            Self::BadCrc => ChannelError::BadCrc,
            Self::Undecodable => ChannelError::Undecodable,
        }
    }
}

impl core::fmt::Display for FrameError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::PayloadTooLong => "message longer than the maximum payload",
            Self::BufferTooSmall => "output buffer too small for the frame",
            Self::Oversized => "frame longer than the maximum",
            Self::Truncated => "frame truncated or badly COBS-encoded",
            Self::BadCrc => "frame CRC mismatch",
            Self::Undecodable => "payload is not a valid message",
        })
    }
}

impl core::error::Error for FrameError {}

/// COBS-encodes `src` into `dst` (no delimiter); the encoded length, or `None` when
/// `dst` is too small. The `cobs` crate's (the one postcard uses), checked.
#[must_use]
pub fn cobs_encode(src: &[u8], dst: &mut [u8]) -> Option<usize> {
    if src.is_empty() {
        // The crate writes nothing for an empty message; COBS's encoding of it is one
        // code byte (what the decoder expects: an empty frame is no message at all).
        *dst.get_mut(0)? = 1;
        return Some(1);
    }
    cobs::try_encode(src, dst).ok()
}

/// COBS-decodes `buf` (no delimiter) in place; the decoded length, or `None` when a
/// code byte is zero or points past the end (truncated frame). The `cobs` crate's.
#[must_use]
pub fn cobs_decode_in_place(buf: &mut [u8]) -> Option<usize> {
    cobs::decode_in_place(buf).ok()
}

/// Encodes `msg` as one frame (delimiter included) into `out`; the written part.
///
/// # Errors
/// [`FrameError::PayloadTooLong`] when the message is over [`MAX_PAYLOAD`] bytes,
/// [`FrameError::BufferTooSmall`] when `out` cannot hold the frame.
pub fn encode_to_slice<'a, M: Serialize>(
    msg: &M,
    out: &'a mut [u8],
) -> Result<&'a mut [u8], FrameError> {
    let mut raw = [0u8; MAX_RAW];
    let payload = raw
        .get_mut(..MAX_PAYLOAD)
        .ok_or(FrameError::PayloadTooLong)?;
    let n = postcard::to_slice(msg, payload)
        .map_err(|_| FrameError::PayloadTooLong)?
        .len();
    let crc = CRC32C.checksum(raw.get(..n).unwrap_or(&[])).to_le_bytes();
    // The CRC right behind the payload (checked indices: no panic path).
    let tail = raw
        .get_mut(n..n + CRC_LEN)
        .ok_or(FrameError::PayloadTooLong)?;
    for (d, s) in tail.iter_mut().zip(crc.iter()) {
        *d = *s;
    }
    let raw = raw.get(..n + CRC_LEN).ok_or(FrameError::PayloadTooLong)?;
    let m = cobs_encode(raw, out).ok_or(FrameError::BufferTooSmall)?;
    *out.get_mut(m).ok_or(FrameError::BufferTooSmall)? = 0;
    out.get_mut(..=m).ok_or(FrameError::BufferTooSmall)
}

/// Encodes `msg` as one frame (delimiter included) into a [`FrameBuf`].
///
/// # Errors
/// [`FrameError::PayloadTooLong`] when the message is over [`MAX_PAYLOAD`] bytes.
pub fn encode<M: Serialize>(msg: &M) -> Result<FrameBuf, FrameError> {
    let mut buf = [0u8; MAX_FRAME];
    let n = encode_to_slice(msg, &mut buf)?.len();
    Vec::from_slice(buf.get(..n).unwrap_or(&[])).map_err(|_| FrameError::BufferTooSmall)
}

/// Decodes a whole payload (from [`Decoder::push`]) as `M`; trailing bytes are an error.
///
/// # Errors
/// [`FrameError::Undecodable`].
pub fn decode<'a, M: Deserialize<'a>>(payload: &'a [u8]) -> Result<M, FrameError> {
    match postcard::take_from_bytes::<M>(payload) {
        Ok((m, [])) => Ok(m),
        _ => Err(FrameError::Undecodable),
    }
}

/// Decodes a request payload, telling apart a frame whose sequence number could be
/// read (the error can then be answered with that number) from one that could not.
///
/// # Errors
/// `(Some(seq), Refusal::UnknownCommand)` for a command index this protocol does not
/// have, `(Some(seq), Refusal::Undecodable)` for a bad body, `(None, Undecodable)`
/// when not even the sequence number decodes.
pub fn decode_request(payload: &[u8]) -> Result<Request, (Option<u32>, Refusal)> {
    let Ok((seq, rest)) = postcard::take_from_bytes::<u32>(payload) else {
        return Err((None, Refusal::Undecodable));
    };
    match postcard::take_from_bytes::<u32>(rest) {
        Ok((tag, _)) if tag >= Command::COUNT => {
            return Err((Some(seq), Refusal::UnknownCommand));
        }
        Ok(_) => {}
        Err(_) => return Err((Some(seq), Refusal::Undecodable)),
    }
    decode::<Request>(payload).map_err(|_| (Some(seq), Refusal::Undecodable))
}

/// Counts of what a [`Decoder`] has seen (wrapping).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FrameStats {
    /// Frames with a good CRC.
    pub ok: u32,
    /// Frames with a bad CRC.
    pub bad_crc: u32,
    /// Truncated / badly encoded frames.
    pub truncated: u32,
    /// Frames over [`MAX_FRAME`] bytes.
    pub oversized: u32,
}

/// The streaming frame receiver (see the module docs). Heap-free: one frame buffer.
#[derive(Clone, Debug)]
pub struct Decoder {
    buf: [u8; MAX_FRAME],
    len: usize,
    /// Discarding the rest of an oversized frame until the next delimiter.
    skipping: bool,
    stats: FrameStats,
}

impl Default for Decoder {
    fn default() -> Self {
        Self::new()
    }
}

impl Decoder {
    /// An empty decoder.
    #[must_use]
    pub const fn new() -> Self {
        Self {
            buf: [0; MAX_FRAME],
            len: 0,
            skipping: false,
            stats: FrameStats {
                ok: 0,
                bad_crc: 0,
                truncated: 0,
                oversized: 0,
            },
        }
    }

    /// What has been seen so far.
    #[must_use]
    pub fn stats(&self) -> FrameStats {
        self.stats
    }

    /// Drops a partly received frame (e.g. after the link was reopened).
    pub fn reset(&mut self) {
        self.len = 0;
        self.skipping = false;
    }

    /// Feeds one byte. Returns `Some(Ok(payload))` when it completed a good frame,
    /// `Some(Err(e))` when it completed (or, for [`FrameError::Oversized`], overflowed)
    /// a bad one, and `None` otherwise. Each bad frame is counted once.
    pub fn push(&mut self, byte: u8) -> Option<Result<&[u8], FrameError>> {
        if byte != 0 {
            if self.skipping {
                return None;
            }
            // Room for an encoded frame without its delimiter.
            if let Some(slot) = self
                .buf
                .get_mut(self.len)
                .filter(|_| self.len < MAX_FRAME - 1)
            {
                *slot = byte;
                self.len += 1;
                return None;
            }
            self.len = 0;
            self.skipping = true;
            self.stats.oversized = self.stats.oversized.wrapping_add(1);
            return Some(Err(FrameError::Oversized));
        }
        if self.skipping {
            self.skipping = false;
            return None;
        }
        let n = core::mem::take(&mut self.len);
        if n == 0 {
            return None;
        }
        let frame = self.buf.get_mut(..n)?;
        let m = match cobs_decode_in_place(frame) {
            Some(m) if m > CRC_LEN => m,
            _ => {
                self.stats.truncated = self.stats.truncated.wrapping_add(1);
                return Some(Err(FrameError::Truncated));
            }
        };
        if m - CRC_LEN > MAX_PAYLOAD {
            // Fits in MAX_FRAME encoded (COBS adds little to data with zeros) but
            // carries more than a message may: too long, whatever its CRC says.
            self.stats.oversized = self.stats.oversized.wrapping_add(1);
            return Some(Err(FrameError::Oversized));
        }
        let (payload, rest) = frame.get(..m)?.split_at_checked(m - CRC_LEN)?;
        let got = rest
            .get(..CRC_LEN)
            .and_then(|c| <[u8; CRC_LEN]>::try_from(c).ok())
            .map(u32::from_le_bytes);
        if got != Some(CRC32C.checksum(payload)) {
            self.stats.bad_crc = self.stats.bad_crc.wrapping_add(1);
            return Some(Err(FrameError::BadCrc));
        }
        self.stats.ok = self.stats.ok.wrapping_add(1);
        Some(Ok(payload))
    }
}
