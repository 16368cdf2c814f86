//! The configuration store under QEMU, through semihosting: the `chasles-qemu-storage`
//! self-test image (beside `CHASLES_QEMU_ELF`) saves a record into
//! `chasles-flash.bin` in QEMU's working directory, and the next QEMU process loads
//! it. Without the file the image has no storage. The file QEMU wrote is then read by
//! the host simulator's backend (`FileFlash`): one slot format on both.
//!
//! Needs the QEMU images: ignored without them (reported as skipped), failing in CI
//! (`CI=true`).

use std::path::Path;
use std::process::{Command, Stdio};

use chasles_firmware::storage::file::open_store;
use chasles_tests::board::qemu_image;

/// Runs the storage image once with `dir` as QEMU's working directory: (success, stdout).
fn run_once(elf: &Path, dir: &Path) -> (bool, String) {
    let out = Command::new("qemu-system-arm")
        .current_dir(dir)
        .args([
            "-cpu",
            "cortex-m4",
            "-machine",
            "mps2-an386",
            "-nographic",
            "-monitor",
            "none",
            "-semihosting-config",
            "enable=on,target=native",
            "-kernel",
        ])
        .arg(elf)
        .stdin(Stdio::null())
        .output()
        .unwrap_or_else(|e| panic!("cannot start qemu-system-arm: {e}"));
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
    )
}

#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn a_record_saved_under_qemu_survives_a_restart_of_qemu() {
    let elf = qemu_image().with_file_name("chasles-qemu-storage");
    assert!(
        elf.is_file(),
        "{} is missing: `cargo xtask firmware` builds it",
        elf.display()
    );
    let dir = std::env::temp_dir().join(format!("chasles-qemu-storage-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");

    // No flash file: no storage.
    let (ok, out) = run_once(&elf, &dir);
    assert!(!ok && out.contains("no usable chasles-flash.bin"), "{out}");
    assert!(!dir.join("chasles-flash.bin").exists());

    // An empty file is an erased flash; each run loads the previous run's record.
    let file = dir.join("chasles-flash.bin");
    std::fs::write(&file, b"").expect("empty flash file");
    for run in 0..3u32 {
        let (ok, out) = run_once(&elf, &dir);
        assert!(ok, "run {run}: {out}");
        let loaded = if run == 0 {
            "storage: loaded none".to_owned()
        } else {
            format!("storage: loaded run {run}")
        };
        assert!(out.contains(&loaded), "run {run}: {out}");
        let saved = format!("storage: saved run {} seq {}", run + 1, run + 1);
        assert!(out.contains(&saved), "run {run}: {out}");
    }
    assert_eq!(std::fs::metadata(&file).expect("file").len(), 8192);

    // The host backend reads what QEMU wrote: run 3's record, sequence 3.
    let mut store = open_store(&file).expect("the host opens QEMU's flash file");
    assert_eq!(store.sequence(), Some(3));
    let mut buf = vec![0u8; 2048];
    let rec = store.load(&mut buf).expect("load").expect("a record");
    assert_eq!(rec.len(), 1001);
    assert_eq!(rec[..4], 3u32.to_le_bytes());
    // And QEMU reads what the host wrote over it (a record of another length: the
    // image checks its own pattern, so it refuses it and fails).
    store.save(b"host record").expect("save");
    drop(store);
    let (ok, out) = run_once(&elf, &dir);
    assert!(!ok && out.contains("not the one saved"), "{out}");

    // A file of the wrong size is not used.
    std::fs::write(&file, [0u8; 100]).expect("short file");
    let (ok, out) = run_once(&elf, &dir);
    assert!(!ok && out.contains("no usable chasles-flash.bin"), "{out}");
    assert_eq!(std::fs::read(&file).expect("file"), [0u8; 100]);
    let _ = std::fs::remove_dir_all(&dir);
}
