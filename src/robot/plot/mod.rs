//! A run as one SVG page a roboticist can read at a glance: torso roll and pitch, base height
//! and forward speed over the whole run; then, over a detail window (the whole of a short run,
//! else the seconds before the fall or the end), the gait diagram, the foot forces, the CoP on the
//! stance sole, one panel per limb with goal against measured angle, and the probed neurons.
//!
//! plotters is built without its `ttf` feature, so there are no font files and no glyph
//! rendering; the SVG back-end does not need any: it writes `<text>` elements and leaves the glyphs
//! to whatever shows the file. Legends get the width of their longest name, so no name is cut.

mod data;
mod feet;
mod panel;

use plotters::prelude::*;

use super::record::Recording;
use data::{Series, detail, forward_speed, span};
use panel::{Area, Axis, Line, TimePanel, err, height_for, legend_rows, text_width};

/// Page width (px).
pub const WIDTH: u32 = 1400;
/// Height of an ordinary panel (px).
const PANEL: u32 = 250;
/// Height of one probed neuron's strip (px).
const STRIP: u32 = 150;
/// Probes beyond this many are left to the CSV: a page of hundreds of strips is read by nobody.
pub const MAX_PROBE_STRIPS: usize = 24;

/// What the plot says besides the recording.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// The page's title (what ran on what).
    pub title: String,
    /// When the robot fell (s), marked on every panel.
    pub fall: Option<f64>,
}

/// The run as an SVG document with the panels described in the module documentation.
///
/// A recording with fewer than two frames, or whose frames do not span a positive time, has
/// nothing to plot and gives an error. Values that are not finite (and frames without a CoP) are
/// left as gaps in the lines.
pub fn to_svg(rec: &Recording) -> Result<String, String> {
    to_svg_with(rec, &Options::default())
}

/// [`to_svg`] with a title and the fall marked.
pub fn to_svg_with(rec: &Recording, opts: &Options) -> Result<String, String> {
    if rec.frames.len() < 2 {
        return Err(format!("the recording has {} frame(s); a plot needs at least 2", rec.frames.len()));
    }
    let Some(whole) = span(&rec.frames) else {
        let (a, b) = (rec.frames[0].t, rec.frames[rec.frames.len() - 1].t);
        return Err(format!("the recording's frames do not span a plottable time ({a} s to {b} s)"));
    };
    let fall = opts.fall.map(|f| f + whole.0);
    let window = detail(whole, fall);
    let zoomed = window != whole;
    let overview = Axis { range: whole, fall, shade: zoomed.then_some(window) };
    let close = Axis { range: window, fall, shade: None };

    let joints = joint_panels(rec);
    let probes = probe_panels(rec);
    let mut attitude = attitude_panel(rec);
    let forces = force_panel(rec);
    let cop = cop_panel(rec);
    let (mut height_panel, mut speed_panel) = base_panels(rec);
    if zoomed {
        for p in [&mut attitude, &mut height_panel, &mut speed_panel] {
            add_trends(p);
        }
    }
    // The legend column fits the longest legend text of the page, so that no name is cut.
    let mut legend_w = 150;
    for p in joints.iter().chain([&attitude, &forces, &cop, &height_panel, &speed_panel]) {
        let names = p.lines.iter().filter_map(|l| l.name.as_deref()).map(|n| text_width(n) + 44);
        let notes = p.notes.iter().map(|n| text_width(n) + 12);
        legend_w = names.chain(notes).fold(legend_w, u32::max);
    }
    legend_w = legend_w.max(text_width(feet::GAIT_NOTES[0]).max(text_width(feet::GAIT_NOTES[1])) + 12);
    let legend_w = legend_w.min(WIDTH / 3);
    let gait_h = 110 + 34 * rec.feet.len().max(1) as u32;
    let strips = probes.len().div_ceil(2) as u32;
    let header = if zoomed || rec.probes.len() > MAX_PROBE_STRIPS { 64 } else { 44 };
    let joint_h: u32 = joints.iter().map(|p| height_for(legend_rows(p), PANEL)).sum();
    let total = header
        + height_for(legend_rows(&attitude), PANEL)
        + PANEL
        + gait_h
        + height_for(legend_rows(&forces), PANEL)
        + height_for(legend_rows(&cop), 300)
        + joint_h
        + if strips > 0 { 40 + strips * STRIP } else { 0 };

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, total)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (top, rest) = root.split_vertically(header);
        draw_header(&top, rec, opts, whole, window, zoomed)?;
        let (a, rest) = rest.split_vertically(height_for(legend_rows(&attitude), PANEL));
        panel::draw(&a, &attitude, overview, legend_w)?;
        let (a, rest) = rest.split_vertically(PANEL);
        let (left, right) = a.split_horizontally(WIDTH / 2);
        panel::draw(&left, &height_panel, overview, legend_w)?;
        panel::draw(&right, &speed_panel, overview, legend_w)?;
        let (a, rest) = rest.split_vertically(gait_h);
        feet::draw_gait(&a, rec, close, legend_w)?;
        let (a, rest) = rest.split_vertically(height_for(legend_rows(&forces), PANEL));
        panel::draw(&a, &forces, close, legend_w)?;
        let (a, mut rest) = rest.split_vertically(height_for(legend_rows(&cop), 300));
        let (left, right) = a.split_horizontally(WIDTH - 420);
        panel::draw(&left, &cop, close, legend_w)?;
        feet::draw_cop_xy(&right, rec, window)?;
        for p in &joints {
            let (a, r) = rest.split_vertically(height_for(legend_rows(p), PANEL));
            panel::draw(&a, p, close, legend_w)?;
            rest = r;
        }
        if strips > 0 {
            let (title, grid) = rest.split_vertically(40);
            let text = format!("Probed neurons ({} of {})", probes.len(), rec.probes.len());
            title.draw(&Text::new(text, (12, 12), ("sans-serif", 18))).map_err(err)?;
            let cells = grid.split_evenly((strips as usize, 2));
            for (cell, p) in cells.iter().zip(&probes) {
                panel::draw(cell, p, close, 10)?;
            }
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}

fn draw_header(
    area: &Area,
    rec: &Recording,
    opts: &Options,
    whole: (f64, f64),
    window: (f64, f64),
    zoomed: bool,
) -> Result<(), String> {
    let title = if opts.title.is_empty() { rec.robot.clone() } else { opts.title.clone() };
    let fall = match opts.fall {
        Some(t) => format!(", fell at {t:.2} s"),
        None => String::new(),
    };
    let line = format!("{title}: {:.2} s{fall}", whole.1 - whole.0);
    area.draw(&Text::new(line, (12, 12), ("sans-serif", 20))).map_err(err)?;
    let mut notes = Vec::new();
    if zoomed {
        notes.push(format!(
            "Panels from the gait diagram down show t = {:.2}\u{2013}{:.2} s (shaded above); the whole run is in --out and --mcap.",
            window.0, window.1
        ));
    }
    if rec.probes.len() > MAX_PROBE_STRIPS {
        notes.push(format!("{} probes: the first {MAX_PROBE_STRIPS} are drawn, all are in the CSV.", rec.probes.len()));
    }
    let style = ("sans-serif", 14).into_font().color(&RGBColor(80, 80, 80));
    area.draw(&Text::new(notes.join(" "), (12, 40), style)).map_err(err)?;
    Ok(())
}

fn line(name: impl Into<String>, s: &Series, color: RGBColor) -> Line {
    Line { name: Some(name.into()), points: s.points.clone(), color, dashed: false, bold: false }
}

/// Adds to a whole-run panel of a long run, after each line, its trend (the moving mean over
/// ±[`data::TREND_HALF_WINDOW`]) in a darker shade and bold: a walk's minute of sway is a band,
/// and the trend is what drifts.
fn add_trends(p: &mut TimePanel) {
    let mut out = Vec::with_capacity(2 * p.lines.len());
    for l in p.lines.drain(..) {
        let RGBColor(r, g, b) = l.color;
        let trend = Line {
            name: l.name.as_ref().map(|n| format!("{n}, {:.0} s mean", 2.0 * data::TREND_HALF_WINDOW)),
            points: data::moving_mean(&l.points, data::TREND_HALF_WINDOW),
            color: RGBColor(r / 2, g / 2, b / 2),
            dashed: false,
            bold: true,
        };
        out.push(Line { color: RGBColor(r / 2 + 128, g / 2 + 128, b / 2 + 128), ..l });
        out.push(trend);
    }
    p.lines = out;
}

/// A colour for line `i` of a panel, from a palette that tells 20 apart.
fn color(i: usize) -> RGBColor {
    const P: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (230, 110, 10),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (90, 90, 90),
        (160, 160, 20),
        (23, 190, 207),
    ];
    let (r, g, b) = P[i % P.len()];
    if i / P.len() % 2 == 1 { RGBColor(r / 2, g / 2, b / 2) } else { RGBColor(r, g, b) }
}

fn attitude_panel(rec: &Recording) -> TimePanel {
    let roll = Series::of("roll", &rec.frames, |f| Some(f.torso_rpy[0].to_degrees()));
    let pitch = Series::of("pitch (+: forward)", &rec.frames, |f| Some(f.torso_rpy[1].to_degrees()));
    TimePanel {
        title: "Torso attitude".into(),
        y_desc: "angle (deg)".into(),
        lines: vec![line("roll (+: right)", &roll, color(0)), line(pitch.name.clone(), &pitch, color(1))],
        notes: vec![],
        empty_note: String::new(),
    }
}

fn base_panels(rec: &Recording) -> (TimePanel, TimePanel) {
    let z = Series::of("base height", &rec.frames, |f| f.links.get(rec.root).map(|p| p[2]));
    let height = TimePanel {
        title: "Base height (root link, world z)".into(),
        y_desc: "height (m)".into(),
        lines: vec![line("root link z", &z, color(2))],
        notes: vec![],
        empty_note: "no base pose recorded".into(),
    };
    let v = forward_speed(rec);
    let speed = TimePanel {
        title: format!("Forward speed (over {:.1} s)", 2.0 * data::SPEED_HALF_WINDOW),
        y_desc: "speed (m/s)".into(),
        lines: vec![line("along the heading", &v, color(4))],
        notes: vec![],
        empty_note: "no base pose recorded".into(),
    };
    (height, speed)
}

fn force_panel(rec: &Recording) -> TimePanel {
    let mut lines: Vec<Line> = rec
        .feet
        .iter()
        .enumerate()
        .map(|(k, foot)| {
            let s = Series::of("", &rec.frames, |f| f.foot_force.get(k).copied());
            line(feet::foot_label(&foot.name), &s, feet::foot_color(k))
        })
        .collect();
    if rec.mass > 0.0 && !lines.is_empty() {
        let w = rec.mass * 9.81;
        let s = Series::of("", &rec.frames, |_| Some(w));
        lines.push(Line { dashed: true, ..line(format!("body weight {w:.1} N"), &s, RGBColor(120, 120, 120)) });
    }
    TimePanel {
        title: "Foot normal forces".into(),
        y_desc: "force (N)".into(),
        lines,
        notes: vec![],
        empty_note: "the robot has no pads".into(),
    }
}

fn cop_panel(rec: &Recording) -> TimePanel {
    let cops = data::stance_cops(rec);
    let at = |axis: usize| Series {
        name: String::new(),
        points: rec.frames.iter().zip(&cops).map(|(f, c)| (f.t, c.map(|(_, p)| 100.0 * p[axis]))).collect(),
    };
    let mut lines = vec![line("x (forward)", &at(0), color(0)), line("y (left)", &at(1), color(2))];
    // The sole's edges, as dashed lines in the colours of the axes they bound.
    let soles: Vec<[f64; 2]> = rec.feet.iter().flat_map(|f| f.sole.iter().copied()).collect();
    for (axis, c) in [(0, color(0)), (1, color(2))] {
        let lo = soles.iter().map(|p| p[axis]).fold(f64::INFINITY, f64::min);
        let hi = soles.iter().map(|p| p[axis]).fold(f64::NEG_INFINITY, f64::max);
        for edge in [lo, hi].into_iter().filter(|v| v.is_finite()) {
            let s = Series::of("", &rec.frames, |_| Some(100.0 * edge));
            lines.push(Line { name: None, dashed: true, ..line("", &s, c) });
        }
    }
    TimePanel {
        title: "CoP in the stance foot's frame (the foot carrying most)".into(),
        y_desc: "position (cm)".into(),
        lines,
        notes: vec!["dashed: the sole's edges".into(), "gaps: no foot on the ground".into()],
        empty_note: "no centre of pressure recorded".into(),
    }
}

fn joint_panels(rec: &Recording) -> Vec<TimePanel> {
    let n = rec.frames.iter().map(|f| f.angles.len()).max().unwrap_or(0).max(rec.joints.len());
    let mut limbs: Vec<(String, Vec<usize>)> = rec.limbs.iter().map(|l| (l.name.clone(), l.joints.clone())).collect();
    // Joints no limb claims (a recording made by hand, say) still get drawn.
    let claimed: Vec<usize> = limbs.iter().flat_map(|(_, j)| j.iter().copied()).collect();
    let rest: Vec<usize> = (0..n).filter(|j| !claimed.contains(j)).collect();
    if !rest.is_empty() {
        limbs.push((if limbs.is_empty() { "joints".into() } else { "other joints".into() }, rest));
    }
    limbs
        .into_iter()
        .map(|(name, joints)| {
            let mut lines = Vec::new();
            for (i, &j) in joints.iter().enumerate() {
                let jname = rec.joints.get(j).cloned().unwrap_or_else(|| format!("joint {j}"));
                let measured = Series::of("", &rec.frames, |f| f.angles.get(j).copied());
                let goal = Series::of("", &rec.frames, |f| f.targets.get(j).copied());
                lines.push(line(jname, &measured, color(i)));
                lines.push(Line { name: None, dashed: true, ..line("", &goal, color(i)) });
            }
            let mut title = name.clone();
            if let Some(first) = title.get_mut(0..1) {
                first.make_ascii_uppercase();
            }
            TimePanel {
                title: format!("{title}: joint angles"),
                y_desc: "angle (rad)".into(),
                lines,
                notes: vec!["solid: measured".into(), "dashed: goal".into()],
                empty_note: "no joints recorded".into(),
            }
        })
        .collect()
}

fn probe_panels(rec: &Recording) -> Vec<TimePanel> {
    rec.probes
        .iter()
        .take(MAX_PROBE_STRIPS)
        .enumerate()
        .map(|(k, name)| {
            let s = Series::of("", &rec.frames, |f| f.probes.get(k).copied());
            TimePanel {
                title: name.clone(),
                y_desc: "value".into(),
                lines: vec![Line { name: None, ..line("", &s, color(k)) }],
                notes: vec![],
                empty_note: "no finite value".into(),
            }
        })
        .collect()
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
                ..Frame::default()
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
