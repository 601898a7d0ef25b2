//! Training plots with `plotters`: return, episode length and success rate per episode.
//!
//! Each chart shows the raw per-episode values faintly (not for success, a 0/1 series) and
//! their moving average (over the config's `plot_window` episodes) boldly, with the periodic
//! greedy evaluations as points. Text uses the bundled DejaVu Sans
//! ([`navrl_env::render::register_fonts`]); files are written atomically.

use crate::config::PlotFormat;
use crate::metrics::{EpisodeRow, EvalRow};
use navrl_env::render::{FONT_FAMILY, register_fonts, write_atomically};
use plotters::coord::{CoordTranslate, Shift};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// Moving average of `v` over the last `w` values (shorter at the start).
pub fn moving_average(v: &[f64], w: usize) -> Vec<f64> {
    let w = w.max(1);
    let mut out = Vec::with_capacity(v.len());
    let mut sum = 0.0;
    for i in 0..v.len() {
        sum += v[i];
        if i >= w {
            sum -= v[i - w];
        }
        out.push(sum / (i + 1).min(w) as f64);
    }
    out
}

/// Draws `chart`'s series legend in the style of every navrl chart: the bundled font at
/// `font_size`, on white of opacity `opacity`, with a black border, at `position`.
pub fn draw_legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    font_size: u32,
    opacity: f64,
    position: SeriesLabelPosition,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .label_font((FONT_FAMILY, font_size))
        .background_style(WHITE.mix(opacity))
        .border_style(BLACK)
        .position(position)
        .draw()
}

/// A legend entry for a line series: a 16-pixel stroke in `color`.
pub fn line_legend(color: RGBColor) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color)
}

struct Series<'a> {
    title: &'a str,
    y_label: &'a str,
    values: Vec<f64>,
    /// Extra points `(episode, value)` drawn as circles.
    points: Vec<(f64, f64)>,
    fixed_range: Option<(f64, f64)>,
    /// Draw the raw values too (not for 0/1 series, where they are noise).
    raw: bool,
    /// Where the legend goes (the corner the curve usually leaves empty).
    legend: SeriesLabelPosition,
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    s: &Series<'_>,
    window: usize,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let n = s.values.len().max(1) as f64;
    let avg = moving_average(&s.values, window);
    let (lo, hi) = s.fixed_range.unwrap_or_else(|| {
        let lo = s.values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = s.values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !lo.is_finite() || !hi.is_finite() {
            (0.0, 1.0)
        } else if hi - lo < 1e-9 {
            (lo - 0.5, hi + 0.5)
        } else {
            let pad = 0.05 * (hi - lo);
            (lo - pad, hi + pad)
        }
    });
    let mut chart = ChartBuilder::on(root)
        .caption(s.title, (FONT_FAMILY, 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..n.max(2.0), lo..hi)?;
    chart
        .configure_mesh()
        .x_label_formatter(&|x| format!("{x:.0}"))
        .x_desc("episode")
        .y_desc(s.y_label)
        .label_style((FONT_FAMILY, 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    if s.raw {
        let faint = RGBColor(150, 180, 220);
        chart.draw_series(LineSeries::new(
            s.values
                .iter()
                .enumerate()
                .map(|(i, v)| (i as f64 + 1.0, *v)),
            faint.stroke_width(1),
        ))?;
    }
    chart
        .draw_series(LineSeries::new(
            avg.iter().enumerate().map(|(i, v)| (i as f64 + 1.0, *v)),
            RGBColor(20, 60, 160).stroke_width(2),
        ))?
        .label(format!("moving average ({window})"))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RGBColor(20, 60, 160)));
    if !s.points.is_empty() {
        chart
            .draw_series(
                s.points
                    .iter()
                    .map(|p| Circle::new(*p, 4, RGBColor(200, 60, 30).filled())),
            )?
            .label("greedy evaluation")
            .legend(|(x, y)| Circle::new((x + 10, y), 4, RGBColor(200, 60, 30).filled()));
    }
    draw_legend(&mut chart, 14, 0.8, s.legend.clone())?;
    root.present()?;
    Ok(())
}

fn write_chart(path: &Path, s: &Series<'_>, window: usize) -> DrawResult {
    let svg = path.extension().is_some_and(|e| e == "svg");
    write_atomically(path, |tmp| -> DrawResult {
        if svg {
            let root = SVGBackend::new(tmp, (800, 450)).into_drawing_area();
            draw(&root, s, window)
        } else {
            let root = BitMapBackend::new(tmp, (800, 450)).into_drawing_area();
            draw(&root, s, window)
        }
    })
}

/// Draws `return`, `length` and `success` charts into `dir` in each format; returns the
/// files written.
pub fn write_training_plots(
    dir: &Path,
    rows: &[EpisodeRow],
    evals: &[EvalRow],
    window: usize,
    formats: &[PlotFormat],
) -> Result<Vec<PathBuf>, Box<dyn std::error::Error>> {
    register_fonts();
    std::fs::create_dir_all(dir)?;
    let series = [
        (
            "return",
            Series {
                title: "Return per training episode",
                y_label: "return",
                values: rows.iter().map(|r| r.ret).collect(),
                points: evals
                    .iter()
                    .map(|e| (e.episode as f64, e.mean_return))
                    .collect(),
                fixed_range: None,
                raw: true,
                legend: SeriesLabelPosition::LowerRight,
            },
        ),
        (
            "length",
            Series {
                title: "Episode length",
                y_label: "steps",
                values: rows.iter().map(|r| r.length as f64).collect(),
                points: evals
                    .iter()
                    .map(|e| (e.episode as f64, e.mean_length))
                    .collect(),
                fixed_range: None,
                raw: true,
                legend: SeriesLabelPosition::UpperRight,
            },
        ),
        (
            "success",
            Series {
                title: "Success rate",
                y_label: "success",
                values: rows
                    .iter()
                    .map(|r| if r.success == Some(true) { 1.0 } else { 0.0 })
                    .collect(),
                points: evals
                    .iter()
                    .map(|e| (e.episode as f64, e.success_rate))
                    .collect(),
                fixed_range: Some((-0.02, 1.02)),
                raw: false,
                legend: SeriesLabelPosition::LowerRight,
            },
        ),
    ];
    let mut written = Vec::new();
    for (name, s) in &series {
        for f in formats {
            let ext = match f {
                PlotFormat::Png => "png",
                PlotFormat::Svg => "svg",
            };
            let path = dir.join(format!("{name}.{ext}"));
            write_chart(&path, s, window).map_err(|e| format!("{}: {e}", path.display()))?;
            written.push(path);
        }
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moving_average_uses_shorter_windows_at_the_start() {
        assert_eq!(
            moving_average(&[1.0, 3.0, 5.0, 7.0], 2),
            vec![1.0, 2.0, 4.0, 6.0]
        );
    }

    #[test]
    fn writes_png_and_svg() {
        let dir = std::env::temp_dir().join(format!("navrl-plots-{}", std::process::id()));
        let rows: Vec<EpisodeRow> = (1..=30)
            .map(|i| EpisodeRow {
                episode: i,
                global_step: i * 10,
                ret: i as f64 / 30.0,
                length: 40 - i as usize,
                success: Some(i > 10),
                terminated: i > 10,
                automata: vec![1],
                schedules: vec![],
                wall_time_s: 0.0,
            })
            .collect();
        let evals = vec![EvalRow {
            episode: 20,
            global_step: 200,
            success_rate: 1.0,
            mean_return: 1.0,
            mean_length: 10.0,
        }];
        let files =
            write_training_plots(&dir, &rows, &evals, 5, &[PlotFormat::Png, PlotFormat::Svg])
                .unwrap();
        assert_eq!(files.len(), 6);
        let png = std::fs::read(dir.join("success.png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = std::fs::read_to_string(dir.join("return.svg")).unwrap();
        assert!(svg.contains("<svg") && svg.contains("Return per training episode"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
