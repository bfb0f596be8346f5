//! A circuit's parameter count: every scalar param, and each param array with its shape
//! (`rnnc check --info`).

use crate::ir::{ArrayKind, Circuit};

/// How many params a circuit has.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamCount {
    /// Every scalar param (array elements included), the size params excepted: the number a
    /// framework reports for the same model.
    pub total: usize,
    /// Params that set array sizes or indices ([`Circuit::fixed_params`]): not counted in
    /// `total`, since no run or training can change them.
    pub sizes: usize,
    /// Each param array: its dotted name, shape and element count, in declaration order.
    pub arrays: Vec<(String, Vec<usize>, usize)>,
}

impl ParamCount {
    /// The params that are no array's elements.
    pub fn scalars(&self) -> usize {
        self.total - self.arrays.iter().map(|a| a.2).sum::<usize>().min(self.total)
    }

    /// The table `rnnc check --info` prints: the total, then a line per array and one for the
    /// scalar params.
    pub fn table(&self, circuit: &str) -> String {
        let sizes = match self.sizes {
            0 => String::new(),
            1 => " (and 1 size param)".to_string(),
            n => format!(" (and {n} size params)"),
        };
        let in_arrays: usize = self.arrays.iter().map(|a| a.2).sum();
        // A framework's count is the weights: with arrays, say how many of the params are theirs.
        let mut out = if self.arrays.is_empty() {
            format!("circuit `{circuit}`: {} params{sizes}\n", thousands(self.total))
        } else {
            let rest = match self.total.saturating_sub(in_arrays) {
                0 => String::new(),
                1 => ", 1 scalar param".to_string(),
                n => format!(", {} scalar params", thousands(n)),
            };
            format!("circuit `{circuit}`: {} params in arrays{rest}{sizes}\n", thousands(in_arrays))
        };
        let shapes: Vec<String> = self.arrays.iter().map(|a| shape_text(&a.1)).collect();
        let w_name = self.arrays.iter().map(|a| a.0.len()).chain([9]).max().unwrap_or(9);
        let w_shape = shapes.iter().map(String::len).max().unwrap_or(0);
        for (a, s) in self.arrays.iter().zip(&shapes) {
            out.push_str(&format!("  {:<w_name$}  {:<w_shape$}  {:>9}\n", a.0, s, thousands(a.2)));
        }
        if !self.arrays.is_empty() {
            out.push_str(&format!("  {:<w_name$}  {:<w_shape$}  {:>9}\n", "(scalars)", "", thousands(self.scalars())));
        }
        out
    }
}

/// A shape as `[12, 400]` (`[]` for a scalar).
pub fn shape_text(shape: &[usize]) -> String {
    format!("[{}]", shape.iter().map(usize::to_string).collect::<Vec<_>>().join(", "))
}

/// `46412` as `46,412`.
pub fn thousands(n: usize) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// The circuit's params, counted.
pub fn count(circuit: &Circuit) -> ParamCount {
    let sizes = circuit.fixed_params.len().min(circuit.params.len());
    ParamCount {
        total: circuit.params.len() - sizes,
        sizes,
        arrays: circuit
            .arrays
            .iter()
            .filter(|a| a.kind == ArrayKind::Param)
            .map(|a| (a.name.clone(), a.shape.clone(), a.len()))
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::weights::bind::tests::with_arrays;

    #[test]
    fn seed_001s_lstm_counts_46412() {
        // LSTM 12 -> 100 (kernel, recurrent kernel, bias) and Dense 100 -> 12.
        let c = with_arrays(&[
            ("lstm.kernel", &[12, 400]),
            ("lstm.recurrent_kernel", &[100, 400]),
            ("lstm.bias", &[400]),
            ("dense.kernel", &[100, 12]),
            ("dense.bias", &[12]),
        ]);
        let n = count(&c);
        assert_eq!(n.total, 46_412);
        assert_eq!(n.scalars(), 0);
        let table = n.table("net");
        assert!(table.starts_with("circuit `net`: 46,412 params in arrays\n"), "{table}");
        assert!(table.contains("lstm.recurrent_kernel  [100, 400]     40,000"), "{table}");
    }

    #[test]
    fn seed_001s_gru_counts_35412() {
        // Keras's GRU (reset_after): kernel [12, 300], recurrent [100, 300], bias [2, 300].
        let c = with_arrays(&[
            ("gru.kernel", &[12, 300]),
            ("gru.recurrent_kernel", &[100, 300]),
            ("gru.bias", &[2, 300]),
            ("dense.kernel", &[100, 12]),
            ("dense.bias", &[12]),
        ]);
        assert_eq!(count(&c).total, 35_412);
    }

    #[test]
    fn thousands_group_by_three() {
        assert_eq!(thousands(0), "0");
        assert_eq!(thousands(999), "999");
        assert_eq!(thousands(1000), "1,000");
        assert_eq!(thousands(1_234_567), "1,234,567");
        assert_eq!(shape_text(&[]), "[]");
        assert_eq!(shape_text(&[12, 400]), "[12, 400]");
    }
}
