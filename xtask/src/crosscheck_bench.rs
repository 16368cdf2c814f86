//! `cargo xtask crosscheck --bench`: Pinocchio's C++ kinematics timed on this machine in
//! the same minute as chasles' criterion bench, on the same URDF arm.
//!
//! A small C++ program (`pin_bench.cpp`) is compiled against the headers of the pip
//! `pin` wheel (header-only, so all of it is built with `-march=native`) (plus the header-only `cmeel-eigen` wheel for Eigen), with
//! `-O3 -march=native`. It builds the arm exactly as Pinocchio's own URDF parser does
//! (dumped through its Python bindings by `pin_dump.py`: the wheel ships no urdfdom
//! headers) and times `forwardKinematics` and `computeJointJacobians` +
//! `updateFramePlacements` + `getFrameJacobian` over 64 pseudo-random configurations.
//! Then `cargo bench -p chasles-bench --bench kinematics` runs, and the ratios are
//! printed. Optional, like `crosscheck`: it needs the pip packages and a C++ compiler.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use crate::exec::{cargo, run};

const CPP: &str = include_str!("pin_bench.cpp");
const DUMP: &str = include_str!("pin_dump.py");

fn python(code: &str) -> Option<String> {
    let o = Command::new("python3").args(["-c", code]).output().ok()?;
    o.status
        .success()
        .then(|| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

/// The wheel's install prefix (`…/site-packages/cmeel.prefix`).
fn cmeel_prefix() -> Option<PathBuf> {
    let p = python("import cmeel, os; print(os.path.join(os.path.dirname(os.path.dirname(cmeel.__file__)), 'cmeel.prefix'))")?;
    let p = PathBuf::from(p);
    p.join("include/pinocchio").is_dir().then_some(p)
}

fn pip_install(pkgs: &[&str]) -> Result<(), String> {
    let mut pip = Command::new("python3");
    pip.args(["-m", "pip", "install", "--quiet"]).args(pkgs);
    run(pip, &format!("installing {} (pip)", pkgs.join(", ")))
}

/// Compiles the timing program into `target/pin_bench/` (again only when it changed).
fn build(root: &Path, prefix: &Path) -> Result<PathBuf, String> {
    let dir = root.join("target/pin_bench");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let src = dir.join("pin_bench.cpp");
    let exe = dir.join("pin_bench");
    let same = std::fs::read_to_string(&src).is_ok_and(|s| s == CPP);
    if same && exe.is_file() {
        return Ok(exe);
    }
    std::fs::write(&src, CPP).map_err(|e| format!("{}: {e}", src.display()))?;
    // Header-only use: the wheel's precompiled instantiations are built for baseline
    // x86-64 and do not mix with -march=native code (Eigen's alignment differs).
    let inc = prefix.join("include");
    let mut cc = Command::new(std::env::var("CXX").unwrap_or_else(|_| "c++".into()));
    cc.args(["-O3", "-march=native", "-DNDEBUG", "-std=c++17"])
        // The compile definitions of the wheel's pinocchio CMake targets.
        .args([
            "-DBOOST_MPL_LIMIT_LIST_SIZE=30",
            "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
            "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
            "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
        ])
        .arg(format!("-I{}", inc.display()))
        .arg(format!("-I{}", inc.join("eigen3").display()))
        .arg(&src)
        .arg("-o")
        .arg(&exe);
    run(
        cc,
        "compiling the Pinocchio timing program (c++ -O3 -march=native)",
    )?;
    Ok(exe)
}

/// The median (ns) of a criterion estimates file.
fn criterion_median(path: &Path) -> Option<f64> {
    let s = std::fs::read_to_string(path).ok()?;
    let m = s.find("\"median\"")?;
    let rest = s.get(m..)?;
    let p = rest.find("\"point_estimate\":")? + "\"point_estimate\":".len();
    let tail = rest.get(p..)?;
    let end = tail.find([',', '}'])?;
    tail.get(..end)?.trim().parse().ok()
}

fn pinocchio_times(exe: &Path, urdf: &Path, tip: &str) -> Result<(f64, f64), String> {
    let dump = Command::new("python3")
        .args(["-c", DUMP])
        .arg(urdf)
        .arg(tip)
        .output()
        .map_err(|e| format!("python3: {e}"))?;
    if !dump.status.success() {
        return Err(format!(
            "dumping the Pinocchio model: {}",
            String::from_utf8_lossy(&dump.stderr)
        ));
    }
    let mut child = Command::new(exe)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .map_err(|e| format!("{}: {e}", exe.display()))?;
    if let Some(mut i) = child.stdin.take() {
        use std::io::Write;
        i.write_all(&dump.stdout)
            .map_err(|e| format!("pin_bench stdin: {e}"))?;
    }
    let out = child
        .wait_with_output()
        .map_err(|e| format!("pin_bench: {e}"))?;
    let text = String::from_utf8_lossy(&out.stdout);
    print!("{text}");
    if !out.status.success() {
        return Err("pin_bench failed".into());
    }
    let ns = |key: &str| {
        text.lines()
            .find(|l| l.starts_with(key))
            .and_then(|l| l.split_whitespace().rev().nth(1))
            .and_then(|v| v.parse::<f64>().ok())
            .ok_or_else(|| format!("pin_bench printed no `{key}`"))
    };
    Ok((
        ns("pinocchio forwardKinematics")?,
        ns("pinocchio computeJointJacobians")?,
    ))
}

/// Runs the timing comparison (see the module docs).
pub fn crosscheck_bench(root: &Path) -> Result<(), String> {
    if python("import pinocchio").is_none() {
        pip_install(&["pin"])?;
    }
    let prefix = cmeel_prefix().ok_or("the pip pin wheel's cmeel.prefix was not found")?;
    if !prefix.join("include/eigen3/Eigen").is_dir() {
        pip_install(&["cmeel-eigen"])?;
    }
    let exe = build(root, &prefix)?;
    let urdf = root.join("host/data/ur5.urdf");
    let (pin_fk, pin_fkj) = pinocchio_times(&exe, &urdf, "tool0")?;
    let mut b = cargo(root);
    b.args([
        "bench",
        "-p",
        "chasles-bench",
        "--bench",
        "kinematics",
        "--",
        "--warm-up-time",
        "1",
        "--measurement-time",
        "3",
        "f64_fk",
    ]);
    run(b, "chasles criterion bench (kinematics, f64)")?;
    // Pinocchio again right after, so both sides see the same machine load.
    let (pin_fk2, pin_fkj2) = pinocchio_times(&exe, &urdf, "tool0")?;
    let pin_fk = pin_fk.min(pin_fk2);
    let pin_fkj = pin_fkj.min(pin_fkj2);
    let crit = root.join("target/criterion/ur5");
    let ours_fk = criterion_median(&crit.join("chasles_f64_fk/new/estimates.json"))
        .ok_or("no criterion result for chasles_f64_fk")?;
    let ours_fkj = criterion_median(&crit.join("chasles_f64_fk_js_jb/new/estimates.json"))
        .ok_or("no criterion result for chasles_f64_fk_js_jb")?;
    println!("\nUR5 from host/data/ur5.urdf, same machine, same minute (medians):");
    println!(
        "  FK:                 Pinocchio {pin_fk:.1} ns, chasles {ours_fk:.1} ns: chasles {:.2}× faster",
        pin_fk / ours_fk
    );
    println!(
        "  FK + Jacobian(s):   Pinocchio {pin_fkj:.1} ns (one frame Jacobian), chasles {ours_fkj:.1} ns (J^s and J^b): chasles {:.2}× faster",
        pin_fkj / ours_fkj
    );
    Ok(())
}
