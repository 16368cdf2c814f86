//! Position, velocity, acceleration and jerk limits from a MoveIt `joint_limits.yaml`,
//! applied to a chain's limits by joint name.
//!
//! ```yaml
//! joint_limits:
//!   shoulder_pan_joint:
//!     has_position_limits: true
//!     min_position: -3.0
//!     max_position: 3.0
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
//! `max_acceleration: 0`). Position limits (`min_position`, `max_position`, both
//! needed when `has_position_limits: true`) may only narrow the URDF's: a bound
//! outside the URDF's `<limit lower upper>` is refused, naming the joint, the key and
//! both values. The other keys MoveIt defines (effort, deceleration and soft limits,
//! `angle_wraparound`, the top-level default scaling factors) are accepted and not
//! used; any other key is an error, so a misspelt `max_acceleraton` does not pass
//! unnoticed. Every named joint must be a joint of the chain.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use chasles_core::JointLimits;
use chasles_wire::Model;
use yaml_serde::Value;

/// The limits one joint's entry sets (`None`: keep the URDF's or the default).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointLimitOverride {
    /// `(min_position, max_position)` (rad or m) when `has_position_limits: true`.
    pub position: Option<(f64, f64)>,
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
    /// A position limit that is not finite.
    #[error("{source_name}: `{key}` is {value}; a position limit must be finite")]
    NotFinite {
        /// The file.
        source_name: String,
        /// The dotted key.
        key: String,
        /// The value.
        value: f64,
    },
    /// `min_position` above `max_position`.
    #[error("{source_name}: joint `{joint}` has min_position {min} above max_position {max}")]
    PositionOrder {
        /// The file.
        source_name: String,
        /// The joint.
        joint: String,
        /// `min_position`.
        min: f64,
        /// `max_position`.
        max: f64,
    },
    /// A position limit outside the URDF's: it would widen them.
    #[error("{source_name}: `{key}` {value} is {side} the URDF's {bound} limit {limit} of joint `{joint}`; a joint_limits.yaml may only narrow the position limits")]
    Widens {
        /// The file.
        source_name: String,
        /// The dotted key.
        key: String,
        /// The joint.
        joint: String,
        /// The file's value.
        value: f64,
        /// The URDF's limit.
        limit: f64,
        /// "lower" or "upper".
        bound: &'static str,
        /// "below" or "above".
        side: &'static str,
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

/// The position keys (flag, lower, upper).
const POSITION: [&str; 3] = ["has_position_limits", "min_position", "max_position"];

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
            let used =
                USED.iter().any(|(f, m)| *f == k || *m == k) || POSITION.contains(&k.as_str());
            if !used && !IGNORED_JOINT_KEYS.contains(&k.as_str()) {
                return Err(JointLimitsError::UnknownKey {
                    source_name: src(),
                    key: at(&k),
                });
            }
        }
        let flag_on = |flag: &str| match entry.get(flag) {
            None | Some(Value::Null) => Ok(false),
            Some(Value::Bool(b)) => Ok(*b),
            Some(v) => Err(JointLimitsError::Shape {
                source_name: src(),
                key: at(flag),
                problem: format!("is {}, not true or false", shown(v)),
            }),
        };
        let number = |key: &str| match entry.get(key) {
            None | Some(Value::Null) => Err(JointLimitsError::Missing {
                source_name: src(),
                key: at(key),
            }),
            Some(Value::Number(n)) => n.as_f64().ok_or_else(|| JointLimitsError::NotANumber {
                source_name: src(),
                key: at(key),
                found: n.to_string(),
            }),
            Some(v) => Err(JointLimitsError::NotANumber {
                source_name: src(),
                key: at(key),
                found: shown(v),
            }),
        };
        let position = if flag_on(POSITION[0])? {
            let mut b = [0.0; 2];
            for (o, key) in b.iter_mut().zip(&POSITION[1..]) {
                *o = number(key)?;
                if !o.is_finite() {
                    return Err(JointLimitsError::NotFinite {
                        source_name: src(),
                        key: at(key),
                        value: *o,
                    });
                }
            }
            if b[0] > b[1] {
                return Err(JointLimitsError::PositionOrder {
                    source_name: src(),
                    joint: name.clone(),
                    min: b[0],
                    max: b[1],
                });
            }
            Some((b[0], b[1]))
        } else {
            None
        };
        let mut limits = [None; 3];
        for (slot, (flag, max)) in limits.iter_mut().zip(USED) {
            if !flag_on(flag)? {
                continue;
            }
            let value = number(max)?;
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
                position,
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

    /// The position limits `[lower, upper]` of joint `joint` (limits `lower..upper`
    /// from the URDF) with the file's `position` put in, narrowing only. `in_f32`:
    /// compared as the wire model holds them (in `f32`, so that a file repeating the
    /// URDF's bound is not a widening), and the limit reported as its `f32`.
    #[allow(clippy::cast_possible_truncation)]
    fn narrowed(
        &self,
        joint: &str,
        position: Option<(f64, f64)>,
        lower: f64,
        upper: f64,
        in_f32: bool,
    ) -> Result<(f64, f64), JointLimitsError> {
        let Some((min, max)) = position else {
            return Ok((lower, upper));
        };
        let round = |x: f64| {
            if in_f32 {
                // The shortest decimal of the f32, as the model shows it.
                (x as f32).to_string().parse().unwrap_or(x)
            } else {
                x
            }
        };
        let widens = |key: &str, value: f64, limit: f64, bound, side| JointLimitsError::Widens {
            source_name: self.source.clone(),
            key: format!("joint_limits.{joint}.{key}"),
            joint: joint.to_owned(),
            value,
            limit: round(limit),
            bound,
            side,
        };
        let below = if in_f32 {
            (min as f32) < (lower as f32)
        } else {
            min < lower
        };
        if below {
            return Err(widens("min_position", min, lower, "lower", "below"));
        }
        let above = if in_f32 {
            (max as f32) > (upper as f32)
        } else {
            max > upper
        };
        if above {
            return Err(widens("max_position", max, upper, "upper", "above"));
        }
        Ok((min, max))
    }

    /// `limits` (one per joint of `joint_names`, in that order) with the file's
    /// position (narrowing only), velocity, acceleration and jerk limits put in.
    ///
    /// # Errors
    /// As [`for_joints`](Self::for_joints); [`JointLimitsError::Widens`] for a position
    /// limit outside the URDF's.
    pub fn apply(
        &self,
        joint_names: &[String],
        limits: &[JointLimits<f64>],
    ) -> Result<Vec<JointLimits<f64>>, JointLimitsError> {
        let o = self.for_joints(joint_names)?;
        limits
            .iter()
            .zip(o)
            .zip(joint_names)
            .map(|((l, o), name)| {
                let (lower, upper) = self.narrowed(name, o.position, l.lower, l.upper, false)?;
                Ok(JointLimits {
                    lower,
                    upper,
                    velocity: o.velocity.unwrap_or(l.velocity),
                    acceleration: o.acceleration.unwrap_or(l.acceleration),
                    jerk: o.jerk.unwrap_or(l.jerk),
                })
            })
            .collect()
    }

    /// Puts the file's limits into a wire model whose joints are `joint_names`.
    /// Nothing is changed when an error is returned.
    ///
    /// # Errors
    /// As [`apply`](Self::apply) (a position limit is compared with the model's, in
    /// `f32`).
    #[allow(clippy::cast_possible_truncation)]
    pub fn apply_to_model(
        &self,
        joint_names: &[String],
        model: &mut Model,
    ) -> Result<(), JointLimitsError> {
        let o = self.for_joints(joint_names)?;
        let mut positions = Vec::with_capacity(o.len());
        for ((l, o), name) in model.limits.iter().zip(&o).zip(joint_names) {
            positions.push(self.narrowed(
                name,
                o.position,
                f64::from(l.lower),
                f64::from(l.upper),
                true,
            )?);
        }
        for ((l, o), (lower, upper)) in model.limits.iter_mut().zip(o).zip(positions) {
            l.lower = lower as f32;
            l.upper = upper as f32;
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
                position: None,
                velocity: Some(2.5),
                acceleration: Some(5.0),
                jerk: None
            }
        );
        assert_eq!(
            f.joints["j2"],
            JointLimitOverride {
                position: None,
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

    const NARROW: &str = "
joint_limits:
  j1:
    has_position_limits: true
    min_position: -0.5
    max_position: 0.75
  j2:
    has_position_limits: false
    min_position: -100
    max_position: 100
";

    #[test]
    fn position_limits_narrow_the_urdfs() {
        let f = parse(NARROW, "jl.yaml").unwrap();
        assert_eq!(f.joints["j1"].position, Some((-0.5, 0.75)));
        assert_eq!(f.joints["j2"].position, None);
        let base = [JointLimits::new(-1.0, 1.0, 3.0); 3];
        let l = f.apply(&names(), &base).unwrap();
        assert_eq!((l[0].lower, l[0].upper), (-0.5, 0.75));
        // The flag is false: the URDF's limits stay.
        assert_eq!((l[1].lower, l[1].upper), (-1.0, 1.0));
        let mut m = Model {
            screws: [[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]; 3].into_iter().collect(),
            home: chasles_wire::WirePose {
                rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                translation: [0.0; 3],
            },
            limits: [chasles_wire::WireJointLimits {
                lower: -1.0,
                upper: 1.0,
                velocity: 3.0,
                acceleration: 10.0,
                jerk: 100.0,
            }; 3]
                .into_iter()
                .collect(),
        };
        f.apply_to_model(&names(), &mut m).unwrap();
        assert_eq!((m.limits[0].lower, m.limits[0].upper), (-0.5, 0.75));
        assert_eq!((m.limits[1].lower, m.limits[1].upper), (-1.0, 1.0));
    }

    #[test]
    fn a_position_limit_outside_the_urdfs_is_refused() {
        let base = [JointLimits::new(-1.0, 1.0, 3.0); 3];
        let wide = parse(
            "joint_limits:\n  j2:\n    has_position_limits: true\n    min_position: -1.5\n    max_position: 0.5\n",
            "jl.yaml",
        )
        .unwrap();
        assert_eq!(
            wide.apply(&names(), &base).unwrap_err().to_string(),
            "jl.yaml: `joint_limits.j2.min_position` -1.5 is below the URDF's lower limit -1 of joint `j2`; a joint_limits.yaml may only narrow the position limits"
        );
        let high = parse(
            "joint_limits:\n  j3:\n    has_position_limits: true\n    min_position: 0\n    max_position: 1.25\n",
            "jl.yaml",
        )
        .unwrap();
        let e = high.apply(&names(), &base).unwrap_err().to_string();
        assert!(e.contains("`joint_limits.j3.max_position` 1.25 is above the URDF's upper limit 1 of joint `j3`"), "{e}");
        // The same bound as the URDF's is not a widening.
        let same = parse(
            "joint_limits:\n  j1:\n    has_position_limits: true\n    min_position: -1\n    max_position: 1\n",
            "jl.yaml",
        )
        .unwrap();
        assert_eq!(same.apply(&names(), &base).unwrap(), base.to_vec());
    }

    #[test]
    fn bad_position_limits_are_named() {
        let e = err("joint_limits:\n  j1:\n    has_position_limits: true\n    min_position: 1\n");
        assert!(
            e.contains("`joint_limits.j1.max_position` is missing"),
            "{e}"
        );
        let e = err("joint_limits:\n  j1:\n    has_position_limits: true\n    min_position: 1\n    max_position: 0\n");
        assert!(
            e.contains("joint `j1` has min_position 1 above max_position 0"),
            "{e}"
        );
        let e = err("joint_limits:\n  j1:\n    has_position_limits: true\n    min_position: .inf\n    max_position: 1\n");
        assert!(
            e.contains("min_position` is inf; a position limit must be finite"),
            "{e}"
        );
        let e = err("joint_limits:\n  j1:\n    has_position_limits: true\n    min_position: low\n    max_position: 1\n");
        assert!(e.contains("min_position` is `low`, not a number"), "{e}");
    }
}
