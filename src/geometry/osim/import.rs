//! An atlas read from an OpenSim model: ligament attachments from path points (or a
//! point-to-point force's two points) expressed in the TFS body's frame at the model's default
//! coordinates, contacts from talus's Hertz expressions.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

use super::{ForceExpression, MM_PER_M, PA_PER_MPA};
use crate::error::{Error, Result};
use crate::geometry::atlas::{Atlas, ContactSpec, LigamentSpec, Meta, MAX_REFERENCE_STRAIN};

/// What `talus import-osim` is told about a model.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportOptions {
    /// The ligament force elements to read, in atlas order; None: every ligament element.
    pub ligaments: Option<Vec<String>>,
    /// Bodies of the tibia–fibula segment; the first one's frame is the atlas frame.
    pub tfs_bodies: Vec<String>,
    /// Bodies of the talus–calcaneus segment.
    pub tcs_bodies: Vec<String>,
    /// Literature [A, B] for ligaments whose element carries no talus law.
    pub stiffness: Option<[f64; 2]>,
    /// The atlas's `side` (`left` or `right`).
    pub side: String,
}

impl Default for ImportOptions {
    fn default() -> ImportOptions {
        ImportOptions {
            ligaments: None,
            tfs_bodies: vec!["TFS".into()],
            tcs_bodies: vec!["TCS".into()],
            stiffness: None,
            side: String::new(),
        }
    }
}

/// An atlas read from a model, with the law its ligament elements carry and what the reader
/// noticed (a slack length other than the neutral length, stiffness given on the command line).
#[derive(Clone, Debug, PartialEq)]
pub struct ImportedAtlas {
    /// The atlas, validated.
    pub atlas: Atlas,
    /// The law the ligament elements carry (`funk`, `literal`, `blankevoort`), if one.
    pub law: Option<&'static str>,
    /// Remarks for the user, one line each.
    pub notes: Vec<String>,
}

/// A rigid transform: a point p in the child frame is r p + t in the parent frame.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Transform {
    r: Matrix3<f64>,
    t: Vector3<f64>,
}

impl Transform {
    fn identity() -> Transform {
        Transform { r: Matrix3::identity(), t: Vector3::zeros() }
    }

    fn rotation(axis: Vector3<f64>, angle: f64) -> Transform {
        let r = Rotation3::from_axis_angle(&Unit::new_normalize(axis), angle).into_inner();
        Transform { r, t: Vector3::zeros() }
    }

    fn translation(t: Vector3<f64>) -> Transform {
        Transform { r: Matrix3::identity(), t }
    }

    /// Body-fixed x–y–z rotations (OpenSim's orientation of offset frames, Ball and Free joints).
    fn body_xyz(a: &[f64; 3]) -> Transform {
        Transform::rotation(Vector3::x(), a[0])
            .then(&Transform::rotation(Vector3::y(), a[1]))
            .then(&Transform::rotation(Vector3::z(), a[2]))
    }

    /// self ∘ child: the child frame's transform composed inside this one.
    fn then(&self, child: &Transform) -> Transform {
        Transform { r: self.r * child.r, t: self.r * child.t + self.t }
    }

    fn inverse(&self) -> Transform {
        let rt = self.r.transpose();
        Transform { r: rt, t: -(rt * self.t) }
    }

    fn apply(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.r * p + self.t
    }
}

/// A joint of the model: its bodies and offset frames; its motion is evaluated only when a
/// point's path to the atlas frame crosses it (a spline elsewhere in a full-body model is no
/// obstacle).
struct Joint<'a, 'i> {
    name: String,
    node: roxmltree::Node<'a, 'i>,
    parent: String,
    child_body: String,
    /// The joint's parent frame in the parent body's, and its child frame in the child body's.
    offsets: [Transform; 2],
}

/// Reads an atlas from an OpenSim model: ligament attachments from path points (or a
/// point-to-point force's two points), contacts from talus's Hertz expressions; Err naming
/// the file, element and value for anything it cannot map (paths with via points or wrapping,
/// a joint type it does not evaluate, a body that is missing).
pub fn import_atlas(text: &str, path: &Path, options: &ImportOptions) -> Result<ImportedAtlas> {
    let doc = roxmltree::Document::parse(text).map_err(|e| Error::Parse {
        path: path.to_path_buf(),
        format: "OpenSim model (XML)",
        message: e.to_string(),
    })?;
    let bad = |entry: &str, field: &str, value: &str, reason: &str| {
        Error::invalid(path, entry, field, value.to_string(), reason)
    };
    let root = doc.root_element();
    if root.tag_name().name() != "OpenSimDocument" {
        return Err(bad("document", "root", root.tag_name().name(), "an .osim file's root is <OpenSimDocument>"));
    }
    let version = root.attribute("Version").unwrap_or("");
    if version.parse::<u32>().map_or(true, |v| v < 40000) {
        return Err(bad(
            "OpenSimDocument",
            "Version",
            version,
            "this reader takes OpenSim 4 models (Version >= 40000): open and save the model in OpenSim 4 first",
        ));
    }
    let model = child(root, "Model").ok_or_else(|| bad("OpenSimDocument", "Model", "none", "no <Model>"))?;
    let model_name = model.attribute("name").unwrap_or("osim").to_string();
    let reader = Reader { path, model };
    let bodies: Vec<String> = reader.objects("BodySet").filter_map(|b| b.attribute("name").map(String::from)).collect();
    for name in options.tfs_bodies.iter().chain(&options.tcs_bodies) {
        if !bodies.contains(name) {
            return Err(bad("BodySet", "body", name, &format!("no such body (the model has {bodies:?})")));
        }
    }
    let joints = reader.joints()?;
    let frame = options.tfs_bodies.first().ok_or_else(|| bad("options", "tfs_bodies", "[]", "name the TFS bodies"))?;
    let mut placer = Placer { reader: &reader, joints: &joints, frame, options, in_frame: HashMap::new() };
    let mut read = Elements::default();
    for force in reader.objects("ForceSet") {
        read.element(force, &mut placer, &model_name)?;
    }
    let Elements { mut ligaments, contacts, slack_lengths, mut notes, mut laws } = read;
    let wanted = &options.ligaments;
    if let Some(list) = &wanted {
        if let Some(missing) = list.iter().find(|n| !ligaments.iter().any(|l: &LigamentSpec| &l.name == *n)) {
            return Err(bad("ForceSet", "ligament", missing, "no force element of that name"));
        }
        ligaments.sort_by_key(|l| list.iter().position(|n| *n == l.name));
    }
    laws.dedup();
    let law = match laws.as_slice() {
        [one] => Some(*one),
        [] => None,
        _ => {
            notes.push(format!("the ligament elements carry different laws {laws:?}: the atlas keeps each one's A, B"));
            None
        }
    };
    let atlas = Atlas {
        meta: Meta {
            name: model_name.clone(),
            side: options.side.clone(),
            frame: format!(
                "the frame of body {frame} at the model's default coordinates: x anterior, y superior, z = x × y; TCS points in the same frame (the TCS frame equals it at neutral)"
            ),
            units: "mm, N, MPa".into(),
            source: format!(
                "Imported by talus import-osim from {} (sha256 {}; model {model_name}; TFS bodies {:?}, TCS bodies {:?})",
                path.display(),
                crate::io::sha256_hex(text.as_bytes()),
                options.tfs_bodies,
                options.tcs_bodies
            ),
            promoted: None,
        },
        ligaments,
        contacts,
    };
    atlas.validate(path)?;
    // An element's slack length far from its neutral length is named as such, after every
    // other check of the atlas (a misplaced point makes any slack length look wrong).
    let mut atlas = atlas;
    for (k, entry, slack, neutral_m) in slack_lengths {
        let reference_strain = neutral_m / slack - 1.0;
        if reference_strain.is_nan() || reference_strain.abs() > MAX_REFERENCE_STRAIN {
            return Err(bad(
                &entry,
                "slack_length",
                &format!("{:.6} mm", slack * MM_PER_M),
                &format!(
                    "against a neutral length of {:.6} mm is a reference strain of {reference_strain:.4}, outside ±{MAX_REFERENCE_STRAIN}",
                    neutral_m * MM_PER_M
                ),
            ));
        }
        atlas.ligaments[k].reference_strain = reference_strain;
    }
    atlas.validate(path)?;
    Ok(ImportedAtlas { atlas, law, notes })
}

/// Places a force's two points in the atlas frame as [TFS point, TCS point], whichever the
/// model lists first, each body's transform to the first TFS body's frame found once.
struct Placer<'r, 'a, 'i> {
    reader: &'r Reader<'a, 'i>,
    joints: &'r [Joint<'a, 'i>],
    frame: &'r str,
    options: &'r ImportOptions,
    in_frame: HashMap<String, Transform>,
}

impl Placer<'_, '_, '_> {
    fn side_of(&self, body: &str) -> Option<Side> {
        if self.options.tfs_bodies.iter().any(|b| b == body) {
            Some(Side::Tfs)
        } else if self.options.tcs_bodies.iter().any(|b| b == body) {
            Some(Side::Tcs)
        } else {
            None
        }
    }

    fn place(
        &mut self,
        ([a, b], [ba, bb]): ([Vector3<f64>; 2], [String; 2]),
        entry: &str,
        what: &str,
    ) -> Result<[Vector3<f64>; 2]> {
        let (tfs, tcs) = match (self.side_of(&ba), self.side_of(&bb)) {
            (Some(Side::Tfs), Some(Side::Tcs)) => ((a, ba), (b, bb)),
            (Some(Side::Tcs), Some(Side::Tfs)) => ((b, bb), (a, ba)),
            _ => {
                return Err(Error::invalid(
                    self.reader.path,
                    entry,
                    "attachments",
                    format!("{ba}, {bb}"),
                    &format!(
                        "a {what} joins a TFS body ({:?}) and a TCS body ({:?}): name them among the TFS bodies (tfs_bodies) and TCS bodies (tcs_bodies)",
                        self.options.tfs_bodies, self.options.tcs_bodies
                    ),
                ));
            }
        };
        Ok([self.located(tfs)?, self.located(tcs)?])
    }

    fn located(&mut self, (p, body): (Vector3<f64>, String)) -> Result<Vector3<f64>> {
        if !self.in_frame.contains_key(&body) {
            let t = self.reader.relative_transform(self.joints, self.frame, &body)?;
            self.in_frame.insert(body.clone(), t);
        }
        Ok(self.in_frame[&body].apply(&p))
    }
}

/// What the ForceSet holds for an atlas, element by element.
#[derive(Default)]
struct Elements {
    ligaments: Vec<LigamentSpec>,
    contacts: Vec<ContactSpec>,
    /// (ligament index, entry, slack length [m], neutral length [m]) of the elements that give one.
    slack_lengths: Vec<(usize, String, f64, f64)>,
    notes: Vec<String>,
    laws: Vec<&'static str>,
}

impl Elements {
    /// Reads one force element: a contact (talus's Hertz expression), a ligament selected by
    /// the options (Ligament, Blankevoort1991Ligament, PointToPointSpring or an
    /// ExpressionBasedPointToPointForce), or nothing.
    fn element(&mut self, force: roxmltree::Node, placer: &mut Placer, model_name: &str) -> Result<()> {
        let (reader, options) = (placer.reader, placer.options);
        let bad = |entry: &str, field: &str, value: &str, reason: &str| {
            Error::invalid(reader.path, entry, field, value.to_string(), reason)
        };
        let name = force.attribute("name").unwrap_or("").to_string();
        let kind = force.tag_name().name();
        let entry = format!("{kind} {name:?}");
        let expression = (kind == "ExpressionBasedPointToPointForce")
            .then(|| text_of(force, "expression").and_then(|e| ForceExpression::parse(&e)))
            .flatten();
        if let Some(ForceExpression::Hertz { e_pa, nu, r_a_m, r_b_m }) = expression {
            let [tfs, tcs] = placer.place(reader.two_points(force, &entry)?, &entry, "contact")?;
            self.contacts.push(ContactSpec {
                name: name.clone(),
                tfs_center: mm(&tfs),
                tfs_radius: r_a_m * MM_PER_M,
                tcs_center: mm(&tcs),
                tcs_radius: r_b_m * MM_PER_M,
                e: e_pa / PA_PER_MPA,
                nu,
                source: format!("{model_name}: {kind} {name} (talus's Hertz expression)"),
            });
            return Ok(());
        }
        let is_ligament = matches!(
            kind,
            "ExpressionBasedPointToPointForce" | "Blankevoort1991Ligament" | "Ligament" | "PointToPointSpring"
        );
        let selected = match &options.ligaments {
            Some(list) => list.contains(&name),
            None => is_ligament,
        };
        if !selected {
            return Ok(());
        }
        if !is_ligament {
            return Err(bad(
                &entry,
                "type",
                kind,
                "a ligament is read from a Ligament, Blankevoort1991Ligament, PointToPointSpring or ExpressionBasedPointToPointForce",
            ));
        }
        let points = if matches!(kind, "Blankevoort1991Ligament" | "Ligament") {
            reader.path_points(force, &entry)?
        } else {
            reader.two_points(force, &entry)?
        };
        let [tfs_point, tcs_point] = placer.place(points, &entry, "ligament")?;
        let neutral_m = (tcs_point - tfs_point).norm();
        let (law, params, slack_m) = match (kind, expression) {
            (_, Some(ForceExpression::Funk { a, b, slack_m })) => (Some("funk"), Some([a, b]), Some(slack_m)),
            (_, Some(ForceExpression::Literal { a, b, slack_m })) => (Some("literal"), Some([a, b]), Some(slack_m)),
            ("Blankevoort1991Ligament", _) => {
                let k = reader.number(force, "linear_stiffness", &entry)?;
                let transition = reader.number(force, "transition_strain", &entry)?;
                let slack = reader.number(force, "slack_length", &entry)?;
                (Some("blankevoort"), Some([k, transition / 2.0]), Some(slack))
            }
            _ => (None, None, None),
        };
        // A slack length other than the neutral length is the ligament's strain at neutral.
        if let Some(slack) = slack_m {
            if (slack - neutral_m).abs() > 1e-9 * neutral_m {
                self.slack_lengths.push((self.ligaments.len(), entry.clone(), slack, neutral_m));
                self.notes.push(format!(
                    "{name}: the element's slack length {:.6} mm differs from its neutral length {:.6} mm: reference_strain = {:.6}",
                    slack * MM_PER_M,
                    neutral_m * MM_PER_M,
                    neutral_m / slack - 1.0
                ));
            }
        }
        let [a_lit, b_lit] = match (params, options.stiffness) {
            (_, Some(given)) => {
                self.notes.push(format!("{name}: A = {}, B = {} as given (stiffness)", given[0], given[1]));
                given
            }
            (Some(p), None) => p,
            (None, None) => {
                return Err(bad(
                    &entry,
                    "stiffness",
                    "none",
                    "the element carries no talus law (Funk or literal expression, Blankevoort1991Ligament): give the literature A, B (stiffness)",
                ))
            }
        };
        if options.stiffness.is_none() {
            self.laws.extend(law);
        }
        self.ligaments.push(LigamentSpec {
            name: name.clone(),
            tfs: mm(&tfs_point),
            tcs: mm(&tcs_point),
            a: a_lit,
            b: b_lit,
            // Set once the rest of the atlas is known valid (see import_atlas).
            reference_strain: 0.0,
            source: format!("{model_name}: {kind} {name}"),
        });
        Ok(())
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Side {
    Tfs,
    Tcs,
}

/// A point in m as an atlas point in mm.
fn mm(p: &Vector3<f64>) -> [f64; 3] {
    [p.x * MM_PER_M, p.y * MM_PER_M, p.z * MM_PER_M]
}

/// The first child element named `tag`.
fn child<'a, 'i>(node: roxmltree::Node<'a, 'i>, tag: &str) -> Option<roxmltree::Node<'a, 'i>> {
    node.children().find(|c| c.is_element() && c.tag_name().name() == tag)
}

/// The trimmed text of the child element `tag`.
fn text_of(node: roxmltree::Node, tag: &str) -> Option<String> {
    child(node, tag).map(|c| c.text().unwrap_or("").trim().to_string())
}

/// The model being read, for errors that name its file.
struct Reader<'a, 'i> {
    path: &'a Path,
    model: roxmltree::Node<'a, 'i>,
}

impl<'a, 'i> Reader<'a, 'i> {
    fn bad(&self, entry: &str, field: &str, value: &str, reason: &str) -> Error {
        Error::invalid(self.path, entry, field, value.to_string(), reason)
    }

    /// The elements of a set's `<objects>` (`BodySet`, `JointSet`, `ForceSet`).
    fn objects(&self, set: &str) -> impl Iterator<Item = roxmltree::Node<'a, 'i>> {
        child(self.model, set)
            .and_then(|s| child(s, "objects"))
            .into_iter()
            .flat_map(|o| o.children().filter(|c| c.is_element()))
    }

    fn numbers(&self, node: roxmltree::Node, tag: &str, entry: &str, count: usize) -> Result<Vec<f64>> {
        let text = text_of(node, tag).ok_or_else(|| self.bad(entry, tag, "none", "missing"))?;
        let values: Vec<f64> = text
            .split_whitespace()
            .map(|w| w.parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| self.bad(entry, tag, &text, "not a list of numbers"))?;
        if values.len() != count || !values.iter().all(|v| v.is_finite()) {
            return Err(self.bad(entry, tag, &text, &format!("must be {count} finite number(s)")));
        }
        Ok(values)
    }

    fn number(&self, node: roxmltree::Node, tag: &str, entry: &str) -> Result<f64> {
        Ok(self.numbers(node, tag, entry, 1)?[0])
    }

    fn vec3(&self, node: roxmltree::Node, tag: &str, entry: &str) -> Result<Vector3<f64>> {
        let v = self.numbers(node, tag, entry, 3)?;
        Ok(Vector3::new(v[0], v[1], v[2]))
    }

    /// The two points of a point-to-point force: ([point1, point2], [body1, body2]).
    fn two_points(&self, force: roxmltree::Node, entry: &str) -> Result<([Vector3<f64>; 2], [String; 2])> {
        // `body1` holds a body's name (ExpressionBasedPointToPointForce), `socket_body1` its
        // path (PointToPointSpring).
        let body = |tag: &str| match text_of(force, tag) {
            Some(name) => Ok(name),
            None => match text_of(force, &format!("socket_{tag}")) {
                Some(frame) => self.body_of_frame(&frame, entry),
                None => Err(self.bad(entry, tag, "none", "missing")),
            },
        };
        Ok(([self.vec3(force, "point1", entry)?, self.vec3(force, "point2", entry)?], [body("body1")?, body("body2")?]))
    }

    /// The two path points of a ligament's GeometryPath, each in its body's frame.
    fn path_points(&self, force: roxmltree::Node, entry: &str) -> Result<([Vector3<f64>; 2], [String; 2])> {
        let geometry = child(force, "GeometryPath").ok_or_else(|| {
            self.bad(entry, "GeometryPath", "none", "a ligament's path must be a GeometryPath of path points")
        })?;
        if let Some(wraps) = child(geometry, "PathWrapSet").and_then(|s| child(s, "objects")) {
            if let Some(w) = wraps.children().find(|c| c.is_element()) {
                return Err(self.bad(
                    entry,
                    "PathWrapSet",
                    w.attribute("name").unwrap_or(w.tag_name().name()),
                    "paths that wrap over surfaces cannot be mapped to a straight cable",
                ));
            }
        }
        let points: Vec<roxmltree::Node> = child(geometry, "PathPointSet")
            .and_then(|s| child(s, "objects"))
            .map(|o| o.children().filter(|c| c.is_element()).collect())
            .unwrap_or_default();
        if let Some(p) = points.iter().find(|p| p.tag_name().name() != "PathPoint") {
            return Err(self.bad(
                entry,
                "PathPointSet",
                p.tag_name().name(),
                "only fixed PathPoints map to an attachment (conditional and moving points do not)",
            ));
        }
        if points.len() != 2 {
            return Err(self.bad(
                entry,
                "PathPointSet",
                &format!("{} points", points.len()),
                "a cable has exactly two attachments (no via points)",
            ));
        }
        let mut location = [Vector3::zeros(); 2];
        let mut bodies = [String::new(), String::new()];
        for (k, p) in points.iter().enumerate() {
            let frame = text_of(*p, "socket_parent_frame").unwrap_or_default();
            bodies[k] = self.body_of_frame(&frame, entry)?;
            location[k] = self.vec3(*p, "location", entry)?;
        }
        Ok((location, bodies))
    }

    /// The body a path point's frame is: `/bodyset/NAME` (an offset frame is refused).
    fn body_of_frame(&self, frame: &str, entry: &str) -> Result<String> {
        match frame.strip_prefix("/bodyset/") {
            Some(name) if !name.contains('/') => Ok(name.to_string()),
            _ => Err(self.bad(entry, "socket_parent_frame", frame, "a path point must sit on a body (/bodyset/NAME)")),
        }
    }

    /// Every joint, with its child body's frame in its parent body's at default coordinates.
    fn joints(&self) -> Result<Vec<Joint<'a, 'i>>> {
        self.objects("JointSet").map(|j| self.joint(j)).collect()
    }

    fn joint(&self, joint: roxmltree::Node<'a, 'i>) -> Result<Joint<'a, 'i>> {
        let name = joint.attribute("name").unwrap_or("").to_string();
        let kind = joint.tag_name().name();
        let entry = format!("{kind} {name:?}");
        // Offset frames defined in the joint's <frames>, by their names and paths.
        let mut offsets: HashMap<String, (String, Transform)> = HashMap::new();
        if let Some(frames) = child(joint, "frames") {
            for f in frames.children().filter(|c| c.is_element()) {
                let fname = f.attribute("name").unwrap_or("").to_string();
                if f.tag_name().name() != "PhysicalOffsetFrame" {
                    return Err(self.bad(&entry, "frames", f.tag_name().name(), "only PhysicalOffsetFrames are read"));
                }
                let parent = text_of(f, "socket_parent").unwrap_or_default();
                let body = self.frame_body(&parent, &entry, &HashMap::new())?.0;
                let translation = self.vec3(f, "translation", &entry)?;
                let o = self.vec3(f, "orientation", &entry)?;
                let t = Transform::translation(translation).then(&Transform::body_xyz(&[o.x, o.y, o.z]));
                offsets.insert(fname.clone(), (body.clone(), t));
                offsets.insert(format!("/jointset/{name}/{fname}"), (body, t));
            }
        }
        let socket = |tag: &str| text_of(joint, tag).ok_or_else(|| self.bad(&entry, tag, "none", "missing"));
        let (parent, x_parent_f) = self.frame_body(&socket("socket_parent_frame")?, &entry, &offsets)?;
        let (child_body, x_child_m) = self.frame_body(&socket("socket_child_frame")?, &entry, &offsets)?;
        Ok(Joint { name, node: joint, parent, child_body, offsets: [x_parent_f, x_child_m] })
    }

    /// The child body's frame in the parent body's at the default coordinates.
    fn joint_transform(&self, joint: &Joint) -> Result<Transform> {
        let kind = joint.node.tag_name().name();
        let entry = format!("{kind} {:?}", joint.name);
        let q = self.coordinates(joint.node, &entry)?;
        let x_fm = self.mobilizer(joint.node, kind, &q, &entry)?;
        Ok(joint.offsets[0].then(&x_fm).then(&joint.offsets[1].inverse()))
    }

    /// The frame of body `body` in the frame of body `frame`, through the joints between them.
    fn relative_transform(&self, joints: &[Joint], frame: &str, body: &str) -> Result<Transform> {
        // Each body's chain up to the root: (ancestor, the body's transform in it).
        let chain = |start: &str| -> Result<Vec<(String, Transform)>> {
            let mut out = vec![(start.to_string(), Transform::identity())];
            let mut current = start.to_string();
            while current != "ground" {
                let joint = joints.iter().find(|j| j.child_body == current).ok_or_else(|| {
                    self.bad(&format!("body {current:?}"), "joint", "none", "no joint connects this body to the model")
                })?;
                if out.iter().any(|(b, _)| *b == joint.parent) {
                    return Err(self.bad(
                        &format!("joint {:?}", joint.name),
                        "parent",
                        &joint.parent,
                        "the joints form a loop",
                    ));
                }
                let t = self.joint_transform(joint)?.then(&out.last().expect("non-empty").1);
                out.push((joint.parent.clone(), t));
                current = joint.parent.clone();
            }
            Ok(out)
        };
        let up_frame = chain(frame)?;
        let up_body = chain(body)?;
        let (common, x_common_body) =
            up_body.iter().find(|(b, _)| up_frame.iter().any(|(f, _)| f == b)).expect("both chains end at ground");
        let x_common_frame = &up_frame.iter().find(|(f, _)| f == common).expect("found above").1;
        Ok(x_common_frame.inverse().then(x_common_body))
    }

    /// The body a socket's frame belongs to, and that frame in the body's.
    fn frame_body(
        &self,
        frame: &str,
        entry: &str,
        offsets: &HashMap<String, (String, Transform)>,
    ) -> Result<(String, Transform)> {
        if frame == "/ground" || frame == "ground" || frame == "../ground" {
            return Ok(("ground".into(), Transform::identity()));
        }
        if let Some(found) = offsets.get(frame) {
            return Ok(found.clone());
        }
        let name = frame.strip_prefix("/bodyset/").or_else(|| frame.strip_prefix("../bodyset/"));
        match name {
            Some(n) if !n.contains('/') => Ok((n.to_string(), Transform::identity())),
            _ => Err(self.bad(
                entry,
                "frame",
                frame,
                "a joint's frame must be /ground, a body (/bodyset/NAME) or one of its own PhysicalOffsetFrames",
            )),
        }
    }

    /// Default values of a joint's coordinates, in order.
    fn coordinates(&self, joint: roxmltree::Node, entry: &str) -> Result<Vec<(String, f64)>> {
        let Some(list) = child(joint, "coordinates") else { return Ok(Vec::new()) };
        list.children()
            .filter(|c| c.is_element() && c.tag_name().name() == "Coordinate")
            .map(|c| {
                let name = c.attribute("name").unwrap_or("").to_string();
                let value = match child(c, "default_value") {
                    Some(_) => self.number(c, "default_value", &format!("{entry} coordinate {name:?}"))?,
                    None => 0.0,
                };
                Ok((name, value))
            })
            .collect()
    }

    /// The joint's transform X_FM at coordinates `q`.
    fn mobilizer(&self, joint: roxmltree::Node, kind: &str, q: &[(String, f64)], entry: &str) -> Result<Transform> {
        let need = |n: usize| -> Result<Vec<f64>> {
            if q.len() != n {
                return Err(self.bad(
                    entry,
                    "coordinates",
                    &q.len().to_string(),
                    &format!("a {kind} has {n} coordinates"),
                ));
            }
            Ok(q.iter().map(|c| c.1).collect())
        };
        let rot = Transform::rotation;
        Ok(match kind {
            "WeldJoint" => {
                need(0)?;
                Transform::identity()
            }
            "PinJoint" => rot(Vector3::z(), need(1)?[0]),
            "SliderJoint" => Transform::translation(Vector3::x() * need(1)?[0]),
            "PlanarJoint" => {
                let v = need(3)?;
                Transform::translation(Vector3::new(v[1], v[2], 0.0)).then(&rot(Vector3::z(), v[0]))
            }
            "BallJoint" | "GimbalJoint" => {
                let v = need(3)?;
                Transform::body_xyz(&[v[0], v[1], v[2]])
            }
            "UniversalJoint" => {
                let v = need(2)?;
                rot(Vector3::x(), v[0]).then(&rot(Vector3::y(), v[1]))
            }
            "FreeJoint" => {
                let v = need(6)?;
                Transform::translation(Vector3::new(v[3], v[4], v[5])).then(&Transform::body_xyz(&[v[0], v[1], v[2]]))
            }
            "CustomJoint" => self.spatial_transform(joint, q, entry)?,
            _ => {
                return Err(self.bad(
                    entry,
                    "type",
                    kind,
                    "joints read: Weld, Pin, Slider, Planar, Ball, Gimbal, Universal, Free and Custom (linear, constant, polynomial or multiplier functions)",
                ))
            }
        })
    }

    /// A CustomJoint's SpatialTransform: rotations 1–3 about their axes in turn, then
    /// translations 1–3 along theirs, each by its function of its coordinate.
    fn spatial_transform(&self, joint: roxmltree::Node, q: &[(String, f64)], entry: &str) -> Result<Transform> {
        let spatial = child(joint, "SpatialTransform")
            .ok_or_else(|| self.bad(entry, "SpatialTransform", "none", "a CustomJoint needs one"))?;
        let mut rotation = Transform::identity();
        let mut translation = Vector3::zeros();
        for axis in spatial.children().filter(|c| c.is_element() && c.tag_name().name() == "TransformAxis") {
            let aname = axis.attribute("name").unwrap_or("").to_string();
            let aentry = format!("{entry} {aname}");
            let coordinate = text_of(axis, "coordinates").unwrap_or_default();
            let names: Vec<&str> = coordinate.split_whitespace().collect();
            let x = match names.as_slice() {
                [] => 0.0,
                [one] => q
                    .iter()
                    .find(|c| c.0 == *one)
                    .map(|c| c.1)
                    .ok_or_else(|| self.bad(&aentry, "coordinates", one, "not a coordinate of this joint"))?,
                _ => return Err(self.bad(&aentry, "coordinates", &coordinate, "one coordinate per axis is read")),
            };
            let function =
                axis.children().find(|c| c.is_element() && !matches!(c.tag_name().name(), "coordinates" | "axis"));
            let value = match function {
                Some(f) if !names.is_empty() || f.tag_name().name() == "Constant" => self.function(f, x, &aentry)?,
                Some(_) | None => 0.0,
            };
            let direction = self.vec3(axis, "axis", &aentry)?;
            if direction.norm() == 0.0 {
                return Err(self.bad(&aentry, "axis", "0 0 0", "an axis needs a direction"));
            }
            if aname.starts_with("rotation") {
                rotation = rotation.then(&Transform::rotation(direction, value));
            } else {
                translation += direction.normalize() * value;
            }
        }
        Ok(Transform::translation(translation).then(&rotation))
    }

    /// An OpenSim function of one variable at x.
    fn function(&self, f: roxmltree::Node, x: f64, entry: &str) -> Result<f64> {
        let kind = f.tag_name().name();
        match kind {
            "Constant" => self.number(f, "value", entry),
            "LinearFunction" => {
                let c = self.numbers(f, "coefficients", entry, 2)?;
                Ok(c[0] * x + c[1])
            }
            "PolynomialFunction" => {
                let text = text_of(f, "coefficients").unwrap_or_default();
                let count = text.split_whitespace().count().max(1);
                Ok(self.numbers(f, "coefficients", entry, count)?.iter().fold(0.0, |acc, c| acc * x + c))
            }
            "MultiplierFunction" => {
                let scale = self.number(f, "scale", entry)?;
                let inner = child(f, "function")
                    .and_then(|w| w.children().find(|c| c.is_element()))
                    .ok_or_else(|| self.bad(entry, "function", "none", "a MultiplierFunction wraps a function"))?;
                Ok(scale * self.function(inner, x, entry)?)
            }
            _ => Err(self.bad(
                entry,
                "function",
                kind,
                "functions read: Constant, LinearFunction, PolynomialFunction, MultiplierFunction",
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn body_fixed_rotations_compose_in_order() {
        // Rotating 90° about x then 90° about the new y maps the body's z onto the parent's x.
        let half = std::f64::consts::FRAC_PI_2;
        let t = Transform::body_xyz(&[half, half, 0.0]);
        assert!((t.apply(&Vector3::z()) - Vector3::x()).norm() < 1e-15);
        let round = t.then(&t.inverse());
        assert!((round.r - Matrix3::identity()).norm() < 1e-15 && round.t.norm() < 1e-15);
    }
}
