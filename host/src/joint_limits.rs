//! Velocity, acceleration and jerk limits from a MoveIt `joint_limits.yaml`, applied to
//! a chain's limits by joint name.
//!
//! ```yaml
//! joint_limits:
//!   shoulder_pan_joint:
//!     has_velocity_limits: true
//!     max_velocity: 3.15
//!     has_acceleration_limits: true
//!     max_acceleration: 5.0
//!     has_jerk_limits: true
//!     max_jerk: 50
//! ```
//!
//! As in MoveIt, a `max_*` value counts only when its `has_*_limits` flag is `true`
//! (MoveIt's generated files carry `has_acceleration_limits: false` with
//! `max_acceleration: 0`). The other keys MoveIt defines (position, effort,
//! deceleration and soft limits, `angle_wraparound`, the top-level default scaling
//! factors) are accepted and not used; any other key is an error, so a misspelt
//! `max_acceleraton` does not pass unnoticed. Every named joint must be a joint of the
//! chain.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use chasles_core::JointLimits;
use chasles_wire::Model;
use yaml_serde::Value;

/// The limits one joint's entry sets (`None`: keep the URDF's or the default).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointLimitOverride {
    /// `max_velocity` (rad/s or m/s) when `has_velocity_limits: true`.
    pub velocity: Option<f64>,
    /// `max_acceleration` when `has_acceleration_limits: true`.
    pub acceleration: Option<f64>,
    /// `max_jerk` when `has_jerk_limits: true`.
    pub jerk: Option<f64>,
}

/// A parsed `joint_limits.yaml`: the entries by joint name.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JointLimitsFile {
    /// Where it was read from (for messages).
    pub source: String,
    /// One entry per joint named in the file.
    pub joints: BTreeMap<String, JointLimitOverride>,
}

/// Why a `joint_limits.yaml` cannot be used. Messages name the file, the joint and the
/// key.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum JointLimitsError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// Not YAML.
    #[error("{source_name} is not valid YAML: {message}")]
    Yaml {
        /// The file.
        source_name: String,
        /// The parser's message (with its line and column).
        message: String,
    },
    /// The document has no `joint_limits` mapping.
    #[error("{source_name} has no `joint_limits:` mapping of joint names")]
    NoJointLimits {
        /// The file.
        source_name: String,
    },
    /// A value has the wrong shape (not a mapping, not a boolean).
    #[error("{source_name}: `{key}` {problem}")]
    Shape {
        /// The file.
        source_name: String,
        /// The dotted key, e.g. `joint_limits.elbow_joint.has_jerk_limits`.
        key: String,
        /// What is wrong, e.g. `is not true or false`.
        problem: String,
    },
    /// A key MoveIt does not define.
    #[error("{source_name}: unknown key `{key}`")]
    UnknownKey {
        /// The file.
        source_name: String,
        /// The dotted key.
        key: String,
    },
    /// A limit that is not a number.
    #[error("{source_name}: `{key}` is {found}, not a number")]
    NotANumber {
        /// The file.
        source_name: String,
        /// The dotted key.
        key: String,
        /// The value as written.
        found: String,
    },
    /// A limit that is zero, negative or not finite.
    #[error("{source_name}: `{key}` is {value}; a limit must be positive and finite")]
    NotPositive {
        /// The file.
        source_name: String,
        /// The dotted key.
        key: String,
        /// The value.
        value: f64,
    },
    /// `has_*_limits: true` without its `max_*`.
    #[error("{source_name}: `{key}` is missing (its has_ flag is true)")]
    Missing {
        /// The file.
        source_name: String,
        /// The dotted key.
        key: String,
    },
    /// A joint the chain does not have.
    #[error("{source_name} names joint `{joint}`, which is not a movable joint of the chain (its joints: {known})")]
    UnknownJoint {
        /// The file.
        source_name: String,
        /// The name in the file.
        joint: String,
        /// The chain's joints, comma-separated.
        known: String,
    },
}

/// Keys MoveIt defines for a joint that are accepted and not used here.
const IGNORED_JOINT_KEYS: &[&str] = &[
    "has_position_limits",
    "min_position",
    "max_position",
    "has_deceleration_limits",
    "max_deceleration",
    "has_effort_limits",
    "max_effort",
    "angle_wraparound",
    "has_soft_limits",
    "k_position",
    "k_velocity",
    "soft_lower_limit",
    "soft_upper_limit",
];

/// Top-level keys besides `joint_limits` that MoveIt files carry.
const IGNORED_TOP_KEYS: &[&str] = &[
    "default_velocity_scaling_factor",
    "default_acceleration_scaling_factor",
];

/// The (flag, value) key pairs that are used.
const USED: [(&str, &str); 3] = [
    ("has_velocity_limits", "max_velocity"),
    ("has_acceleration_limits", "max_acceleration"),
    ("has_jerk_limits", "max_jerk"),
];

fn key_name(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => yaml_serde::to_string(other)
            .map(|s| s.trim().to_owned())
            .unwrap_or_else(|_| "?".into()),
    }
}

fn shown(v: &Value) -> String {
    match v {
        Value::String(s) => format!("`{s}`"),
        Value::Null => "empty".into(),
        other => format!(
            "`{}`",
            yaml_serde::to_string(other)
                .map(|s| s.trim().to_owned())
                .unwrap_or_else(|_| "?".into())
        ),
    }
}

/// Parses the text of a `joint_limits.yaml`; `source_name` is used in messages.
///
/// # Errors
/// A [`JointLimitsError`] naming the key at fault.
pub fn parse(text: &str, source_name: &str) -> Result<JointLimitsFile, JointLimitsError> {
    let src = || source_name.to_owned();
    let doc: Value = yaml_serde::from_str(text).map_err(|e| JointLimitsError::Yaml {
        source_name: src(),
        message: e.to_string(),
    })?;
    let Value::Mapping(top) = doc else {
        return Err(JointLimitsError::NoJointLimits { source_name: src() });
    };
    let mut joints_value = None;
    for (k, v) in &top {
        let k = key_name(k);
        if k == "joint_limits" {
            joints_value = Some(v);
        } else if !IGNORED_TOP_KEYS.contains(&k.as_str()) {
            return Err(JointLimitsError::UnknownKey {
                source_name: src(),
                key: k,
            });
        }
    }
    let joints = match joints_value {
        Some(Value::Mapping(m)) => m,
        Some(Value::Null) | None => {
            return Err(JointLimitsError::NoJointLimits { source_name: src() })
        }
        Some(_) => {
            return Err(JointLimitsError::Shape {
                source_name: src(),
                key: "joint_limits".into(),
                problem: "is not a mapping of joint names".into(),
            })
        }
    };
    let mut out = JointLimitsFile {
        source: src(),
        joints: BTreeMap::new(),
    };
    for (name, entry) in joints {
        let name = key_name(name);
        let at = |k: &str| format!("joint_limits.{name}.{k}");
        let entry = match entry {
            Value::Mapping(m) => m,
            Value::Null => {
                out.joints.insert(name, JointLimitOverride::default());
                continue;
            }
            _ => {
                return Err(JointLimitsError::Shape {
                    source_name: src(),
                    key: format!("joint_limits.{name}"),
                    problem: "is not a mapping of limit keys".into(),
                })
            }
        };
        for k in entry.keys() {
            let k = key_name(k);
            let used = USED.iter().any(|(f, m)| *f == k || *m == k);
            if !used && !IGNORED_JOINT_KEYS.contains(&k.as_str()) {
                return Err(JointLimitsError::UnknownKey {
                    source_name: src(),
                    key: at(&k),
                });
            }
        }
        let mut limits = [None; 3];
        for (slot, (flag, max)) in limits.iter_mut().zip(USED) {
            let on = match entry.get(flag) {
                None | Some(Value::Null) => false,
                Some(Value::Bool(b)) => *b,
                Some(v) => {
                    return Err(JointLimitsError::Shape {
                        source_name: src(),
                        key: at(flag),
                        problem: format!("is {}, not true or false", shown(v)),
                    })
                }
            };
            if !on {
                continue;
            }
            let value = match entry.get(max) {
                None | Some(Value::Null) => {
                    return Err(JointLimitsError::Missing {
                        source_name: src(),
                        key: at(max),
                    })
                }
                Some(Value::Number(n)) => {
                    n.as_f64().ok_or_else(|| JointLimitsError::NotANumber {
                        source_name: src(),
                        key: at(max),
                        found: n.to_string(),
                    })?
                }
                Some(v) => {
                    return Err(JointLimitsError::NotANumber {
                        source_name: src(),
                        key: at(max),
                        found: shown(v),
                    })
                }
            };
            if !(value.is_finite() && value > 0.0) {
                return Err(JointLimitsError::NotPositive {
                    source_name: src(),
                    key: at(max),
                    value,
                });
            }
            *slot = Some(value);
        }
        out.joints.insert(
            name,
            JointLimitOverride {
                velocity: limits[0],
                acceleration: limits[1],
                jerk: limits[2],
            },
        );
    }
    Ok(out)
}

/// Reads and parses the file at `path`.
///
/// # Errors
/// [`JointLimitsError::Read`], or as [`parse`].
pub fn load(path: &Path) -> Result<JointLimitsFile, JointLimitsError> {
    let text = crate::input_file::read_text(path).map_err(|source| JointLimitsError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&text, &path.display().to_string())
}

impl JointLimitsFile {
    /// The override for each of `joint_names` (base to tip), after checking that every
    /// joint the file names is one of them.
    ///
    /// # Errors
    /// [`JointLimitsError::UnknownJoint`] for the first name that is not in
    /// `joint_names`.
    pub fn for_joints(
        &self,
        joint_names: &[String],
    ) -> Result<Vec<JointLimitOverride>, JointLimitsError> {
        if let Some(unknown) = self.joints.keys().find(|n| !joint_names.contains(n)) {
            return Err(JointLimitsError::UnknownJoint {
                source_name: self.source.clone(),
                joint: unknown.clone(),
                known: joint_names.join(", "),
            });
        }
        Ok(joint_names
            .iter()
            .map(|n| self.joints.get(n).copied().unwrap_or_default())
            .collect())
    }

    /// `limits` (one per joint of `joint_names`, in that order) with the file's
    /// velocity, acceleration and jerk limits put in.
    ///
    /// # Errors
    /// As [`for_joints`](Self::for_joints).
    pub fn apply(
        &self,
        joint_names: &[String],
        limits: &[JointLimits<f64>],
    ) -> Result<Vec<JointLimits<f64>>, JointLimitsError> {
        let o = self.for_joints(joint_names)?;
        Ok(limits
            .iter()
            .zip(o)
            .map(|(l, o)| JointLimits {
                velocity: o.velocity.unwrap_or(l.velocity),
                acceleration: o.acceleration.unwrap_or(l.acceleration),
                jerk: o.jerk.unwrap_or(l.jerk),
                ..*l
            })
            .collect())
    }

    /// Puts the file's limits into a wire model whose joints are `joint_names`.
    ///
    /// # Errors
    /// As [`for_joints`](Self::for_joints).
    #[allow(clippy::cast_possible_truncation)]
    pub fn apply_to_model(
        &self,
        joint_names: &[String],
        model: &mut Model,
    ) -> Result<(), JointLimitsError> {
        let o = self.for_joints(joint_names)?;
        for (l, o) in model.limits.iter_mut().zip(o) {
            if let Some(v) = o.velocity {
                l.velocity = v as f32;
            }
            if let Some(a) = o.acceleration {
                l.acceleration = a as f32;
            }
            if let Some(j) = o.jerk {
                l.jerk = j as f32;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "
# Generated by the MoveIt Setup Assistant
default_velocity_scaling_factor: 0.1
default_acceleration_scaling_factor: 0.1
joint_limits:
  j1:
    has_velocity_limits: true
    max_velocity: 2.5
    has_acceleration_limits: true
    max_acceleration: 5
    has_jerk_limits: false
    max_jerk: 0
    has_position_limits: false
  j2:
    has_velocity_limits: false
    max_velocity: 0
    has_acceleration_limits: false
    max_acceleration: 0
    has_jerk_limits: true
    max_jerk: 40.5
";

    fn names() -> Vec<String> {
        vec!["j1".into(), "j2".into(), "j3".into()]
    }

    #[test]
    fn a_moveit_file_sets_only_the_flagged_limits() {
        let f = parse(GOOD, "jl.yaml").unwrap();
        assert_eq!(
            f.joints["j1"],
            JointLimitOverride {
                velocity: Some(2.5),
                acceleration: Some(5.0),
                jerk: None
            }
        );
        assert_eq!(
            f.joints["j2"],
            JointLimitOverride {
                velocity: None,
                acceleration: None,
                jerk: Some(40.5)
            }
        );
        let base = [JointLimits::new(-1.0, 1.0, 3.0); 3];
        let l = f.apply(&names(), &base).unwrap();
        assert_eq!(
            (l[0].velocity, l[0].acceleration, l[0].jerk),
            (2.5, 5.0, 100.0)
        );
        assert_eq!(
            (l[1].velocity, l[1].acceleration, l[1].jerk),
            (3.0, 10.0, 40.5)
        );
        assert_eq!(l[2], base[2]);
        assert_eq!((l[0].lower, l[0].upper), (-1.0, 1.0));
    }

    fn err(text: &str) -> String {
        parse(text, "jl.yaml").unwrap_err().to_string()
    }

    #[test]
    fn bad_values_are_named() {
        let e =
            err("joint_limits:\n  j1:\n    has_velocity_limits: true\n    max_velocity: fast\n");
        assert_eq!(
            e,
            "jl.yaml: `joint_limits.j1.max_velocity` is `fast`, not a number"
        );
        let e = err(
            "joint_limits:\n  j1:\n    has_acceleration_limits: true\n    max_acceleration: -2\n",
        );
        assert!(
            e.contains("`joint_limits.j1.max_acceleration` is -2; a limit must be positive"),
            "{e}"
        );
        let e = err("joint_limits:\n  j1:\n    has_jerk_limits: true\n    max_jerk: 0\n");
        assert!(e.contains("max_jerk` is 0;"), "{e}");
        let e = err("joint_limits:\n  j1:\n    has_jerk_limits: true\n    max_jerk: .nan\n");
        assert!(e.contains("max_jerk` is NaN;"), "{e}");
        let e = err("joint_limits:\n  j1:\n    has_jerk_limits: true\n");
        assert!(e.contains("`joint_limits.j1.max_jerk` is missing"), "{e}");
        let e = err("joint_limits:\n  j1:\n    has_jerk_limits: yes please\n    max_jerk: 3\n");
        assert!(
            e.contains("has_jerk_limits` is `yes please`, not true or false"),
            "{e}"
        );
        let e = err("joint_limits:\n  j1:\n    max_acceleraton: 3\n");
        assert!(
            e.contains("unknown key `joint_limits.j1.max_acceleraton`"),
            "{e}"
        );
        let e = err("limits:\n  j1: {}\n");
        assert!(e.contains("unknown key `limits`"), "{e}");
        assert!(err("default_velocity_scaling_factor: 1\n").contains("no `joint_limits:`"));
        assert!(err("joint_limits: [1, 2]\n").contains("is not a mapping"));
        assert!(err("joint_limits:\n  j1: 3\n").contains("`joint_limits.j1` is not a mapping"));
        assert!(err("joint_limits: {\n").contains("not valid YAML"));
    }

    #[test]
    fn unknown_joints_are_named_with_the_chain_joints() {
        let f = parse(
            "joint_limits:\n  elbow:\n    has_velocity_limits: true\n    max_velocity: 1\n",
            "jl.yaml",
        )
        .unwrap();
        let e = f
            .apply(&names(), &[JointLimits::new(-1.0, 1.0, 3.0); 3])
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "jl.yaml names joint `elbow`, which is not a movable joint of the chain (its joints: j1, j2, j3)"
        );
    }
}
