//! Exactly-once execution: a retried request (same sequence number, its reply lost) is
//! answered with the stored reply and not executed again.

mod rig;

use chasles_firmware::controller::REPLY_TTL_TICKS;
use chasles_firmware::model;
use chasles_wire::*;
use rig::*;

#[test]
fn a_retried_move_is_not_executed_twice() {
    let mut r = Rig::new();
    let target = jv(&near_ready([0.5, 0.0, 0.0, 0.0, 0.0, 0.0]));
    let first = request_seq(
        &mut r,
        7001,
        Command::MoveJoints {
            target: target.clone(),
        },
    );
    r.run(50);
    let again = request_seq(&mut r, 7001, Command::MoveJoints { target });
    assert_eq!(first, again);
    assert_eq!(r.ctl.last_move().id, 1);
    assert_eq!(r.ctl.last_move().status, MoveStatus::Active);
    assert_eq!(
        r.finished(1),
        None,
        "the move was not preempted by its own retry"
    );
}

#[test]
fn a_retried_clear_fault_does_not_clear_a_fault_that_latched_since() {
    let mut r = Rig::new();
    r.ok(Command::EStop);
    assert_eq!(
        request_seq(
            &mut r,
            42,
            Command::ClearFault {
                fault: Fault::EStop
            }
        ),
        Ok(Reply::Done)
    );
    assert_eq!(r.ctl.mode(), Mode::Idle);
    // A new e-stop latches; then the host, which lost the first reply, retries.
    r.ok(Command::EStop);
    assert_eq!(
        request_seq(
            &mut r,
            42,
            Command::ClearFault {
                fault: Fault::EStop
            }
        ),
        Ok(Reply::Done)
    );
    assert_eq!(
        r.ctl.fault(),
        Some(Fault::EStop),
        "the retry cleared a new e-stop"
    );
    // The e-stop itself always executes, whatever its sequence number.
    r.ok(Command::ClearFault {
        fault: Fault::EStop,
    });
    let a = request_seq(&mut r, 900, Command::EStop);
    r.ok(Command::ClearFault {
        fault: Fault::EStop,
    });
    let b = request_seq(&mut r, 900, Command::EStop);
    assert_eq!(a, b);
    assert_eq!(r.ctl.fault(), Some(Fault::EStop));
}

#[test]
fn a_remembered_reply_expires_and_queries_run_again() {
    let mut r = Rig::new();
    let g = match r.ok(Command::GetGains) {
        Reply::Gains(g) => g,
        o => panic!("{o:?}"),
    };
    assert_eq!(
        request_seq(&mut r, 5, Command::SetGains(g)),
        Ok(Reply::Done)
    );
    // Refusals are remembered too: the same seq answers the same.
    let bad = Gains { joint: -1.0, ..g };
    assert_eq!(
        request_seq(&mut r, 6, Command::SetGains(bad)),
        Err(Refusal::OutOfRange {
            param: Param::JointGain
        })
    );
    assert_eq!(
        request_seq(&mut r, 6, Command::SetGains(bad)),
        Err(Refusal::OutOfRange {
            param: Param::JointGain
        })
    );
    // Another request under the same number (a new session counting from the same
    // start) is not a retry: it executes.
    assert_eq!(
        request_seq(&mut r, 6, Command::SetGains(g)),
        Ok(Reply::Done)
    );
    r.ok(Command::EStop);
    assert_eq!(
        request_seq(
            &mut r,
            5,
            Command::ClearFault {
                fault: Fault::EStop
            }
        ),
        Ok(Reply::Done)
    );
    assert_eq!(
        r.ctl.mode(),
        Mode::Idle,
        "a ClearFault reusing seq 5 must execute"
    );
    // Queries are executed each time (fresh state).
    let a = request_seq(&mut r, 8, Command::GetState);
    r.run(10);
    let b = request_seq(&mut r, 8, Command::GetState);
    assert_ne!(a, b);
    // After the time to live the number is new again.
    r.run(REPLY_TTL_TICKS + 1);
    let target = jv(&model::READY);
    let m1 = request_seq(&mut r, 6, Command::MoveJoints { target });
    assert!(matches!(m1, Ok(Reply::MoveStarted { .. })), "{m1:?}");
}
