//! The host simulator with a configuration flash file (`chasles-sim --flash FILE`),
//! killed as a power cut would stop a board: an empty flash boots unconfigured and
//! refuses motion; a configuration saved with `chasles config save` comes back after a
//! SIGKILL and a restart on the same file, `chasles config show --json` byte-identical;
//! a SIGKILL at random points of `config save`, repeated, always boots configured with
//! the old or the new configuration, never a mix and never nothing.

use std::path::Path;
use std::time::Duration;

use chasles_host::emulator::{Emulator, EmulatorKind, EmulatorOptions};
use chasles_testkit::rng::XorShift32;
use chasles_tests::cli_harness::{scratch, sim_bin, Chasles};
use serde_json::Value;

fn start(flash: &Path) -> Emulator {
    let mut o = EmulatorOptions::default();
    o.kind = Some(EmulatorKind::Host);
    o.sim_bin = Some(sim_bin().to_path_buf());
    o.sim_args = vec!["--flash".into(), flash.as_os_str().to_owned()];
    Emulator::start(&o).expect("chasles-sim starts")
}

/// SIGKILL: the process gets no chance to finish anything.
fn kill(sim: Emulator) {
    // SAFETY: a plain kill(2) of our own child.
    let r = unsafe { libc::kill(sim.pid() as libc::pid_t, libc::SIGKILL) };
    assert_eq!(r, 0, "kill -9 {}", sim.pid());
    drop(sim);
}

/// A plain descriptor of the emulator's pseudo-terminal (no lock, never read), taken
/// before a client that will be cut off mid-request is started and dropped after that
/// client is gone. While it is open the killed emulator's terminal keeps its number, so a
/// late client opens a dead terminal (and fails), never the one the number would have
/// gone to next: another test's emulator.
fn pin(port: &str) -> std::fs::File {
    use std::os::unix::fs::OpenOptionsExt;
    std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags(libc::O_NOCTTY)
        .open(port)
        .unwrap_or_else(|e| panic!("open {port}: {e}"))
}

fn show(port: &str) -> String {
    Chasles::on(port, &["config", "show", "--json"]).run().ok()
}

fn status(port: &str) -> Value {
    let v: Value = serde_json::from_str(&show(port)).expect("config show --json is JSON");
    v["status"].clone()
}

#[test]
fn a_saved_configuration_survives_a_sigkill_and_an_empty_flash_boots_unconfigured() {
    let dir = scratch("sim-flash");
    let flash = dir.join("flash.bin");
    let sim = start(&flash);
    let port = sim.port().to_owned();
    assert_eq!(status(&port)["configured"], false);
    Chasles::on(&port, &["move", "joints", "0,-1.2,1.4,-0.3,1,0.4"])
        .run()
        .fails(1, &["not configured"]);
    // Commission (unconfigured: no e-stop needed), then save.
    Chasles::on(&port, &["config", "set", "hard.q1.velocity", "2.5"])
        .run()
        .ok();
    Chasles::on(&port, &["config", "set", "gains.joint", "4.5"])
        .run()
        .ok();
    let saved = Chasles::on(&port, &["config", "save"]).run().ok();
    assert!(saved.contains("saved"), "{saved}");
    let before = show(&port);
    let st = status(&port);
    assert_eq!(st["configured"], true, "{st}");
    assert_eq!(st["saved"], st["hash"], "{st}");
    kill(sim);

    let sim = start(&flash);
    let after = show(sim.port());
    assert_eq!(
        after, before,
        "config show --json after a SIGKILL and a restart"
    );
    // Configured: a move runs.
    Chasles::on(sim.port(), &["move", "joints", "0.1,-1.2,1.4,-0.3,1,0.4"])
        .run()
        .ok();
}

#[test]
fn a_sigkill_in_the_middle_of_a_save_boots_the_old_or_the_new_configuration() {
    let dir = scratch("sim-flash-torn");
    let flash = dir.join("flash.bin");
    let sim = start(&flash);
    let port = sim.port().to_owned();
    Chasles::on(&port, &["config", "set", "gains.joint", "4"])
        .run()
        .ok();
    Chasles::on(&port, &["config", "save"]).run().ok();
    let mut old = status(&port)["hash"].clone();
    kill(sim);

    let mut rng = XorShift32(0x5EED_F1A5);
    let (mut kept_old, mut took_new) = (0, 0);
    for round in 0..12 {
        let sim = start(&flash);
        let port = sim.port().to_owned();
        let st = status(&port);
        assert_eq!(st["configured"], true, "round {round}: booted {st}");
        assert_eq!(
            st["hash"], old,
            "round {round}: booted another configuration"
        );
        Chasles::on(&port, &["estop"]).run().ok();
        // Never the first configuration's 4: every round's configuration is new.
        let gain = format!("{}", 2.0 + f64::from(round) * 0.125);
        Chasles::on(&port, &["config", "set", "gains.joint", &gain])
            .run()
            .ok();
        let new = status(&port)["hash"].clone();
        assert_ne!(new, old);
        // The save and a kill at a random point of it (the file's writes take a few
        // milliseconds; the request's round trip about one).
        let held = pin(&port);
        let save = Chasles::on(&port, &["config", "save"]).spawn();
        std::thread::sleep(Duration::from_micros(u64::from(rng.next_u32() % 6000)));
        kill(sim);
        drop(save);
        drop(held);

        let sim = start(&flash);
        let st = status(sim.port());
        assert_eq!(st["configured"], true, "round {round}: {st}");
        if st["hash"] == old {
            kept_old += 1;
        } else {
            assert_eq!(
                st["hash"], new,
                "round {round}: neither the old nor the new"
            );
            took_new += 1;
            old = new;
        }
        assert_eq!(st["saved"], st["hash"], "round {round}: {st}");
        kill(sim);
    }
    println!("SIGKILL during config save: 12 rounds, {kept_old} booted the old configuration, {took_new} the new, 0 other");
    assert_eq!(kept_old + took_new, 12);
}

/// The Cortex-M image under QEMU with `chasles-flash.bin` in its working directory:
/// commissioned, saved, QEMU killed, started again on the same file.
#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn qemu_a_saved_configuration_survives_a_sigkill_of_qemu() {
    let dir = scratch("qemu-flash");
    let flash = dir.join("chasles-flash.bin");
    std::fs::write(&flash, b"").expect("an empty flash file");
    let start_qemu = || {
        let mut o = EmulatorOptions::default();
        o.kind = Some(EmulatorKind::Qemu);
        o.qemu_elf = Some(chasles_tests::board::qemu_image());
        o.dir = Some(dir.clone());
        o.start_timeout = Some(Duration::from_secs(30));
        Emulator::start(&o).expect("QEMU starts")
    };
    let qemu = start_qemu();
    let port = qemu.port().to_owned();
    assert_eq!(status(&port)["configured"], false, "an empty flash");
    assert_eq!(status(&port)["storage"], true);
    Chasles::on(&port, &["config", "set", "gains.joint", "4.5"])
        .run()
        .ok();
    let saved = Chasles::on(&port, &["config", "save"]).run().ok();
    assert!(saved.contains("saved"), "{saved}");
    let before = show(&port);
    kill(qemu);

    let mut qemu = start_qemu();
    let after = show(qemu.port());
    assert_eq!(
        after, before,
        "config show --json after QEMU was killed and restarted"
    );
    let mut old = status(qemu.port())["hash"].clone();
    // Killed at random points of a save (semihosting writes take tens of ms): the next
    // boot has the old or the new configuration.
    let mut rng = XorShift32(0xC0FF_EE11);
    let mut outcomes = (0, 0);
    for round in 0..4 {
        let port = qemu.port().to_owned();
        let st = status(&port);
        assert_eq!(st["configured"], true, "round {round}: {st}");
        assert_eq!(st["saved"], st["hash"], "round {round}: {st}");
        assert!(st["hash"] == old, "round {round}: booted {st}");
        Chasles::on(&port, &["estop"]).run().ok();
        let gain = format!("{}", 2.0 + f64::from(round) * 0.125);
        Chasles::on(&port, &["config", "set", "gains.joint", &gain])
            .run()
            .ok();
        let new = status(&port)["hash"].clone();
        let held = pin(&port);
        let save = Chasles::on(&port, &["config", "save"]).spawn();
        std::thread::sleep(Duration::from_millis(u64::from(rng.next_u32() % 30)));
        kill(qemu);
        drop(save);
        drop(held);
        qemu = start_qemu();
        let st = status(qemu.port());
        assert_eq!(st["configured"], true, "round {round}: {st}");
        if st["hash"] == old {
            outcomes.0 += 1;
        } else {
            assert_eq!(
                st["hash"], new,
                "round {round}: neither the old nor the new"
            );
            outcomes.1 += 1;
            old = new;
        }
    }
    println!(
        "SIGKILL of QEMU during config save: 4 rounds, {} booted the old configuration, {} the new",
        outcomes.0, outcomes.1
    );
    kill(qemu);
}
