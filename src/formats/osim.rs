//! OpenSim models of a fitted model: the planar model (TCS on a PlanarJoint, the fitted
//! cables and Hertz pairs) and the 3D model it was calibrated from (TCS on a FreeJoint,
//! ligaments with their literature stiffness), in OpenSim's units (m, N, Pa).
//!
//! Each ligament is an `ExpressionBasedPointToPointForce` carrying its law exactly (Funk or
//! literal) or OpenSim's own `Blankevoort1991Ligament`; each Hertz pair a point-to-point force
//! between the sphere centres (see [`ForceExpression`]). `talus import-osim` reads these back.
//!
//! Written as text, not with quick-xml's writer: names are limited to letters, digits, `_` and `-`
//! when an atlas is read, and numbers are Rust's shortest round-trip form, so nothing needs
//! escaping; the files are read back with roxmltree in the tests and loaded by OpenSim 4.5 in the
//! cross-check, and quick-xml would add a crate to save none of that.

use std::fmt::Write;

use crate::calibration::fitted::FittedModel;
use crate::geometry::atlas::{point3, sagittal, Atlas};
use crate::geometry::osim::{ForceExpression, MM_PER_M, PA_PER_MPA};
use crate::io::job::FileHash;
use crate::model::law::Law;

/// OpenSim document version written (4.6; files load in OpenSim 4.0 and later).
pub(crate) const DOCUMENT_VERSION: u32 = 40600;

/// Which of the two models to write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OsimModel {
    /// The fitted planar model: attachments and centres projected on z = 0, planar slack
    /// lengths, the fitted (A, B).
    Planar,
    /// The 3D model of the atlas: 3D attachments and centres, 3D slack lengths, the atlas's
    /// literature (A, B); the targets' model (its contact pairs are not used by the targets).
    Spatial,
}

/// The .osim text of `fitted` as `which` model; `sources` (the files it came from, with their
/// hashes) and the fitted values with their standard errors go into its provenance comment.
pub fn osim_model(fitted: &FittedModel, which: OsimModel, sources: &[FileHash]) -> String {
    let atlas = fitted.atlas();
    let planar = which == OsimModel::Planar;
    let mut x = Xml::default();
    x.line(r#"<?xml version="1.0" encoding="UTF-8" ?>"#);
    x.comment(&provenance(fitted, which, sources));
    x.open_attr("OpenSimDocument", "Version", &DOCUMENT_VERSION.to_string());
    let suffix = if planar { "planar" } else { "3d" };
    x.open_attr("Model", "name", &component_name(&format!("{}_{suffix}", atlas.meta.name)));
    x.leaf(
        "credits",
        &format!(
            "Written by talus {} from the atlas {:?}, law {}",
            fitted.written_by().0,
            atlas.meta.name,
            fitted.law().name()
        ),
    );
    x.leaf(
        "publications",
        "Borucka A, Ciszkiewicz A. A Planar Model of an Ankle Joint with Optimized Material Parameters and Hertzian Contact Pairs. Materials 2019, 12(16):2621",
    );
    x.leaf("length_units", "meters");
    x.leaf("force_units", "N");
    x.comment("Statics only: no gravity, and mass and inertia are placeholders.");
    x.leaf("gravity", "0 0 0");
    x.open("BodySet", "bodyset");
    x.open_plain("objects");
    for body in ["TFS", "TCS"] {
        x.open("Body", body);
        x.leaf("mass", "1");
        x.leaf("mass_center", "0 0 0");
        x.leaf("inertia", "0.001 0.001 0.001 0 0 0");
        x.close("Body");
    }
    x.close("objects");
    x.close("BodySet");
    joints(&mut x, planar);
    x.open("ForceSet", "forceset");
    x.open_plain("objects");
    for (spec, fit) in atlas.ligaments.iter().zip(fitted.fits()) {
        let (tfs, tcs, slack_mm, params) = if planar {
            let (a, b) = (sagittal(&spec.tfs), sagittal(&spec.tcs));
            ([a.x, a.y, 0.0], [b.x, b.y, 0.0], spec.slack_length_2d(), [fit.a, fit.b])
        } else {
            (spec.tfs, spec.tcs, spec.slack_length_3d(), [spec.a, spec.b])
        };
        ligament(&mut x, &spec.name, fitted.law(), params, &tfs, &tcs, slack_mm / MM_PER_M);
    }
    for c in &atlas.contacts {
        let (a, b) = if planar {
            let (a, b) = (sagittal(&c.tfs_center), sagittal(&c.tcs_center));
            ([a.x, a.y, 0.0], [b.x, b.y, 0.0])
        } else {
            (c.tfs_center, c.tcs_center)
        };
        x.comment(&format!(
            "Hertz pair {}: female sphere r_a = {} mm on the TFS, male r_b = {} mm on the TCS, E = {} MPa, nu = {}; F = K delta^1.5 pulls the centres together, delta = |O_b - O_a| + r_b - r_a (Eqs. 11-13).",
            c.name, c.tfs_radius, c.tcs_radius, c.e, c.nu
        ));
        let expression = ForceExpression::Hertz {
            e_pa: c.e * PA_PER_MPA,
            nu: c.nu,
            r_a_m: c.tfs_radius / MM_PER_M,
            r_b_m: c.tcs_radius / MM_PER_M,
        };
        point_to_point(&mut x, &c.name, &a, &b, &expression);
    }
    x.close("objects");
    x.close("ForceSet");
    x.close("Model");
    x.close("OpenSimDocument");
    x.out
}

/// TFS welded to ground; TCS on a PlanarJoint (theta, px, py) or a FreeJoint.
fn joints(x: &mut Xml, planar: bool) {
    x.open("JointSet", "jointset");
    x.open_plain("objects");
    x.open("WeldJoint", "ground_TFS");
    x.leaf("socket_parent_frame", "/ground");
    x.leaf("socket_child_frame", "/bodyset/TFS");
    x.close("WeldJoint");
    let (kind, coordinates): (&str, &[(&str, &str)]) = if planar {
        x.comment(
            "q = (theta, px, py) of talus: theta [rad] rotates the TCS about z (z = x x y, x anterior, y superior); the paper's angle in degrees is -theta*180/pi (plantarflexion positive). px, py [m] translate the TCS origin in the TFS frame. An external moment M [N*m] in the paper's sense (plantarflexion positive) is the generalized force -M on theta.",
        );
        ("PlanarJoint", &[("theta", "rotational"), ("px", "translational"), ("py", "translational")])
    } else {
        x.comment(
            "The 3D model: body-fixed x-y-z rotations [rad], then translations [m] of the TCS origin in the TFS frame; the targets displace it by +-4 mm along x and y (tx, ty).",
        );
        (
            "FreeJoint",
            &[
                ("rx", "rotational"),
                ("ry", "rotational"),
                ("rz", "rotational"),
                ("tx", "translational"),
                ("ty", "translational"),
                ("tz", "translational"),
            ],
        )
    };
    x.open(kind, "ankle");
    x.leaf("socket_parent_frame", "/bodyset/TFS");
    x.leaf("socket_child_frame", "/bodyset/TCS");
    x.open_plain("coordinates");
    for (name, motion) in coordinates {
        x.open("Coordinate", name);
        x.leaf("default_value", "0");
        let range = if *motion == "rotational" { "-3.1415926535897931 3.1415926535897931" } else { "-0.1 0.1" };
        x.leaf("range", range);
        x.close("Coordinate");
    }
    x.close("coordinates");
    x.close(kind);
    x.close("objects");
    x.close("JointSet");
}

/// One ligament: its law as an expression, or Blankevoort's law as OpenSim's own element.
fn ligament(x: &mut Xml, name: &str, law: Law, [a, b]: [f64; 2], tfs: &[f64; 3], tcs: &[f64; 3], slack_m: f64) {
    x.comment(&format!("Ligament {name}: {} with A = {a} N, B = {b}, slack length {slack_m} m.", law.formula()));
    let (tfs_m, tcs_m) = (metres(tfs), metres(tcs));
    match law {
        Law::Funk => point_to_point(x, name, tfs, tcs, &ForceExpression::Funk { a, b, slack_m }),
        Law::Literal => point_to_point(x, name, tfs, tcs, &ForceExpression::Literal { a, b, slack_m }),
        Law::Blankevoort => {
            // OpenSim's toe ends at transition_strain = 2 eps_l, and its linear region has slope A.
            x.open("Blankevoort1991Ligament", name);
            x.open("GeometryPath", "path");
            x.open_plain("PathPointSet");
            x.open_plain("objects");
            for (k, (body, p)) in [("TFS", tfs_m), ("TCS", tcs_m)].into_iter().enumerate() {
                x.open("PathPoint", &format!("{name}-P{}", k + 1));
                x.leaf("socket_parent_frame", &format!("/bodyset/{body}"));
                x.leaf("location", &p);
                x.close("PathPoint");
            }
            x.close("objects");
            x.close("PathPointSet");
            x.close("GeometryPath");
            x.leaf("linear_stiffness", &a.to_string());
            x.leaf("transition_strain", &(2.0 * b).to_string());
            x.leaf("damping_coefficient", "0");
            x.leaf("slack_length", &slack_m.to_string());
            x.close("Blankevoort1991Ligament");
        }
    }
}

/// A force of magnitude `expression` between a TFS point and a TCS point (mm in, m out).
fn point_to_point(x: &mut Xml, name: &str, tfs: &[f64; 3], tcs: &[f64; 3], expression: &ForceExpression) {
    x.open("ExpressionBasedPointToPointForce", name);
    x.leaf("body1", "TFS");
    x.leaf("body2", "TCS");
    x.leaf("point1", &metres(tfs));
    x.leaf("point2", &metres(tcs));
    x.leaf("expression", &expression.text());
    x.close("ExpressionBasedPointToPointForce");
}

/// A name OpenSim accepts for a component: it refuses spaces, tabs, line breaks, '\\', '/',
/// '*' and '+' (an atlas name may hold them), each written as '_'.
fn component_name(name: &str) -> String {
    name.chars().map(|c| if c.is_whitespace() || "\\/*+".contains(c) { '_' } else { c }).collect()
}

/// A point in mm as OpenSim's "x y z" in m.
fn metres(p: &[f64; 3]) -> String {
    let v = point3(p) / MM_PER_M;
    format!("{} {} {}", v.x, v.y, v.z)
}

/// The header comment: what the file is, where it came from, and the fitted values.
fn provenance(fitted: &FittedModel, which: OsimModel, sources: &[FileHash]) -> String {
    let atlas: &Atlas = fitted.atlas();
    let mut s = String::new();
    let what = match which {
        OsimModel::Planar => "the fitted planar model",
        OsimModel::Spatial => "the 3D ligament model the planar model was calibrated from",
    };
    let _ = writeln!(s, "talus {}: {what} of atlas {:?} as an OpenSim model.", fitted.written_by().0, atlas.meta.name);
    let _ = writeln!(s, "Units: m, N, Pa. Law: {}.", fitted.law().formula());
    let _ = writeln!(s, "Atlas source: {}", atlas.meta.source);
    for f in sources {
        let _ = writeln!(s, "Source file {} sha256 {}", f.path, f.sha256);
    }
    let _ = writeln!(
        s,
        "ligament, planar A [N] (standard error), planar B (standard error), fit status, literature A [N], literature B, planar slack [mm], 3D slack [mm]"
    );
    let se = |v: Option<f64>| v.map_or("no standard error".to_string(), |v| format!("se {v}"));
    for (spec, fit) in atlas.ligaments.iter().zip(fitted.fits()) {
        let _ = writeln!(
            s,
            "{}, {} ({}), {} ({}), {}, {}, {}, {}, {}",
            spec.name,
            fit.a,
            se(fit.std_error_a),
            fit.b,
            se(fit.std_error_b),
            fit.status.text(),
            spec.a,
            spec.b,
            spec.slack_length_2d(),
            spec.slack_length_3d()
        );
    }
    s
}

/// An indented XML writer for a fixed vocabulary (names are atlas names: letters, digits,
/// '_' and '-'; free text is escaped).
#[derive(Default)]
struct Xml {
    out: String,
    depth: usize,
}

impl Xml {
    fn line(&mut self, text: &str) {
        for _ in 0..self.depth {
            self.out.push('\t');
        }
        self.out.push_str(text);
        self.out.push('\n');
    }

    fn open_attr(&mut self, tag: &str, attr: &str, value: &str) {
        self.line(&format!("<{tag} {attr}=\"{}\">", escape(value)));
        self.depth += 1;
    }

    fn open(&mut self, tag: &str, name: &str) {
        self.open_attr(tag, "name", name);
    }

    fn open_plain(&mut self, tag: &str) {
        self.line(&format!("<{tag}>"));
        self.depth += 1;
    }

    fn close(&mut self, tag: &str) {
        self.depth -= 1;
        self.line(&format!("</{tag}>"));
    }

    fn leaf(&mut self, tag: &str, text: &str) {
        self.line(&format!("<{tag}>{}</{tag}>", escape(text)));
    }

    /// A comment; "--" may not appear inside one.
    fn comment(&mut self, text: &str) {
        let mut text = text.trim_end().replace("--", "- -");
        if text.ends_with('-') {
            text.push(' ');
        }
        self.line(&format!("<!--{}-->", text.replace('\n', &format!("\n{}", "\t".repeat(self.depth + 1)))));
    }
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::{calibrate, CalibrationSettings};
    use crate::geometry::osim::{import_atlas, ImportOptions};
    use std::path::Path;

    fn fitted(law: Law) -> FittedModel {
        let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/atlas_geometry/borucka2019.toml"));
        fitted_from(Atlas::from_file(path).unwrap(), law)
    }

    fn fitted_from(atlas: Atlas, law: Law) -> FittedModel {
        let settings = CalibrationSettings { law, ..CalibrationSettings::default() };
        let calibration = calibrate(&atlas, &settings).unwrap();
        FittedModel::new(&atlas, &settings, &calibration).unwrap()
    }

    #[test]
    fn the_3d_export_reads_back_as_the_same_atlas() {
        for law in [Law::Funk, Law::Literal, Law::Blankevoort] {
            let model = fitted(law);
            let text = osim_model(&model, OsimModel::Spatial, &[]);
            let read = import_atlas(&text, Path::new("x.osim"), &ImportOptions::default()).unwrap();
            assert_eq!(read.law, Some(law.name()));
            let (a, b) = (model.atlas(), &read.atlas);
            assert_eq!(a.ligaments.len(), b.ligaments.len());
            for (l, m) in a.ligaments.iter().zip(&b.ligaments) {
                assert_eq!(l.name, m.name);
                for k in 0..3 {
                    assert!((l.tfs[k] - m.tfs[k]).abs() < 1e-12 && (l.tcs[k] - m.tcs[k]).abs() < 1e-12, "{}", l.name);
                }
                assert_eq!([l.a, l.b], [m.a, m.b], "{}", l.name);
            }
            for (c, d) in a.contacts.iter().zip(&b.contacts) {
                assert_eq!(c.name, d.name);
                assert_eq!([c.e, c.nu], [d.e, d.nu]);
                assert!((c.tfs_radius - d.tfs_radius).abs() < 1e-12 && (c.tcs_radius - d.tcs_radius).abs() < 1e-12);
                for k in 0..3 {
                    assert!((c.tfs_center[k] - d.tfs_center[k]).abs() < 1e-12);
                    assert!((c.tcs_center[k] - d.tcs_center[k]).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn the_planar_export_carries_the_fitted_values_on_the_plane() {
        let model = fitted(Law::Funk);
        let text = osim_model(&model, OsimModel::Planar, &[]);
        assert!(text.contains("<PlanarJoint name=\"ankle\">"));
        let read = import_atlas(&text, Path::new("x.osim"), &ImportOptions::default()).unwrap();
        for ((l, fit), m) in model.atlas().ligaments.iter().zip(model.fits()).zip(&read.atlas.ligaments) {
            assert_eq!([m.a, m.b], [fit.a, fit.b]);
            assert_eq!(m.tfs[2], 0.0);
            assert!((m.slack_length_3d() - l.slack_length_2d()).abs() < 1e-12);
        }
    }

    #[test]
    fn comments_stay_comments() {
        let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/atlas_geometry/borucka2019.toml"));
        let mut atlas = Atlas::from_file(path).unwrap();
        atlas.meta.source = "a -- b --> <c> & d".into();
        atlas.meta.name = "x (PTT.tfs.y +1) a/b\\c*d".into();
        let model = fitted_from(atlas, Law::Funk);
        let text = osim_model(&model, OsimModel::Planar, &[]);
        roxmltree::Document::parse(&text).expect("well-formed XML");
        assert!(text.contains("a - - b - -> <c> & d"));
        assert!(text.contains(r#"<Model name="x_(PTT.tfs.y__1)_a_b_c_d_planar">"#), "{text}");
    }
}
