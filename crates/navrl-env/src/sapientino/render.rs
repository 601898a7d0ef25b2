//! Pictures of Sapientino maps: walls, coloured cells, a trajectory and its beeps, numbered in
//! order. PNG or SVG, chosen by the file extension; files are written atomically with the
//! bundled font (see [`crate::render`]).

use super::map::{Cell, SapientinoMap};
use crate::Pose;
use crate::render::{FONT_FAMILY, ImageFormat, register_fonts, write_atomically};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Why a picture could not be made.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The file could not be written, or its extension is not `.png` / `.svg`.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// The drawing backend failed.
    #[error("drawing {path}: {message}")]
    Draw {
        /// The picture's path.
        path: String,
        /// The backend's message.
        message: String,
    },
    /// A beep index points past the end of the trajectory.
    #[error("beep {beep} refers to pose {index}, but the trajectory has {len} poses")]
    BadBeep {
        /// Which beep (from 1).
        beep: usize,
        /// The pose index it names.
        index: usize,
        /// The number of poses.
        len: usize,
    },
}

/// Pixels per cell side.
const CELL: i32 = 72;
/// Margin around the grid, in pixels.
const MARGIN: i32 = 16;
/// Height of the title band, in pixels.
const TITLE: i32 = 30;

/// Draws the map alone to `path` (`.png` or `.svg`).
pub fn render_map(map: &SapientinoMap, path: &Path) -> Result<(), RenderError> {
    render_trajectory(map, &[], &[], None, path)
}

/// Draws `map` with the trajectory `poses` (map coordinates, θ in radians as in
/// [`crate::Info::pose`]) and the beeps at the pose indices `beeps` (the pose *after* each
/// beeping step), numbered 1, 2, … in order, to `path` (`.png` or `.svg`). The start is a
/// hollow circle, the end an arrow along the final heading. `title` goes above the grid.
///
/// ```no_run
/// use navrl_env::Pose;
/// use navrl_env::sapientino::{SapientinoMap, render_trajectory};
/// let map = SapientinoMap::builtin("report-map1").unwrap();
/// let poses = [Pose { x: 0.0, y: 0.0, theta: 0.0 }, Pose { x: 0.0, y: 2.0, theta: 0.0 }];
/// render_trajectory(&map, &poses, &[1], Some("red"), "episode.png".as_ref()).unwrap();
/// ```
pub fn render_trajectory(
    map: &SapientinoMap,
    poses: &[Pose],
    beeps: &[usize],
    title: Option<&str>,
    path: &Path,
) -> Result<(), RenderError> {
    if let Some((k, &index)) = beeps.iter().enumerate().find(|(_, i)| **i >= poses.len()) {
        return Err(RenderError::BadBeep {
            beep: k + 1,
            index,
            len: poses.len(),
        });
    }
    let format = ImageFormat::from_path(path)?;
    register_fonts();
    let top = if title.is_some() { TITLE } else { 0 };
    let w = (map.cols() as i32 * CELL + 2 * MARGIN) as u32;
    let h = (map.rows() as i32 * CELL + 2 * MARGIN + top) as u32;
    let draw_err = |e: String| RenderError::Draw {
        path: path.display().to_string(),
        message: e,
    };
    write_atomically(path, |tmp| match format {
        ImageFormat::Png => {
            let root = BitMapBackend::new(tmp, (w, h)).into_drawing_area();
            draw(&root, map, poses, beeps, title, top).map_err(draw_err)?;
            root.present().map_err(|e| draw_err(e.to_string()))
        }
        ImageFormat::Svg => {
            let root = SVGBackend::new(tmp, (w, h)).into_drawing_area();
            draw(&root, map, poses, beeps, title, top).map_err(draw_err)?;
            root.present().map_err(|e| draw_err(e.to_string()))
        }
    })
}

/// Draws what [`render_trajectory`] draws into an RGB buffer instead of a file: returns
/// `(width, height, pixels)`, the pixels row-major, three bytes each (what a Gymnasium
/// `render_mode="rgb_array"` returns).
pub fn trajectory_rgb(
    map: &SapientinoMap,
    poses: &[Pose],
    beeps: &[usize],
    title: Option<&str>,
) -> Result<(u32, u32, Vec<u8>), RenderError> {
    if let Some((k, &index)) = beeps.iter().enumerate().find(|(_, i)| **i >= poses.len()) {
        return Err(RenderError::BadBeep {
            beep: k + 1,
            index,
            len: poses.len(),
        });
    }
    register_fonts();
    let top = if title.is_some() { TITLE } else { 0 };
    let w = (map.cols() as i32 * CELL + 2 * MARGIN) as u32;
    let h = (map.rows() as i32 * CELL + 2 * MARGIN + top) as u32;
    let mut pixels = vec![0u8; w as usize * h as usize * 3];
    {
        let draw_err = |e: String| RenderError::Draw {
            path: "an RGB buffer".into(),
            message: e,
        };
        let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        draw(&root, map, poses, beeps, title, top).map_err(draw_err)?;
        root.present().map_err(|e| draw_err(e.to_string()))?;
    }
    Ok((w, h, pixels))
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    map: &SapientinoMap,
    poses: &[Pose],
    beeps: &[usize],
    title: Option<&str>,
    top: i32,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    if let Some(t) = title {
        let style = TextStyle::from((FONT_FAMILY, 20).into_font())
            .color(&BLACK)
            .pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Left,
                plotters::style::text_anchor::VPos::Center,
            ));
        root.draw_text(t, &style, (MARGIN, MARGIN / 2 + TITLE / 2))
            .map_err(e)?;
    }
    // Map coordinates (cell centres at integers) to pixels.
    let px = |x: f64, y: f64| -> (i32, i32) {
        (
            MARGIN + ((x + 0.5) * f64::from(CELL)).round() as i32,
            MARGIN + top + ((y + 0.5) * f64::from(CELL)).round() as i32,
        )
    };
    let wall = RGBColor(60, 60, 60);
    let blank = RGBColor(245, 245, 240);
    let line = RGBColor(200, 200, 200);
    for row in 0..map.rows() {
        for col in 0..map.cols() {
            let (x0, y0) = px(col as f64 - 0.5, row as f64 - 0.5);
            let fill = match map.cell(col, row) {
                Cell::Blank => blank,
                Cell::Wall => wall,
                Cell::Colour(c) => {
                    let (r, g, b) = c.rgb();
                    RGBColor(r, g, b)
                }
            };
            root.draw(&Rectangle::new(
                [(x0, y0), (x0 + CELL, y0 + CELL)],
                fill.filled(),
            ))
            .map_err(e)?;
            root.draw(&Rectangle::new(
                [(x0, y0), (x0 + CELL, y0 + CELL)],
                line.stroke_width(1),
            ))
            .map_err(e)?;
        }
    }
    let (gx0, gy0) = px(-0.5, -0.5);
    let (gx1, gy1) = px(map.cols() as f64 - 0.5, map.rows() as f64 - 0.5);
    root.draw(&Rectangle::new(
        [(gx0, gy0), (gx1, gy1)],
        BLACK.stroke_width(2),
    ))
    .map_err(e)?;

    let path_colour = RGBColor(20, 20, 20);
    if let Some(first) = poses.first() {
        let points: Vec<(i32, i32)> = poses.iter().map(|p| px(p.x, p.y)).collect();
        root.draw(&PathElement::new(points, path_colour.stroke_width(2)))
            .map_err(e)?;
        root.draw(&Circle::new(
            px(first.x, first.y),
            10,
            path_colour.stroke_width(2),
        ))
        .map_err(e)?;
        let last = poses[poses.len() - 1];
        let (ex, ey) = px(last.x, last.y);
        // An arrow along the final heading (θ counter-clockwise as drawn: y flips).
        let (s, c) = last.theta.sin_cos();
        let len = f64::from(CELL) * 0.35;
        let tip = (ex + (c * len) as i32, ey - (s * len) as i32);
        root.draw(&PathElement::new(
            vec![(ex, ey), tip],
            path_colour.stroke_width(3),
        ))
        .map_err(e)?;
        let wing = |a: f64| {
            let (ws, wc) = (last.theta + a).sin_cos();
            (
                tip.0 - (wc * len * 0.4) as i32,
                tip.1 + (ws * len * 0.4) as i32,
            )
        };
        root.draw(&Polygon::new(
            vec![tip, wing(0.5), wing(-0.5)],
            path_colour.filled(),
        ))
        .map_err(e)?;
    }
    let badge = TextStyle::from((FONT_FAMILY, 19).into_font().style(FontStyle::Bold))
        .color(&BLACK)
        .pos(plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Center,
            plotters::style::text_anchor::VPos::Center,
        ));
    for (k, &i) in beeps.iter().enumerate() {
        let p = poses[i];
        // Beeps near an earlier one go on a ring around it, so that their numbers stay
        // readable; badges are kept inside the grid.
        let crowd = beeps[..k]
            .iter()
            .filter(|&&j| (poses[j].x - p.x).abs() < 0.3 && (poses[j].y - p.y).abs() < 0.3)
            .count();
        let (cx, cy) = px(p.x, p.y);
        let (ox, oy) = if crowd == 0 {
            (0, 0)
        } else {
            let ring = 1 + (crowd - 1) / 6;
            let angle = (crowd - 1) as f64 * std::f64::consts::PI / 3.0 + ring as f64 * 0.5;
            let r = 26.0 * ring as f64;
            ((r * angle.cos()) as i32, (r * angle.sin()) as i32)
        };
        let centre = (
            (cx + ox).clamp(gx0 + 13, gx1 - 13),
            (cy + oy).clamp(gy0 + 13, gy1 - 13),
        );
        root.draw(&Circle::new(centre, 13, WHITE.filled()))
            .map_err(e)?;
        root.draw(&Circle::new(centre, 13, BLACK.stroke_width(2)))
            .map_err(e)?;
        root.draw_text(&(k + 1).to_string(), &badge, centre)
            .map_err(e)?;
    }
    Ok(())
}
