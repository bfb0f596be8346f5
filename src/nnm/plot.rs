//! The training's pictures as SVG: completed steps against trials (seed Fig. 8) and the neurons
//! of each controller against trials (seed Table 8).

use super::TrialRecord;
use plotters::prelude::*;

const WIDTH: u32 = 900;
const HEIGHT: u32 = 420;
/// Trials averaged in the steps chart's running mean.
pub const MEAN_OF: usize = 10;

fn err(e: impl std::fmt::Display) -> String {
    format!("cannot draw the plot: {e}")
}

/// The mean of the last [`MEAN_OF`] trials' steps at every trial.
pub fn running_mean(steps: &[u32]) -> Vec<f64> {
    (0..steps.len())
        .map(|i| {
            let from = (i + 1).saturating_sub(MEAN_OF);
            let w = &steps[from..=i];
            w.iter().map(|&s| s as f64).sum::<f64>() / w.len() as f64
        })
        .collect()
}

/// Steps per trial (dots), their running mean (line) and the goal (dashed): seed Fig. 8.
pub fn steps_svg(records: &[TrialRecord], goal: u32, title: &str) -> Result<String, String> {
    let n = records.len().max(1) as f64;
    let steps: Vec<u32> = records.iter().map(|r| r.steps).collect();
    let top = steps.iter().copied().max().unwrap_or(0).max(goal) as f64 + 1.0;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(48)
            .build_cartesian_2d(0.0..n + 1.0, 0.0..top)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("trial")
            .y_desc("completed steps")
            .label_style(("sans-serif", 12))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(err)?;
        let dots = records.iter().map(|r| Circle::new((r.trial as f64 + 1.0, r.steps as f64), 2, BLUE.filled()));
        chart
            .draw_series(dots)
            .map_err(err)?
            .label("steps of a trial")
            .legend(|(x, y)| Circle::new((x + 10, y), 3, BLUE.filled()));
        let mean = running_mean(&steps);
        let line = records.iter().zip(&mean).map(|(r, m)| (r.trial as f64 + 1.0, *m));
        chart
            .draw_series(LineSeries::new(line, RED.stroke_width(2)))
            .map_err(err)?
            .label(format!("mean of the last {MEAN_OF}"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
        let g = goal as f64;
        let dashes = (0..(n as usize + 1)).step_by(2).map(|i| {
            let x = i as f64;
            PathElement::new(vec![(x, g), ((x + 1.0).min(n + 1.0), g)], BLACK.stroke_width(1))
        });
        chart.draw_series(dashes).map_err(err)?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(RGBColor(200, 200, 200))
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// Neurons of each controller (and all together) after every trial: seed Table 8.
pub fn neurons_svg(records: &[TrialRecord], names: &[&str], title: &str) -> Result<String, String> {
    let n = records.len().max(1) as f64;
    let total = |r: &TrialRecord| r.neurons.values().sum::<usize>() as f64;
    let top = records.iter().map(total).fold(1.0, f64::max) * 1.05;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..n + 1.0, 0.0..top)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("trial")
            .y_desc("neurons")
            .label_style(("sans-serif", 12))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(err)?;
        for (i, name) in names.iter().enumerate() {
            let color = Palette99::pick(i);
            let pts = records.iter().map(|r| (r.trial as f64 + 1.0, r.neurons.get(*name).copied().unwrap_or(0) as f64));
            chart
                .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                .map_err(err)?
                .label(*name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        }
        let pts = records.iter().map(|r| (r.trial as f64 + 1.0, total(r)));
        chart
            .draw_series(LineSeries::new(pts, BLACK.stroke_width(2)))
            .map_err(err)?
            .label("all")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(RGBColor(200, 200, 200))
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_running_mean_covers_the_last_ten_trials() {
        let steps: Vec<u32> = (0..15).collect();
        let m = running_mean(&steps);
        assert_eq!(m[0], 0.0);
        assert_eq!(m[3], 1.5);
        assert_eq!(m[9], 4.5);
        assert_eq!(m[14], 9.5);
    }

    #[test]
    fn charts_draw_with_and_without_trials() {
        for k in [0usize, 1, 30] {
            let records: Vec<TrialRecord> = (0..k)
                .map(|i| TrialRecord {
                    trial: i as u64,
                    steps: (i % 21) as u32,
                    neurons: [("a".to_string(), 10 * i), ("b".to_string(), i)].into_iter().collect(),
                    ..TrialRecord::default()
                })
                .collect();
            let s = steps_svg(&records, 20, "steps").unwrap();
            assert!(s.starts_with("<svg") && s.contains("completed steps"));
            let s = neurons_svg(&records, &["a", "b"], "neurons").unwrap();
            // plotters writes a text element's words on a line of their own.
            assert!(s.starts_with("<svg") && s.contains("\na\n</text>"), "{s}");
        }
    }
}
