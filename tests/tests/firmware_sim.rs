//! The firmware on the host simulator, over a real pseudo-terminal: connect and
//! identify, model upload and a pose move seen through telemetry, a garbage burst
//! mid-move, and the watchdog stopping the arm when the port is closed mid-move.

use std::path::Path;

use chasles_tests::board::Board;
use chasles_tests::scenarios;

fn sim() -> Board {
    Board::sim(Path::new(env!("CARGO_BIN_EXE_firmware-sim")))
}

#[test]
fn sim_connects_and_identifies() {
    scenarios::connect_and_identify(&sim());
}

#[test]
fn sim_takes_a_model_and_reaches_a_pose() {
    scenarios::upload_model_then_move_to_pose(&sim());
}

#[test]
fn sim_survives_a_garbage_burst_mid_move() {
    scenarios::garbage_burst_mid_move(&sim());
}

#[test]
fn sim_stops_the_arm_when_the_port_closes_mid_move() {
    scenarios::closing_the_port_mid_move_stops_the_arm(&sim());
}
