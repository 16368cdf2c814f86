//! `chasles urdf show`: a URDF's links, joints with their limits, and its root-to-leaf
//! chains with their IK family, as text and JSON, on the files in the tree.

mod util;

use util::{data, ur5, TestCommand};

#[test]
fn ur5_shows_its_joints_limits_and_closed_form_chain() {
    let file = ur5();
    let out = TestCommand::new(["urdf", "show", file.to_str().unwrap()]).stdout();
    assert!(out.starts_with("robot ur5"), "{out}");
    assert!(out.contains("shoulder_pan_joint"), "{out}");
    // Joint type, parent -> child, axis and limits on one line.
    let pan = out
        .lines()
        .find(|l| l.trim_start().starts_with("shoulder_pan_joint"))
        .expect("a line for shoulder_pan_joint");
    assert!(
        pan.contains("revolute")
            && pan.contains("base_link -> shoulder_link")
            && pan.contains("axis 0 0 1"),
        "{pan}"
    );
    assert!(
        pan.contains("position [") && pan.contains("velocity 3.15") && pan.contains("effort "),
        "{pan}"
    );
    assert!(
        out.contains("base_link -> tool0: 6 joints (shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint, wrist_2_joint, wrist_3_joint), IK closed form ("),
        "{out}"
    );

    let j = TestCommand::new(["urdf", "show", file.to_str().unwrap(), "--json"]).json();
    assert_eq!(j["robot"], "ur5");
    let joints = j["joints"].as_array().unwrap();
    let pan = joints
        .iter()
        .find(|x| x["name"] == "shoulder_pan_joint")
        .unwrap();
    assert_eq!(pan["type"], "revolute");
    assert_eq!(pan["parent"], "base_link");
    assert_eq!(pan["child"], "shoulder_link");
    assert_eq!(pan["axis"], serde_json::json!([0.0, 0.0, 1.0]));
    assert!(pan["velocity"].as_f64().unwrap() > 3.0);
    assert!(pan["lower"].as_f64().unwrap() < 0.0 && pan["upper"].as_f64().unwrap() > 0.0);
    let fixed = joints.iter().find(|x| x["type"] == "fixed").unwrap();
    assert!(
        fixed["axis"].is_null() && fixed["velocity"].is_null(),
        "{fixed}"
    );
    let chains = j["chains"].as_array().unwrap();
    assert_eq!(chains.len(), 1, "{chains:?}");
    assert_eq!(chains[0]["base"], "base_link");
    assert_eq!(chains[0]["tip"], "tool0");
    assert_eq!(chains[0]["joints"].as_array().unwrap().len(), 6);
    assert!(chains[0]["ik"]
        .as_str()
        .unwrap()
        .starts_with("closed form ("));
}

#[test]
fn a_tree_lists_one_chain_per_leaf() {
    let file = data("two_arms.urdf");
    let j = TestCommand::new(["urdf", "show", file.to_str().unwrap(), "--json"]).json();
    let chains: Vec<(String, String, usize, String)> = j["chains"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["base"].as_str().unwrap().to_owned(),
                c["tip"].as_str().unwrap().to_owned(),
                c["joints"].as_array().unwrap().len(),
                c["ik"].as_str().unwrap().to_owned(),
            )
        })
        .collect();
    assert_eq!(
        chains,
        [
            ("base".into(), "l_hand".into(), 3, "numeric".into()),
            ("base".into(), "r_hand".into(), 3, "numeric".into()),
        ]
    );
    assert_eq!(j["links"].as_array().unwrap().len(), 8);
    // A chain the tool cannot use says why.
    let floating = data("floating_joint.urdf");
    let out = TestCommand::new(["urdf", "show", floating.to_str().unwrap()]).stdout();
    assert!(out.contains("not usable: joint `"), "{out}");
    // Not a URDF: a usage error, as for --urdf.
    let dir = std::env::temp_dir().join(format!("chasles-urdf-show-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let svg = dir.join("logo.svg");
    std::fs::write(&svg, "<svg xmlns=\"http://www.w3.org/2000/svg\"/>").unwrap();
    TestCommand::new(["urdf", "show", svg.to_str().unwrap()])
        .assert_usage_error(&["is an SVG image, not a URDF"]);
    let _ = std::fs::remove_dir_all(&dir);
}
