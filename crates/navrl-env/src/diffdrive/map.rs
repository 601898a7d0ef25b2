//! Maps: ROS `map_server` occupancy maps (YAML + PGM/PNG), a TOML vector format for
//! hand-made worlds, and the built-in training and test maps.
//!
//! ## ROS `map_server` maps
//! A YAML file names an image and how to read it, exactly as ROS 1 `map_server` and ROS 2
//! `nav2_map_server` do:
//!
//! ```yaml
//! image: rooms.png          # relative to the YAML file
//! resolution: 0.05          # metres per pixel
//! origin: [0.0, 0.0, 0.0]   # lower-left pixel's corner: x, y, yaw
//! negate: 0
//! occupied_thresh: 0.65
//! free_thresh: 0.196
//! mode: trinary             # trinary (default), scale or raw
//! ```
//!
//! A pixel's occupancy is `p = (255 − v) / 255` (`v / 255` with `negate: 1`; `v / 100` in
//! `raw` mode); `p > occupied_thresh` is occupied, `p < free_thresh` free, anything else
//! unknown. Unknown counts as an obstacle. Colour images are read as grey levels and alpha
//! is ignored. The boundary between free and other cells becomes wall segments (see
//! [`Raster::boundary_segments`]).
//!
//! ## The vector format (TOML)
//! ```toml
//! name = "my-room"
//! description = "A room with a pillar"
//! bounds = [[0.0, 0.0], [6.0, 4.0]]   # the region the robot may use
//! walls = true                        # enclose the bounds (default true)
//! [[rect]]                            # solid, axis-aligned
//! min = [1.0, 1.0]
//! max = [1.5, 2.5]
//! [[circle]]                          # solid
//! center = [4.0, 2.0]
//! radius = 0.3
//! [[segment]]                         # a thin wall
//! a = [3.0, 0.0]
//! b = [3.0, 1.5]
//! [[polygon]]                         # solid, any simple polygon
//! points = [[5.0, 3.0], [5.5, 3.0], [5.5, 3.5]]
//! [[moving]]                          # optional moving obstacles
//! center = [2.0, 3.0]
//! radius = 0.15
//! velocity = [0.1, 0.0]
//! [[regions]]                         # optional named places (see `regions`)
//! name = "charger"
//! center = [5.0, 1.0]
//! radius = 0.3
//! ```
//!
//! A ROS map takes its named places from a side file `STEM.regions.toml` beside the YAML
//! (the same `[[regions]]` tables), if there is one; see [`super::regions`].
//!
//! ## Cost and limits
//! Loading is linear in the image's pixels (one pass to classify, two to trace the
//! boundary) or in the vector file's shapes. Vector rectangles are axis-aligned (use a
//! `polygon` for others); circles are solid. Obstacles may overlap and may reach outside the
//! bounds; the robot, its starts and its targets stay inside the bounds.
//!
//! ## Built-in maps
//! See [`BUILTIN_MAPS`] and the pictures in `docs/maps/`. `train` is an enclosed room with
//! obstacles; `corridors`, `clutter`, `utraps` and `rooms` are the four unseen test maps. The
//! files are compiled into the library, so a built-in name works from any folder.

use super::geometry::{Aabb, Circle, Segment, Vec2};
use super::movers::MoverSpec;
use super::regions::{self, Region, RegionSpec};
use super::task::{EpisodeSpec, parse_pairs};
use super::world::{CellState, Raster, World, WorldBuilder};
use serde::Deserialize;
use std::fmt;
use std::path::{Path, PathBuf};

/// A map that failed to load: names the file and, when it is one, the field.
#[derive(Debug)]
pub struct MapError {
    file: String,
    field: Option<String>,
    message: String,
}

impl MapError {
    pub(crate) fn new(
        file: impl Into<String>,
        field: Option<&str>,
        message: impl Into<String>,
    ) -> Self {
        Self {
            file: file.into(),
            field: field.map(str::to_string),
            message: message.into(),
        }
    }

    /// The file at fault.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The field at fault, if the problem is in one.
    pub fn field(&self) -> Option<&str> {
        self.field.as_deref()
    }
}

impl fmt::Display for MapError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.field {
            Some(field) => write!(f, "{}: field `{field}`: {}", self.file, self.message),
            None => write!(f, "{}: {}", self.file, self.message),
        }
    }
}

impl std::error::Error for MapError {}

/// The names of the built-in maps: the training map first, then the four test maps.
pub const BUILTIN_MAPS: &[&str] = &["train", "corridors", "clutter", "utraps", "rooms"];

enum BuiltinFiles {
    Vector(&'static str),
    Ros {
        yaml: &'static str,
        image_name: &'static str,
        image: &'static [u8],
    },
}

fn builtin_files(name: &str) -> Option<(BuiltinFiles, &'static str)> {
    Some(match name {
        "train" => (
            BuiltinFiles::Vector(include_str!("../../data/maps/train.toml")),
            include_str!("../../data/maps/train.pairs.csv"),
        ),
        "corridors" => (
            BuiltinFiles::Vector(include_str!("../../data/maps/corridors.toml")),
            include_str!("../../data/maps/corridors.pairs.csv"),
        ),
        "clutter" => (
            BuiltinFiles::Vector(include_str!("../../data/maps/clutter.toml")),
            include_str!("../../data/maps/clutter.pairs.csv"),
        ),
        "utraps" => (
            BuiltinFiles::Vector(include_str!("../../data/maps/utraps.toml")),
            include_str!("../../data/maps/utraps.pairs.csv"),
        ),
        "rooms" => (
            BuiltinFiles::Ros {
                yaml: include_str!("../../data/maps/rooms.yaml"),
                image_name: "rooms.png",
                image: include_bytes!("../../data/maps/rooms.png"),
            },
            include_str!("../../data/maps/rooms.pairs.csv"),
        ),
        _ => return None,
    })
}

/// A loaded map: the world, its moving obstacles and its stored evaluation pairs.
#[derive(Clone, Debug)]
pub struct Map {
    /// Short name (a built-in name, the file's `name`, or the file stem).
    pub name: String,
    /// One line about the map.
    pub description: String,
    /// Where it came from: `builtin:NAME` or the path given.
    pub source: String,
    /// The static world.
    pub world: World,
    /// Moving obstacles the file declares.
    pub movers: Vec<MoverSpec>,
    /// Stored evaluation pairs (built-ins; for files, a `STEM.pairs.csv` beside the map).
    pub stored_pairs: Option<Vec<EpisodeSpec>>,
    /// Named places (`[[regions]]`, or a ROS map's `STEM.regions.toml`), in file order.
    pub regions: Vec<Region>,
}

impl Map {
    /// A built-in map by name (see [`BUILTIN_MAPS`]).
    pub fn builtin(name: &str) -> Result<Map, MapError> {
        let Some((files, pairs)) = builtin_files(name) else {
            return Err(MapError::new(
                name,
                None,
                format!(
                    "no such built-in map (built-ins: {}) and no such file",
                    BUILTIN_MAPS.join(", ")
                ),
            ));
        };
        let source = format!("builtin:{name}");
        let mut map = match files {
            BuiltinFiles::Vector(text) => parse_vector(text, &format!("{source}.toml"), name)?,
            BuiltinFiles::Ros {
                yaml,
                image_name,
                image,
            } => parse_ros(yaml, &format!("{source}.yaml"), name, |img| {
                if img == image_name {
                    Ok(image.to_vec())
                } else {
                    Err(format!("the built-in map has no image {img}"))
                }
            })?,
        };
        map.source.clone_from(&source);
        if name == "rooms" {
            map.regions = parse_regions(
                include_str!("../../data/maps/rooms.regions.toml"),
                &format!("{source}.regions.toml"),
            )?;
        }
        if map.description.is_empty() && name == "rooms" {
            map.description =
                "Test map 4: four rooms joined by 0.9 m doors, with furniture, 10 m x 10 m".into();
        }
        if !pairs.trim().is_empty() {
            map.stored_pairs = Some(
                parse_pairs(pairs)
                    .map_err(|e| MapError::new(format!("{source}.pairs.csv"), None, e))?,
            );
        }
        Ok(map)
    }

    /// A built-in name, a generated world `generated:KIND[:SEED]` (see
    /// [`super::generate`]), or else a path to a `.yaml`/`.yml` (ROS) or `.toml` (vector)
    /// file.
    pub fn resolve(name_or_path: &str) -> Result<Map, MapError> {
        if name_or_path.starts_with("generated:") {
            return super::generate::resolve(name_or_path);
        }
        if builtin_files(name_or_path).is_some() {
            return Map::builtin(name_or_path);
        }
        let path = Path::new(name_or_path);
        if !path.exists() && path.extension().is_none() {
            return Map::builtin(name_or_path);
        }
        Map::load(path)
    }

    /// Loads a map file: `.yaml`/`.yml` as a ROS `map_server` map, `.toml` as a vector map.
    /// A `STEM.pairs.csv` beside it, if present, supplies stored evaluation pairs.
    pub fn load(path: &Path) -> Result<Map, MapError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| {
            // A relative path in a config is read from the working folder, not the config's.
            let here = match std::env::current_dir() {
                Ok(cwd) if path.is_relative() && e.kind() == std::io::ErrorKind::NotFound => {
                    format!(
                        " (relative paths are read from the working folder, {})",
                        cwd.display()
                    )
                }
                _ => String::new(),
            };
            MapError::new(&file, None, format!("cannot read the map: {e}{here}"))
        })?;
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let mut map = match ext.as_str() {
            "yaml" | "yml" => parse_ros(&text, &file, &stem, |img| {
                let p: PathBuf = dir.join(img);
                std::fs::read(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))
            })?,
            "toml" => parse_vector(&text, &file, &stem)?,
            _ => {
                return Err(MapError::new(
                    &file,
                    None,
                    "unknown map format: use a ROS map_server .yaml or a vector .toml file",
                ));
            }
        };
        map.source = file;
        let regions_path = path.with_file_name(format!("{stem}.regions.toml"));
        if matches!(ext.as_str(), "yaml" | "yml") && regions_path.exists() {
            let where_ = regions_path.display().to_string();
            let t = std::fs::read_to_string(&regions_path)
                .map_err(|e| MapError::new(&where_, None, format!("cannot read: {e}")))?;
            map.regions = parse_regions(&t, &where_)?;
        }
        let pairs_path = path.with_file_name(format!("{stem}.pairs.csv"));
        if pairs_path.exists() {
            let t = std::fs::read_to_string(&pairs_path).map_err(|e| {
                MapError::new(pairs_path.display().to_string(), None, e.to_string())
            })?;
            map.stored_pairs = Some(
                parse_pairs(&t)
                    .map_err(|e| MapError::new(pairs_path.display().to_string(), None, e))?,
            );
        }
        Ok(map)
    }

    /// Parses a vector map from TOML text; `file` names it in errors.
    pub fn from_vector_str(text: &str, file: &str) -> Result<Map, MapError> {
        parse_vector(text, file, "map")
    }

    /// Parses a ROS map YAML; `load_image` reads the named image's bytes (or explains why
    /// not). `file` names the YAML in errors.
    pub fn from_ros_str(
        text: &str,
        file: &str,
        load_image: impl FnOnce(&str) -> Result<Vec<u8>, String>,
    ) -> Result<Map, MapError> {
        parse_ros(text, file, "map", load_image)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct VectorFile {
    name: Option<String>,
    #[serde(default)]
    description: String,
    bounds: [[f64; 2]; 2],
    #[serde(default = "yes")]
    walls: bool,
    #[serde(default)]
    rect: Vec<RectSpec>,
    #[serde(default)]
    circle: Vec<CircleSpec>,
    #[serde(default)]
    segment: Vec<SegmentSpec>,
    #[serde(default)]
    polygon: Vec<PolygonSpec>,
    #[serde(default)]
    moving: Vec<MoverSpec>,
    #[serde(default)]
    regions: Vec<RegionSpec>,
}

fn yes() -> bool {
    true
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RectSpec {
    min: [f64; 2],
    max: [f64; 2],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CircleSpec {
    center: [f64; 2],
    radius: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SegmentSpec {
    a: [f64; 2],
    b: [f64; 2],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PolygonSpec {
    points: Vec<[f64; 2]>,
}

fn v2(p: [f64; 2]) -> Vec2 {
    Vec2::new(p[0], p[1])
}

fn finite(file: &str, field: &str, vals: &[f64]) -> Result<(), MapError> {
    if vals.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(MapError::new(
            file,
            Some(field),
            "values must be finite numbers",
        ))
    }
}

fn parse_vector(text: &str, file: &str, default_name: &str) -> Result<Map, MapError> {
    let f: VectorFile = toml::from_str(text)
        .map_err(|e| MapError::new(file, None, e.to_string().trim_end().to_string()))?;
    let [lo, hi] = f.bounds;
    finite(file, "bounds", &[lo[0], lo[1], hi[0], hi[1]])?;
    if !(lo[0] < hi[0] && lo[1] < hi[1]) {
        return Err(MapError::new(
            file,
            Some("bounds"),
            "needs [[min_x, min_y], [max_x, max_y]] with min < max",
        ));
    }
    let bounds = Aabb::new(v2(lo), v2(hi));
    let mut b = WorldBuilder::new().bounds(bounds);
    if f.walls {
        let c = [
            bounds.min,
            Vec2::new(bounds.max.x, bounds.min.y),
            bounds.max,
            Vec2::new(bounds.min.x, bounds.max.y),
        ];
        for i in 0..4 {
            b = b.segment(Segment::new(c[i], c[(i + 1) % 4]));
        }
    }
    for (i, r) in f.rect.iter().enumerate() {
        let field = format!("rect[{i}]");
        finite(file, &field, &[r.min[0], r.min[1], r.max[0], r.max[1]])?;
        if !(r.min[0] < r.max[0] && r.min[1] < r.max[1]) {
            return Err(MapError::new(file, Some(&field), "needs min < max"));
        }
        b = b.rect(v2(r.min), v2(r.max));
    }
    for (i, c) in f.circle.iter().enumerate() {
        let field = format!("circle[{i}]");
        finite(file, &field, &[c.center[0], c.center[1], c.radius])?;
        if c.radius <= 0.0 {
            return Err(MapError::new(file, Some(&field), "radius must be positive"));
        }
        b = b.circle(Circle::new(v2(c.center), c.radius));
    }
    for (i, s) in f.segment.iter().enumerate() {
        let field = format!("segment[{i}]");
        finite(file, &field, &[s.a[0], s.a[1], s.b[0], s.b[1]])?;
        if s.a == s.b {
            return Err(MapError::new(file, Some(&field), "a and b must differ"));
        }
        b = b.segment(Segment::new(v2(s.a), v2(s.b)));
    }
    for (i, p) in f.polygon.iter().enumerate() {
        let field = format!("polygon[{i}]");
        let flat: Vec<f64> = p.points.iter().flatten().copied().collect();
        finite(file, &field, &flat)?;
        if p.points.len() < 3 {
            return Err(MapError::new(file, Some(&field), "needs at least 3 points"));
        }
        b = b.polygon(p.points.iter().copied().map(v2).collect());
    }
    for (i, m) in f.moving.iter().enumerate() {
        let field = format!("moving[{i}]");
        finite(
            file,
            &field,
            &[
                m.center[0],
                m.center[1],
                m.radius,
                m.velocity[0],
                m.velocity[1],
            ],
        )?;
        if m.radius <= 0.0 {
            return Err(MapError::new(file, Some(&field), "radius must be positive"));
        }
    }
    Ok(Map {
        name: f.name.unwrap_or_else(|| default_name.to_string()),
        description: f.description,
        source: file.to_string(),
        world: b.build(),
        movers: f.moving,
        stored_pairs: None,
        regions: regions::build(f.regions)
            .map_err(|(field, m)| MapError::new(file, Some(&field), m))?,
    })
}

#[derive(Deserialize)]
struct RosYaml {
    image: String,
    resolution: f64,
    origin: Vec<f64>,
    #[serde(default)]
    negate: i64,
    #[serde(default = "occ_default")]
    occupied_thresh: f64,
    #[serde(default = "free_default")]
    free_thresh: f64,
    #[serde(default)]
    mode: Option<String>,
}

fn occ_default() -> f64 {
    0.65
}

fn free_default() -> f64 {
    0.196
}

fn parse_ros(
    text: &str,
    file: &str,
    name: &str,
    load_image: impl FnOnce(&str) -> Result<Vec<u8>, String>,
) -> Result<Map, MapError> {
    let y: RosYaml = yaml_serde::from_str(text)
        .map_err(|e| MapError::new(file, None, format!("not a ROS map YAML: {e}")))?;
    if !(y.resolution.is_finite() && y.resolution > 0.0) {
        return Err(MapError::new(
            file,
            Some("resolution"),
            format!(
                "must be a positive number of metres per pixel, got {}",
                y.resolution
            ),
        ));
    }
    if !(y.origin.len() == 3 || y.origin.len() == 2) || y.origin.iter().any(|v| !v.is_finite()) {
        return Err(MapError::new(
            file,
            Some("origin"),
            format!("must be [x, y, yaw] of finite numbers, got {:?}", y.origin),
        ));
    }
    if y.negate != 0 && y.negate != 1 {
        return Err(MapError::new(
            file,
            Some("negate"),
            format!("must be 0 or 1, got {}", y.negate),
        ));
    }
    if !(0.0..=1.0).contains(&y.occupied_thresh) {
        return Err(MapError::new(
            file,
            Some("occupied_thresh"),
            format!("must be in [0, 1], got {}", y.occupied_thresh),
        ));
    }
    if !(0.0..=1.0).contains(&y.free_thresh) || y.free_thresh >= y.occupied_thresh {
        return Err(MapError::new(
            file,
            Some("free_thresh"),
            format!(
                "must be in [0, 1] and below occupied_thresh ({}), got {}",
                y.occupied_thresh, y.free_thresh
            ),
        ));
    }
    let mode = y.mode.as_deref().unwrap_or("trinary");
    if !matches!(mode, "trinary" | "scale" | "raw") {
        return Err(MapError::new(
            file,
            Some("mode"),
            format!("must be trinary, scale or raw, got {mode}"),
        ));
    }
    let bytes = load_image(&y.image).map_err(|e| MapError::new(file, Some("image"), e))?;
    let img = image::load_from_memory(&bytes).map_err(|e| {
        MapError::new(
            file,
            Some("image"),
            format!("cannot decode {} as a PGM or PNG image: {e}", y.image),
        )
    })?;
    let gray = img.to_luma8();
    let (w, h) = (gray.width() as usize, gray.height() as usize);
    let cells: Vec<CellState> = gray
        .as_raw()
        .iter()
        .map(|&v| {
            let p = if mode == "raw" {
                if v > 100 {
                    return CellState::Unknown;
                }
                f64::from(v) / 100.0
            } else if y.negate == 1 {
                f64::from(v) / 255.0
            } else {
                (255.0 - f64::from(v)) / 255.0
            };
            if p > y.occupied_thresh {
                CellState::Occupied
            } else if p < y.free_thresh {
                CellState::Free
            } else {
                CellState::Unknown
            }
        })
        .collect();
    let raster = Raster {
        width: w,
        height: h,
        resolution: y.resolution,
        origin: Vec2::new(y.origin[0], y.origin[1]),
        yaw: y.origin.get(2).copied().unwrap_or(0.0),
        cells,
    };
    if raster.free_cells() == 0 {
        return Err(MapError::new(
            file,
            Some("image"),
            format!(
                "{} has no free cells (negate = {}, free_thresh = {}): nowhere to start",
                y.image, y.negate, y.free_thresh
            ),
        ));
    }
    let bounds = raster.aabb();
    // Cells of a fine raster are small: a coarser acceleration grid keeps cell lists short.
    let world = WorldBuilder::new().bounds(bounds).raster(raster).build();
    Ok(Map {
        name: name.to_string(),
        description: String::new(),
        source: file.to_string(),
        world,
        movers: Vec::new(),
        stored_pairs: None,
        regions: Vec::new(),
    })
}

/// Parses a regions side file (`STEM.regions.toml`); `file` names it in errors.
fn parse_regions(text: &str, file: &str) -> Result<Vec<Region>, MapError> {
    regions::parse_side_file(text)
        .map_err(|(field, m)| MapError::new(file, (!field.is_empty()).then_some(field.as_str()), m))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_relative_map_names_the_folder_it_was_read_from() {
        let e = Map::resolve("no/such/place.toml").unwrap_err().to_string();
        let cwd = std::env::current_dir().unwrap();
        assert!(
            e.starts_with("no/such/place.toml: cannot read the map"),
            "{e}"
        );
        assert!(
            e.contains(&format!("read from the working folder, {}", cwd.display())),
            "{e}"
        );
        let e = Map::resolve("/no/such/place.toml").unwrap_err().to_string();
        assert!(!e.contains("working folder"), "{e}");
    }

    #[test]
    fn every_builtin_loads() {
        for name in BUILTIN_MAPS {
            let m = Map::builtin(name).unwrap();
            assert!(!m.world.segments().is_empty(), "{name}");
        }
        let e = Map::resolve("no-such-map").unwrap_err().to_string();
        assert!(e.contains("no such built-in map"), "{e}");
    }

    #[test]
    fn bad_regions_name_the_file_and_the_field() {
        let e = Map::from_vector_str(
            "bounds = [[0.0, 0.0], [1.0, 1.0]]\n[[regions]]\nname = \"k\"\ncenter = [0.5, 0.5]\n\
             radius = 0.0\n",
            "rooms.toml",
        )
        .unwrap_err();
        assert_eq!(e.field(), Some("regions[0].radius"));
        let msg = e.to_string();
        assert!(
            msg.starts_with("rooms.toml: field `regions[0].radius`"),
            "{msg}"
        );
        // A ROS map's side file is named in its errors.
        let e = parse_regions(
            "[[regions]]\nname = \"a\"\npoints = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]\n",
            "maps/office.regions.toml",
        )
        .unwrap_err();
        assert_eq!(e.field(), Some("regions[0].points"));
        let msg = e.to_string();
        assert!(
            msg.contains("maps/office.regions.toml") && msg.contains("no area"),
            "{msg}"
        );
        let e = parse_regions("[[regions]]\nname = 3\n", "x.regions.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.regions.toml") && e.contains("line 2"), "{e}");
    }

    #[test]
    fn vector_errors_name_the_field() {
        let e = Map::from_vector_str(
            "bounds = [[0.0, 0.0], [1.0, 1.0]]\n[[rect]]\nmin = [0.5, 0.5]\nmax = [0.2, 0.9]\n",
            "x.toml",
        )
        .unwrap_err();
        assert_eq!(e.field(), Some("rect[0]"));
        assert!(e.to_string().starts_with("x.toml: field `rect[0]`"), "{e}");
        let e = Map::from_vector_str("bounds = [[0.0, 0.0], [1.0, 1.0]]\nbogus = 3\n", "y.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("y.toml") && e.contains("bogus"), "{e}");
    }
}
