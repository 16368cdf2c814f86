use std::path::Path;

use chasles_core::{
    Chain, ChainBuilder, InertiaError, JointKind, JointLimits, Joints, LinkInertia, Mat3, Pose,
    Vec3,
};

use super::dynamics::link_inertia;
use super::parse::{root_element, NonFiniteNumbers};
use super::*;

/// A robot from `body` (links and joints).
fn robot(body: &str) -> String {
    format!(r#"<?xml version="1.0"?><robot name="t">{body}</robot>"#)
}

fn links(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!(r#"<link name="{n}"/>"#))
        .collect()
}

fn joint(name: &str, kind: &str, parent: &str, child: &str, extra: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>{extra}</joint>"#
    )
}

const LIM: &str = r#"<limit lower="-1" upper="2" effort="1" velocity="3"/>"#;

fn err(xml: &str, base: &str, tip: &str) -> UrdfError {
    chain_from_str(xml, base, tip).expect_err("import should fail")
}

#[test]
fn kinds_limits_and_names() {
    let xml = robot(&format!(
        "{}{}{}{}",
        links(&["a", "b", "c", "d"]),
        joint(
            "r",
            "revolute",
            "a",
            "b",
            &format!(r#"<axis xyz="0 0 1"/>{LIM}"#)
        ),
        joint(
            "c",
            "continuous",
            "b",
            "c",
            r#"<axis xyz="0 3 0"/><limit effort="1" velocity="0"/>"#
        ),
        joint(
            "p",
            "prismatic",
            "c",
            "d",
            r#"<limit lower="0" upper="0.5" effort="1" velocity="0.2"/>"#
        ),
    ));
    let arm = chain_from_str(&xml, "a", "d").unwrap();
    assert_eq!(arm.joint_names, ["r", "c", "p"]);
    assert_eq!(
        (arm.base.as_str(), arm.tip.as_str(), arm.robot.as_str()),
        ("a", "d", "t")
    );
    assert_eq!(
        arm.chain.kinds(),
        [
            JointKind::Revolute,
            JointKind::Revolute,
            JointKind::Prismatic
        ]
    );
    let l = arm.chain.limits();
    assert_eq!((l[0].lower, l[0].upper, l[0].velocity), (-1.0, 2.0, 3.0));
    // Continuous: no position limit; velocity 0 means none either; acceleration and
    // jerk take the defaults (URDF has none).
    assert_eq!(
        l[1],
        JointLimits::new(f64::NEG_INFINITY, f64::INFINITY, f64::INFINITY)
    );
    assert_eq!((l[0].acceleration, l[0].jerk), (10.0, 100.0));
    assert_eq!((l[2].lower, l[2].upper, l[2].velocity), (0.0, 0.5, 0.2));
    // Axes normalised; the prismatic axis defaults to x.
    let s = arm.chain.space_screws();
    assert_eq!(s[1].angular(), Vec3::y());
    assert_eq!(s[2].linear(), Vec3::x());
}

#[test]
fn missing_limit_bounds_mean_unlimited() {
    // URDF 1.0 without <limit>: urdf-rs reports 0/0/0.
    let xml = robot(&format!(
        "{}{}",
        links(&["a", "b"]),
        joint("r", "revolute", "a", "b", "")
    ));
    let arm = chain_from_str(&xml, "a", "b").unwrap();
    assert_eq!(
        arm.chain.limits()[0],
        JointLimits::new(f64::NEG_INFINITY, f64::INFINITY, f64::INFINITY)
    );
    // URDF 1.2: omitted attributes are infinite.
    let xml = format!(
        r#"<robot name="t" version="1.2">{}{}</robot>"#,
        links(&["a", "b"]),
        joint("r", "revolute", "a", "b", r#"<limit lower="-1"/>"#)
    );
    let arm = chain_from_str(&xml, "a", "b").unwrap();
    let l = arm.chain.limits()[0];
    assert_eq!(
        (l.lower, l.upper, l.velocity),
        (-1.0, f64::INFINITY, f64::INFINITY)
    );
}

/// The fixed-joint file, against a naive product of its transforms in URDF order
/// (origin, then the joint's rotation about its axis) — no screws involved.
#[test]
fn fixed_joints_fold_into_neighbours() {
    use chasles_core::nalgebra::{Rotation3, Unit};
    let xml = include_str!("../../tests/data/fixed_middle.urdf");
    let arm = chain_from_str(xml, "base", "tool").unwrap();
    assert_eq!(arm.joint_names, ["j1", "j2"]);
    let crate::AnyChain::C2(chain) = arm.chain else {
        panic!("expected a 2-joint chain")
    };
    let o = |xyz: [f64; 3], rpy: [f64; 3]| Pose::from_xyz_rpy(xyz, rpy);
    let rot = |axis: Vec3<f64>, q: f64| {
        let r = Rotation3::from_axis_angle(&Unit::new_normalize(axis), q);
        Pose::new(*r.matrix(), Vec3::zeros())
    };
    let half_pi = std::f64::consts::FRAC_PI_2;
    for (q1, q2) in [(0.0, 0.0), (0.3, -1.1), (-2.0, 1.7)] {
        let expected = o([0.1, 0.2, 0.3], [0.1, 0.2, 0.3])
            * o([0.0, 0.0, 0.5], [0.0; 3])
            * rot(Vec3::z(), q1)
            * o([0.4, 0.0, 0.0], [half_pi, 0.0, 0.3])
            * o([0.0, 0.2, 0.0], [0.0, 0.5, 0.0])
            * rot(Vec3::new(1.0, 1.0, 0.0), q2)
            * o([0.0, 0.0, 0.1], [0.0, 0.0, -0.7]);
        let got = chain.fk(&Joints::<f64, 2>::new(q1, q2));
        assert!(got.max_abs_diff(&expected) < 1e-14, "{q1} {q2}");
    }
    // Mid-chain base and a branch tip work too.
    let arm = chain_from_str(xml, "link1", "finger").unwrap();
    assert_eq!(arm.joint_names, ["j2", "finger_joint"]);
    // And the same walk through the builder by hand gives identical screws.
    let mut b = ChainBuilder::<f64, 2>::new();
    b.fixed(&o([0.1, 0.2, 0.3], [0.1, 0.2, 0.3]))
        .fixed(&o([0.0, 0.0, 0.5], [0.0; 3]))
        .joint(
            JointKind::Revolute,
            &Vec3::z(),
            JointLimits::new(-2.0, 2.0, 1.5),
        )
        .fixed(&o([0.4, 0.0, 0.0], [half_pi, 0.0, 0.3]))
        .fixed(&o([0.0, 0.2, 0.0], [0.0, 0.5, 0.0]))
        .joint(
            JointKind::Revolute,
            &Vec3::new(1.0, 1.0, 0.0).normalize(),
            JointLimits::new(-2.0, 2.0, 1.5),
        )
        .fixed(&o([0.0, 0.0, 0.1], [0.0, 0.0, -0.7]));
    let by_hand: Chain<f64, 2> = b.build().unwrap();
    assert_eq!(by_hand, chain);
}

#[test]
fn missing_links() {
    let xml = robot(&format!(
        "{}{}",
        links(&["a", "b"]),
        joint("j", "revolute", "a", "b", LIM)
    ));
    match err(&xml, "x", "b") {
        UrdfError::MissingBase { link, known } => {
            assert_eq!(link, "x");
            assert_eq!(known, ["a", "b"]);
        }
        e => panic!("{e}"),
    }
    assert!(matches!(err(&xml, "a", "y"), UrdfError::MissingTip { link, .. } if link == "y"));
}

#[test]
fn not_descendant() {
    let xml = robot(&format!(
        "{}{}{}",
        links(&["a", "b", "c"]),
        joint("j1", "revolute", "a", "b", LIM),
        joint("j2", "revolute", "a", "c", LIM),
    ));
    assert!(matches!(
        err(&xml, "b", "a"),
        UrdfError::NotDescendant { reversed: true, .. }
    ));
    let e = err(&xml, "b", "c");
    assert!(matches!(
        e,
        UrdfError::NotDescendant {
            reversed: false,
            ..
        }
    ));
    assert_eq!(
        e.to_string(),
        "tip link `c` is not a descendant of base link `b`"
    );
}

#[test]
fn broken_trees() {
    let two_parents = robot(&format!(
        "{}{}{}",
        links(&["a", "b", "c"]),
        joint("j1", "revolute", "a", "c", LIM),
        joint("j2", "revolute", "b", "c", LIM),
    ));
    assert!(
        matches!(err(&two_parents, "a", "c"), UrdfError::MultipleParents { link } if link == "c")
    );
    let cycle = robot(&format!(
        "{}{}{}",
        links(&["a", "b", "c"]),
        joint("j1", "revolute", "a", "b", LIM),
        joint("j2", "revolute", "b", "a", LIM),
    ));
    assert!(matches!(err(&cycle, "c", "b"), UrdfError::Cycle { .. }));
}

#[test]
fn unsupported_joints_are_named() {
    for kind in ["floating", "planar", "spherical"] {
        let xml = robot(&format!(
            "{}{}{}",
            links(&["a", "b", "c"]),
            joint("ok", "revolute", "a", "b", LIM),
            joint("odd", kind, "b", "c", ""),
        ));
        match err(&xml, "a", "c") {
            UrdfError::UnsupportedJoint { joint, kind: k } => {
                assert_eq!((joint.as_str(), k), ("odd", kind));
            }
            e => panic!("{e}"),
        }
        // Off the chain it does not matter.
        assert_eq!(chain_from_str(&xml, "a", "b").unwrap().dof(), 1);
    }
    let mimic = robot(&format!(
        "{}{}{}",
        links(&["a", "b", "c"]),
        joint("j1", "revolute", "a", "b", LIM),
        joint(
            "m",
            "revolute",
            "b",
            "c",
            &format!(r#"{LIM}<mimic joint="j1"/>"#)
        ),
    ));
    assert!(matches!(
        err(&mimic, "a", "c"),
        UrdfError::MimicJoint { joint, leader } if joint == "m" && leader == "j1"
    ));
    // A mimic joint whose leader is off the chain is a coordinate of the chain: the
    // leader `j1` hangs off `a` on another branch.
    let branch = robot(&format!(
        "{}{}{}",
        links(&["a", "b", "c"]),
        joint("j1", "revolute", "a", "b", LIM),
        joint(
            "m",
            "revolute",
            "a",
            "c",
            &format!(r#"{LIM}<mimic joint="j1" multiplier="-1"/>"#)
        ),
    ));
    let c = chain_from_str(&branch, "a", "c").unwrap();
    assert_eq!(c.joint_names, ["m"]);
    // Off the path it does not matter either.
    assert_eq!(chain_from_str(&mimic, "a", "b").unwrap().dof(), 1);
}

#[test]
fn bad_joint_values() {
    let one = |extra: &str| {
        robot(&format!(
            "{}{}",
            links(&["a", "b"]),
            joint("j", "revolute", "a", "b", extra)
        ))
    };
    assert!(matches!(
        err(&one(&format!(r#"<axis xyz="0 0 0"/>{LIM}"#)), "a", "b"),
        UrdfError::ZeroAxis { joint, .. } if joint == "j"
    ));
    assert!(matches!(
        err(&one(&format!(r#"<origin xyz="0 nan 0"/>{LIM}"#)), "a", "b"),
        UrdfError::NonFinite { .. }
    ));
    assert!(matches!(
        err(&one(&format!(r#"<axis xyz="0 inf 0"/>{LIM}"#)), "a", "b"),
        UrdfError::NonFinite { .. }
    ));
    assert!(matches!(
        err(&one(r#"<limit lower="1" upper="-1" effort="1" velocity="1"/>"#), "a", "b"),
        UrdfError::LimitsOrder { lower, upper, .. } if lower == 1.0 && upper == -1.0
    ));
    assert!(matches!(
        err(&one(r#"<limit lower="-1" upper="1" effort="1" velocity="-2"/>"#), "a", "b"),
        UrdfError::NegativeVelocity { velocity, .. } if velocity == -2.0
    ));
}

/// Every number the chain reads must be finite as written: `1e309` (infinite once
/// parsed) and `inf` are refused, naming the joint, the attribute and the value —
/// in URDF 1.2 too, where a bound left out reads as infinite and still means none.
#[test]
fn non_finite_numbers_are_refused_as_written() {
    let with = |version: &str, extra: &str| {
        format!(
            r#"<robot name="t"{version}>{}{}{}</robot>"#,
            links(&["a", "b", "c"]),
            joint("j", "revolute", "a", "b", extra),
            // Off the chain a-b: does not matter.
            joint(
                "off",
                "revolute",
                "a",
                "c",
                r#"<origin xyz="1e309 0 0"/><limit lower="-1" upper="inf" effort="1" velocity="1e400"/>"#
            ),
        )
    };
    let cases = [
        (
            r#"<limit lower="-1" upper="1e309" effort="1" velocity="1"/>"#,
            ("limit", "upper", "1e309"),
        ),
        (
            r#"<limit lower="-1e309" upper="1" effort="1" velocity="1"/>"#,
            ("limit", "lower", "-1e309"),
        ),
        (
            r#"<limit lower="-1" upper="1" effort="1" velocity="inf"/>"#,
            ("limit", "velocity", "inf"),
        ),
        (
            r#"<origin xyz="0 0 1" rpy="0 1e309 0"/>"#,
            ("origin", "rpy", "0 1e309 0"),
        ),
        (r#"<axis xyz="0 0 -1e999"/>"#, ("axis", "xyz", "0 0 -1e999")),
    ];
    for version in ["", r#" version="1.2""#] {
        for (extra, (element, attribute, value)) in cases {
            let e = err(&with(version, extra), "a", "b");
            assert!(
                matches!(&e, UrdfError::NonFinite { joint, element: el, attribute: at, value: v }
                        if joint == "j" && *el == element && *at == attribute && v == value),
                "{version} {extra}: {e:?}"
            );
            assert_eq!(
                    e.to_string(),
                    format!("joint `j` has a non-finite number: <{element} {attribute}=\"{value}\"> (a finite one is needed)")
                );
        }
        // The finite chain beside the bad joint imports.
        assert!(chain_from_str(&with(version, LIM), "a", "b").is_ok());
    }
    // A fixed joint's origin is read too.
    let fixed = robot(&format!(
        "{}{}{}",
        links(&["a", "b", "c"]),
        joint("f", "fixed", "a", "b", r#"<origin xyz="1e309 0 0"/>"#),
        joint("j", "revolute", "b", "c", LIM),
    ));
    assert!(matches!(err(&fixed, "a", "c"), UrdfError::NonFinite { joint, .. } if joint == "f"));
    // Without the text (a parsed robot): what the values show.
    let parsed = urdf_rs::read_from_string(&with("", cases[0].0)).unwrap();
    let e = chain_from_robot(&parsed, "a", "b").unwrap_err();
    assert!(
        matches!(&e, UrdfError::NonFinite { attribute: "upper", value, .. } if value == "inf"),
        "{e:?}"
    );
}

/// An axis is normalised after scaling by its largest component: a huge or a tiny
/// one keeps its direction (its norm would overflow or underflow), a zero one is
/// refused.
#[test]
fn huge_and_tiny_axes_keep_their_direction() {
    let one = |axis: &str| {
        robot(&format!(
            "{}{}",
            links(&["a", "b"]),
            joint(
                "j",
                "revolute",
                "a",
                "b",
                &format!(r#"<origin xyz="0.1 0.2 0.3"/><axis xyz="{axis}"/>{LIM}"#)
            )
        ))
    };
    let screws = |axis: &str| {
        chain_from_str(&one(axis), "a", "b")
            .unwrap_or_else(|e| panic!("{axis}: {e}"))
            .chain
            .space_screws()[0]
    };
    for (huge, plain) in [
        ("1e300 0 0", "1 0 0"),
        ("1e200 1e200 0", "1 1 0"),
        ("0 -1.7e308 1.7e308", "0 -1 1"),
        ("1e-320 0 0", "1 0 0"),
        ("3e-310 0 3e-310", "1 0 1"),
    ] {
        assert_eq!(screws(huge), screws(plain), "{huge}");
    }
    let e = err(&one("0 0 0"), "a", "b");
    assert_eq!(
        e.to_string(),
        "joint `j` has a zero axis (<axis xyz=\"0 0 0\">): a movable joint needs a direction"
    );
}

#[test]
fn joint_counts() {
    let fixed_only = robot(&format!(
        "{}{}",
        links(&["a", "b"]),
        joint("f", "fixed", "a", "b", "")
    ));
    assert!(matches!(
        err(&fixed_only, "a", "b"),
        UrdfError::NoJoints { .. }
    ));
    assert!(matches!(
        err(&fixed_only, "a", "a"),
        UrdfError::NoJoints { .. }
    ));
    let nine = include_str!("../../tests/data/nine_joints.urdf");
    assert!(matches!(
        err(nine, "l0", "l9"),
        UrdfError::TooManyJoints { found: 9, .. }
    ));
    assert_eq!(chain_from_str(nine, "l0", "l8").unwrap().dof(), 8);
    assert_eq!(chain_from_str(nine, "l1", "l9").unwrap().dof(), 8);
}

#[test]
fn file_errors() {
    let missing = Path::new("/nonexistent/robot.urdf");
    assert!(matches!(
        load_chain(missing, "a", "b"),
        Err(UrdfError::Read { .. })
    ));
    assert!(matches!(
        chain_from_str("<robot name=\"x\"><link name=", "a", "b"),
        Err(UrdfError::Parse { .. })
    ));
    assert!(matches!(
        chain_from_str("not xml at all", "a", "b"),
        Err(UrdfError::Parse { .. })
    ));
}

#[test]
fn root_elements() {
    assert_eq!(root_element("<robot name=\"r\"/>"), Some("robot"));
    assert_eq!(
        root_element("\u{feff}<?xml version=\"1.0\"?>\n<!-- c -->\n<!DOCTYPE svg>\n<svg:svg>"),
        Some("svg")
    );
    assert_eq!(root_element("<launch>"), Some("launch"));
    assert_eq!(root_element("not xml"), None);
    assert!(matches!(
        chain_from_str("<svg xmlns=\"http://www.w3.org/2000/svg\"/>", "a", "b"),
        Err(UrdfError::NotUrdf { xacro: false, .. })
    ));
    assert!(matches!(
        chain_from_str(
            "<robot name=\"r\"><xacro:macro name=\"m\"/></robot>",
            "a",
            "b"
        ),
        Err(UrdfError::NotUrdf { xacro: true, .. })
    ));
}

// ---- inertias ----

fn inertial_link(name: &str, inertial: &str) -> String {
    format!(r#"<link name="{name}"><inertial>{inertial}</inertial></link>"#)
}

fn inertial(xyz: &str, rpy: &str, m: f64, d: [f64; 3]) -> String {
    format!(
        r#"<origin xyz="{xyz}" rpy="{rpy}"/><mass value="{m}"/><inertia ixx="{}" ixy="0" ixz="0" iyy="{}" iyz="0" izz="{}"/>"#,
        d[0], d[1], d[2]
    )
}

fn dyn_err(xml: &str, base: &str, tip: &str) -> UrdfError {
    dynamics_from_str(xml, base, tip).expect_err("dynamics import should fail")
}

/// The inertia tensor is given in the inertial origin's rotated axes: the body's
/// tensor in the link frame is `R diag Rᵀ`, its centre of mass the origin's xyz.
#[test]
fn inertial_with_a_rotated_origin() {
    let xml = robot(&format!(
        "{}{}{}",
        links(&["a"]),
        inertial_link(
            "b",
            &inertial("0.1 0.2 0.3", "0.4 -0.5 0.6", 2.0, [0.01, 0.02, 0.025])
        ),
        joint(
            "j",
            "revolute",
            "a",
            "b",
            &format!(r#"<origin xyz="0 0 1" rpy="0.3 0 0"/><axis xyz="0 1 0"/>{LIM}"#)
        ),
    ));
    let d = dynamics_from_str(&xml, "a", "b").unwrap();
    assert_eq!(d.bodies.len(), 1);
    assert_eq!(d.body_links, [vec!["b".to_owned()]]);
    let r = chasles_core::so3::from_rpy(0.4, -0.5, 0.6);
    let expected = r * Mat3::from_diagonal(&Vec3::new(0.01, 0.02, 0.025)) * r.transpose();
    let b = d.bodies[0];
    assert_eq!(b.mass(), 2.0);
    assert!((b.com() - Vec3::new(0.1, 0.2, 0.3)).amax() < 1e-15);
    assert!((b.inertia() - expected).amax() < 1e-15);
    // The body frame is the joint frame.
    let f = Pose::from_xyz_rpy([0.0, 0.0, 1.0], [0.3, 0.0, 0.0]);
    assert!(d.frames[0].max_abs_diff(&f) < 1e-15);
    assert_eq!(d.total_mass(), 2.0);
}

/// A link joined by a fixed joint is part of the body before it: spatial inertias
/// add once moved into the body's frame (`G' = Ad_{g⁻¹}ᵀ G Ad_{g⁻¹}`). Links fixed
/// to the base are left out, and so is a bad inertial there.
#[test]
fn fixed_joint_links_fold_into_one_body() {
    let xml = robot(&format!(
        "{}{}{}{}{}{}{}",
        links(&["a"]),
        inertial_link("a2", &inertial("0 0 0", "0 0 0", -5.0, [1.0, 1.0, 1.0])),
        inertial_link("b", &inertial("0 0 0.1", "0 0 0", 1.0, [0.01, 0.01, 0.01])),
        inertial_link(
            "c",
            &inertial("0.2 0 0", "0 0.3 0", 0.5, [0.002, 0.003, 0.004])
        ),
        joint("fa", "fixed", "a", "a2", r#"<origin xyz="0 0 0.5"/>"#),
        joint(
            "j",
            "revolute",
            "a2",
            "b",
            &format!(r#"<axis xyz="0 0 1"/>{LIM}"#)
        ),
        joint(
            "f",
            "fixed",
            "b",
            "c",
            r#"<origin xyz="0.3 0 0" rpy="0 0 1.0"/>"#
        ),
    ));
    let d = dynamics_from_str(&xml, "a", "c").unwrap();
    assert_eq!(d.body_links, [vec!["b".to_owned(), "c".to_owned()]]);
    assert_eq!(d.total_mass(), 1.5);
    let none = NonFiniteNumbers::default();
    let lb = link_inertia(&urdf_rs::read_from_string(&xml).unwrap().links[2], &none).unwrap();
    let lc = link_inertia(&urdf_rs::read_from_string(&xml).unwrap().links[3], &none).unwrap();
    let g = Pose::from_xyz_rpy([0.3, 0.0, 0.0], [0.0, 0.0, 1.0]);
    let adi = g.adjoint_inverse();
    let expected = lb.spatial() + adi.transpose() * lc.spatial() * adi;
    assert!((d.bodies[0].spatial() - expected).amax() < 1e-15);
}

/// Subtrees off the base-to-tip path — a finger on a prismatic joint below the tip,
/// a camera on a revolute joint off a middle link — are lumped into the link they
/// hang from, with their joints at zero: the axes do not matter, the origins do.
#[test]
fn off_chain_subtrees_are_lumped_at_zero() {
    let build = |finger_axis: &str, cam_origin: &str| {
        robot(&format!(
            "{}{}{}{}{}{}{}{}{}",
            links(&["a"]),
            inertial_link("b", &inertial("0 0 0.2", "0 0 0", 1.0, [0.01, 0.01, 0.01])),
            inertial_link("c", &inertial("0.3 0 0", "0 0 0", 2.0, [0.01, 0.02, 0.02])),
            inertial_link(
                "finger",
                &inertial("0 0.05 0", "0 0 0", 0.1, [1e-4, 1e-4, 1e-4])
            ),
            inertial_link("cam", &inertial("0 0 0", "0 0 0", 0.3, [1e-3, 1e-3, 1e-3])),
            joint(
                "j1",
                "revolute",
                "a",
                "b",
                &format!(r#"<axis xyz="0 0 1"/>{LIM}"#)
            ),
            joint(
                "j2",
                "revolute",
                "b",
                "c",
                &format!(r#"<origin xyz="0 0 0.4"/><axis xyz="0 1 0"/>{LIM}"#)
            ),
            joint(
                "fj",
                "prismatic",
                "c",
                "finger",
                &format!(r#"<origin xyz="0.5 0 0"/><axis xyz="{finger_axis}"/>{LIM}"#)
            ),
            joint(
                "cj",
                "revolute",
                "b",
                "cam",
                &format!(r#"<origin xyz="{cam_origin}"/><axis xyz="1 0 0"/>{LIM}"#)
            ),
        ))
    };
    let d = dynamics_from_str(&build("0 1 0", "0.1 0 0"), "a", "c").unwrap();
    assert_eq!(d.arm.joint_names, ["j1", "j2"]);
    assert_eq!(d.body_links[0], ["b", "cam"]);
    assert_eq!(d.body_links[1], ["c", "finger"]);
    // Body 1: b (1 kg at z 0.2) + cam (0.3 kg at x 0.1).
    let b1 = d.bodies[0];
    assert!((b1.mass() - 1.3).abs() < 1e-15);
    assert!((b1.com() - Vec3::new(0.03, 0.0, 0.2) / 1.3).amax() < 1e-15);
    // Body 2 in c's frame: c (2 kg at x 0.3) + finger (0.1 kg at (0.5, 0.05, 0)).
    let b2 = d.bodies[1];
    assert!((b2.com() - Vec3::new(0.65, 0.005, 0.0) / 2.1).amax() < 1e-15);
    let other = dynamics_from_str(&build("1 0 0", "0.1 0 0"), "a", "c").unwrap();
    assert_eq!(other.bodies, d.bodies);
    let moved = dynamics_from_str(&build("0 1 0", "0 0 0"), "a", "c").unwrap();
    assert_ne!(moved.bodies[0], d.bodies[0]);
    // A tip in the middle: the finger's link c is then the tip and j2 the last joint.
    let up_to_b = dynamics_from_str(&build("0 1 0", "0.1 0 0"), "a", "b").unwrap();
    assert_eq!(up_to_b.body_links[0], ["b", "cam", "c", "finger"]);
    assert!((up_to_b.total_mass() - 3.4).abs() < 1e-15);
}

#[test]
fn inertial_errors_each_cause() {
    let one = |m: f64, d: [f64; 3], extra: &str| {
        let b = format!(
            r#"<link name="b"><inertial><mass value="{m}"/><inertia ixx="{}" ixy="{extra}" ixz="0" iyy="{}" iyz="0" izz="{}"/></inertial></link>"#,
            d[0], d[1], d[2]
        );
        robot(&format!(
            "{}{b}{}",
            links(&["a"]),
            joint("j", "revolute", "a", "b", LIM),
        ))
    };
    let e = dyn_err(&one(-1.5, [1.0, 1.0, 1.0], "0"), "a", "b");
    assert!(
        matches!(&e, UrdfError::Inertial { link, cause: InertiaError::NegativeMass, mass: Some(m) } if link == "b" && *m == -1.5),
        "{e}"
    );
    assert_eq!(
        e.to_string(),
        "link `b` has an invalid <inertial>: mass is negative (-1.5 kg)"
    );
    let e = dyn_err(&one(1.0, [1.0, 1.0, 1.0], "2"), "a", "b");
    assert!(matches!(
        e,
        UrdfError::Inertial {
            cause: InertiaError::NotPositiveSemiDefinite,
            mass: None,
            ..
        }
    ));
    let e = dyn_err(&one(1.0, [1.0, 1.0, 3.0], "0"), "a", "b");
    assert!(matches!(
        e,
        UrdfError::Inertial {
            cause: InertiaError::TriangleInequality,
            ..
        }
    ));
    assert!(e.to_string().contains("triangle inequality"), "{e}");
    let e = dyn_err(&one(1.0, [f64::NAN, 1.0, 1.0], "0"), "a", "b");
    assert!(
        matches!(&e, UrdfError::NonFiniteInertial { link, element: "inertia", attribute: "ixx", value } if link == "b" && value == "NaN"),
        "{e:?}"
    );
    let e = dyn_err(&one(f64::INFINITY, [1.0, 1.0, 1.0], "0"), "a", "b");
    assert_eq!(
            e.to_string(),
            "link `b` has a non-finite number in its <inertial>: <mass value=\"inf\"> (a finite one is needed)"
        );
    // No inertial anywhere: an error for dynamics, not for kinematics.
    let bare = robot(&format!(
        "{}{}",
        links(&["a", "b"]),
        joint("j", "revolute", "a", "b", LIM)
    ));
    assert!(matches!(
        dyn_err(&bare, "a", "b"),
        UrdfError::NoInertia { .. }
    ));
    assert!(chain_from_str(&bare, "a", "b").is_ok());
    // Kinematic errors come first.
    assert!(matches!(
        dyn_err(&bare, "b", "a"),
        UrdfError::NotDescendant { .. }
    ));
}

/// Two arms on a turning torso. A link of the right arm with an impossible
/// inertia (principal moments 1, 1, 3) does not stop the left arm's dynamics: it
/// hangs off that chain, so it is counted as a point mass, with a warning; on the
/// right arm's own chain it is refused.
#[test]
fn invalid_inertials_off_the_chain_warn_on_it_refuse() {
    let xml = include_str!("../../tests/data/two_arms.urdf");
    let left = dynamics_from_str(xml, "base", "l_hand").unwrap();
    assert_eq!(left.arm.joint_names, ["torso_yaw", "l_shoulder", "l_elbow"]);
    assert_eq!(left.warnings.len(), 1, "{:?}", left.warnings);
    let w = &left.warnings[0];
    assert!(w.contains("link `r_upper`"), "{w}");
    assert!(w.contains("triangle inequality"), "{w}");
    assert!(w.contains("below joint `r_shoulder`"), "{w}");
    assert!(w.contains("point mass of 1.5 kg"), "{w}");
    assert!(!w.contains('\n'));
    // The torso carries the right arm (torso 4 kg + r_upper 1.5 + r_lower 1).
    assert_eq!(
        left.body_links[0],
        ["torso", "r_upper", "r_lower", "r_hand"]
    );
    assert!((left.bodies[0].mass() - 6.5).abs() < 1e-12);
    // From the torso the right arm is fixed to the base: nothing to say.
    let from_torso = dynamics_from_str(xml, "torso", "l_hand").unwrap();
    assert!(from_torso.warnings.is_empty(), "{:?}", from_torso.warnings);
    let e = dyn_err(xml, "base", "r_hand");
    assert!(
        matches!(&e, UrdfError::Inertial { link, cause: InertiaError::TriangleInequality, .. } if link == "r_upper"),
        "{e:?}"
    );
    // Off the chain, a negative mass leaves the link out; a joint origin that is
    // not finite, the links below it.
    let worse = xml
        .replace(r#"<mass value="1.5"/>"#, r#"<mass value="-1.5"/>"#)
        .replace(r#"xyz="0 -0.2 0.3""#, r#"xyz="0 -0.2 1e309""#);
    let left = dynamics_from_str(&worse, "base", "l_hand").unwrap();
    assert_eq!(left.warnings.len(), 1, "{:?}", left.warnings);
    assert!(
        left.warnings[0].contains("joint `r_shoulder`"),
        "{:?}",
        left.warnings
    );
    assert_eq!(left.body_links[0], ["torso"]);
    let worse = xml.replace(r#"<mass value="1.5"/>"#, r#"<mass value="-1.5"/>"#);
    let left = dynamics_from_str(&worse, "base", "l_hand").unwrap();
    assert!(left.warnings[0].contains("left out"), "{:?}", left.warnings);
    assert_eq!(left.body_links[0], ["torso", "r_lower", "r_hand"]);
}

/// The bundled UR5's inertias give UR's published masses, and its dynamic model.
#[test]
fn bundled_ur5_has_inertias() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/ur5.urdf");
    let d = load_dynamics(&path, "base_link", "tool0").unwrap();
    let masses: Vec<f64> = d.bodies.iter().map(LinkInertia::mass).collect();
    assert_eq!(masses, [3.7, 8.393, 2.275, 1.219, 1.219, 0.1879]);
    assert_eq!(d.body_links[5], ["wrist_3_link", "tool0"]);
    // Centre of mass of the upper arm halfway along it, as in UR's table.
    assert!((d.bodies[1].com() - Vec3::new(-0.2125, 0.0, 0.11336)).amax() < 1e-15);
}

#[test]
fn bundled_ur5_loads() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/ur5.urdf");
    let arm = load_chain(&path, "base_link", "tool0").unwrap();
    assert_eq!(arm.dof(), 6);
    assert_eq!(arm.joint_names[0], "shoulder_pan_joint");
    assert_eq!(arm.joint_names[5], "wrist_3_joint");
    for l in arm.chain.limits() {
        assert_eq!(
            (l.lower, l.upper, l.velocity),
            (-std::f64::consts::TAU, std::f64::consts::TAU, 3.15)
        );
    }
}

#[test]
fn the_pandas_fingers_load_with_their_mimic_joint() {
    let panda = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/arms/panda.urdf");
    // The right finger's joint mimics the left one's, which is on another branch: the
    // chain to the right finger has it as its eighth coordinate.
    let right = load_chain(&panda, "panda_link0", "panda_rightfinger").unwrap();
    assert_eq!(right.dof(), 8);
    assert_eq!(right.joint_names[7], "panda_finger_joint2");
    let left = load_chain(&panda, "panda_link0", "panda_leftfinger").unwrap();
    assert_eq!(left.joint_names[7], "panda_finger_joint1");
    // Opening both fingers by 3 cm moves them 6 cm apart, along the hand's y axis.
    let q = [0.3, -0.5, 0.2, -1.8, 0.1, 1.6, 0.7, 0.03];
    let at = |c: &UrdfChain| crate::with_chain!(&c.chain, k => k.fk(&chasles_core::Joints::from_column_slice(&q)));
    let (l, r) = (at(&left), at(&right));
    assert!(((l.translation - r.translation).norm() - 0.06).abs() < 1e-12);
    let y = l.rotation.column(1).into_owned();
    assert!(((l.translation - r.translation).normalize() - y).norm() < 1e-9);
    // The hand and the dynamics load too (the fingers lumped at zero, or on the chain).
    assert_eq!(
        load_chain(&panda, "panda_link0", "panda_hand_tcp")
            .unwrap()
            .dof(),
        7
    );
    let d = load_dynamics(&panda, "panda_link0", "panda_rightfinger").unwrap();
    assert_eq!(d.bodies.len(), 8);
    assert!(load_dynamics(&panda, "panda_link0", "panda_hand").is_ok());
}

/// Three revolute joints a -> b -> c -> d, the later ones with `mimic2` and `mimic3`
/// inside their elements (limits `LIM` on each).
fn three(mimic2: &str, mimic3: &str) -> String {
    robot(&format!(
        "{}{}{}{}",
        links(&["a", "b", "c", "d"]),
        joint("j1", "revolute", "a", "b", LIM),
        joint("j2", "revolute", "b", "c", &format!("{LIM}{mimic2}")),
        joint("j3", "revolute", "c", "d", &format!("{LIM}{mimic3}")),
    ))
}

fn coupling_err(xml: &str) -> (String, String, chasles_core::CouplingError, String) {
    match coupled_from_str(xml, "a", "d").expect_err("the coupling should be refused") {
        UrdfError::Coupling {
            joint,
            leader,
            cause,
            message,
        } => (joint, leader, cause, message),
        e => panic!("{e}"),
    }
}

#[test]
fn a_mimic_on_the_chain_loads_as_a_coupled_joint() {
    // j3 follows j2, which follows j1 (URDF's defaults: multiplier 1, offset 0).
    let xml = three(
        r#"<mimic joint="j1" multiplier="2" offset="0.1"/>"#,
        r#"<mimic joint="j2" multiplier="-0.5"/>"#,
    );
    let c = coupled_from_str(&xml, "a", "d").unwrap();
    assert!(c.is_coupled());
    assert_eq!((c.dof(), c.joints.dof()), (1, 3));
    assert_eq!(c.coordinate_names, ["j1"]);
    // j2 = 2 j1 + 0.1; j3 = −0.5 j2 = −j1 − 0.05.
    let q = c.joint_positions(&[0.4]);
    let want = [0.4, 0.9, -0.45];
    assert!(
        q.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-15),
        "{q:?}"
    );
    let m = c.mimics();
    assert_eq!(m.len(), 2);
    assert_eq!(
        (m[1].joint.as_str(), m[1].coordinate.as_str()),
        ("j3", "j1")
    );
    assert!((m[1].multiplier + 1.0).abs() < 1e-15 && (m[1].offset + 0.05).abs() < 1e-15);
    // Every joint's [−1, 2] on j1: j2 gives [−0.55, 0.95], j3 [−2.05, 0.95].
    let l = c.limits[0];
    assert!(
        (l.lower + 0.55).abs() < 1e-12 && (l.upper - 0.95).abs() < 1e-12,
        "{l:?}"
    );
    // The velocity limit 3 of j2, moved twice as fast, allows 1.5 on j1.
    assert!((l.velocity - 1.5).abs() < 1e-15);
    // The FK is the chain's at the joints the coordinate stands for.
    let g = c.fk(&[0.4]);
    let full = crate::with_chain!(&c.joints.chain, k => k.fk(&chasles_core::Joints::from_column_slice(&q)));
    assert_eq!(g, full);
    // The plain loaders, and the commands on them, still refuse it, naming the first.
    match chain_from_str(&xml, "a", "d") {
        Err(UrdfError::MimicJoint { joint, leader }) => {
            assert_eq!((joint, leader), ("j2".to_owned(), "j1".to_owned()))
        }
        r => panic!("{r:?}"),
    }
    assert!(matches!(
        c.independent(),
        Err(UrdfError::MimicJoint { joint, leader }) if joint == "j2" && leader == "j1"
    ));
    // Without a coupled joint, the coupled loader gives the plain chain.
    let plain = coupled_from_str(&xml, "a", "b").unwrap();
    assert!(!plain.is_coupled());
    assert_eq!(
        plain.independent().unwrap(),
        &chain_from_str(&xml, "a", "b").unwrap()
    );
}

#[test]
fn a_leader_that_follows_a_later_joint_resolves_to_it() {
    // j1 follows j3 (later on the chain), j2 is independent.
    let xml = robot(&format!(
        "{}{}{}{}",
        links(&["a", "b", "c", "d"]),
        joint(
            "j1",
            "revolute",
            "a",
            "b",
            &format!(r#"{LIM}<mimic joint="j3" offset="0.2"/>"#)
        ),
        joint("j2", "revolute", "b", "c", LIM),
        joint("j3", "revolute", "c", "d", LIM),
    ));
    let c = coupled_from_str(&xml, "a", "d").unwrap();
    assert_eq!(c.coordinate_names, ["j2", "j3"]);
    assert_eq!(c.joint_positions(&[0.5, 0.7]), [0.7 + 0.2, 0.5, 0.7]);
}

#[test]
fn couplings_that_cannot_be_are_refused_naming_the_joints() {
    // A loop: j2 follows j3 and j3 follows j2.
    let (joint, leader, cause, message) =
        coupling_err(&three(r#"<mimic joint="j3"/>"#, r#"<mimic joint="j2"/>"#));
    assert_eq!((joint.as_str(), leader.as_str()), ("j2", "j3"));
    assert!(matches!(cause, chasles_core::CouplingError::Cycle { .. }));
    assert!(
        message.contains("form a loop") && message.contains("remove one <mimic>"),
        "{message}"
    );
    let (joint, _, cause, message) =
        coupling_err(&three(r#"<mimic joint="j1" multiplier="0"/>"#, ""));
    assert_eq!(joint, "j2");
    assert!(matches!(
        cause,
        chasles_core::CouplingError::ZeroMultiplier { .. }
    ));
    assert!(message.contains("make it a fixed joint"), "{message}");
    let (_, _, cause, _) = coupling_err(&three(r#"<mimic joint="j1" offset="inf"/>"#, ""));
    assert!(matches!(
        cause,
        chasles_core::CouplingError::NonFinite { .. }
    ));
    // j2 = j1 + 5 can never be within [−1, 2] while j1 is.
    let (joint, leader, cause, message) =
        coupling_err(&three(r#"<mimic joint="j1" offset="5"/>"#, ""));
    assert_eq!((joint.as_str(), leader.as_str()), ("j2", "j1"));
    assert!(matches!(
        cause,
        chasles_core::CouplingError::EmptyRange { .. }
    ));
    assert!(message.contains("widen"), "{message}");
}

#[test]
fn the_pandas_fingers_are_not_coupled_on_a_chain_to_one_finger() {
    let panda = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/arms/panda.urdf");
    let c = load_coupled(&panda, "panda_link0", "panda_rightfinger").unwrap();
    assert!(!c.is_coupled());
    assert_eq!(c.dof(), 8);
    let s = summary(&panda).unwrap();
    assert!(s
        .chains
        .iter()
        .all(|c| c.coupled.is_empty() && c.problem.is_none()));
}
