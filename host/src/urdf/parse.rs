//! Reading a URDF file: parsing it (`urdf-rs`), what its root element is, and the
//! numbers as the file writes them.

use std::collections::HashMap;
use std::path::Path;

use super::error::UrdfError;

/// Reads and parses a URDF file (a regular file of at most
/// [`MAX_INPUT_BYTES`](crate::input_file::MAX_INPUT_BYTES)).
pub(super) fn read(path: &Path) -> Result<(urdf_rs::Robot, NonFiniteNumbers), UrdfError> {
    let text = crate::input_file::read_text(path).map_err(|source| UrdfError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&text, &path.display().to_string())
}

pub(super) fn parse(
    text: &str,
    origin: &str,
) -> Result<(urdf_rs::Robot, NonFiniteNumbers), UrdfError> {
    let not_urdf = |what: String, xacro: bool| UrdfError::NotUrdf {
        origin: origin.to_owned(),
        what,
        xacro,
    };
    if text.contains("xmlns:xacro") || text.contains("<xacro:") {
        return Err(not_urdf(
            "a xacro file (xacro macros, not a URDF)".to_owned(),
            true,
        ));
    }
    match root_element(text) {
        Some("robot") | None => {}
        Some("svg") => return Err(not_urdf("an SVG image, not a URDF".to_owned(), false)),
        Some(other) => {
            return Err(not_urdf(
                format!("an XML document with root element <{other}>, not a URDF (<robot>)"),
                false,
            ))
        }
    }
    let robot = urdf_rs::read_from_string(text).map_err(|source| UrdfError::Parse {
        origin: origin.to_owned(),
        source,
    })?;
    if robot.links.is_empty() {
        return Err(not_urdf(
            "a <robot> without any <link>, not a robot model".to_owned(),
            false,
        ));
    }
    let numbers = NonFiniteNumbers::of(&robot, Some(text));
    Ok((robot, numbers))
}

/// The name of the root element of XML text (after the declaration, comments and a
/// doctype), or `None` when the text does not start like XML.
pub(super) fn root_element(text: &str) -> Option<&str> {
    let mut rest = text.trim_start_matches('\u{feff}').trim_start();
    loop {
        if let Some(r) = rest.strip_prefix("<?") {
            rest = r.split_once("?>")?.1.trim_start();
        } else if let Some(r) = rest.strip_prefix("<!--") {
            rest = r.split_once("-->")?.1.trim_start();
        } else if let Some(r) = rest.strip_prefix("<!") {
            rest = r.split_once('>')?.1.trim_start();
        } else {
            break;
        }
    }
    let r = rest.strip_prefix('<')?;
    let end = r
        .find(|c: char| c.is_whitespace() || c == '>' || c == '/')
        .unwrap_or(r.len());
    let name = &r[..end];
    // A namespace prefix (`<svg:svg>`) names the same element.
    let name = name.rsplit(':').next().unwrap_or(name);
    (!name.is_empty()).then_some(name)
}

/// A number the file gives that is not finite: NaN, `inf`, or too large for a double
/// (`1e309` reads as infinity).
#[derive(Clone, Debug, PartialEq, Eq)]
struct Written {
    /// `origin`, `axis`, `limit`, `mass`, `inertia`.
    element: &'static str,
    /// `xyz`, `upper`, `value`, `ixx`, ...
    attribute: &'static str,
    /// The attribute's value.
    value: String,
}

/// The numbers of a joint that the chain reads: its origin, axis and limits.
const JOINT_NUMBERS: [(&str, &[&str]); 3] = [
    ("origin", &["xyz", "rpy", "quat_xyzw"]),
    ("axis", &["xyz"]),
    ("limit", &["lower", "upper", "velocity"]),
];

/// The numbers of a link's `<inertial>` that the dynamics reads.
const INERTIAL_NUMBERS: [(&str, &[&str]); 3] = [
    ("origin", &["xyz", "rpy", "quat_xyzw"]),
    ("mass", &["value"]),
    ("inertia", &["ixx", "ixy", "ixz", "iyy", "iyz", "izz"]),
];

/// The non-finite numbers of each joint and each link's `<inertial>`, by name. Looked
/// up only for what an import uses: a bad number elsewhere in the file does not stop it.
#[derive(Debug, Default)]
pub(super) struct NonFiniteNumbers {
    joints: HashMap<String, Vec<Written>>,
    links: HashMap<String, Vec<Written>>,
}

/// True when some number of `text` (one or more separated by whitespace) is not finite.
fn has_non_finite(text: &str) -> bool {
    text.split_whitespace()
        .any(|t| t.parse::<f64>().is_ok_and(|x| !x.is_finite()))
}

/// The numbers `xs` as a URDF attribute value.
pub(super) fn shown(xs: &[f64]) -> String {
    xs.iter().map(f64::to_string).collect::<Vec<_>>().join(" ")
}

impl NonFiniteNumbers {
    /// The non-finite numbers of a parsed robot, and, given its text, those written
    /// there — what the parsed values cannot tell: `urdf-rs` reads a bound that a URDF
    /// 1.2 file leaves out as an infinite one, and the text shows the number as written.
    pub(super) fn of(robot: &urdf_rs::Robot, text: Option<&str>) -> Self {
        let mut out = Self::from_robot(robot);
        if let Some(written) = text.and_then(Self::from_text) {
            out.joints.extend(written.joints);
            out.links.extend(written.links);
        }
        out
    }

    /// From the XML: every number of [`JOINT_NUMBERS`] and [`INERTIAL_NUMBERS`] the
    /// file writes. `None` when the text does not parse (`urdf-rs` parsed it already,
    /// with the same parser).
    fn from_text(text: &str) -> Option<Self> {
        let root: xml::Element = text.parse().ok()?;
        let mut out = Self::default();
        let scan = |e: &xml::Element, wanted: &[(&'static str, &'static [&'static str])]| {
            let mut found = Vec::new();
            for (element, attributes) in wanted {
                for c in e.get_children(element, None) {
                    for attribute in *attributes {
                        if let Some(v) = c.get_attribute(attribute, None) {
                            if has_non_finite(v) {
                                found.push(Written {
                                    element,
                                    attribute,
                                    value: v.trim().to_owned(),
                                });
                            }
                        }
                    }
                }
            }
            found
        };
        for c in &root.children {
            let xml::Xml::ElementNode(e) = c else {
                continue;
            };
            let Some(name) = e.get_attribute("name", None) else {
                continue;
            };
            let (map, found) = match e.name.as_str() {
                "joint" => (&mut out.joints, scan(e, &JOINT_NUMBERS)),
                "link" => (
                    &mut out.links,
                    e.get_children("inertial", None)
                        .flat_map(|i| scan(i, &INERTIAL_NUMBERS))
                        .collect(),
                ),
                _ => continue,
            };
            if !found.is_empty() {
                map.entry(name.to_owned()).or_default().extend(found);
            }
        }
        Some(out)
    }

    /// From the parsed values (for a robot given without its text). URDF 1.2 writes a
    /// missing bound or velocity limit as infinite: there, an infinite one is taken for
    /// a missing one.
    fn from_robot(robot: &urdf_rs::Robot) -> Self {
        let v1_2 = robot.version.as_deref().is_some_and(|v| {
            let mut p = v.trim().split('.').map(|x| x.parse::<u32>().unwrap_or(0));
            (p.next().unwrap_or(0), p.next().unwrap_or(0)) >= (1, 2)
        });
        let mut out = Self::default();
        let push = |found: &mut Vec<Written>, element, attribute, xs: &[f64]| {
            if xs.iter().any(|x| !x.is_finite()) {
                found.push(Written {
                    element,
                    attribute,
                    value: shown(xs),
                });
            }
        };
        for j in &robot.joints {
            let mut found = Vec::new();
            push(&mut found, "origin", "xyz", &j.origin.xyz.0);
            push(&mut found, "origin", "rpy", &j.origin.rpy.0);
            push(&mut found, "axis", "xyz", &j.axis.xyz.0);
            let l = &j.limit;
            for (attribute, x, missing) in [
                ("lower", l.lower, f64::NEG_INFINITY),
                ("upper", l.upper, f64::INFINITY),
                ("velocity", l.velocity, f64::INFINITY),
            ] {
                if !(v1_2 && x == missing) {
                    push(&mut found, "limit", attribute, &[x]);
                }
            }
            if !found.is_empty() {
                out.joints.entry(j.name.clone()).or_default().extend(found);
            }
        }
        for link in &robot.links {
            let i = &link.inertial;
            let t = &i.inertia;
            let mut found = Vec::new();
            push(&mut found, "origin", "xyz", &i.origin.xyz.0);
            push(&mut found, "origin", "rpy", &i.origin.rpy.0);
            push(&mut found, "mass", "value", &[i.mass.value]);
            for (attribute, x) in [
                ("ixx", t.ixx),
                ("ixy", t.ixy),
                ("ixz", t.ixz),
                ("iyy", t.iyy),
                ("iyz", t.iyz),
                ("izz", t.izz),
            ] {
                push(&mut found, "inertia", attribute, &[x]);
            }
            if !found.is_empty() {
                out.links
                    .entry(link.name.clone())
                    .or_default()
                    .extend(found);
            }
        }
        out
    }

    /// The first non-finite number of joint `j` in one of `elements`.
    pub(super) fn joint(&self, j: &urdf_rs::Joint, elements: &[&str]) -> Option<UrdfError> {
        let w = self
            .joints
            .get(&j.name)?
            .iter()
            .find(|w| elements.contains(&w.element))?;
        Some(UrdfError::NonFinite {
            joint: j.name.clone(),
            element: w.element,
            attribute: w.attribute,
            value: w.value.clone(),
        })
    }

    /// The first non-finite number of link `l`'s `<inertial>`.
    pub(super) fn inertial(&self, l: &urdf_rs::Link) -> Option<UrdfError> {
        let w = self.links.get(&l.name)?.first()?;
        Some(UrdfError::NonFiniteInertial {
            link: l.name.clone(),
            element: w.element,
            attribute: w.attribute,
            value: w.value.clone(),
        })
    }
}
