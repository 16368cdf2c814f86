//! The URDF importer on arbitrary text: never panics. The chain is asked for between
//! the first and the last link the parser found (so well-formed inputs reach the tree
//! walk and the screw construction), and between two fixed names.
#![no_main]

use chasles_host::urdf;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(robot) = urdf_rs::read_from_string(text) {
        if let (Some(a), Some(b)) = (robot.links.first(), robot.links.last()) {
            if let Ok(c) = urdf::chain_from_robot(&robot, &a.name, &b.name) {
                assert_eq!(c.dof(), c.joint_names.len());
            }
            let _ = urdf::chain_from_robot(&robot, &b.name, &a.name);
        }
    }
    let _ = urdf::chain_from_str(text, "base_link", "tool0");
});
