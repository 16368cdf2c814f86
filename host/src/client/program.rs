//! Waypoint programs: uploaded to the device's queue (`ProgramClear`, one
//! `ProgramAppend` per segment), run there (`ProgramRun`), each segment's end reported
//! as it happens ([`Event::SegmentFinished`]) and the whole program waited for like a
//! move (this client feeds the watchdog: it owns the program).

use std::time::{Duration, Instant};

use chasles_wire::{Command, Event, MoveStatus, ProgramSegment, Reply, PROGRAM_CAPACITY};

use super::{Channel, Client, ClientError, Seen, Update, WaitOptions};

/// A program uploaded to the device.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UploadedProgram {
    /// Its name on the device (what runs it).
    pub program: u32,
    /// Its segments.
    pub segments: u8,
}

/// One segment's end, as the device reported it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentReport {
    /// The segment (0 first).
    pub segment: u8,
    /// Blended into the next one (the arm did not stop at its end point).
    pub blended: bool,
    /// When its end was seen, from the program's start.
    pub at: Duration,
}

/// What [`Client::run_program`] shows its callback while the program runs.
#[derive(Clone, Copy, Debug)]
pub enum ProgramProgress<'a> {
    /// A segment ended.
    Segment(&'a SegmentReport),
    /// Anything the wait saw (telemetry, events, its own state polls).
    Seen(Seen<'a>),
}

/// How a program ran.
#[derive(Clone, Debug, PartialEq)]
pub struct ProgramReport {
    /// The program's move id.
    pub move_id: u32,
    /// How it ended (`Reached` when every segment was done).
    pub status: MoveStatus,
    /// The first segment's planned duration.
    pub first_planned: Duration,
    /// The segments' ends in order (a lost event leaves one out).
    pub segments: Vec<SegmentReport>,
    /// From `ProgramRun` to the program's end.
    pub total: Duration,
    /// The wait's cancel flag stopped it.
    pub cancelled: bool,
    /// The device's state at the end.
    pub state: chasles_wire::Telemetry,
}

impl<L: Channel> Client<L> {
    /// Uploads `segments` as a new program (replacing the device's queue).
    ///
    /// # Errors
    /// [`ClientError::TooMany`] beyond the device's capacity, or the first
    /// refused segment ([`ClientError::Refused`], e.g. `JointOutOfLimits`,
    /// `OutOfRange` for a blend or a scale; nothing of it is kept), or see
    /// [`request`](Self::request).
    pub fn upload_program(
        &mut self,
        segments: &[ProgramSegment],
    ) -> Result<UploadedProgram, ClientError> {
        if segments.len() > PROGRAM_CAPACITY {
            return Err(ClientError::TooMany {
                what: "the program",
                got: segments.len(),
                max: PROGRAM_CAPACITY,
            });
        }
        let program = match self.request(Command::ProgramClear)? {
            Reply::ProgramOpened { program } => program,
            r => return Err(self.unexpected("ProgramClear", &r)),
        };
        let mut count = 0u8;
        for (i, s) in segments.iter().enumerate() {
            let index = u8::try_from(i).unwrap_or(u8::MAX);
            match self.request(Command::ProgramAppend {
                program,
                index,
                segment: s.clone(),
            })? {
                Reply::ProgramAppended { count: c } => count = c,
                r => return Err(self.unexpected("ProgramAppend", &r)),
            }
        }
        Ok(UploadedProgram {
            program,
            segments: count,
        })
    }

    /// Runs an uploaded program and waits for it to end (as
    /// [`wait_move`](Self::wait_move): heartbeats, `opts.cancel` stops it), calling
    /// `on_progress` with each segment's end as it is reported and with everything
    /// the wait sees (telemetry included: set a telemetry period to record the run).
    ///
    /// # Errors
    /// [`ClientError::Refused`] (`ProgramMismatch` when another upload replaced it, or,
    /// through a port broker, when another session uploaded it (`current` 0),
    /// `Faulted`, `NotHomed`, `PlanningFailed`, ...), or those of
    /// [`wait_move`](Self::wait_move).
    pub fn run_program(
        &mut self,
        program: &UploadedProgram,
        opts: &WaitOptions<'_>,
        mut on_progress: impl FnMut(ProgramProgress<'_>),
    ) -> Result<ProgramReport, ClientError> {
        let (move_id, duration) = match self.request(Command::ProgramRun {
            program: program.program,
        })? {
            Reply::ProgramStarted {
                move_id,
                duration,
                segments,
            } if segments == program.segments => (move_id, duration),
            Reply::ProgramStarted { segments, .. } => {
                // Stopped whatever the stop's answer: the reason is the mismatch.
                let _ = self.stop();
                return Err(ClientError::ProgramChanged {
                    uploaded: program.segments,
                    running: segments,
                });
            }
            r => return Err(self.unexpected("ProgramRun", &r)),
        };
        let start = Instant::now();
        let mut segments = Vec::new();
        let mut end: Option<Duration> = None;
        let outcome = self.wait_move(move_id, opts, |seen| {
            on_progress(ProgramProgress::Seen(seen));
            if let Seen::Update(Update::Event(e)) = seen {
                match *e {
                    Event::SegmentFinished {
                        move_id: m,
                        segment,
                        blended,
                    } if m == move_id => {
                        let s = SegmentReport {
                            segment,
                            blended,
                            at: start.elapsed(),
                        };
                        on_progress(ProgramProgress::Segment(&s));
                        segments.push(s);
                    }
                    Event::MoveFinished { move_id: m, .. } if m == move_id => {
                        end.get_or_insert_with(|| start.elapsed());
                    }
                    _ => {}
                }
            }
        })?;
        Ok(ProgramReport {
            move_id,
            status: outcome.status,
            first_planned: Duration::try_from_secs_f32(duration).unwrap_or_default(),
            segments,
            total: end.unwrap_or(outcome.elapsed),
            cancelled: outcome.cancelled,
            state: outcome.state,
        })
    }
}
