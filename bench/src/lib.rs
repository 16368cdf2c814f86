//! Shared arms for the benchmarks: the UR5 read from `host/data/ur5.urdf` (chasles
//! through `chasles-host`'s URDF import, `k` through its own), and the same arm as a
//! DH table.

use chasles_core::{robots, Chain, JointLimits, Pose, Real};
use k::nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

pub use chasles_core::robots::UR5_DH;

pub mod ikgeo;
pub use chasles_testkit::rng;

/// The project's UR5 URDF (`host/data/ur5.urdf`).
pub const UR5_URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../host/data/ur5.urdf");

/// The UR5 as a chasles chain, read from [`UR5_URDF`] (`base_link` to `tool0`).
///
/// # Panics
/// If the file is missing or not a 6-joint chain.
#[must_use]
pub fn ur5<T: Real>() -> Chain<T, 6> {
    let u = chasles_host::urdf::load_chain(std::path::Path::new(UR5_URDF), "base_link", "tool0")
        .unwrap_or_else(|e| panic!("{UR5_URDF}: {e}"));
    match u.chain {
        chasles_host::AnyChain::C6(c) => c.cast(),
        other => panic!("UR5 URDF has {} joints", other.dof()),
    }
}

/// The UR5 with its links' inertias (UR's published masses and centres of mass), read
/// from [`UR5_URDF`].
///
/// # Panics
/// If the file is missing or its inertias are invalid.
#[must_use]
pub fn ur5_dynamics() -> chasles_core::DynamicChain<f64, 6> {
    let path = std::path::Path::new(UR5_URDF);
    let d = chasles_host::urdf::load_dynamics(path, "base_link", "tool0")
        .unwrap_or_else(|e| panic!("{UR5_URDF}: {e}"));
    let chasles_host::AnyChain::C6(chain) = d.arm.chain else {
        panic!("the UR5 has 6 joints")
    };
    let frames: [Pose<f64>; 6] = core::array::from_fn(|i| d.frames[i]);
    let bodies: [chasles_core::LinkInertia<f64>; 6] = core::array::from_fn(|i| d.bodies[i]);
    chasles_core::DynamicChain::new(chain, &frames, &bodies).expect("valid UR5 inertias")
}

/// The UR5 in `k`, read by `k` itself from [`UR5_URDF`].
///
/// # Panics
/// If `k` cannot read the file.
#[must_use]
pub fn k_ur5() -> k::SerialChain<f64> {
    let c = k::Chain::<f64>::from_urdf_file(UR5_URDF).unwrap_or_else(|e| panic!("{e}"));
    k::SerialChain::new_unchecked(c)
}

/// The UR5 as a chasles chain from its DH table ([`chasles_core::robots::ur5`]), without
/// joint limits.
///
/// # Panics
/// Never (the table is valid).
#[must_use]
pub fn ur5_dh<T: Real>() -> Chain<T, 6> {
    match robots::ur5().and_then(|c| c.with_limits([JointLimits::unlimited(); 6])) {
        Ok(c) => c,
        Err(e) => panic!("UR5 table is valid: {e}"),
    }
}

/// The PUMA-560 (standard DH; the spherical-wrist family with intersecting axes 1, 2),
/// tool frame at the wrist centre.
///
/// # Panics
/// Never (the table is valid).
#[must_use]
pub fn puma<T: Real>() -> Chain<T, 6> {
    const H: f64 = core::f64::consts::FRAC_PI_2;
    let (a, alpha, d) = (
        [0.0, 0.4318, 0.0203, 0.0, 0.0, 0.0],
        [H, 0.0, -H, H, -H, 0.0],
        [0.0, 0.0, 0.15005, 0.4318, 0.0, 0.0],
    );
    let rows: [chasles_core::DhRow<T>; 6] = core::array::from_fn(|i| {
        chasles_core::DhRow::revolute(
            T::of_f64(a[i]),
            T::of_f64(alpha[i]),
            T::of_f64(d[i]),
            T::zero(),
        )
    });
    chasles_core::chain_from_dh(
        &rows,
        chasles_core::DhConvention::Standard,
        &Pose::identity(),
        [JointLimits::unlimited(); 6],
    )
    .expect("PUMA table is valid")
}

/// A 7-DoF redundant arm: the Franka Panda ([`chasles_core::robots::panda`]) with its
/// position limits.
///
/// # Panics
/// Never (the table is valid).
#[must_use]
pub fn panda() -> Chain<f64, 7> {
    match robots::panda() {
        Ok(c) => c,
        Err(e) => panic!("Panda table is valid: {e}"),
    }
}

/// A 5-DoF arm (KUKA youBot-like, [`chasles_core::robots::arm5`]) with its asymmetric
/// limits, the one of `core/tests/ik_limits.rs`.
///
/// # Panics
/// Never (the table is valid).
#[must_use]
pub fn arm5() -> Chain<f64, 5> {
    match robots::arm5() {
        Ok(c) => c,
        Err(e) => panic!("5-DoF table is valid: {e}"),
    }
}

/// Deterministic pseudo-random configurations in [−π, π]⁶.
#[must_use]
pub fn configs(n: usize) -> Vec<[f64; 6]> {
    let mut rng = rng::Rng(0x2545_F491_4F6C_DD1D);
    (0..n)
        .map(|_| {
            core::array::from_fn(|_| {
                rng.unit() * 2.0 * core::f64::consts::PI - core::f64::consts::PI
            })
        })
        .collect()
}

/// The UR5 (DH table) in `k`: each node carries the previous DH row's fixed part as its origin and
/// a rotation about its z axis; a fixed end node carries the last row's fixed part.
pub fn k_ur5_dh() -> k::SerialChain<f64> {
    let fixed = |(a, alpha, d): (f64, f64, f64)| {
        // Tz(d) Tx(a) Rx(α) (θ offsets are zero).
        Isometry3::from_parts(
            Translation3::new(a, 0.0, d),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), alpha),
        )
    };
    let mut nodes = Vec::new();
    for i in 0..6 {
        let origin = if i == 0 {
            Isometry3::identity()
        } else {
            fixed(UR5_DH[i - 1])
        };
        nodes.push(
            k::NodeBuilder::new()
                .name(&format!("j{i}"))
                .origin(origin)
                .joint_type(k::JointType::Rotational {
                    axis: Vector3::z_axis(),
                })
                .into_node(),
        );
    }
    nodes.push(
        k::NodeBuilder::new()
            .name("tool")
            .origin(fixed(UR5_DH[5]))
            .joint_type(k::JointType::Fixed)
            .into_node(),
    );
    for w in nodes.windows(2) {
        w[1].set_parent(&w[0]);
    }
    k::SerialChain::new_unchecked(k::Chain::from_nodes(nodes))
}

/// Where the benches keep criterion's results (the workspace's `target/criterion`).
#[must_use]
pub fn criterion_dir() -> std::path::PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map_or_else(
            || std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../target"),
            std::path::PathBuf::from,
        )
        .join("criterion")
}

static START: std::sync::OnceLock<std::time::SystemTime> = std::sync::OnceLock::new();

/// Criterion configured to write to [`criterion_dir`] (so [`median_ns`] finds it).
#[must_use]
pub fn criterion() -> criterion::Criterion {
    START.get_or_init(std::time::SystemTime::now);
    criterion::Criterion::default()
        .output_directory(&criterion_dir())
        .configure_from_args()
}

/// The median (ns) criterion measured for `group/id` in this process (since
/// [`criterion`] was called), from its `estimates.json`; `None` if not measured.
#[must_use]
pub fn median_ns(group: &str, id: &str) -> Option<f64> {
    let path = criterion_dir()
        .join(group)
        .join(id)
        .join("new/estimates.json");
    let start = START.get()?;
    if std::fs::metadata(&path).ok()?.modified().ok()? < *start {
        return None;
    }
    let text = std::fs::read_to_string(path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v["median"]["point_estimate"].as_f64()
}

/// Prints, for each `(label, peer id, chasles id)`, both medians and `peer / chasles`
/// (how many times faster chasles is), from the run that just finished.
pub fn print_ratios(group: &str, rows: &[(&str, &str, &str)]) {
    println!("\nratios, {group} (criterion medians of this run; > 1: chasles faster)");
    for (label, peer, ours) in rows {
        match (median_ns(group, peer), median_ns(group, ours)) {
            (Some(p), Some(o)) => {
                println!(
                    "  {label:<40} {peer} {p:>9.1} ns / {ours} {o:>9.1} ns = {:.2}×",
                    p / o
                )
            }
            _ => println!("  {label:<40} (not measured in this run: {peer}, {ours})"),
        }
    }
}
