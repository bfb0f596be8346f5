//! Values of input ports over time, as the environment gives them.

/// Gives the values of a circuit's input ports (in [`crate::ir::Circuit::inputs`] order).
pub trait Inputs {
    /// Writes the input values at time `t` into `out`.
    fn at(&mut self, t: f64, out: &mut [f64]);

    /// The values held when no series gives one, one per input port, which the environment may
    /// overwrite between steps (a robot's sensor readings, the REPL's `:set` of an input). Empty
    /// when the source holds nothing.
    fn held_mut(&mut self) -> &mut [f64] {
        &mut []
    }
}

/// Inputs held at fixed values.
#[derive(Clone, Debug, Default)]
pub struct ConstInputs(pub Vec<f64>);

impl Inputs for ConstInputs {
    fn at(&mut self, _t: f64, out: &mut [f64]) {
        out.copy_from_slice(&self.0);
    }

    fn held_mut(&mut self) -> &mut [f64] {
        &mut self.0
    }
}

/// Inputs read from a time series, linearly interpolated between rows and held beyond the ends.
/// At a row's own time (to within the rounding of a time computed as `k * dt`) the row's value is
/// taken exactly, so a discrete-time circuit sees the numbers of the file.
#[derive(Clone, Debug)]
pub struct SeriesInputs {
    /// Sample times, strictly increasing.
    pub times: Vec<f64>,
    /// `values[k][j]`: input j at `times[k]`. Inputs without a column keep `fallback[j]`.
    pub values: Vec<Vec<f64>>,
    /// For each input, the series column feeding it, if any.
    pub column: Vec<Option<usize>>,
    /// Values of inputs without a column.
    pub fallback: Vec<f64>,
    /// Where the last lookup ended, so that marching forward in time is O(1).
    cursor: usize,
}

impl SeriesInputs {
    /// A series; `times` must be strictly increasing and every row as long as the columns.
    pub fn new(times: Vec<f64>, values: Vec<Vec<f64>>, column: Vec<Option<usize>>, fallback: Vec<f64>) -> Self {
        SeriesInputs { times, values, column, fallback, cursor: 0 }
    }
}

impl Inputs for SeriesInputs {
    fn at(&mut self, t: f64, out: &mut [f64]) {
        let n = self.times.len();
        if n == 0 {
            out.copy_from_slice(&self.fallback);
            return;
        }
        // Move the cursor to the last row with time <= t.
        if self.cursor >= n || self.times[self.cursor] > t {
            self.cursor = 0;
        }
        while self.cursor + 1 < n && self.times[self.cursor + 1] <= t {
            self.cursor += 1;
        }
        let k = self.cursor;
        // Which row, if any, `t` stands on: times accumulated as `k * dt` or by repeated sums
        // miss a row's decimal time by a few ulps, on either side.
        let on_row = |j: usize| {
            let spacing = match (j.checked_sub(1), self.times.get(j + 1)) {
                (Some(p), Some(&next)) => (self.times[j] - self.times[p]).min(next - self.times[j]),
                (Some(p), None) => self.times[j] - self.times[p],
                (None, Some(&next)) => next - self.times[j],
                (None, None) => f64::INFINITY,
            };
            let tol = (1e-9 * spacing).min(1e-6) + 16.0 * f64::EPSILON * t.abs();
            (t - self.times[j]).abs() <= tol
        };
        let exact = if t <= self.times[0] || on_row(k) {
            Some(if t <= self.times[0] { 0 } else { k })
        } else if k + 1 < n && on_row(k + 1) {
            Some(k + 1)
        } else {
            None
        };
        for (j, slot) in out.iter_mut().enumerate() {
            *slot = match self.column[j] {
                None => self.fallback[j],
                Some(col) => match exact {
                    Some(row) => self.values[row][col],
                    None if k + 1 >= n => self.values[n - 1][col],
                    None => {
                        let (t0, t1) = (self.times[k], self.times[k + 1]);
                        let w = (t - t0) / (t1 - t0);
                        self.values[k][col] + w * (self.values[k + 1][col] - self.values[k][col])
                    }
                },
            };
        }
    }

    fn held_mut(&mut self) -> &mut [f64] {
        &mut self.fallback
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_row_is_taken_exactly_at_its_time() {
        // Rows every 0.01 s; the times a stepper reaches are `k * 0.01`, a few ulps off the rows.
        let times: Vec<f64> = (0..=100).map(|k| format!("{}", k as f64 / 100.0).parse().unwrap()).collect();
        let values: Vec<Vec<f64>> = (0..=100).map(|k| vec![0.3 + 0.011 * k as f64]).collect();
        let mut s = SeriesInputs::new(times, values.clone(), vec![Some(0)], vec![0.0]);
        let mut out = [0.0];
        for (k, row) in values.iter().enumerate() {
            s.at(k as f64 * 0.01, &mut out);
            assert_eq!(out[0], row[0], "row {k}");
        }
        // Between rows it still interpolates.
        s.at(0.355, &mut out);
        assert!((out[0] - (values[35][0] + values[36][0]) / 2.0).abs() < 1e-12);
    }

    #[test]
    fn held_values_are_what_inputs_without_a_column_read() {
        let mut s = SeriesInputs::new(vec![0.0, 1.0], vec![vec![1.0], vec![2.0]], vec![Some(0), None], vec![0.0, 5.0]);
        s.held_mut()[1] = 7.0;
        let mut out = [0.0; 2];
        s.at(0.5, &mut out);
        assert_eq!(out, [1.5, 7.0]);
        let mut c = ConstInputs(vec![1.0]);
        c.held_mut()[0] = 3.0;
        c.at(0.0, &mut out[..1]);
        assert_eq!(out[0], 3.0);
    }
}
