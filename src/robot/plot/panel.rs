//! One time-series panel: a chart with labelled axes on the left and a legend of full names on
//! the right, the detail window shaded and the fall marked.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::chart::{range, segments};

/// The drawing area type of the SVG back-end.
pub type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// Legend row height (px).
pub const ROW: u32 = 17;
/// Legend font size (px).
pub const LEGEND_FONT: u32 = 15;
/// Height of the caption and the axes around a chart (px): what a panel needs besides its plot.
pub const CHROME: u32 = 90;

/// One line of a panel.
pub struct Line {
    /// Legend text (`None`: not in the legend, e.g. the goal partner of a measured line).
    pub name: Option<String>,
    /// Points; `None` is a gap.
    pub points: Vec<(f64, Option<f64>)>,
    /// Colour.
    pub color: RGBColor,
    /// Drawn dashed (goals, reference lines).
    pub dashed: bool,
    /// Drawn bold (a trend over a band of fast oscillation).
    pub bold: bool,
}

/// A time-series panel.
pub struct TimePanel {
    /// Caption.
    pub title: String,
    /// The y axis' description, with its unit.
    pub y_desc: String,
    /// The lines.
    pub lines: Vec<Line>,
    /// Extra legend rows that explain the line styles (e.g. "dashed: goal").
    pub notes: Vec<String>,
    /// Shown when no line has a finite point.
    pub empty_note: String,
}

/// Where and how the time axis is drawn, shared by every panel of a page.
#[derive(Clone, Copy, Debug)]
pub struct Axis {
    /// The time range shown (s).
    pub range: (f64, f64),
    /// The fall, if in range (s).
    pub fall: Option<f64>,
    /// A part to shade (the detail window on a whole-run panel).
    pub shade: Option<(f64, f64)>,
}

/// Legend rows a panel needs.
pub fn legend_rows(p: &TimePanel) -> usize {
    p.lines.iter().filter(|l| l.name.is_some()).count() + p.notes.len()
}

/// A panel's height for its legend: never fewer rows than the legend has, so no name is cut.
pub fn height_for(rows: usize, min: u32) -> u32 {
    min.max(CHROME + ROW * rows as u32)
}

/// The style of a fall marker and of the "fell" label.
pub const FALL: RGBColor = RGBColor(200, 30, 30);

/// Draws `p` on `area`: chart on the left, legend in the last `legend_w` pixels.
pub fn draw(area: &Area, p: &TimePanel, axis: Axis, legend_w: u32) -> Result<(), String> {
    let (w, h) = area.dim_in_pixel();
    let (chart_area, legend_area) = area.split_horizontally(w.saturating_sub(legend_w));
    let (t0, t1) = axis.range;
    let inside = |t: f64| t.is_finite() && t >= t0 && t <= t1;
    let values = p.lines.iter().flat_map(|l| l.points.iter()).filter(|(t, _)| inside(*t)).filter_map(|&(_, v)| v);
    let (y0, y1) = range(values);
    let mut chart = ChartBuilder::on(&chart_area)
        .caption(&p.title, ("sans-serif", 20))
        .margin(8)
        .margin_right(16)
        .x_label_area_size(40)
        .y_label_area_size(72)
        .build_cartesian_2d(t0..t1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc(p.y_desc.as_str())
        // About one label every 36 px: plotters' default of 10 crowds a short strip.
        .y_labels((h.saturating_sub(CHROME) / 36).clamp(3, 10) as usize)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 16))
        .light_line_style(RGBColor(238, 238, 238))
        .draw()
        .map_err(err)?;
    if let Some((a, b)) = axis.shade {
        let style = RGBColor(255, 214, 102).mix(0.25).filled();
        chart.draw_series(std::iter::once(Rectangle::new([(a.max(t0), y0), (b.min(t1), y1)], style))).map_err(err)?;
    }
    let mut any = false;
    for line in &p.lines {
        for seg in segments(super::data::thin(&line.points, axis.range)) {
            any = true;
            if line.dashed {
                let style = line.color.stroke_width(1);
                chart.draw_series(DashedLineSeries::new(seg, 5, 4, style)).map_err(err)?;
            } else {
                let width = if line.bold { 3 } else { 1 };
                chart.draw_series(LineSeries::new(seg, line.color.stroke_width(width))).map_err(err)?;
            }
        }
    }
    if let Some(tf) = axis.fall.filter(|t| inside(*t)) {
        let style = FALL.stroke_width(2);
        chart.draw_series(DashedLineSeries::new([(tf, y0), (tf, y1)], 6, 4, style)).map_err(err)?;
        let font = ("sans-serif", 15).into_font().color(&FALL);
        chart.draw_series(std::iter::once(Text::new(" fell", (tf, y1), font))).map_err(err)?;
    }
    if !any && !p.empty_note.is_empty() {
        let (cw, ch) = chart_area.dim_in_pixel();
        let style = ("sans-serif", 15).into_font().color(&RGBColor(110, 110, 110));
        let at = (cw as i32 / 2 - 4 * p.empty_note.len() as i32, ch as i32 / 2);
        chart_area.draw(&Text::new(p.empty_note.as_str(), at, style)).map_err(err)?;
    }
    draw_legend(&legend_area, p)
}

/// The legend: one row per named line, full names, then the notes.
fn draw_legend(area: &Area, p: &TimePanel) -> Result<(), String> {
    let top = 34;
    let mut row = 0;
    for line in &p.lines {
        let Some(name) = &line.name else { continue };
        let y = top + (row * ROW) as i32;
        let sample = vec![(4, y + 7), (26, y + 7)];
        area.draw(&PathElement::new(sample, line.color.stroke_width(2))).map_err(err)?;
        area.draw(&Text::new(name.as_str(), (32, y), ("sans-serif", LEGEND_FONT))).map_err(err)?;
        row += 1;
    }
    for note in &p.notes {
        let y = top + (row * ROW) as i32;
        let style = ("sans-serif", LEGEND_FONT).into_font().color(&RGBColor(90, 90, 90));
        area.draw(&Text::new(note.as_str(), (4, y), style)).map_err(err)?;
        row += 1;
    }
    Ok(())
}

/// A drawing error as the plot's error text.
pub fn err(e: impl std::fmt::Display) -> String {
    format!("cannot draw the plot: {e}")
}

/// The estimated width (px) of `text` at the legend's font: plotters' SVG back-end writes `<text>`
/// and leaves the glyphs to the viewer, so this is generous (0.62 em a character).
pub fn text_width(text: &str) -> u32 {
    (text.chars().count() as f64 * LEGEND_FONT as f64 * 0.62).ceil() as u32
}
