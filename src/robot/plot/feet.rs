//! The feet: the gait diagram (each foot's contact phases as bars against time) and the CoP in
//! the stance foot's frame over that foot's sole.

use plotters::prelude::*;

use super::data::{MAX_POINTS, stance_cops};
use super::panel::{Area, Axis, FALL, err};
use crate::robot::record::Recording;

/// The colour of foot `k`: left blue and right orange on a two-footed robot, as in the lines.
pub fn foot_color(k: usize) -> RGBColor {
    match k {
        0 => RGBColor(31, 119, 180),
        1 => RGBColor(230, 110, 10),
        k => {
            let c = Palette99::pick(k + 2).to_rgba();
            RGBColor(c.0, c.1, c.2)
        }
    }
}

/// What to call foot `name` in a legend.
pub fn foot_label(name: &str) -> String {
    match name.to_ascii_lowercase().as_str() {
        "l" | "left" => "left foot".into(),
        "r" | "right" => "right foot".into(),
        _ => format!("foot `{name}`"),
    }
}

/// The gait diagram's legend.
pub const GAIT_NOTES: [&str; 2] = ["bar: foot in contact", "(a pad above 0.05 N)"];

/// The gait diagram: one row per foot, a bar wherever it touches the ground.
pub fn draw_gait(area: &Area, rec: &Recording, axis: Axis, legend_w: u32) -> Result<(), String> {
    let (w, _) = area.dim_in_pixel();
    let (chart_area, legend_area) = area.split_horizontally(w.saturating_sub(legend_w));
    let (t0, t1) = axis.range;
    let n = rec.feet.len().max(1);
    let mut chart = ChartBuilder::on(&chart_area)
        .caption("Gait diagram: when each foot is on the ground", ("sans-serif", 20))
        .margin(8)
        .margin_right(16)
        .x_label_area_size(40)
        .y_label_area_size(72)
        .build_cartesian_2d(t0..t1, 0.0..n as f64)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("foot")
        .disable_y_mesh()
        .y_labels(0)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 16))
        .light_line_style(RGBColor(238, 238, 238))
        .draw()
        .map_err(err)?;
    // Feet top to bottom in model order: the first foot's row is the top one.
    for (k, foot) in rec.feet.iter().enumerate() {
        let row = (n - 1 - k) as f64;
        let mut start: Option<f64> = None;
        let mut bars = Vec::new();
        let frames = rec.frames.iter().filter(|f| f.t.is_finite() && f.t >= t0 && f.t <= t1);
        let mut last_t = t0;
        for f in frames {
            let on = f.touching.get(k).copied().unwrap_or(false);
            match (on, start) {
                (true, None) => start = Some(f.t),
                (false, Some(s)) => {
                    bars.push((s, f.t));
                    start = None;
                }
                _ => {}
            }
            last_t = f.t;
        }
        if let Some(s) = start {
            bars.push((s, last_t));
        }
        let style = foot_color(k).filled();
        chart
            .draw_series(bars.into_iter().map(|(a, b)| Rectangle::new([(a, row + 0.15), (b, row + 0.6)], style)))
            .map_err(err)?;
        let font = ("sans-serif", 15).into_font().color(&RGBColor(40, 40, 40));
        chart.draw_series(std::iter::once(Text::new(foot_label(&foot.name), (t0, row + 0.95), font))).map_err(err)?;
    }
    if let Some(tf) = axis.fall.filter(|t| *t >= t0 && *t <= t1) {
        chart
            .draw_series(DashedLineSeries::new([(tf, 0.0), (tf, n as f64)], 6, 4, FALL.stroke_width(2)))
            .map_err(err)?;
    }
    let style = ("sans-serif", 15).into_font().color(&RGBColor(90, 90, 90));
    legend_area.draw(&Text::new(GAIT_NOTES[0], (4, 34), style.clone())).map_err(err)?;
    legend_area.draw(&Text::new(GAIT_NOTES[1], (4, 51), style)).map_err(err)?;
    Ok(())
}

/// The CoP in the stance foot's frame (cm) over the soles' outlines, seen from above: x forward,
/// y to the left. Each point is coloured by the foot it stands on.
pub fn draw_cop_xy(area: &Area, rec: &Recording, (t0, t1): (f64, f64)) -> Result<(), String> {
    let cm = 100.0;
    let soles = rec.feet.iter().flat_map(|f| f.sole.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for p in soles {
        x0 = x0.min(p[0] * cm);
        x1 = x1.max(p[0] * cm);
        y0 = y0.min(p[1] * cm);
        y1 = y1.max(p[1] * cm);
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (-5.0, 5.0, -3.0, 3.0);
    }
    let mut points: Vec<Vec<(f64, f64)>> = vec![Vec::new(); rec.feet.len()];
    for (f, c) in rec.frames.iter().zip(stance_cops(rec)) {
        if f.t >= t0
            && f.t <= t1
            && let Some((foot, [x, y])) = c
            && let Some(v) = points.get_mut(foot)
        {
            v.push((x * cm, y * cm));
        }
    }
    // Room for a CoP outside the sole, within reason: a point far outside is clamped to the
    // frame's edge, where it still shows that the foot was tipping.
    let (mx, my) = (0.35 * (x1 - x0).max(1.0), 0.35 * (y1 - y0).max(1.0));
    let (xr, yr) = ((x0 - mx, x1 + mx), (y0 - my, y1 + my));
    // Equal scales on both axes: the sole keeps its shape.
    let (w, h) = area.dim_in_pixel();
    let (pw, ph) = (w.saturating_sub(90).max(10) as f64, h.saturating_sub(110).max(10) as f64);
    let (sx, sy) = ((xr.1 - xr.0) / pw, (yr.1 - yr.0) / ph);
    let s = sx.max(sy);
    let (cx, cy) = ((xr.0 + xr.1) / 2.0, (yr.0 + yr.1) / 2.0);
    let (xr, yr) = ((cx - s * pw / 2.0, cx + s * pw / 2.0), (cy - s * ph / 2.0, cy + s * ph / 2.0));
    // Seen from above with x forward up the page and y to the left: plot (−y, x).
    let mut chart = ChartBuilder::on(area)
        .caption("CoP on the stance sole (from above)", ("sans-serif", 20))
        .margin(8)
        .margin_right(16)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(-yr.1..-yr.0, xr.0..xr.1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("to the right (cm)")
        .y_desc("forward (cm)")
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 16))
        .light_line_style(RGBColor(238, 238, 238))
        .draw()
        .map_err(err)?;
    for (k, foot) in rec.feet.iter().enumerate() {
        let mut outline: Vec<(f64, f64)> = foot.sole.iter().map(|p| (-p[1] * cm, p[0] * cm)).collect();
        if let Some(&first) = outline.first() {
            outline.push(first);
        }
        chart.draw_series(std::iter::once(PathElement::new(outline, foot_color(k).stroke_width(2)))).map_err(err)?;
    }
    for (k, pts) in points.iter().enumerate() {
        let step = pts.len().div_ceil(MAX_POINTS / 2).max(1);
        let color = foot_color(k).mix(0.5).filled();
        let clamp = |(x, y): (f64, f64)| (-y.clamp(yr.0, yr.1), x.clamp(xr.0, xr.1));
        chart.draw_series(pts.iter().step_by(step).map(|&p| Circle::new(clamp(p), 2, color))).map_err(err)?;
    }
    Ok(())
}
