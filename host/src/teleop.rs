//! Teleoperation: a leader arm's joint readings (a second arm moved by hand with its
//! torque off, or any device whose joints move) stream to a follower, which tracks
//! them on jerk-limited trajectories within its own limits ([`Client::stream_joints`]'s
//! rules: clamped to its position limits, a ramped stop when the targets stop).
//!
//! Safety: an e-stop on either side e-stops the other; a fault on the leader stops the
//! follower with a ramp; a leader that stops answering stops the follower with a ramp
//! (and were the session itself to die, the follower ramps to a stop at the stream's
//! deadline). Someone stopping the follower (or another move) ends the session; a
//! stream that lapsed because this host was late (the follower ramped to a stop at
//! its deadline) is followed by a new one, counted in [`TeleopReport::resumed`].

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use chasles_wire::{Fault, Mode, MotionScale, MoveStatus, Refusal};

use crate::client::{Channel, Client, ClientError, TargetOutcome};

/// The shortest deadline a teleoperation stream is given.
pub const TELEOP_MIN_DEADLINE: Duration = Duration::from_millis(150);

/// How a teleoperation session runs.
#[derive(Clone, Debug)]
pub struct TeleopOptions {
    /// Targets per second (the leader is read as often).
    pub rate_hz: f64,
    /// Fractions of the follower's limits.
    pub scale: MotionScale,
    /// Follower joint `i` follows leader joint `map[i]`.
    pub map: Vec<usize>,
    /// Stop after this long (`None`: until interrupted or ended).
    pub duration: Option<Duration>,
}

/// Why a session ended.
#[derive(Clone, Debug, PartialEq)]
pub enum TeleopEnd {
    /// Its duration passed.
    Done,
    /// The stop flag was raised (Ctrl-C); the follower stopped with a ramp.
    Interrupted,
    /// The leader was e-stopped: so was the follower.
    LeaderEstop,
    /// The follower was e-stopped: so was the leader.
    FollowerEstop,
    /// The leader faulted: the follower stopped with a ramp.
    LeaderFault(Fault),
    /// The follower faulted (and stopped by its own rules).
    FollowerFault(Fault),
    /// The leader stopped answering: the follower stopped with a ramp.
    LeaderLost(String),
    /// The follower left streaming (someone stopped it, or another move took over):
    /// its stream is over.
    FollowerStopped,
}

/// What a session did.
#[derive(Clone, Debug, PartialEq)]
pub struct TeleopReport {
    /// Targets sent to the follower.
    pub targets: u32,
    /// Targets with a joint clamped to the follower's limits.
    pub clamped: u32,
    /// The follower's stream move id (the last stream's).
    pub move_id: u32,
    /// Times the follower's stream lapsed (this host late past the deadline: the
    /// follower ramped to a stop) and a new one was started.
    pub resumed: u32,
    /// How it ended.
    pub end: TeleopEnd,
    /// How long it ran.
    pub elapsed: Duration,
}

/// The joint map for two arms: identity when they have as many joints, else an error
/// naming both counts.
///
/// # Errors
/// A one-line message when the counts differ and no map is given.
pub fn identity_map(leader: usize, follower: usize) -> Result<Vec<usize>, String> {
    if leader == follower {
        Ok((0..follower).collect())
    } else {
        Err(format!(
            "the leader has {leader} joints and the follower {follower}; give --map with one leader joint per follower joint"
        ))
    }
}

/// The joint map by name: follower joint `i` follows the leader joint of the same name
/// (two arms of one model, or a leader whose URDF names its joints as the follower's
/// does). Leader joints the follower lacks are not read.
///
/// # Errors
/// A one-line message naming the first follower joint the leader has not.
pub fn name_map(leader: &[String], follower: &[String]) -> Result<Vec<usize>, String> {
    follower
        .iter()
        .map(|name| {
            leader.iter().position(|l| l == name).ok_or_else(|| {
                format!(
                    "the follower's joint {name} has no leader joint of that name (the leader has {}); give --map with one leader joint per follower joint",
                    leader.join(", ")
                )
            })
        })
        .collect()
}

/// Runs a session until its duration, `stop`, an e-stop, a fault or a lost leader.
///
/// # Errors
/// A follower link error or refusal other than a fault (the follower then ramps to a
/// stop at its deadline).
pub fn teleop<A: Channel, B: Channel>(
    leader: &mut Client<A>,
    follower: &mut Client<B>,
    opts: &TeleopOptions,
    stop: &AtomicBool,
) -> Result<TeleopReport, ClientError> {
    let period = Duration::from_secs_f64(1.0 / opts.rate_hz.clamp(1.0, 1000.0));
    // Three periods, and never below what a loaded host's read-and-send cycle through
    // two brokers can take (the follower only finishes its plan to the last target
    // meanwhile).
    let deadline = (period * 3).max(TELEOP_MIN_DEADLINE);
    let start = Instant::now();
    let mut report = TeleopReport {
        targets: 0,
        clamped: 0,
        move_id: 0,
        resumed: 0,
        end: TeleopEnd::Done,
        elapsed: Duration::ZERO,
    };
    let mut seq = 0u32;
    // The stream this host let lapse, until a new one is taken.
    let mut lapsed: Option<u32> = None;
    let mut ticks = 0u32;
    let mut target = vec![0f32; opts.map.len()];
    let end = loop {
        if stop.load(Ordering::SeqCst) {
            let _ = follower.stop();
            break TeleopEnd::Interrupted;
        }
        if opts.duration.is_some_and(|d| start.elapsed() >= d) {
            break TeleopEnd::Done;
        }
        let s = match leader.state() {
            Ok(s) => s,
            Err(e) => {
                // No more targets: stop now rather than at the deadline.
                let _ = follower.stop();
                break TeleopEnd::LeaderLost(e.to_string());
            }
        };
        if s.mode == Mode::Faulted {
            match s.fault {
                Some(Fault::EStop) => {
                    let _ = follower.estop();
                    break TeleopEnd::LeaderEstop;
                }
                f => {
                    let _ = follower.stop();
                    break TeleopEnd::LeaderFault(f.unwrap_or(Fault::EStop));
                }
            }
        }
        for (t, &j) in target.iter_mut().zip(&opts.map) {
            *t = s.positions.get(j).copied().unwrap_or(f32::NAN);
        }
        if let (0, Some(id)) = (seq, lapsed) {
            // A new stream after this host's own lapse, only if nobody stopped the
            // follower meanwhile (the lapsed stream is still `StreamEnded`, nothing
            // newer ran): a stop during the lapse's ramp or the hold after it, or one
            // between the retries while that ramp runs, ends the session.
            let f = follower.state()?;
            if f.last_move.id != id || f.last_move.status != MoveStatus::StreamEnded {
                break TeleopEnd::FollowerStopped;
            }
        }
        seq = seq.wrapping_add(1);
        match follower.stream_target(seq, &target, opts.scale, deadline) {
            Ok(TargetOutcome::Taken {
                move_id, clamped, ..
            }) => {
                report.targets += 1;
                report.move_id = move_id;
                lapsed = None;
                if clamped != 0 {
                    report.clamped += 1;
                }
            }
            Ok(_) => {}
            Err(ClientError::Refused {
                error: Refusal::Faulted { fault },
                ..
            }) => {
                if fault == Fault::EStop {
                    let _ = leader.estop();
                    break TeleopEnd::FollowerEstop;
                }
                break TeleopEnd::FollowerFault(fault);
            }
            Err(ClientError::StreamEnded { .. }) => {
                // The stream's own deadline ended it (this host was late): the arm
                // ramped to a stop, and a new stream follows the leader from there.
                // Stopped by anyone, a fault, or another move: the session is over.
                match follower.state() {
                    Ok(f) if f.last_move.status == MoveStatus::StreamEnded => {
                        lapsed = Some(f.last_move.id);
                    }
                    _ => break TeleopEnd::FollowerStopped,
                }
                report.resumed += 1;
                seq = 0;
            }
            // A new stream's first target while the lapsed one's stop still ramps:
            // again next period.
            Err(ClientError::Refused {
                error: Refusal::Busy,
                ..
            }) if seq == 1 && report.resumed > 0 => seq = 0,
            Err(e) => return Err(e),
        }
        ticks = ticks.saturating_add(1);
        let next = start + period * ticks;
        if let Some(wait) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    };
    report.end = end;
    report.elapsed = start.elapsed();
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::{identity_map, name_map};

    fn names(n: &[&str]) -> Vec<String> {
        n.iter().map(|&s| s.to_owned()).collect()
    }

    #[test]
    fn joints_are_mapped_by_name_in_any_order() {
        let leader = names(&["pan", "lift", "elbow", "wrist", "roll", "gripper"]);
        let follower = names(&["lift", "pan", "roll"]);
        assert_eq!(name_map(&leader, &follower).unwrap(), vec![1, 0, 4]);
        let e = name_map(&leader, &names(&["pan", "twist"])).unwrap_err();
        assert!(
            e.contains("twist") && e.contains("pan, lift") && e.contains("--map"),
            "{e}"
        );
    }

    #[test]
    fn arms_of_different_sizes_need_a_map() {
        assert_eq!(identity_map(6, 6).unwrap(), vec![0, 1, 2, 3, 4, 5]);
        let e = identity_map(5, 6).unwrap_err();
        assert!(e.contains("5 joints") && e.contains("follower 6") && e.contains("--map"));
    }
}
