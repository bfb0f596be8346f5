//! A training run as SVG: the loss curves (E of the training and test windows against the epoch,
//! on a log scale) and the fit (desired against predicted targets, row by row). The style is
//! `robot::plot`'s: plotters' SVG back-end, text left to the viewer's fonts.

use crate::chart::{range, segments};
use plotters::prelude::*;

/// Picture width (px).
const WIDTH: u32 = 1000;
/// Picture height of one panel (px).
const HEIGHT: u32 = 420;
/// Rows of the fit drawn at most.
pub const MAX_ROWS: usize = 5000;

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("cannot draw the plot: {e:?}")
}

/// One target of the fit plot: desired values (a NaN is missing) and predictions (`None` in
/// the warm-up rows), against the row.
pub struct Fit {
    /// The target column.
    pub name: String,
    /// `(row, desired)`.
    pub desired: Vec<(f64, f64)>,
    /// `(row, predicted)`.
    pub predicted: Vec<(f64, Option<f64>)>,
}

/// The loss curves: log10 E of the training windows (and of the test windows) after each epoch,
/// epoch 0 being the start.
pub fn loss_svg(history: &[(f64, Option<f64>)]) -> Result<String, String> {
    let log = |e: f64| if e > 0.0 { Some(e.log10()) } else { None };
    let train: Vec<(f64, Option<f64>)> = history.iter().enumerate().map(|(k, h)| (k as f64, log(h.0))).collect();
    let test: Vec<(f64, Option<f64>)> =
        history.iter().enumerate().map(|(k, h)| (k as f64, h.1.and_then(log))).collect();
    let (y0, y1) = range(train.iter().chain(&test).filter_map(|p| p.1));
    let x1 = (history.len().saturating_sub(1) as f64).max(1.0);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption("Loss: E = mean of ½‖S_d − S‖² over the scored rows", ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .build_cartesian_2d(0f64..x1, y0..y1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("epoch")
            .y_desc("log10 E")
            .label_style(("sans-serif", 12))
            .axis_desc_style(("sans-serif", 13))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(err)?;
        for (i, (name, points)) in [("training", &train), ("test", &test)].into_iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            let mut first = true;
            for seg in segments(points.iter().copied()) {
                let s = chart.draw_series(LineSeries::new(seg, color.stroke_width(2))).map_err(err)?;
                if first {
                    s.label(name)
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
                    first = false;
                }
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// The fit on the `which` windows: each target's desired values (thin, light) and the circuit's
/// predictions (solid) against the row, the windows one after another.
pub fn fit_svg(lines: &[Fit], which: &str) -> Result<String, String> {
    let rows = lines.iter().flat_map(|l| l.desired.iter().map(|p| p.0));
    let x1 = rows.fold(1.0f64, f64::max);
    let (y0, y1) =
        range(lines.iter().flat_map(|l| l.desired.iter().map(|p| p.1).chain(l.predicted.iter().filter_map(|p| p.1))));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("Fit on the {which} windows: desired (light) and predicted (solid)"), ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .build_cartesian_2d(0f64..x1, y0..y1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("row")
            .y_desc("value")
            .label_style(("sans-serif", 12))
            .axis_desc_style(("sans-serif", 13))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(err)?;
        for (i, l) in lines.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            let light = color.mix(0.35);
            for seg in segments(l.desired.iter().map(|&(x, y)| (x, Some(y)))) {
                chart.draw_series(LineSeries::new(seg, light.stroke_width(3))).map_err(err)?;
            }
            let mut first = true;
            for seg in segments(l.predicted.iter().copied()) {
                let s = chart.draw_series(LineSeries::new(seg, color.stroke_width(1))).map_err(err)?;
                if first {
                    s.label(l.name.clone())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
                    first = false;
                }
            }
        }
        if !lines.is_empty() {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 11))
                .draw()
                .map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// A named series of predictions: `(row, value)`, `None` where there is none.
pub type Predicted = (String, Vec<(f64, Option<f64>)>);

/// One target against several predictors, as seed 000's Fig. 2 draws the right knee: the
/// desired values (thick, green) and each predictor's values (thin, in turn) against the row.
pub fn compare_svg(
    title: &str,
    y_desc: &str,
    desired: &[(f64, f64)],
    predicted: &[Predicted],
) -> Result<String, String> {
    let x0 = desired.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
    let x1 = desired.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
    let (x0, x1) = if x0 < x1 { (x0, x1) } else { (0.0, 1.0) };
    let (y0, y1) =
        range(desired.iter().map(|p| p.1).chain(predicted.iter().flat_map(|s| s.1.iter().filter_map(|p| p.1))));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("row (step)")
            .y_desc(y_desc)
            .label_style(("sans-serif", 12))
            .axis_desc_style(("sans-serif", 13))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(err)?;
        let green = RGBColor(40, 170, 60).to_rgba();
        chart
            .draw_series(LineSeries::new(desired.iter().copied(), green.stroke_width(4)))
            .map_err(err)?
            .label("desired")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], green.stroke_width(3)));
        let colours =
            [RGBColor(220, 40, 40).to_rgba(), RGBColor(40, 80, 220).to_rgba(), RGBColor(120, 120, 120).to_rgba()];
        for (i, (name, points)) in predicted.iter().enumerate() {
            let color = colours[i % colours.len()];
            let mut first = true;
            for seg in segments(points.iter().copied()) {
                let s = chart.draw_series(LineSeries::new(seg, color.stroke_width(1))).map_err(err)?;
                if first {
                    s.label(name.clone())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
                    first = false;
                }
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}
