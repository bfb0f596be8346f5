//! A terminal line plot in braille: each character cell holds 2 × 4 dots, with y-axis labels,
//! time labels on the x axis and a legend.
//!
//! Several curves share the cells, so each one also carries a marker character (`*`, `+`, `o`,
//! ...) at a few places along it, which the legend names; with colour on, each curve has its own
//! colour as well.

use std::fmt::Write;

/// The size and look of a plot.
#[derive(Clone, Copy, Debug)]
pub struct PlotOptions {
    /// Total width in columns, labels included.
    pub width: usize,
    /// Rows of the plotting area.
    pub height: usize,
    /// ANSI colours.
    pub color: bool,
}

impl Default for PlotOptions {
    fn default() -> Self {
        PlotOptions { width: 72, height: 16, color: false }
    }
}

/// Marker characters of the curves, in order.
pub const MARKERS: [char; 8] = ['*', '+', 'o', 'x', '#', '@', '%', '&'];
const COLORS: [u8; 8] = [36, 35, 33, 32, 31, 34, 96, 95];

/// The braille bit of the dot at column `x` (0..2) and row `y` (0..4) of a cell.
fn dot(x: usize, y: usize) -> u8 {
    const BITS: [[u8; 4]; 2] = [[0x01, 0x02, 0x04, 0x40], [0x08, 0x10, 0x20, 0x80]];
    BITS[x][y]
}

/// About `target` round numbers (1, 2 or 5 times a power of ten apart) between `lo` and `hi`,
/// and their spacing.
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> (Vec<f64>, f64) {
    let span = hi - lo;
    if span.is_nan() || span <= 0.0 || !span.is_finite() {
        return (vec![lo], 1.0);
    }
    let raw = span / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let step = mag
        * if norm < 1.5 {
            1.0
        } else if norm < 3.0 {
            2.0
        } else if norm < 7.0 {
            5.0
        } else {
            10.0
        };
    let mut v = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while v <= hi + step * 1e-9 && out.len() < 100 {
        out.push(if v.abs() < step * 1e-9 { 0.0 } else { v });
        v += step;
    }
    (out, step)
}

/// A tick label: as many decimals as the spacing needs; exponent form for large or tiny numbers.
pub fn tick_label(v: f64, step: f64) -> String {
    let big = v.abs().max(step);
    if big >= 1e6 || step < 1e-5 {
        return format!("{v:.1e}");
    }
    let decimals = (-step.log10().floor()).clamp(0.0, 10.0) as usize;
    // Steps of 2.5 etc. do not occur (1, 2, 5 only), so the decimals of the step suffice.
    format!("{v:.decimals$}")
}

/// Draws `series` (name, values at `t`) against time `t`.
pub fn render(t: &[f64], series: &[(String, Vec<f64>)], opts: &PlotOptions) -> String {
    let mut out = String::new();
    if t.is_empty() || series.is_empty() {
        return "nothing to plot\n".into();
    }
    let (t0, mut t1) = (t[0], t[t.len() - 1]);
    if t1.is_nan() || t1 <= t0 {
        t1 = t0 + 1.0;
    }
    let finite = series.iter().flat_map(|(_, v)| v.iter().copied()).filter(|v| v.is_finite());
    let (mut ymin, mut ymax) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if ymin > ymax {
        return "nothing to plot (no finite values)\n".into();
    }
    if ymax - ymin <= 1e-12 * ymax.abs().max(ymin.abs()).max(1e-300) {
        let pad = if ymax == 0.0 { 1.0 } else { ymax.abs() * 0.5 };
        ymin -= pad;
        ymax += pad;
    }
    let height = opts.height.max(2);
    // Widen the range to round numbers, so that the top and bottom rows carry labels.
    let (_, step) = nice_ticks(ymin, ymax, 5);
    (ymin, ymax) = ((ymin / step).floor() * step, (ymax / step).ceil() * step);
    let (yticks, ystep) = nice_ticks(ymin, ymax, 5);
    let ylabels: Vec<String> = yticks.iter().map(|&v| tick_label(v, ystep)).collect();
    let lw = ylabels.iter().map(|l| l.chars().count()).max().unwrap_or(1);
    // Labels, a space and the axis; the time axis ends in ` t`.
    let w = opts.width.saturating_sub(lw + 4).max(10);
    let (pw, ph) = (2 * w, 4 * height);
    let px = |tv: f64| (((tv - t0) / (t1 - t0)) * (pw - 1) as f64).round().clamp(0.0, (pw - 1) as f64) as usize;
    let py = |v: f64| (((ymax - v) / (ymax - ymin)) * (ph - 1) as f64).round().clamp(0.0, (ph - 1) as f64) as usize;

    // One dot mask per curve and cell.
    let mut masks = vec![vec![0u8; w * height]; series.len()];
    for (k, (_, ys)) in series.iter().enumerate() {
        let mask = &mut masks[k];
        let mut set = |x: usize, y: usize| mask[(y / 4) * w + x / 2] |= dot(x % 2, y % 4);
        let mut prev: Option<(usize, usize)> = None;
        for (&tv, &v) in t.iter().zip(ys) {
            if !v.is_finite() {
                prev = None;
                continue;
            }
            let p = (px(tv), py(v));
            match prev {
                Some(q) if q != p => line(q, p, &mut set),
                _ => set(p.0, p.1),
            }
            prev = Some(p);
        }
    }
    // Markers on the curves, staggered so that two curves do not put theirs in one column.
    let mut marks: Vec<Option<usize>> = vec![None; w * height];
    if series.len() > 1 {
        let per = 3;
        for (k, (_, ys)) in series.iter().enumerate() {
            for j in 0..per {
                let frac = (j as f64 + (k + 1) as f64 / (series.len() + 1) as f64) / per as f64;
                let c = ((frac * w as f64) as usize).min(w - 1);
                let tc = t0 + (2 * c) as f64 / (pw - 1) as f64 * (t1 - t0);
                let i = t.partition_point(|&x| x < tc).min(t.len() - 1);
                let v = ys[i];
                if v.is_finite() {
                    marks[(py(v) / 4) * w + c] = Some(k);
                }
            }
        }
    }
    let paint = |s: &mut String, k: usize, text: &str| {
        if opts.color {
            let _ = write!(s, "\x1b[{}m{text}\x1b[0m", COLORS[k % COLORS.len()]);
        } else {
            s.push_str(text);
        }
    };
    // Which rows carry a y label.
    let mut label_at: Vec<Option<&str>> = vec![None; height];
    for (v, l) in yticks.iter().zip(&ylabels) {
        label_at[py(*v) / 4] = Some(l);
    }
    for (r, label) in label_at.iter().enumerate() {
        match label {
            Some(l) => {
                let _ = write!(out, "{l:>lw$} ┤");
            }
            None => {
                let _ = write!(out, "{:lw$} │", "");
            }
        }
        let mut row = String::new();
        for c in 0..w {
            let i = r * w + c;
            if let Some(k) = marks[i] {
                paint(&mut row, k, &MARKERS[k % MARKERS.len()].to_string());
                continue;
            }
            let union = masks.iter().fold(0u8, |a, m| a | m[i]);
            if union == 0 {
                row.push(' ');
                continue;
            }
            let ch = char::from_u32(0x2800 + union as u32).unwrap_or('?');
            // The colour of the curve with the most dots in the cell.
            let owner = (0..series.len()).max_by_key(|&k| (masks[k][i].count_ones(), k)).unwrap_or(0);
            paint(&mut row, owner, &ch.to_string());
        }
        out.push_str(row.trim_end());
        out.push('\n');
    }
    // The time axis.
    let (xticks, xstep) = nice_ticks(t0, t1, (w / 12).max(2));
    let mut axis: Vec<char> = vec!['─'; w];
    let mut labels: Vec<char> = vec![' '; lw + 4 + w];
    let mut free_from = 0;
    for &x in &xticks {
        let c = px(x) / 2;
        axis[c] = '┬';
        let l: Vec<char> = tick_label(x, xstep).chars().collect();
        let start = (lw + 2 + c).saturating_sub(l.len() / 2).max(free_from).min(labels.len().saturating_sub(l.len()));
        if start >= free_from {
            labels[start..start + l.len()].copy_from_slice(&l);
            free_from = start + l.len() + 1;
        }
    }
    let _ = writeln!(out, "{:lw$} └{} t", "", axis.iter().collect::<String>());
    let labels: String = labels.iter().collect();
    let _ = writeln!(out, "{}", labels.trim_end());
    // The legend.
    let mut legend = String::from(" ");
    let mut len = 1;
    for (k, (name, ys)) in series.iter().enumerate() {
        let (lo, hi) = ys
            .iter()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        let range = if lo <= hi { format!(" [{} .. {}]", short(lo), short(hi)) } else { String::new() };
        let mark = if series.len() > 1 { MARKERS[k % MARKERS.len()] } else { '⣿' };
        let entry_len = 2 + name.chars().count() + range.chars().count() + 3;
        if len + entry_len > opts.width && len > 1 {
            out.push_str(legend.trim_end());
            out.push('\n');
            legend = String::from(" ");
            len = 1;
        }
        legend.push(' ');
        paint(&mut legend, k, &mark.to_string());
        let _ = write!(legend, " {name}{range}  ");
        len += entry_len;
    }
    out.push_str(legend.trim_end());
    out.push('\n');
    out
}

/// Bresenham's line from `a` to `b`, both ends included.
fn line(a: (usize, usize), b: (usize, usize), set: &mut impl FnMut(usize, usize)) {
    let (mut x, mut y) = (a.0 as i64, a.1 as i64);
    let (x1, y1) = (b.0 as i64, b.1 as i64);
    let (dx, dy) = ((x1 - x).abs(), -(y1 - y).abs());
    let (sx, sy) = (if x < x1 { 1 } else { -1 }, if y < y1 { 1 } else { -1 });
    let mut err = dx + dy;
    loop {
        set(x as usize, y as usize);
        if x == x1 && y == y1 {
            break;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

/// A number in at most 6 significant digits, for people (not for reading back).
pub fn short(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-4..1e7).contains(&a) {
        let s = format!("{v:.5e}");
        // 1.50000e3 -> 1.5e3
        if let Some((m, e)) = s.split_once('e') {
            let m = if m.contains('.') { m.trim_end_matches('0').trim_end_matches('.') } else { m };
            return format!("{m}e{e}");
        }
        return s;
    }
    let digits = (5 - a.log10().floor() as i64).clamp(0, 12) as usize;
    let s = format!("{v:.digits$}");
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round() {
        let (t, s) = nice_ticks(0.0, 1.0, 5);
        assert_eq!(s, 0.2);
        assert_eq!(t.len(), 6);
        assert_eq!(tick_label(t[1], s), "0.2");
        let (t, s) = nice_ticks(-1.0, 1.0, 4);
        assert_eq!(s, 0.5);
        assert_eq!(t.iter().map(|&v| tick_label(v, s)).collect::<Vec<_>>(), ["-1.0", "-0.5", "0.0", "0.5", "1.0"]);
    }

    #[test]
    fn short_numbers() {
        assert_eq!(short(-0.5440211108893698), "-0.544021");
        assert_eq!(short(1.0), "1");
        assert_eq!(short(12345.678), "12345.7");
        assert_eq!(short(1.5e-7), "1.5e-7");
        assert_eq!(short(0.0), "0");
    }

    #[test]
    fn a_sine_has_axes_braille_and_a_legend() {
        let t: Vec<f64> = (0..=1000).map(|k| k as f64 / 1000.0).collect();
        let s: Vec<f64> = t.iter().map(|x| (10.0 * x).sin()).collect();
        let c: Vec<f64> = t.iter().map(|x| (10.0 * x).cos()).collect();
        let p = render(&t, &[("y1".into(), s), ("y2".into(), c)], &PlotOptions::default());
        assert!(p.chars().any(|ch| ('\u{2801}'..='\u{28ff}').contains(&ch)), "{p}");
        assert!(p.contains("1.0 ┤") && p.contains("-1.0 ┤"), "{p}");
        assert!(p.contains('└') && p.contains("0.2") && p.contains("┬ t"), "{p}");
        assert!(p.contains("* y1 [-0.999997 .. 1]") && p.contains("+ y2 [-0.999999 .. 1]"), "{p}");
        assert!(p.lines().all(|l| l.chars().count() <= 72), "{p}");
    }

    #[test]
    fn flat_and_single_sample_series_still_plot() {
        let p = render(&[0.0], &[("k".into(), vec![2.0])], &PlotOptions::default());
        assert!(p.contains("⣿ k [2 .. 2]"), "{p}");
        let p =
            render(&[0.0, 1.0], &[("z".into(), vec![0.0, 0.0])], &PlotOptions { color: true, ..Default::default() });
        assert!(p.contains("\x1b[36m"), "{p}");
    }
}
