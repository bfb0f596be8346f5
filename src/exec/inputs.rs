//! Values of input ports over time, as the environment gives them.

/// Gives the values of a circuit's input ports (in [`crate::ir::Circuit::inputs`] order).
pub trait Inputs {
    /// Writes the input values at time `t` into `out`.
    fn at(&mut self, t: f64, out: &mut [f64]);
}

/// Inputs held at fixed values.
#[derive(Clone, Debug, Default)]
pub struct ConstInputs(pub Vec<f64>);

impl Inputs for ConstInputs {
    fn at(&mut self, _t: f64, out: &mut [f64]) {
        out.copy_from_slice(&self.0);
    }
}

/// Inputs read from a time series, linearly interpolated between rows and held beyond the ends.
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
        for (j, slot) in out.iter_mut().enumerate() {
            *slot = match self.column[j] {
                None => self.fallback[j],
                Some(col) => {
                    if t <= self.times[0] {
                        self.values[0][col]
                    } else if k + 1 >= n {
                        self.values[n - 1][col]
                    } else {
                        let (t0, t1) = (self.times[k], self.times[k + 1]);
                        let w = (t - t0) / (t1 - t0);
                        self.values[k][col] + w * (self.values[k + 1][col] - self.values[k][col])
                    }
                }
            };
        }
    }
}

/// Inputs the environment overwrites between steps (a robot's sensors): the back-end reads the
/// buffer as it is, and the owner of the other handle writes new readings into it.
#[derive(Clone, Debug, Default)]
pub struct SharedInputs(pub std::rc::Rc<std::cell::RefCell<Vec<f64>>>);

impl SharedInputs {
    /// A buffer holding `values`.
    pub fn new(values: Vec<f64>) -> Self {
        SharedInputs(std::rc::Rc::new(std::cell::RefCell::new(values)))
    }
}

impl Inputs for SharedInputs {
    fn at(&mut self, _t: f64, out: &mut [f64]) {
        let v = self.0.borrow();
        let n = out.len().min(v.len());
        out[..n].copy_from_slice(&v[..n]);
    }
}
