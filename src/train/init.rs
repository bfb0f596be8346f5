//! Starting values drawn from the spec's seed: uniform, normal, and Keras's `Orthogonal` for a
//! param array (the recurrent kernels' default in Keras's LSTM and GRU).

use nalgebra::DMatrix;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::Rng;

/// A uniform number in [0, 1) from the top 53 bits of one draw.
pub fn uniform(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A normal number with mean 0 and deviation `sd`: Box–Muller from two draws (1 − u keeps the
/// log finite).
pub fn normal(rng: &mut ChaCha8Rng, sd: f64) -> f64 {
    let (u1, u2) = (1.0 - uniform(rng), uniform(rng));
    sd * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// A `rows × cols` matrix (row-major) with orthonormal rows or columns, whichever are fewer,
/// times `gain`: Keras's `Orthogonal` initialiser. A normal matrix of shape (max, min) is
/// factored as Q R, Q's columns take the signs of R's diagonal (so that Q is uniformly
/// distributed), and Q is transposed when there are fewer rows than columns.
pub fn orthogonal(rng: &mut ChaCha8Rng, rows: usize, cols: usize, gain: f64) -> Vec<f64> {
    let (m, n) = (rows.max(cols), rows.min(cols));
    let mut a = DMatrix::<f64>::zeros(m, n);
    // Row-major draws, whatever nalgebra's storage order.
    for i in 0..m {
        for j in 0..n {
            a[(i, j)] = normal(rng, 1.0);
        }
    }
    let qr = a.qr();
    let (mut q, r) = (qr.q(), qr.r());
    for j in 0..n {
        if r[(j, j)] < 0.0 {
            q.column_mut(j).neg_mut();
        }
    }
    let q = if rows < cols { q.transpose() } else { q };
    let mut out = Vec::with_capacity(rows * cols);
    for i in 0..rows {
        for j in 0..cols {
            out.push(gain * q[(i, j)]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_chacha::rand_core::SeedableRng;

    fn gram(w: &[f64], rows: usize, cols: usize, of_rows: bool) -> Vec<f64> {
        let k = if of_rows { rows } else { cols };
        let mut g = vec![0.0; k * k];
        for a in 0..k {
            for b in 0..k {
                g[a * k + b] = if of_rows {
                    (0..cols).map(|j| w[a * cols + j] * w[b * cols + j]).sum()
                } else {
                    (0..rows).map(|i| w[i * cols + a] * w[i * cols + b]).sum()
                };
            }
        }
        g
    }

    #[test]
    fn orthogonal_rows_or_columns_times_the_gain_and_seeded() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        // Fewer rows: orthonormal rows (a recurrent kernel (H, 3H)); fewer columns: columns.
        for (rows, cols, of_rows) in [(4, 12, true), (12, 4, false), (6, 6, true)] {
            let w = orthogonal(&mut rng, rows, cols, 2.0);
            assert_eq!(w.len(), rows * cols);
            let g = gram(&w, rows, cols, of_rows);
            let k = rows.min(cols);
            for a in 0..k {
                for b in 0..k {
                    let want = if a == b { 4.0 } else { 0.0 };
                    assert!((g[a * k + b] - want).abs() < 1e-12, "{rows}×{cols} [{a},{b}] = {}", g[a * k + b]);
                }
            }
        }
        let again = orthogonal(&mut ChaCha8Rng::seed_from_u64(3), 4, 12, 2.0);
        assert_eq!(again, orthogonal(&mut ChaCha8Rng::seed_from_u64(3), 4, 12, 2.0));
        assert_ne!(again, orthogonal(&mut ChaCha8Rng::seed_from_u64(4), 4, 12, 2.0));
    }
}
