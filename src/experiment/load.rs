//! The loads an experiment prescribes, named as the clinical literature names them: moments
//! about the anatomical axes (plantarflexion, inversion, internal rotation, and supination about
//! the subtalar axis), and forces on the TCS (the anterior and posterior drawer, medial and
//! lateral shift, distraction and axial compression); or any direction in the tibial frame.
//! A force acts at a point of the TCS: by default the centroid of the contact pairs' male
//! sphere centres, where a standing foot's load passes through the talar dome.

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::equilibrium::{decimal_steps, MAX_FORCE_N, MAX_MOMENT_NM, MAX_STEPS};
use crate::error::{Error, Result};
use crate::geometry::atlas::Atlas;
use crate::spatial::model::Load;
use crate::statics::model::PlanarLoad;
use crate::statics::sweep::LoadPath;

/// Whether a direction is a moment's or a force's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum LoadKind {
    /// A couple [N·m].
    Moment,
    /// A force \[N\] at the load's point.
    Force,
}

impl LoadKind {
    /// The unit of a value along a direction of this kind.
    pub fn unit(self) -> &'static str {
        match self {
            LoadKind::Moment => "N*m",
            LoadKind::Force => "N",
        }
    }

    /// The suffix of an experiment's fields in this unit (`from_nm`, `from_n`).
    pub(crate) fn suffix(self) -> &'static str {
        match self {
            LoadKind::Moment => "nm",
            LoadKind::Force => "n",
        }
    }
}

/// The subtalar axis that `supination` turns about, in a right atlas's tibial frame: 42° above
/// the transverse plane and 16° medial of the sagittal plane, running anterior, superior and
/// medial (Manter 1941, Anat Rec 80:397, cadavers; the orientation most cited, as by Payne et al.
/// 2003, J Am Podiatr Med Assoc 93:131). A positive rotation about it inverts, adducts
/// (internal rotation) and plantarflexes the foot: supination.
pub(crate) const SUBTALAR_AXIS_DEG: (f64, f64) = (42.0, 16.0);

/// A named load direction, positive in the sense its name says.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, schemars::JsonSchema)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Axis {
    /// A moment about the tibial z axis, positive in plantarflexion (about −z), as in the paper.
    Plantarflexion,
    /// A moment about the tibial x (anterior) axis, positive in inversion (about +x for a right
    /// ankle).
    Inversion,
    /// A moment about the tibial y (superior) axis, positive in internal rotation (about +y for a
    /// right ankle).
    InternalRotation,
    /// A moment about the subtalar axis (42° up, 16° medial: `SUBTALAR_AXIS_DEG`), positive in
    /// supination.
    Supination,
    /// A force on the TCS toward anterior (+x): the anterior drawer test.
    AnteriorDrawer,
    /// A force toward posterior (−x).
    PosteriorDrawer,
    /// A force toward medial (−z for a right ankle).
    Medial,
    /// A force toward lateral (+z for a right ankle).
    Lateral,
    /// A force pulling the TCS away from the tibia (−y).
    Distraction,
    /// A force pressing the TCS into the tibia (+y): axial compression, as in standing.
    Compression,
}

/// Every named axis, for messages and listings.
pub const AXES: [Axis; 10] = [
    Axis::Plantarflexion,
    Axis::Inversion,
    Axis::InternalRotation,
    Axis::Supination,
    Axis::AnteriorDrawer,
    Axis::PosteriorDrawer,
    Axis::Medial,
    Axis::Lateral,
    Axis::Distraction,
    Axis::Compression,
];

impl Axis {
    /// The name in files and tables.
    pub fn name(self) -> &'static str {
        match self {
            Axis::Plantarflexion => "plantarflexion",
            Axis::Inversion => "inversion",
            Axis::InternalRotation => "internal-rotation",
            Axis::Supination => "supination",
            Axis::AnteriorDrawer => "anterior-drawer",
            Axis::PosteriorDrawer => "posterior-drawer",
            Axis::Medial => "medial",
            Axis::Lateral => "lateral",
            Axis::Distraction => "distraction",
            Axis::Compression => "compression",
        }
    }

    /// A moment's or a force's.
    pub fn kind(self) -> LoadKind {
        match self {
            Axis::Plantarflexion | Axis::Inversion | Axis::InternalRotation | Axis::Supination => LoadKind::Moment,
            _ => LoadKind::Force,
        }
    }

    /// The unit direction in the tibial frame: moments as axial vectors, forces as vectors. A
    /// left atlas (z medial) is the right one mirrored in the sagittal plane: a force's z and a
    /// moment's x and y change sign.
    pub fn direction(self, left: bool) -> Vector3<f64> {
        let right = match self {
            Axis::Plantarflexion => Vector3::new(0.0, 0.0, -1.0),
            Axis::Inversion => Vector3::new(1.0, 0.0, 0.0),
            Axis::InternalRotation => Vector3::new(0.0, 1.0, 0.0),
            Axis::Supination => {
                let (up, medial) = (SUBTALAR_AXIS_DEG.0.to_radians(), SUBTALAR_AXIS_DEG.1.to_radians());
                Vector3::new(up.cos() * medial.cos(), up.sin(), -up.cos() * medial.sin())
            }
            Axis::AnteriorDrawer => Vector3::new(1.0, 0.0, 0.0),
            Axis::PosteriorDrawer => Vector3::new(-1.0, 0.0, 0.0),
            Axis::Medial => Vector3::new(0.0, 0.0, -1.0),
            Axis::Lateral => Vector3::new(0.0, 0.0, 1.0),
            Axis::Distraction => Vector3::new(0.0, -1.0, 0.0),
            Axis::Compression => Vector3::new(0.0, 1.0, 0.0),
        };
        // `0.0 - x`: a mirrored zero stays +0.
        match (left, self.kind()) {
            (false, _) => right,
            (true, LoadKind::Moment) => Vector3::new(0.0 - right.x, 0.0 - right.y, right.z),
            (true, LoadKind::Force) => Vector3::new(right.x, right.y, 0.0 - right.z),
        }
    }

    /// What a sweep along this axis is read against: the anatomical angle it turns (0
    /// plantarflexion, 1 inversion, 2 internal rotation; supination by its inversion) or the
    /// translation (0 x, 1 y, 2 z) it pushes.
    pub fn response(self) -> Response {
        match self {
            Axis::Plantarflexion => Response::Angle(0),
            Axis::Inversion | Axis::Supination => Response::Angle(1),
            Axis::InternalRotation => Response::Angle(2),
            Axis::AnteriorDrawer | Axis::PosteriorDrawer => Response::Translation(0),
            Axis::Distraction | Axis::Compression => Response::Translation(1),
            Axis::Medial | Axis::Lateral => Response::Translation(2),
        }
    }

    /// The axis of a name, or the list of names.
    pub fn parse(name: &str) -> std::result::Result<Axis, String> {
        AXES.into_iter()
            .find(|a| a.name() == name)
            .ok_or_else(|| format!("is not an axis: use {}", AXES.map(|a| a.name()).join(", ")))
    }
}

/// What a sweep's values move, for its figures and its headline number.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Response {
    /// The anatomical angle of this index.
    Angle(usize),
    /// The translation of this index.
    Translation(usize),
}

/// A load direction, resolved: a named axis (mirrored for a left atlas) or a direction given in
/// the tibial frame, normalised.
#[derive(Clone, Debug, PartialEq)]
pub struct Direction {
    /// A moment's or a force's.
    pub kind: LoadKind,
    /// The unit direction, TFS components.
    pub unit: Vector3<f64>,
    /// The named axis it is, if it is one.
    pub axis: Option<Axis>,
}

impl Direction {
    /// A named axis on a right or left atlas.
    pub fn named(axis: Axis, left: bool) -> Direction {
        Direction { kind: axis.kind(), unit: axis.direction(left), axis: Some(axis) }
    }

    /// The name in reports: the axis's, or the kind with its direction.
    pub fn name(&self) -> String {
        match self.axis {
            Some(a) => a.name().to_string(),
            None => format!(
                "{} along [{:.4}, {:.4}, {:.4}]",
                match self.kind {
                    LoadKind::Moment => "moment",
                    LoadKind::Force => "force",
                },
                self.unit.x,
                self.unit.y,
                self.unit.z
            ),
        }
    }

    /// What a sweep along it moves most: the axis's response, or for a given direction the
    /// angle (x inversion, y internal rotation, z plantarflexion) or translation of its largest
    /// component.
    pub fn response(&self) -> Response {
        if let Some(a) = self.axis {
            return a.response();
        }
        let k = self.unit.iamax();
        match self.kind {
            LoadKind::Moment => Response::Angle([1, 2, 0][k]),
            LoadKind::Force => Response::Translation(k),
        }
    }

    /// Whether the planar model can take it: a moment about z, or a force in the x–y plane.
    pub(crate) fn in_plane(&self) -> bool {
        match self.kind {
            LoadKind::Moment => self.unit.x == 0.0 && self.unit.y == 0.0,
            LoadKind::Force => self.unit.z == 0.0,
        }
    }
}

/// Declares an entry of an experiment that sweeps a load (a `[[simulation]]`, a `[[spatial]]`)
/// with the load's fields, written once for both: a named `axis`, or a `direction` with its
/// `load` kind; the range `from_nm`/`to_nm` (a moment's) or `from_n`/`to_n` (a force's); a
/// constant `axial_n`; the forces' `point_mm`. Its `load_fields()` lends them to [`LoadFields`].
macro_rules! load_entry {
    ($(#[$meta:meta])* pub struct $name:ident { $($(#[$field_meta:meta])* pub $field:ident: $ty:ty,)* }) => {
        $(#[$meta])*
        pub struct $name {
            $($(#[$field_meta])* pub $field: $ty,)*
            /// The named load swept ([`crate::experiment::load::Axis`]); default `plantarflexion`.
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub axis: Option<$crate::experiment::load::Axis>,
            /// Or any direction in the tibial frame, with `load`.
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub direction: Option<[f64; 3]>,
            /// The kind of `direction`'s load: `moment` or `force`.
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub load: Option<$crate::experiment::load::LoadKind>,
            /// First moment [N·m], positive in the axis's sense (a moment's sweep; negative:
            /// dorsiflexion about the plantarflexion axis).
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub from_nm: Option<f64>,
            /// Last moment \[N·m\].
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub to_nm: Option<f64>,
            /// First force \[N\], positive in the axis's sense (a force's sweep).
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub from_n: Option<f64>,
            /// Last force \[N\].
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub to_n: Option<f64>,
            /// A constant axial compression \[N\]: a force along +y on the TCS at `point_mm`,
            /// pressing it into the TFS.
            #[serde(default, skip_serializing_if = "crate::experiment::load::is_zero")]
            pub axial_n: f64,
            /// Where the forces act, in the TCS frame \[mm\]; default the contacts' centroid.
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub point_mm: Option<[f64; 3]>,
        }

        impl $name {
            /// Its load's fields, for [`crate::experiment::load::LoadFields::resolve`].
            pub(crate) fn load_fields(&self) -> $crate::experiment::load::LoadFields<'_> {
                $crate::experiment::load::LoadFields {
                    axis: self.axis,
                    direction: self.direction.as_ref(),
                    load: self.load,
                    moments: (self.from_nm, self.to_nm),
                    forces: (self.from_n, self.to_n),
                    steps: self.steps,
                    axial_n: self.axial_n,
                    point_mm: self.point_mm.as_ref(),
                }
            }
        }
    };
}
pub(crate) use load_entry;

/// A load given in memory (`talus.sweep`, `talus.spatial_sweep`, a `[[spatial]]` case): as an
/// entry's fields name it, without its range, the values being given.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoadOptions {
    /// A named load (default plantarflexion moments).
    pub axis: Option<Axis>,
    /// Or a direction in the tibial frame, with `load`.
    pub direction: Option<[f64; 3]>,
    /// The kind of `direction`'s load.
    pub load: Option<LoadKind>,
    /// Where the forces act, TCS frame \[mm\] (default the contacts' centroid).
    pub point_mm: Option<[f64; 3]>,
    /// A constant compression along +y \[N\].
    pub axial_n: f64,
}

impl LoadOptions {
    /// The load at `values`, checked and resolved on `atlas`; `bad` names the call and the
    /// field (the values as `values[i]`).
    pub fn resolve(
        &self,
        values: &[f64],
        atlas: &Atlas,
        bad: &dyn Fn(&str, String, &str) -> Error,
    ) -> Result<ResolvedLoad> {
        let fields = LoadFields {
            axis: self.axis,
            direction: self.direction.as_ref(),
            load: self.load,
            moments: (None, None),
            forces: (None, None),
            steps: values.len(),
            axial_n: self.axial_n,
            point_mm: self.point_mm.as_ref(),
        };
        fields.resolve_with(values, atlas, bad)
    }

    /// The field its direction was given in: `axis` or `direction`.
    pub fn field(&self) -> &'static str {
        if self.direction.is_some() {
            "direction"
        } else {
            "axis"
        }
    }
}

/// Whether a number is zero (an unwritten `axial_n`).
pub(crate) fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// The load an entry prescribes (a `[[simulation]]` or a `[[spatial]]`), as written: a named
/// `axis` or a `direction` with its `load` kind, the range of values in the kind's unit, a
/// constant axial compression, and the point the forces act at.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LoadFields<'a> {
    /// A named axis.
    pub axis: Option<Axis>,
    /// A direction in the tibial frame.
    pub direction: Option<&'a [f64; 3]>,
    /// The kind of `direction`'s load.
    pub load: Option<LoadKind>,
    /// The range of a moment [N·m].
    pub moments: (Option<f64>, Option<f64>),
    /// The range of a force \[N\].
    pub forces: (Option<f64>, Option<f64>),
    /// Values, ends included.
    pub steps: usize,
    /// A constant compression along +y \[N\].
    pub axial_n: f64,
    /// Where the forces act, TCS frame \[mm\]; None: the contacts' centroid.
    pub point_mm: Option<&'a [f64; 3]>,
}

/// A load, checked and resolved against an atlas.
#[derive(Clone, Debug, PartialEq)]
pub struct ResolvedLoad {
    /// The direction of the swept load.
    pub direction: Direction,
    /// The swept values, in the direction's unit.
    pub values: Vec<f64>,
    /// A constant compression along +y \[N\].
    pub axial_n: f64,
    /// Where the forces act, TCS frame \[mm\].
    pub point_mm: [f64; 3],
    /// Whether that point is the contacts' centroid (the default, which moves with the
    /// contacts' centres), not one given.
    pub point_at_contacts: bool,
}

/// Largest axial compression an entry may prescribe \[N\] (about 14 times body weight).
pub(crate) const MAX_AXIAL_N: f64 = 1e4;

/// Largest distance of a force's point from the TCS origin \[mm\].
const MAX_POINT_MM: f64 = 1e4;

impl LoadFields<'_> {
    /// Checks the fields and resolves them on `atlas`; `bad` names the entry's file and entry.
    pub fn resolve(&self, atlas: &Atlas, bad: &dyn Fn(&str, String, &str) -> Error) -> Result<ResolvedLoad> {
        let mut load = self.resolve_with(&[], atlas, bad)?;
        load.values = self.values(&load.direction, bad)?;
        Ok(load)
    }

    /// The load with the values given (checked as a sweep's, named `values[i]`) in place of the
    /// fields' range, which must then be absent.
    pub(crate) fn resolve_with(
        &self,
        values: &[f64],
        atlas: &Atlas,
        bad: &dyn Fn(&str, String, &str) -> Error,
    ) -> Result<ResolvedLoad> {
        let direction = self.direction(atlas, bad)?;
        if !(self.axial_n.is_finite() && (0.0..=MAX_AXIAL_N).contains(&self.axial_n)) {
            return Err(bad(
                "axial_n",
                format!("{:?}", self.axial_n),
                &format!("a compression: finite, 0 .. {MAX_AXIAL_N} N"),
            ));
        }
        let point_mm = match self.point_mm {
            Some(p) if p.iter().all(|x| x.is_finite() && x.abs() <= MAX_POINT_MM) => *p,
            Some(p) => return Err(bad("point_mm", format!("{p:?}"), "must be finite and within -10000 .. 10000 mm")),
            None => contact_centroid(atlas),
        };
        let point_at_contacts = self.point_mm.is_none();
        let limit = match direction.kind {
            LoadKind::Moment => MAX_MOMENT_NM,
            LoadKind::Force => MAX_FORCE_N,
        };
        if let Some(i) = values.iter().position(|v| !(v.is_finite() && v.abs() <= limit)) {
            let reason = format!("must be finite and within -{limit} .. {limit} {}", direction.kind.unit());
            return Err(bad(&format!("values[{i}]"), format!("{:?}", values[i]), &reason));
        }
        Ok(ResolvedLoad { direction, values: values.to_vec(), axial_n: self.axial_n, point_mm, point_at_contacts })
    }

    /// The named axis or the given direction, with its kind (the default: plantarflexion).
    fn direction(&self, atlas: &Atlas, bad: &dyn Fn(&str, String, &str) -> Error) -> Result<Direction> {
        match (self.axis, self.direction, self.load) {
            (Some(_), Some(d), _) => {
                Err(bad("direction", format!("{d:?}"), "give a named `axis` or a `direction`, not both"))
            }
            (_, Some(d), None) => Err(bad(
                "load",
                "missing".into(),
                &format!("a `direction` ({d:?}) needs load = \"moment\" or \"force\""),
            )),
            (_, None, Some(k)) => Err(bad(
                "load",
                format!("{:?}", k.unit()),
                "says the kind of a `direction`: give one, or leave `load` out",
            )),
            (_, Some(d), Some(kind)) => {
                let v = Vector3::new(d[0], d[1], d[2]);
                if !(v.iter().all(|x| x.is_finite()) && v.norm() > 0.0) {
                    return Err(bad("direction", format!("{d:?}"), "must be finite and not zero"));
                }
                Ok(Direction { kind, unit: v / v.norm(), axis: None })
            }
            (axis, None, None) => Ok(Direction::named(axis.unwrap_or(Axis::Plantarflexion), atlas.is_left())),
        }
    }

    /// The swept values alone, checked without an atlas (the direction's kind is known from
    /// its name): what a command checks before it reads its files.
    pub(crate) fn check_values(&self, bad: &dyn Fn(&str, String, &str) -> Error) -> Result<Vec<f64>> {
        let kind = match (self.axis, self.load) {
            (_, Some(kind)) => kind,
            (axis, None) => axis.unwrap_or(Axis::Plantarflexion).kind(),
        };
        let direction = Direction { kind, unit: Vector3::zeros(), axis: self.axis.or(Some(Axis::Plantarflexion)) };
        self.values(&direction, bad)
    }

    /// The swept values: `steps` from the range in the direction's unit, the other unit's range
    /// refused.
    fn values(&self, direction: &Direction, bad: &dyn Fn(&str, String, &str) -> Error) -> Result<Vec<f64>> {
        let (given, other, limit) = match direction.kind {
            LoadKind::Moment => (self.moments, self.forces, MAX_MOMENT_NM),
            LoadKind::Force => (self.forces, self.moments, MAX_FORCE_N),
        };
        let (suffix, unit) = (direction.kind.suffix(), direction.kind.unit());
        let other_suffix = if suffix == "nm" { "n" } else { "nm" };
        for (end, v) in [("from", other.0), ("to", other.1)] {
            if let Some(v) = v {
                let reason =
                    format!("{} sweeps values in {unit}: give from_{suffix} and to_{suffix}", direction.name());
                return Err(bad(&format!("{end}_{other_suffix}"), v.to_string(), &reason));
            }
        }
        let mut range = [0.0; 2];
        for (k, (end, v)) in [("from", given.0), ("to", given.1)].into_iter().enumerate() {
            let field = format!("{end}_{suffix}");
            let v = v.ok_or_else(|| bad(&field, "missing".into(), &format!("required by {}", direction.name())))?;
            if !(v.is_finite() && v.abs() <= limit) {
                return Err(bad(
                    &field,
                    format!("{v:?}"),
                    &format!("must be finite and within -{limit} .. {limit} {unit}"),
                ));
            }
            range[k] = v;
        }
        if range[0] >= range[1] {
            return Err(bad(
                &format!("to_{suffix}"),
                range[1].to_string(),
                &format!("must exceed from_{suffix} = {}", range[0]),
            ));
        }
        if !(2..=MAX_STEPS).contains(&self.steps) {
            return Err(bad("steps", self.steps.to_string(), &format!("must be between 2 and {MAX_STEPS}")));
        }
        Ok(decimal_steps(range[0], range[1], self.steps))
    }
}

impl ResolvedLoad {
    /// The unit of the swept values.
    pub fn unit(&self) -> &'static str {
        self.direction.kind.unit()
    }

    /// The spatial model's load at λ = 0 (the compression at the point) and per unit of λ.
    pub fn spatial(&self) -> (Load, Load) {
        let point = Vector3::from(self.point_mm);
        let base = Load { force: Vector3::new(0.0, self.axial_n, 0.0), point, ..Load::default() };
        let rate = match self.direction.kind {
            LoadKind::Moment => Load { moment: self.direction.unit * 1000.0, ..Load::default() },
            LoadKind::Force => Load { force: self.direction.unit, ..Load::default() },
        };
        (base, rate)
    }

    /// The planar model's path, for a direction in the plane (`Direction::in_plane`): a moment
    /// about −z is the paper's positive (plantarflexion) moment.
    pub fn planar(&self) -> LoadPath {
        let point_mm = Vector2::new(self.point_mm[0], self.point_mm[1]);
        let base = PlanarLoad { force_n: Vector2::new(0.0, self.axial_n), point_mm, ..PlanarLoad::default() };
        let u = self.direction.unit;
        let rate = match self.direction.kind {
            LoadKind::Moment => PlanarLoad::moment(0.0 - u.z),
            LoadKind::Force => PlanarLoad { force_n: Vector2::new(u.x, u.y), ..PlanarLoad::default() },
        };
        LoadPath { base, rate }
    }
}

/// The default point a force acts at, in the TCS frame \[mm\]: the centroid of the contact pairs'
/// male sphere centres (the TCS origin without contacts).
pub(crate) fn contact_centroid(atlas: &Atlas) -> [f64; 3] {
    let n = atlas.contacts.len().max(1) as f64;
    let mut c = [0.0; 3];
    for k in &atlas.contacts {
        for (ci, v) in c.iter_mut().zip(k.tcs_center) {
            *ci += v / n;
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn directions_follow_their_names_and_mirror_for_a_left_ankle() {
        for a in AXES {
            let (r, l) = (a.direction(false), a.direction(true));
            assert!((r.norm() - 1.0).abs() < 1e-15 && (l.norm() - 1.0).abs() < 1e-15, "{a:?}");
            assert_eq!(Axis::parse(a.name()), Ok(a));
        }
        // Supination: inversion (+x), internal rotation (+y) and plantarflexion (−z) together.
        let s = Axis::Supination.direction(false);
        assert!(s.x > 0.0 && s.y > 0.0 && s.z < 0.0, "{s}");
        assert!((s.y.asin().to_degrees() - 42.0).abs() < 1e-12);
        assert!((s.z.atan2(s.x).to_degrees() + 16.0).abs() < 1e-12);
        assert_eq!(Axis::Medial.direction(true), Vector3::new(0.0, 0.0, 1.0));
        assert_eq!(Axis::Plantarflexion.direction(true), Axis::Plantarflexion.direction(false));
        assert!(Axis::parse("eversion").unwrap_err().contains("anterior-drawer"));
    }
}
