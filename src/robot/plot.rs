//! A run as an SVG chart: joint angles, centre of pressure and torso attitude against time.
//!
//! plotters is built without its `ttf` feature, so there are no font files and no glyph
//! rendering; the SVG back-end does not need any: it writes `<text>` elements and leaves the glyphs
//! to whatever shows the file. Layout uses plotters' built-in estimate of text width.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::record::Recording;
use crate::chart::{LIMIT, range, segments};

/// Picture width (px).
const WIDTH: u32 = 1000;
/// Height of one of the three panels (px).
const PANEL_HEIGHT: u32 = 280;
/// Width of the legend column right of each chart (px).
const LEGEND_WIDTH: u32 = 190;
/// Values beyond this magnitude are drawn at it: nothing a robot measures gets near, and plotters'
/// axis arithmetic overflows on ranges near `f64::MAX`.
/// Legend row height (px).
const ROW: i32 = 14;

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// One line of a panel: its legend text and its points; `None` is a gap in the line.
struct Series {
    name: String,
    points: Vec<(f64, Option<f64>)>,
}

/// The run as an SVG document with three panels stacked against time (s): the joint angles (rad,
/// one line per joint), the centre of pressure x and y (m) and the torso roll and pitch
/// (degrees), each with a legend.
///
/// A recording with fewer than two frames, or whose frames do not span a positive time, has
/// nothing to plot and gives an error. Values that are not finite (and frames without a CoP) are
/// left as gaps in the lines.
pub fn to_svg(rec: &Recording) -> Result<String, String> {
    if rec.frames.len() < 2 {
        return Err(format!("the recording has {} frame(s); a plot needs at least 2", rec.frames.len()));
    }
    let times = rec.frames.iter().map(|f| f.t).filter(|t| t.is_finite());
    let (t0, t1) = times.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| (lo.min(t), hi.max(t)));
    // Both are finite unless no time is (then t0 = +inf > t1 = -inf). plotters' tick placement
    // does not terminate on spans too small for f64 to tell the ends apart, so those are refused
    // as well, like times far beyond any run.
    if t1 <= t0 || t1 - t0 < 1e-9 * t0.abs().max(t1.abs()) || t0.abs().max(t1.abs()) > LIMIT {
        return Err(format!("the recording's frames do not span a plottable time ({t0} s to {t1} s)"));
    }

    let joint_count = rec.frames.iter().map(|f| f.angles.len()).max().unwrap_or(0).max(rec.joints.len());
    let joints: Vec<Series> = (0..joint_count)
        .map(|j| Series {
            name: rec.joints.get(j).cloned().unwrap_or_else(|| format!("joint {j}")),
            points: rec.frames.iter().map(|f| (f.t, f.angles.get(j).copied())).collect(),
        })
        .collect();
    let cop: Vec<Series> = ["CoP x", "CoP y"]
        .iter()
        .enumerate()
        .map(|(k, name)| Series {
            name: (*name).to_string(),
            points: rec.frames.iter().map(|f| (f.t, f.cop.map(|c| c[k]))).collect(),
        })
        .collect();
    let attitude: Vec<Series> = ["roll", "pitch"]
        .iter()
        .enumerate()
        .map(|(k, name)| Series {
            name: (*name).to_string(),
            points: rec.frames.iter().map(|f| (f.t, Some(f.torso_rpy[k].to_degrees()))).collect(),
        })
        .collect();

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, 3 * PANEL_HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let panels = root.split_evenly((3, 1));
        let specs = [
            ("Joint angles", "angle (rad)", &joints, "no joints recorded"),
            ("Centre of pressure", "position (m)", &cop, "no centre of pressure recorded"),
            ("Torso attitude", "angle (deg)", &attitude, ""),
        ];
        for (panel, (title, y_desc, series, empty_note)) in panels.iter().zip(specs) {
            draw_panel(panel, title, y_desc, series, empty_note, (t0, t1))?;
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// One panel: the chart on the left, the legend on the right.
fn draw_panel(
    panel: &Area,
    title: &str,
    y_desc: &str,
    series: &[Series],
    empty_note: &str,
    (t0, t1): (f64, f64),
) -> Result<(), String> {
    let (chart_area, legend_area) = panel.split_horizontally(WIDTH - LEGEND_WIDTH);
    let (y0, y1) = range(series.iter().flat_map(|s| s.points.iter()).filter_map(|&(t, v)| v.filter(|_| t.is_finite())));
    let mut chart = ChartBuilder::on(&chart_area)
        .caption(title, ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(t0..t1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc(y_desc)
        .label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 13))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    let has_data = series.iter().any(|s| s.points.iter().any(|(t, v)| t.is_finite() && v.is_some_and(f64::is_finite)));
    for (i, s) in series.iter().enumerate() {
        let color = Palette99::pick(i);
        for seg in segments(s.points.iter().copied()) {
            chart.draw_series(LineSeries::new(seg, color.stroke_width(1))).map_err(err)?;
        }
    }
    if !has_data && !empty_note.is_empty() {
        let (w, h) = chart_area.dim_in_pixel();
        let style = ("sans-serif", 14).into_font().color(&RGBColor(120, 120, 120));
        chart_area.draw(&Text::new(empty_note, (w as i32 / 2 - 90, h as i32 / 2), style)).map_err(err)?;
    }
    draw_legend(&legend_area, series)
}

/// The legend in as many columns as the panel's height needs; names are shortened to fit a
/// column, and if even that is too tight the rest is summed up as "+N more".
fn draw_legend(area: &Area, series: &[Series]) -> Result<(), String> {
    if series.is_empty() {
        return Ok(());
    }
    let (w, h) = area.dim_in_pixel();
    let top = 30;
    let rows = ((h as i32 - top - 8) / ROW).max(1) as usize;
    // Columns narrower than 60 px hold no readable name: cap the columns and cut the list.
    let cols = series.len().div_ceil(rows).clamp(1, (w as usize / 60).max(1));
    let col_w = w as i32 / cols as i32;
    let shown = (rows * cols).min(series.len());
    // The back-end's text estimate is about 0.56 em per character at these sizes.
    let chars = ((col_w - 30) as f64 / (11.0 * 0.56)).max(3.0) as usize;
    for (i, s) in series.iter().take(shown).enumerate() {
        let (col, row) = (i / rows, i % rows);
        let x = col as i32 * col_w + 4;
        let y = top + row as i32 * ROW;
        let color = Palette99::pick(i);
        let label = if i + 1 == shown && shown < series.len() {
            format!("+{} more", series.len() - shown + 1)
        } else {
            shorten(&s.name, chars)
        };
        area.draw(&PathElement::new(vec![(x, y + 6), (x + 20, y + 6)], color.stroke_width(2))).map_err(err)?;
        area.draw(&Text::new(label, (x + 24, y), ("sans-serif", 11))).map_err(err)?;
    }
    Ok(())
}

/// `s` cut to `n` characters, marking the cut with an ellipsis.
fn shorten(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        let mut out: String = s.chars().take(n.saturating_sub(1)).collect();
        out.push('…');
        out
    }
}

fn err(e: impl std::fmt::Display) -> String {
    format!("cannot draw the plot: {e}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::record::Frame;

    fn rec(times: &[f64], value: impl Fn(usize) -> f64) -> Recording {
        let frames = times
            .iter()
            .enumerate()
            .map(|(i, &t)| Frame {
                t,
                links: vec![],
                angles: vec![value(i)],
                targets: vec![],
                sensors: vec![],
                cop: Some([value(i), -value(i)]),
                torso_rpy: [value(i); 3],
            })
            .collect();
        Recording { joints: vec!["j".into()], frames, ..Recording::default() }
    }

    #[test]
    fn extreme_values_give_a_plot_or_an_error_but_no_panic() {
        let huge = |i: usize| if i.is_multiple_of(2) { f64::MAX } else { -f64::MAX };
        for r in [
            rec(&[0.0, 1.0, 2.0], huge),
            rec(&[0.0, 1.0, 2.0], |_| f64::NAN),
            rec(&[0.0, 1.0, 2.0], |i| if i == 1 { f64::INFINITY } else { 1.0 }),
            rec(&[0.0, 1e-300, 2e-300], |i| i as f64),
            rec(&[-1e300, 0.0, 1e300], |i| i as f64),
            rec(&[f64::NAN, f64::NAN], |i| i as f64),
            rec(&[1.0, 1.0, 1.0], |i| i as f64),
        ] {
            // Either answer is fine; what is tested is that there is one (no panic, no hang).
            let _ = to_svg(&r);
        }
        assert!(to_svg(&rec(&[1.0, 1.0], |i| i as f64)).is_err());
        assert!(to_svg(&rec(&[0.0, 1.0], |_| f64::NAN)).is_ok_and(|s| s.starts_with("<svg")));
    }
}
