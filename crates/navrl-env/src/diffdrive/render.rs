//! Pictures of a world: obstacles, the robot, its laser beams, the target and a trajectory,
//! as PNG or SVG (chosen by the file's extension), drawn with plotters.
//!
//! The world is drawn to scale in metres with y up (as a ROS map), obstacles dark, free
//! space white. Raster maps are drawn as merged runs of blocked cells, so even a large
//! occupancy grid makes a small SVG. Cost: linear in the number of primitives and points.

use super::geometry::{Circle, Vec2};
use super::regions::{Region, RegionShape};
use super::world::{CellState, World};
use crate::Pose;
use crate::render::{FONT_FAMILY, ImageFormat, register_fonts, write_atomically};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Why a picture could not be drawn.
#[derive(Debug)]
pub struct RenderError(String);

impl std::fmt::Display for RenderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for RenderError {}

impl From<std::io::Error> for RenderError {
    fn from(e: std::io::Error) -> Self {
        RenderError(e.to_string())
    }
}

/// A trajectory to draw, with its colour and where it ended.
#[derive(Clone, Debug)]
pub struct Track {
    /// The poses, in order.
    pub poses: Vec<Pose>,
    /// The episode's target.
    pub target: Option<Vec2>,
    /// RGB colour of the line.
    pub color: (u8, u8, u8),
    /// Whether the episode ended in a collision (marked with a cross).
    pub crashed: bool,
    /// The automaton state after each pose (as many as `poses`), to colour the line by
    /// state with a legend; empty: the line is drawn in `color`.
    pub states: Vec<u32>,
}

/// The colour a trajectory is drawn in while its automaton is in state `q`.
pub fn state_color(q: u32) -> (u8, u8, u8) {
    const PALETTE: [(u8, u8, u8); 8] = [
        (30, 100, 220),
        (230, 120, 20),
        (40, 160, 70),
        (200, 40, 140),
        (120, 80, 200),
        (20, 170, 180),
        (160, 120, 40),
        (90, 90, 90),
    ];
    PALETTE[q as usize % PALETTE.len()]
}

/// The fill colour of region `i` of a map (see [`super::regions::region_color`]).
fn region_color(name: &str, i: usize) -> RGBColor {
    let (r, g, b) = super::regions::region_color(name, i);
    RGBColor(r, g, b)
}

/// What to draw on top of the world.
#[derive(Clone, Debug)]
pub struct Picture<'a> {
    /// The static world.
    pub world: &'a World,
    /// A title above the map.
    pub title: String,
    /// A line of small text under the map (e.g. a legend); empty for none.
    pub note: String,
    /// Trajectories, drawn in order.
    pub tracks: Vec<Track>,
    /// The robot, drawn at this pose.
    pub robot: Option<Pose>,
    /// The robot's radius for drawing.
    pub robot_radius: f64,
    /// Laser beams from the robot: `(angle relative to the heading, range)`.
    pub beams: Vec<(f64, f64)>,
    /// Target radius for the target markers.
    pub target_radius: f64,
    /// Moving obstacles.
    pub movers: Vec<Circle>,
    /// Small faint points (e.g. the evaluation starts and targets).
    pub dots: Vec<(Vec2, (u8, u8, u8))>,
    /// Named places, drawn as translucent shapes with their names.
    pub regions: Vec<Region>,
    /// Scale, pixels per metre (PNG) or user units per metre (SVG). Default in
    /// [`Picture::new`]: 64.
    pub pixels_per_metre: f64,
}

impl<'a> Picture<'a> {
    /// A picture of `world` alone.
    pub fn new(world: &'a World, title: impl Into<String>) -> Self {
        Self {
            world,
            title: title.into(),
            note: String::new(),
            tracks: Vec::new(),
            robot: None,
            robot_radius: 0.105,
            beams: Vec::new(),
            target_radius: 0.2,
            movers: Vec::new(),
            dots: Vec::new(),
            regions: Vec::new(),
            pixels_per_metre: 64.0,
        }
    }

    /// Writes the picture to `path` (`.png` or `.svg`), atomically.
    pub fn write(&self, path: &Path) -> Result<(), RenderError> {
        let format = ImageFormat::from_path(path)?;
        register_fonts();
        let b = self.world.bounds();
        let s = b.size();
        let note = if self.note.is_empty() { 0 } else { 22 };
        let margin = (60u32, 30u32, 50u32 + note, 20u32); // left, top, bottom, right
        let w = (s.x * self.pixels_per_metre).ceil() as u32 + margin.0 + margin.3;
        let h = (s.y * self.pixels_per_metre).ceil() as u32 + margin.1 + margin.2;
        write_atomically(path, |tmp| match format {
            ImageFormat::Png => {
                let root = BitMapBackend::new(tmp, (w, h)).into_drawing_area();
                self.paint(&root, margin)
                    .and_then(|()| root.present().map_err(|e| e.to_string()))
                    .map_err(RenderError)
            }
            ImageFormat::Svg => {
                let root = SVGBackend::new(tmp, (w, h)).into_drawing_area();
                self.paint(&root, margin)
                    .and_then(|()| root.present().map_err(|e| e.to_string()))
                    .map_err(RenderError)
            }
        })
    }

    /// Draws the picture into an RGB buffer: `(width, height, pixels)`, row-major, three
    /// bytes a pixel.
    pub fn rgb(&self) -> Result<(u32, u32, Vec<u8>), RenderError> {
        register_fonts();
        let b = self.world.bounds();
        let s = b.size();
        let note = if self.note.is_empty() { 0 } else { 22 };
        let margin = (60u32, 30u32, 50u32 + note, 20u32);
        let w = (s.x * self.pixels_per_metre).ceil() as u32 + margin.0 + margin.3;
        let h = (s.y * self.pixels_per_metre).ceil() as u32 + margin.1 + margin.2;
        let mut pixels = vec![0u8; w as usize * h as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
            self.paint(&root, margin)
                .and_then(|()| root.present().map_err(|e| e.to_string()))
                .map_err(RenderError)?;
        }
        Ok((w, h, pixels))
    }

    fn paint<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        margin: (u32, u32, u32, u32),
    ) -> Result<(), String> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let obstacle = RGBColor(58, 63, 74);
        root.fill(&WHITE).map_err(err)?;
        let root = if self.note.is_empty() {
            root.clone()
        } else {
            let (w, h) = root.dim_in_pixel();
            let (top, bottom) = root.split_vertically(h.saturating_sub(24));
            bottom
                .draw(&Text::new(
                    self.note.clone(),
                    (margin.0 as i32, 2),
                    (FONT_FAMILY, 12).into_font().color(&RGBColor(80, 80, 80)),
                ))
                .map_err(err)?;
            let _ = w;
            top
        };
        let root = &root;
        let b = self.world.bounds();
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, (FONT_FAMILY, 18).into_font())
            .margin_top(6)
            .margin_right(margin.3)
            .x_label_area_size(margin.2 - 10)
            .y_label_area_size(margin.0 - 10)
            .build_cartesian_2d(b.min.x..b.max.x, b.min.y..b.max.y)
            .map_err(err)?;
        chart
            .configure_mesh()
            .light_line_style(TRANSPARENT)
            .bold_line_style(RGBColor(230, 233, 238))
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style((FONT_FAMILY, 12).into_font())
            .draw()
            .map_err(err)?;
        let px = 1.0 / self.pixels_per_metre;
        // Obstacles: raster runs, solid polygons, discs, then every wall segment.
        if let Some(r) = self.world.raster() {
            for row in 0..r.height {
                let rb = (r.height - 1 - row) as f64;
                let mut c = 0;
                while c < r.width {
                    if r.cells[row * r.width + c] == CellState::Free {
                        c += 1;
                        continue;
                    }
                    let start = c;
                    let unknown = r.cells[row * r.width + c] == CellState::Unknown;
                    while c < r.width
                        && r.cells[row * r.width + c] != CellState::Free
                        && (r.cells[row * r.width + c] == CellState::Unknown) == unknown
                    {
                        c += 1;
                    }
                    let corners = [
                        (start as f64, rb),
                        (c as f64, rb),
                        (c as f64, rb + 1.0),
                        (start as f64, rb + 1.0),
                    ]
                    .map(|(x, y)| {
                        let p = r.origin + Vec2::new(x, y).rotated(r.yaw) * r.resolution;
                        (p.x, p.y)
                    });
                    let color = if unknown {
                        RGBColor(170, 176, 186)
                    } else {
                        obstacle
                    };
                    chart
                        .draw_series(std::iter::once(Polygon::new(
                            corners.to_vec(),
                            color.filled(),
                        )))
                        .map_err(err)?;
                }
            }
        }
        for s in self.world.solids() {
            let super::world::Solid::Polygon(pts) = s;
            chart
                .draw_series(std::iter::once(Polygon::new(
                    pts.iter().map(|p| (p.x, p.y)).collect::<Vec<_>>(),
                    obstacle.filled(),
                )))
                .map_err(err)?;
        }
        let disc = |c: &Circle, style: ShapeStyle, n: usize| {
            Polygon::new(
                (0..n)
                    .map(|k| {
                        let p = c.center
                            + Vec2::from_angle(k as f64 * std::f64::consts::TAU / n as f64)
                                * c.radius;
                        (p.x, p.y)
                    })
                    .collect::<Vec<_>>(),
                style,
            )
        };
        chart
            .draw_series(
                self.world
                    .circles()
                    .iter()
                    .map(|c| disc(c, obstacle.filled(), 48)),
            )
            .map_err(err)?;
        if self.world.raster().is_none() {
            chart
                .draw_series(self.world.segments().iter().map(|s| {
                    PathElement::new(
                        vec![(s.a.x, s.a.y), (s.b.x, s.b.y)],
                        obstacle.stroke_width(3),
                    )
                }))
                .map_err(err)?;
        }
        // Named places under everything that moves.
        for (i, r) in self.regions.iter().enumerate() {
            let color = region_color(&r.name, i);
            let outline: Vec<(f64, f64)> = match &r.shape {
                RegionShape::Circle { center, radius } => (0..48)
                    .map(|k| {
                        let p = *center
                            + Vec2::from_angle(k as f64 * std::f64::consts::TAU / 48.0) * *radius;
                        (p.x, p.y)
                    })
                    .collect(),
                RegionShape::Polygon { points } => points.iter().map(|p| (p.x, p.y)).collect(),
            };
            let mut closed = outline.clone();
            closed.extend(outline.first().copied());
            chart
                .draw_series(std::iter::once(Polygon::new(
                    outline,
                    color.mix(0.22).filled(),
                )))
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    closed,
                    color.mix(0.8).stroke_width(1),
                )))
                .map_err(err)?;
            let c = r.center();
            chart
                .draw_series(std::iter::once(Text::new(
                    r.name.clone(),
                    (c.x, c.y),
                    (FONT_FAMILY, 12)
                        .into_font()
                        .color(&RGBColor(20, 20, 20))
                        .pos(plotters::style::text_anchor::Pos::new(
                            plotters::style::text_anchor::HPos::Center,
                            plotters::style::text_anchor::VPos::Center,
                        )),
                )))
                .map_err(err)?;
        }
        // Faint dots, e.g. the evaluation pairs.
        chart
            .draw_series(self.dots.iter().map(|(p, (r, g, bl))| {
                disc(
                    &Circle::new(*p, 1.6 * px),
                    RGBColor(*r, *g, *bl).mix(0.45).filled(),
                    8,
                )
            }))
            .map_err(err)?;
        chart
            .draw_series(
                self.movers
                    .iter()
                    .map(|c| disc(c, RGBColor(140, 70, 170).filled(), 32)),
            )
            .map_err(err)?;
        // Beams under the tracks.
        if let Some(p) = self.robot {
            let o = Vec2::new(p.x, p.y);
            let beam = RGBColor(255, 140, 40);
            chart
                .draw_series(self.beams.iter().map(|(a, r)| {
                    let e = o + Vec2::from_angle(p.theta + a) * *r;
                    PathElement::new(vec![(o.x, o.y), (e.x, e.y)], beam.mix(0.6).stroke_width(1))
                }))
                .map_err(err)?;
            chart
                .draw_series(self.beams.iter().map(|(a, r)| {
                    let e = o + Vec2::from_angle(p.theta + a) * *r;
                    disc(&Circle::new(e, 2.5 * px), beam.filled(), 8)
                }))
                .map_err(err)?;
        }
        for t in &self.tracks {
            let color = RGBColor(t.color.0, t.color.1, t.color.2);
            if let (Some(g), Some(s)) = (t.target, t.poses.first()) {
                // The straight line a greedy driver would take, faint.
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(s.x, s.y), (g.x, g.y)],
                        color.mix(0.35).stroke_width(1),
                    )))
                    .map_err(err)?;
            }
            if let Some(g) = t.target {
                let red = RGBColor(220, 40, 40);
                chart
                    .draw_series([
                        disc(
                            &Circle::new(g, self.target_radius),
                            red.mix(0.25).filled(),
                            40,
                        ),
                        disc(&Circle::new(g, 4.0 * px), red.filled(), 12),
                    ])
                    .map_err(err)?;
            }
            if t.states.len() == t.poses.len() && !t.states.is_empty() {
                // One run of poses per automaton state, each joined to the next run.
                let mut seen: Vec<u32> = Vec::new();
                let mut start = 0;
                while start < t.poses.len() {
                    let q = t.states[start];
                    let mut end = start;
                    while end + 1 < t.poses.len() && t.states[end + 1] == q {
                        end += 1;
                    }
                    let (r, g, bl) = state_color(q);
                    let c = RGBColor(r, g, bl);
                    let last = (end + 1).min(t.poses.len() - 1);
                    let series = chart
                        .draw_series(std::iter::once(PathElement::new(
                            t.poses[start..=last]
                                .iter()
                                .map(|p| (p.x, p.y))
                                .collect::<Vec<_>>(),
                            c.stroke_width(3),
                        )))
                        .map_err(err)?;
                    if !seen.contains(&q) {
                        seen.push(q);
                        series
                            .label(format!("automaton state {q}"))
                            .legend(move |(x, y)| {
                                PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(3))
                            });
                    }
                    start = end + 1;
                }
                chart
                    .configure_series_labels()
                    .label_font((FONT_FAMILY, 11))
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .position(SeriesLabelPosition::UpperRight)
                    .draw()
                    .map_err(err)?;
            } else {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        t.poses.iter().map(|p| (p.x, p.y)).collect::<Vec<_>>(),
                        color.stroke_width(2),
                    )))
                    .map_err(err)?;
            }
            if let Some(s) = t.poses.first() {
                chart
                    .draw_series(std::iter::once(disc(
                        &Circle::new(Vec2::new(s.x, s.y), 4.0 * px),
                        color.filled(),
                        12,
                    )))
                    .map_err(err)?;
            }
            if let (true, Some(e)) = (t.crashed, t.poses.last()) {
                let k = 6.0 * px;
                chart
                    .draw_series([
                        PathElement::new(
                            vec![(e.x - k, e.y - k), (e.x + k, e.y + k)],
                            BLACK.stroke_width(2),
                        ),
                        PathElement::new(
                            vec![(e.x - k, e.y + k), (e.x + k, e.y - k)],
                            BLACK.stroke_width(2),
                        ),
                    ])
                    .map_err(err)?;
            }
        }
        if let Some(p) = self.robot {
            let o = Vec2::new(p.x, p.y);
            let blue = RGBColor(30, 100, 220);
            let tip = o + Vec2::from_angle(p.theta) * self.robot_radius;
            chart
                .draw_series([disc(
                    &Circle::new(o, self.robot_radius),
                    blue.mix(0.35).filled(),
                    40,
                )])
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    (0..=40)
                        .map(|k| {
                            let q = o + Vec2::from_angle(k as f64 * std::f64::consts::TAU / 40.0)
                                * self.robot_radius;
                            (q.x, q.y)
                        })
                        .collect::<Vec<_>>(),
                    blue.stroke_width(2),
                )))
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(o.x, o.y), (tip.x, tip.y)],
                    blue.stroke_width(2),
                )))
                .map_err(err)?;
        }
        Ok(())
    }
}

/// Draws a recorded diffdrive episode (an `episodes.json` entry) to `path` (`.png` or
/// `.svg`): the scene's walls and discs, the trajectory, the target, and the robot with its
/// last recorded scan and moving obstacles. Solid obstacles appear as their outlines (a
/// [`Scene`](crate::replay::Scene) stores edges, not areas).
pub fn draw_replay(
    replay: &crate::replay::EpisodeReplay,
    title: &str,
    path: &Path,
) -> Result<(), RenderError> {
    let world = scene_world(&replay.scene);
    draw_replay_on(&world, &[], replay, title, path)
}

/// The named places a recorded scene carries (damaged entries left out).
fn scene_regions(sc: &crate::replay::Scene) -> Vec<Region> {
    sc.regions.iter().filter_map(Region::from_scene).collect()
}

/// A recorded (or ongoing) diffdrive episode drawn as [`draw_replay`] draws it, into an RGB
/// buffer: `(width, height, pixels)`, row-major, three bytes a pixel.
pub fn replay_rgb(
    replay: &crate::replay::EpisodeReplay,
    title: &str,
) -> Result<(u32, u32, Vec<u8>), RenderError> {
    let world = scene_world(&replay.scene);
    replay_picture(&world, replay, title).rgb()
}

/// The world of a recorded scene (solid obstacles as their outlines).
fn scene_world(sc: &crate::replay::Scene) -> World {
    use super::geometry::{Aabb, Segment};
    let mut b = super::world::WorldBuilder::new().bounds(Aabb::new(
        Vec2::new(sc.bounds[0], sc.bounds[1]),
        Vec2::new(sc.bounds[2], sc.bounds[3]),
    ));
    for s in &sc.segments {
        b = b.segment(Segment::new(Vec2::new(s[0], s[1]), Vec2::new(s[2], s[3])));
    }
    for c in &sc.circles {
        b = b.circle(Circle::new(Vec2::new(c[0], c[1]), c[2]));
    }
    b.build()
}

/// Draws a recorded diffdrive episode like [`draw_replay`], on the given world (e.g. the
/// map it was recorded on, so solid obstacles are drawn filled) with the map's named places
/// (`regions`, drawn with their names; when empty, those the scene records, if any). When
/// the steps carry automaton states
/// (a mission), the trajectory is coloured by the first goal's state, with a legend.
pub fn draw_replay_on(
    world: &World,
    regions: &[Region],
    replay: &crate::replay::EpisodeReplay,
    title: &str,
    path: &Path,
) -> Result<(), RenderError> {
    draw_replay_noted(world, regions, replay, title, "", path)
}

/// [`draw_replay_on`] with `extra` appended to the note under the map (for what one
/// episode does not show, such as the rate over all of them).
pub fn draw_replay_noted(
    world: &World,
    regions: &[Region],
    replay: &crate::replay::EpisodeReplay,
    title: &str,
    extra: &str,
    path: &Path,
) -> Result<(), RenderError> {
    let mut pic = replay_picture(world, replay, title);
    if !regions.is_empty() {
        pic.regions = regions.to_vec();
    }
    pic.note.push_str(extra);
    pic.write(path)
}

/// The picture [`draw_replay_on`] draws.
fn replay_picture<'a>(
    world: &'a World,
    replay: &crate::replay::EpisodeReplay,
    title: &str,
) -> Picture<'a> {
    let sc = &replay.scene;
    let mut pic = Picture::new(world, title);
    pic.robot_radius = sc.robot_radius;
    pic.regions = scene_regions(sc);
    let size = world.bounds().size();
    pic.pixels_per_metre = 640.0 / size.x.max(size.y).max(1e-9);
    let last = replay.steps.last();
    let target = replay
        .steps
        .iter()
        .find_map(|s| s.snapshot.as_ref().and_then(|n| n.target))
        .map(|t| Vec2::new(t[0], t[1]));
    // In a mission the target is unused (the environment still samples one): not drawn.
    let mission = replay.steps.iter().any(|s| !s.automata.is_empty());
    pic.tracks.push(Track {
        poses: replay.steps.iter().map(|s| s.pose).collect(),
        target: if mission { None } else { target },
        color: (30, 100, 220),
        crashed: replay.ends_with("collision"),
        states: if mission {
            replay
                .steps
                .iter()
                .map(|s| s.automata.first().copied().unwrap_or(0))
                .collect()
        } else {
            Vec::new()
        },
    });
    if let Some(s) = last {
        pic.robot = Some(s.pose);
        if let Some(n) = &s.snapshot {
            pic.beams = n.beam_pairs(sc);
            pic.movers = n
                .moving
                .iter()
                .map(|m| Circle::new(Vec2::new(m[0], m[1]), m[2]))
                .collect();
        }
    }
    pic.note = format!(
        "{} steps, return {:.1}{}",
        replay.steps.len().saturating_sub(1),
        replay.ret,
        match replay.success {
            Some(true) if mission => ", mission accomplished",
            Some(false) if mission => ", mission not accomplished",
            Some(true) => ", reached the target",
            Some(false) => ", target not reached",
            None => "",
        }
    );
    pic
}
