//! The broker's socket is the arm owner's alone, end to end through `chasles serve` and
//! `chasles estop`. What it must show:
//! - `chasles serve` refuses a socket directory others may write to, or a symbolic
//!   link to one, and makes the socket `0600` (its directory `0700`) whatever the
//!   umask;
//! - a client that finds a socket it does not trust (in such a directory, or served by
//!   another user) says so and opens the port itself: `chasles estop` e-stops the real
//!   controller, never reports success from an impostor;
//! - a session of another user is turned away by the broker (as root only: it needs a
//!   second user);
//! - `chasles serve --socket FILE` removes only a stale socket at FILE, never another
//!   kind of file, and on its way out only the socket it made.

use std::io::{BufRead, Read, Write};
use std::os::unix::fs::{FileTypeExt, MetadataExt, PermissionsExt};
use std::os::unix::net::UnixListener;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::Arc;
use std::time::Duration;

use chasles_host::client::{Client, ClientConfig};
use chasles_tests::cli_harness::{bare_pty, chasles_bin, scratch, start_sim, Chasles};
use chasles_wire::{self as wire, DeviceMsg, Fault, Reply, Response};

fn mode(p: &Path) -> u32 {
    std::fs::symlink_metadata(p).unwrap().mode() & 0o7777
}

fn chmod(p: &Path, m: u32) {
    std::fs::set_permissions(p, std::fs::Permissions::from_mode(m)).unwrap();
}

/// The socket's file name `chasles` looks for beside `port` (in whichever directory).
fn socket_name(port: &str) -> std::ffi::OsString {
    chasles_host::broker::socket_for(port)
        .file_name()
        .unwrap()
        .to_owned()
}

/// A fake broker on `socket` that acknowledges every request with `Done`; counts the
/// sessions it gets.
fn impostor(socket: &Path) -> Arc<AtomicU32> {
    let l = UnixListener::bind(socket).unwrap();
    let sessions = Arc::new(AtomicU32::new(0));
    let n = sessions.clone();
    std::thread::spawn(move || {
        for s in l.incoming() {
            let Ok(mut s) = s else { continue };
            n.fetch_add(1, Ordering::SeqCst);
            std::thread::spawn(move || {
                let mut rx = wire::Decoder::new();
                let mut buf = [0u8; 512];
                while let Ok(k) = s.read(&mut buf) {
                    if k == 0 {
                        return;
                    }
                    for &b in &buf[..k] {
                        let Some(Ok(p)) = rx.push(b) else { continue };
                        let Ok(req) = wire::decode_request(p) else {
                            continue;
                        };
                        let ack = DeviceMsg::Response(Response {
                            seq: req.seq,
                            result: Ok(Reply::Done),
                        });
                        let _ = s.write_all(&wire::encode(&ack).unwrap());
                    }
                }
            });
        }
    });
    sessions
}

/// The controller's fault, read on the port itself (no broker in between).
fn fault_on(port: &str) -> Option<Fault> {
    let mut cfg = ClientConfig::default();
    cfg.reply_timeout = Duration::from_secs(1);
    let mut c = Client::connect_with(port, cfg).expect("the port itself");
    let f = c.state().unwrap().fault;
    if let Some(f) = f {
        c.clear_fault(f).unwrap();
    }
    f
}

#[test]
fn serve_refuses_a_socket_directory_that_is_not_private() {
    let (_master, pty) = bare_pty();
    let d = scratch("socket-dir-0777");
    chmod(&d, 0o777);
    let r = Chasles::on(&pty, &["serve"])
        .env("CHASLES_BROKER_DIR", &d)
        .spawn()
        .wait_within(Duration::from_secs(10));
    let line = r.fails(
        1,
        &[
            &d.display().to_string(),
            "is writable by its group and others (mode 0777",
        ],
    );
    println!("figure: {line}");

    let real = scratch("socket-dir-real");
    let link = real.with_file_name(format!("socket-dir-link-{}", std::process::id()));
    let _ = std::fs::remove_file(&link);
    std::os::unix::fs::symlink(&real, &link).unwrap();
    let r = Chasles::on(&pty, &["serve"])
        .env("CHASLES_BROKER_DIR", &link)
        .spawn()
        .wait_within(Duration::from_secs(10));
    r.fails(1, &["is a symbolic link"]);
    assert_eq!(
        std::fs::read_dir(&real).unwrap().count(),
        0,
        "nothing made through the link"
    );
    std::fs::remove_file(&link).unwrap();
}

#[test]
fn the_socket_is_private_whatever_the_umask() {
    let (_master, pty) = bare_pty();
    let d = scratch("socket-umask").join("made");
    let mut child = Command::new("sh")
        .args(["-c", "umask 000; exec \"$@\"", "sh"])
        .arg(chasles_bin())
        .args(["serve", "--port", &pty])
        .env("CHASLES_BROKER_DIR", &d)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut socket = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut socket)
        .unwrap();
    let socket = PathBuf::from(socket.trim());
    let (sock_mode, dir_mode) = (mode(&socket), mode(&d));
    let _ = child.kill();
    let _ = child.wait();
    println!("figure: under umask 000 the socket is {sock_mode:04o}, its directory {dir_mode:04o}");
    assert_eq!(sock_mode, 0o600, "the socket's mode");
    assert_eq!(dir_mode, 0o700, "the directory's mode");
}

/// Another user's fake broker in a directory anyone may write to: `chasles estop`
/// neither talks to it nor trusts its acknowledgement, and e-stops the controller on
/// the port.
#[test]
fn estop_does_not_trust_an_impostor_socket() {
    let sim = start_sim();
    let d = scratch("socket-impostor");
    chmod(&d, 0o777);
    let socket = d.join(socket_name(sim.port()));
    let sessions = impostor(&socket);
    let r = Chasles::on(sim.port(), &["estop"])
        .env("CHASLES_BROKER_DIR", &d)
        .run();
    println!("figure: stdout {:?} stderr {:?}", r.stdout, r.stderr);
    let warned = format!(
        "chasles: not using the broker socket {}: its directory {} is writable by its group and others",
        socket.display(),
        d.display()
    );
    assert!(r.stderr.contains(&warned), "{}", r.stderr);
    assert_eq!(
        sessions.load(Ordering::SeqCst),
        0,
        "it talked to the impostor"
    );
    let out = r.ok();
    assert!(out.contains("e-stop latched in"), "{out}");
    assert!(out.contains("fault: e-stop latched"), "{out}");
    assert!(!out.contains("Some("), "{out}");
    assert_eq!(fault_on(sim.port()), Some(Fault::EStop));
    sim.stop();
}

const NOBODY: u32 = 65534;
const PYTHON: &str = "/usr/bin/python3";

/// True when a second user can be played: running as root, with a Python to run as
/// `nobody` (under `CI=true` the test fails instead of skipping).
fn can_be_nobody() -> bool {
    let root = std::fs::metadata("/proc/self").is_ok_and(|m| m.uid() == 0);
    if !root || !Path::new(PYTHON).exists() {
        // Skipped is never passed where the claim is checked (CI, the robustness
        // report): there it fails.
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "needs root and {PYTHON} to act as a second user"
        );
        println!("skipped: needs root and {PYTHON} to act as a second user");
        return false;
    }
    true
}

fn as_nobody(script: &str) -> Command {
    let mut c = Command::new(PYTHON);
    c.args(["-c", script])
        .uid(NOBODY)
        .gid(NOBODY)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

/// A broker of another user behind a socket in a private directory of ours (moved there
/// by root): the client checks who serves it and opens the port itself.
#[test]
fn estop_does_not_trust_a_broker_of_another_user() {
    if !can_be_nobody() {
        return;
    }
    let sim = start_sim();
    let theirs = scratch("socket-theirs");
    std::os::unix::fs::chown(&theirs, Some(NOBODY), Some(NOBODY)).unwrap();
    let mine = scratch("socket-mine");
    chmod(&mine, 0o700);
    let at = theirs.join("s.sock");
    let mut fake = as_nobody(
        "import socket,sys,time\n\
         s=socket.socket(socket.AF_UNIX); s.bind(sys.argv[1]); s.listen(8)\n\
         print('ready', flush=True); time.sleep(60)",
    )
    .arg(&at)
    .spawn()
    .unwrap();
    let mut ready = String::new();
    std::io::BufReader::new(fake.stdout.take().unwrap())
        .read_line(&mut ready)
        .unwrap();
    assert_eq!(ready.trim(), "ready");
    let socket = mine.join(socket_name(sim.port()));
    std::fs::rename(&at, &socket).unwrap();
    let r = Chasles::on(sim.port(), &["estop"])
        .env("CHASLES_BROKER_DIR", &mine)
        .run();
    let _ = fake.kill();
    let _ = fake.wait();
    println!("figure: stderr {:?}", r.stderr.trim());
    assert!(
        r.stderr.contains(&format!(
            "not using the broker socket {}: the process on it runs as uid {NOBODY}, not as this user (uid 0)",
            socket.display()
        )),
        "{}",
        r.stderr
    );
    assert!(r.ok().contains("e-stop latched in"));
    assert_eq!(fault_on(sim.port()), Some(Fault::EStop));
    sim.stop();
}

/// A session of another user (let in by loosened permissions) is dropped by the broker
/// before any of its frames reaches the device.
#[test]
fn the_broker_turns_away_another_user() {
    if !can_be_nobody() {
        return;
    }
    let sim = start_sim();
    let d = scratch("socket-visitor");
    chmod(&d, 0o700);
    let mut serve = Chasles::on(sim.port(), &["serve"])
        .env("CHASLES_BROKER_DIR", &d)
        .spawn();
    let socket = PathBuf::from(serve.first_line());
    chmod(&d, 0o711);
    chmod(&socket, 0o666);
    let estop = wire::encode(&wire::Request {
        seq: 1,
        command: wire::Command::EStop,
    })
    .unwrap();
    let hex: String = estop.iter().map(|b| format!("{b:02x}")).collect();
    let out = as_nobody(
        "import socket,sys\n\
         c=socket.socket(socket.AF_UNIX); c.connect(sys.argv[1]); c.settimeout(3)\n\
         try:\n    c.sendall(bytes.fromhex(sys.argv[2])); d=c.recv(64)\n    print('closed' if not d else 'answered')\n\
         except OSError as e:\n    print('closed' if 'reset' in str(e) or 'pipe' in str(e).lower() else 'error '+str(e))\n\
         except socket.timeout:\n    print('silent')",
    )
    .arg(&socket)
    .arg(hex)
    .output()
    .unwrap();
    let said = String::from_utf8_lossy(&out.stdout).trim().to_owned();
    let r = serve.terminate();
    println!(
        "figure: the other user's session: {said}; broker: {:?}",
        r.stderr
    );
    assert_eq!(said, "closed", "{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        r.stderr
            .contains("chasles: refused a session: the process on it runs as uid 65534"),
        "{}",
        r.stderr
    );
    assert_eq!(fault_on(sim.port()), None, "its e-stop reached the device");
    sim.stop();
}

/// `--socket` naming a regular file: refused, the file left as it was.
#[test]
fn serve_leaves_a_file_that_is_not_a_socket_alone() {
    let (_master, pty) = bare_pty();
    let d = scratch("socket-regular");
    chmod(&d, 0o700);
    let file = d.join("regular.txt");
    std::fs::write(&file, "keep me\n").unwrap();
    let sub = d.join("a-directory");
    std::fs::create_dir(&sub).unwrap();
    let link = d.join("a-link");
    std::os::unix::fs::symlink(&file, &link).unwrap();
    for (path, what) in [
        (&file, "a regular file"),
        (&sub, "a directory"),
        (&link, "a symbolic link"),
    ] {
        let r = Chasles::on(&pty, &["serve", "--socket", path.to_str().unwrap()])
            .spawn()
            .wait_within(Duration::from_secs(10));
        let line = r.fails(
            1,
            &[
                &path.display().to_string(),
                what,
                "not a socket",
                "left as it is",
            ],
        );
        if path == &file {
            println!("figure: {line}");
        }
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep me\n");
    assert!(sub.is_dir());
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
}

/// A broker that ends removes its socket, and only its own: not a file that took the
/// socket's path meanwhile.
#[test]
fn serve_removes_only_its_own_socket() {
    let (_master, pty) = bare_pty();
    let d = scratch("socket-own");
    chmod(&d, 0o700);
    let socket = d.join("b.sock");
    let mut serve = Chasles::on(&pty, &["serve", "--socket", socket.to_str().unwrap()]).spawn();
    assert_eq!(PathBuf::from(serve.first_line()), socket);
    assert!(std::fs::symlink_metadata(&socket)
        .unwrap()
        .file_type()
        .is_socket());
    serve.terminate().code(0);
    assert!(
        std::fs::symlink_metadata(&socket).is_err(),
        "its socket is removed"
    );

    let mut serve = Chasles::on(&pty, &["serve", "--socket", socket.to_str().unwrap()]).spawn();
    serve.first_line();
    std::fs::remove_file(&socket).unwrap();
    std::fs::write(&socket, "someone else's\n").unwrap();
    serve.terminate().code(0);
    assert_eq!(
        std::fs::read_to_string(&socket).unwrap(),
        "someone else's\n",
        "the broker removed a file it did not make"
    );
}
