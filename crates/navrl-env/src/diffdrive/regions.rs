//! Named places on a map: circles and polygons with proposition names, for temporal missions
//! ("go to the kitchen, then the charger, and never cross the wet floor").
//!
//! A vector map declares them in `[[regions]]` tables; a ROS map in a side file
//! `STEM.regions.toml` beside its YAML, holding the same tables:
//!
//! ```toml
//! [[regions]]
//! name = "kitchen"            # the proposition: lowercase letters, digits, `_`
//! points = [[0.5, 0.5], [2.5, 0.5], [2.5, 2.0], [0.5, 2.0]]   # a polygon, or:
//! [[regions]]
//! name = "charger"
//! center = [5.0, 1.0]
//! radius = 0.3
//! ```
//!
//! A region is *visited* while the robot's centre is inside it (the boundary counts); the
//! diffdrive environment then labels the step with the region's name, beside `collision` and
//! `unsafe`. Regions may overlap (both hold then) and may cover obstacles (only their free
//! part can be visited). Names must be unique and must not be a built-in proposition.
//!
//! Cost: a containment or distance query is O(1) for a circle and O(vertices) for a polygon.

use super::geometry::{Segment, Vec2, point_in_polygon};
use serde::Deserialize;

/// The propositions every diffdrive world has; region names may not reuse them.
pub const RESERVED: [&str; 3] = ["at_target", "collision", "unsafe"];

/// The most regions one map may declare (labels are a 64-bit set shared with the built-in
/// propositions).
pub const MAX_REGIONS: usize = 48;

/// The shape of a region.
#[derive(Clone, Debug, PartialEq)]
pub enum RegionShape {
    /// A disc.
    Circle {
        /// Its centre.
        center: Vec2,
        /// Its radius, metres (positive).
        radius: f64,
    },
    /// A simple polygon (at least 3 points, either orientation).
    Polygon {
        /// Its vertices in order.
        points: Vec<Vec2>,
    },
}

/// A named place.
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    /// The proposition name.
    pub name: String,
    /// The shape.
    pub shape: RegionShape,
}

impl Region {
    /// Whether `p` is inside (or on the boundary).
    pub fn contains(&self, p: Vec2) -> bool {
        match &self.shape {
            RegionShape::Circle { center, radius } => (p - *center).norm() <= *radius,
            RegionShape::Polygon { points } => {
                point_in_polygon(p, points) || self.boundary_distance(p) < 1e-12
            }
        }
    }

    fn boundary_distance(&self, p: Vec2) -> f64 {
        match &self.shape {
            RegionShape::Circle { center, radius } => ((p - *center).norm() - radius).abs(),
            RegionShape::Polygon { points } => (0..points.len())
                .map(|i| Segment::new(points[i], points[(i + 1) % points.len()]).distance(p))
                .fold(f64::INFINITY, f64::min),
        }
    }

    /// The distance from `p` to the region: 0 inside, else to the nearest boundary point.
    pub fn distance(&self, p: Vec2) -> f64 {
        if self.contains(p) {
            0.0
        } else {
            self.boundary_distance(p)
        }
    }

    /// The gap between this region and `other`, metres (0 when they touch or overlap),
    /// measured from points of this region's boundary (its vertices and edge midpoints, or 32
    /// points around a disc) and its centre: exact for discs facing discs or polygons up to the
    /// sampling, which is all a heuristic route length needs.
    pub fn gap_to(&self, other: &Region) -> f64 {
        let mut pts = vec![self.center()];
        match &self.shape {
            RegionShape::Circle { center, radius } => {
                pts.extend((0..32).map(|i| {
                    let t = f64::from(i) * std::f64::consts::TAU / 32.0;
                    *center + Vec2::new(t.cos(), t.sin()) * *radius
                }));
            }
            RegionShape::Polygon { points } => {
                for (i, a) in points.iter().enumerate() {
                    let b = points[(i + 1) % points.len()];
                    pts.push(*a);
                    pts.push((*a + b) * 0.5);
                }
            }
        }
        pts.into_iter()
            .map(|p| other.distance(p))
            .fold(f64::INFINITY, f64::min)
    }

    /// A representative point: the circle's centre, the polygon's vertex mean.
    pub fn center(&self) -> Vec2 {
        match &self.shape {
            RegionShape::Circle { center, .. } => *center,
            RegionShape::Polygon { points } => {
                let s = points.iter().fold(Vec2::default(), |a, b| a + *b);
                s * (1.0 / points.len() as f64)
            }
        }
    }

    /// The axis-aligned box around the region, `(min, max)`.
    pub fn bounds(&self) -> (Vec2, Vec2) {
        match &self.shape {
            RegionShape::Circle { center, radius } => (
                Vec2::new(center.x - radius, center.y - radius),
                Vec2::new(center.x + radius, center.y + radius),
            ),
            RegionShape::Polygon { points } => {
                let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
                let mut hi = Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
                for p in points {
                    lo = Vec2::new(lo.x.min(p.x), lo.y.min(p.y));
                    hi = Vec2::new(hi.x.max(p.x), hi.y.max(p.y));
                }
                (lo, hi)
            }
        }
    }
}

impl Region {
    /// The region as a replay scene records it.
    pub fn to_scene(&self) -> crate::replay::SceneRegion {
        let mut out = crate::replay::SceneRegion {
            name: self.name.clone(),
            ..Default::default()
        };
        match &self.shape {
            RegionShape::Circle { center, radius } => {
                out.circle = Some([center.x, center.y, *radius]);
            }
            RegionShape::Polygon { points } => {
                out.points = points.iter().map(|p| [p.x, p.y]).collect();
            }
        }
        out
    }

    /// A region from a replay scene's record, if it is a disc with a positive radius or a
    /// polygon of at least 3 points (else `None`: a damaged file draws without it).
    pub fn from_scene(r: &crate::replay::SceneRegion) -> Option<Self> {
        let shape = match (r.circle, r.points.len()) {
            (Some([x, y, radius]), 0) if radius > 0.0 => RegionShape::Circle {
                center: Vec2::new(x, y),
                radius,
            },
            (None, n) if n >= 3 => RegionShape::Polygon {
                points: r.points.iter().map(|p| Vec2::new(p[0], p[1])).collect(),
            },
            _ => return None,
        };
        Some(Self {
            name: r.name.clone(),
            shape,
        })
    }
}

/// The colour region `index` of a map is drawn in, `(r, g, b)`: red for a hazard-like name
/// (containing `hazard`, `wet`, `danger`, `forbidden` or `unsafe`), else a palette colour by
/// index. The pictures of `navrl render` and the report's replay both use it.
pub fn region_color(name: &str, index: usize) -> (u8, u8, u8) {
    if ["hazard", "wet", "danger", "forbidden", "unsafe"]
        .iter()
        .any(|w| name.contains(w))
    {
        return (225, 60, 50);
    }
    const PALETTE: [(u8, u8, u8); 5] = [
        (60, 170, 90),
        (70, 130, 210),
        (235, 170, 30),
        (150, 90, 200),
        (30, 170, 170),
    ];
    PALETTE[index % PALETTE.len()]
}

/// One `[[regions]]` table as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RegionSpec {
    name: String,
    center: Option<[f64; 2]>,
    radius: Option<f64>,
    points: Option<Vec<[f64; 2]>>,
}

/// A side file of regions (`STEM.regions.toml`).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RegionFile {
    #[serde(default)]
    regions: Vec<RegionSpec>,
}

/// What is wrong with a region: the field (`regions[2].radius`) and a message.
pub(crate) type RegionError = (String, String);

fn valid_name(name: &str) -> bool {
    let mut chars = name.chars();
    chars.next().is_some_and(|c| c.is_ascii_lowercase())
        && chars.all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
}

/// Checks and converts the tables of a file.
pub(crate) fn build(specs: Vec<RegionSpec>) -> Result<Vec<Region>, RegionError> {
    if specs.len() > MAX_REGIONS {
        return Err((
            "regions".into(),
            format!("at most {MAX_REGIONS} regions, got {}", specs.len()),
        ));
    }
    let mut out: Vec<Region> = Vec::with_capacity(specs.len());
    for (i, s) in specs.into_iter().enumerate() {
        let field = |k: &str| format!("regions[{i}].{k}");
        if !valid_name(&s.name) {
            return Err((
                field("name"),
                format!(
                    "`{}` is not a proposition name (lowercase letter first, then lowercase \
                     letters, digits or `_`)",
                    s.name
                ),
            ));
        }
        if RESERVED.contains(&s.name.as_str()) {
            return Err((
                field("name"),
                format!("`{}` is a built-in proposition of the world", s.name),
            ));
        }
        if out.iter().any(|r| r.name == s.name) {
            return Err((field("name"), format!("`{}` is declared twice", s.name)));
        }
        let shape = match (s.center, s.radius, s.points) {
            (Some(c), Some(r), None) => {
                if !(c.iter().all(|v| v.is_finite())) {
                    return Err((field("center"), "values must be finite numbers".into()));
                }
                if !(r.is_finite() && r > 0.0) {
                    return Err((
                        field("radius"),
                        format!("must be a positive number, got {r}"),
                    ));
                }
                RegionShape::Circle {
                    center: Vec2::new(c[0], c[1]),
                    radius: r,
                }
            }
            (None, None, Some(pts)) => {
                if pts.len() < 3 {
                    return Err((field("points"), "a polygon needs at least 3 points".into()));
                }
                if pts.iter().flatten().any(|v| !v.is_finite()) {
                    return Err((field("points"), "values must be finite numbers".into()));
                }
                let points: Vec<Vec2> = pts.iter().map(|p| Vec2::new(p[0], p[1])).collect();
                let area2: f64 = (0..points.len())
                    .map(|k| points[k].cross(points[(k + 1) % points.len()]))
                    .sum();
                if area2.abs() < 1e-12 {
                    return Err((field("points"), "the polygon has no area".into()));
                }
                RegionShape::Polygon { points }
            }
            _ => {
                return Err((
                    field("name"),
                    format!(
                        "region `{}` needs either `center` and `radius` (a circle) or \
                         `points` (a polygon), not both or neither",
                        s.name
                    ),
                ));
            }
        };
        out.push(Region {
            name: s.name,
            shape,
        });
    }
    Ok(out)
}

/// Parses a regions side file's text. Errors are `(field or "", message)`; TOML syntax errors
/// carry their line and column in the message.
pub(crate) fn parse_side_file(text: &str) -> Result<Vec<Region>, RegionError> {
    let f: RegionFile =
        toml::from_str(text).map_err(|e| (String::new(), e.to_string().trim_end().to_string()))?;
    build(f.regions)
}

/// The regions that contain `p`, as indices into `regions`.
pub fn containing(regions: &[Region], p: Vec2) -> impl Iterator<Item = usize> + '_ {
    regions
        .iter()
        .enumerate()
        .filter(move |(_, r)| r.contains(p))
        .map(|(i, _)| i)
}

/// Every set of regions that may hold at once, as index lists: the empty set, each region,
/// and each larger set whose regions' bounding boxes pairwise overlap (a superset of the
/// sets that can really co-occur, which is what an automaton's alphabet needs).
pub fn possible_sets(regions: &[Region]) -> Vec<Vec<usize>> {
    let boxes: Vec<(Vec2, Vec2)> = regions.iter().map(Region::bounds).collect();
    let overlap = |a: usize, b: usize| {
        let ((al, ah), (bl, bh)) = (boxes[a], boxes[b]);
        al.x <= bh.x && bl.x <= ah.x && al.y <= bh.y && bl.y <= ah.y
    };
    let mut out = vec![Vec::new()];
    // Extend each clique by later regions that overlap all of its members.
    let mut i = 0;
    while i < out.len() {
        let set = out[i].clone();
        let from = set.last().map_or(0, |l| l + 1);
        for r in from..regions.len() {
            if set.iter().all(|&s| overlap(s, r)) {
                let mut next = set.clone();
                next.push(r);
                out.push(next);
            }
        }
        i += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_contain_and_measure() {
        let r = parse_side_file(
            "[[regions]]\nname = \"a\"\ncenter = [1.0, 1.0]\nradius = 0.5\n\
             [[regions]]\nname = \"b2\"\npoints = [[2.0, 0.0], [4.0, 0.0], [4.0, 2.0], [2.0, 2.0]]\n",
        )
        .unwrap();
        assert!(r[0].contains(Vec2::new(1.2, 1.2)));
        assert!((r[0].distance(Vec2::new(2.0, 1.0)) - 0.5).abs() < 1e-12);
        assert!(r[1].contains(Vec2::new(3.0, 1.0)) && r[1].contains(Vec2::new(2.0, 1.0)));
        assert!((r[1].distance(Vec2::new(5.0, 1.0)) - 1.0).abs() < 1e-12);
        assert_eq!(r[1].center(), Vec2::new(3.0, 1.0));
        assert_eq!(
            containing(&r, Vec2::new(1.0, 1.0)).collect::<Vec<_>>(),
            vec![0]
        );
        // The boxes of a and b do not overlap: only the empty set and the singletons.
        assert_eq!(possible_sets(&r).len(), 3);
    }

    #[test]
    fn bad_regions_name_the_field() {
        let cases = [
            (
                "name = \"Kitchen\"\ncenter = [0.0, 0.0]\nradius = 1.0",
                "regions[0].name",
            ),
            (
                "name = \"unsafe\"\ncenter = [0.0, 0.0]\nradius = 1.0",
                "regions[0].name",
            ),
            (
                "name = \"k\"\ncenter = [0.0, 0.0]\nradius = -1.0",
                "regions[0].radius",
            ),
            (
                "name = \"k\"\npoints = [[0.0, 0.0], [1.0, 1.0]]",
                "regions[0].points",
            ),
            ("name = \"k\"\ncenter = [0.0, 0.0]", "regions[0].name"),
        ];
        for (body, field) in cases {
            let (f, m) = parse_side_file(&format!("[[regions]]\n{body}\n")).unwrap_err();
            assert_eq!(f, field, "{body}: {m}");
        }
        let (_, m) = parse_side_file(
            "[[regions]]\nname = \"a\"\ncenter = [0.0, 0.0]\nradius = 1.0\n\
             [[regions]]\nname = \"a\"\ncenter = [3.0, 0.0]\nradius = 1.0\n",
        )
        .unwrap_err();
        assert!(m.contains("twice"), "{m}");
        let (_, m) =
            parse_side_file("[[regions]]\nname = \"a\"\nradius = 1.0\ncolour = 3\n").unwrap_err();
        assert!(m.contains("line") && m.contains("colour"), "{m}");
    }
}
