//! A sparse LU factorisation for the implicit method's linear systems `(diag(d) - J) x = b`,
//! where `J` has a pattern fixed once (a circuit's Jacobian).
//!
//! Symbolic analysis, once per pattern ([`SparseLu::new`]): a minimum-degree ordering of the
//! symmetrised pattern of `diag + J`, found by eliminating vertices of the graph one by one
//! (on a dense graph, where that costs O(n^3), vertices sorted by degree instead); then the
//! filled pattern from the elimination tree, in time proportional to the fill. That pattern
//! holds the L and U factors of the symmetrically permuted matrix, with no pivoting (it is the
//! Cholesky pattern of the symmetrised matrix, which bounds L and U), so each numeric
//! factorisation ([`SparseLu::factor`]) runs
//! in place on preallocated storage with one dense work vector of length n: no allocation, no
//! dense matrix, and work proportional to the filled pattern's flops.
//!
//! No pivoting: the matrices here are `I/(h*gamma) - J_f` scaled row-wise by eps, that is
//! `diag(eps/(h*gamma)) - J_drive` (`J_drive = J_rhs - I`), whose diagonal dominates for lagging
//! neurons; a pivot that comes out zero or tiny against its row is reported (`factor` returns
//! false) and the integrator retries with a smaller step, where the scaled matrix tends to
//! `diag(eps/(h*gamma))`.

use super::Csr;
use std::cmp::Reverse;
use std::collections::{BTreeSet, BinaryHeap};

/// Factors of a matrix with a fixed pattern, in a fill-reducing symmetric permutation.
#[derive(Clone, Debug)]
pub(super) struct SparseLu {
    n: usize,
    /// Original index of the row/column at permuted position k.
    perm: Vec<usize>,
    /// Permuted position of original index i.
    inv: Vec<usize>,
    /// The filled pattern, by permuted row; columns ascending (L part, diagonal, U part).
    row_start: Vec<usize>,
    cols: Vec<usize>,
    /// Position of row k's diagonal in `cols`/`vals`.
    diag: Vec<usize>,
    vals: Vec<f64>,
    /// Position in `vals` of each entry of the Jacobian pattern.
    jac_pos: Vec<usize>,
    work: Vec<f64>,
}

/// Set insertions the minimum-degree elimination may spend, beyond 50 per edge of the graph.
const MIN_DEGREE_BUDGET: usize = 20_000_000;

/// A pivot smaller than this times the largest entry of its row counts as zero.
const TINY_PIVOT: f64 = 1e-14;

impl SparseLu {
    /// Orders and lays out the factors for matrices `diag(d) - J`, J with `pattern`'s entries.
    /// `pattern` must be well formed (see [`valid_pattern`]).
    pub(super) fn new(pattern: &Csr) -> Self {
        let n = pattern.n;
        // The symmetrised graph, without the diagonal.
        let mut adj: Vec<Vec<usize>> = vec![Vec::new(); n];
        for i in 0..n {
            for &j in &pattern.cols[pattern.row_start[i]..pattern.row_start[i + 1]] {
                if i != j {
                    adj[i].push(j);
                    adj[j].push(i);
                }
            }
        }
        for a in &mut adj {
            a.sort_unstable();
            a.dedup();
        }
        let edges: usize = adj.iter().map(Vec::len).sum();
        let perm = min_degree(&adj, MIN_DEGREE_BUDGET + 50 * edges).unwrap_or_else(|| {
            // Too dense for explicit elimination to pay: fewest neighbours first.
            let mut p: Vec<usize> = (0..n).collect();
            p.sort_by_key(|&v| (adj[v].len(), v));
            p
        });
        let mut inv = vec![0; n];
        for (k, &v) in perm.iter().enumerate() {
            inv[v] = k;
        }
        // The permuted graph, then the rows of L by the elimination tree: row k's pattern is
        // every node met walking up the tree from each neighbour j < k of k, up to k. Work in
        // proportion to the fill; U's pattern is L's transposed.
        let padj: Vec<Vec<usize>> = (0..n).map(|k| adj[perm[k]].iter().map(|&v| inv[v]).collect()).collect();
        const NONE: usize = usize::MAX;
        let mut parent = vec![NONE; n];
        let mut ancestor = vec![NONE; n];
        for (k, nbrs) in padj.iter().enumerate() {
            for &j in nbrs {
                let mut i = j;
                while i != NONE && i < k {
                    let next = ancestor[i];
                    ancestor[i] = k;
                    if next == NONE {
                        parent[i] = k;
                    }
                    i = next;
                }
            }
        }
        let mut mark = vec![NONE; n];
        let mut rows: Vec<Vec<usize>> = (0..n).map(|k| vec![k]).collect();
        for k in 0..n {
            mark[k] = k;
            for &j in &padj[k] {
                let mut i = j;
                while i < k && mark[i] != k {
                    mark[i] = k;
                    rows[k].push(i);
                    i = parent[i];
                }
            }
        }
        // Add U: entry (k, i) of L puts (i, k) in U.
        for k in 0..n {
            let lower: Vec<usize> = rows[k].iter().copied().filter(|&i| i < k).collect();
            for i in lower {
                rows[i].push(k);
            }
        }
        let mut row_start = Vec::with_capacity(n + 1);
        let mut cols = Vec::new();
        let mut diag = Vec::with_capacity(n);
        row_start.push(0);
        for (k, mut r) in rows.into_iter().enumerate() {
            r.sort_unstable();
            r.dedup();
            diag.push(cols.len() + r.binary_search(&k).expect("diagonal"));
            cols.extend(r);
            row_start.push(cols.len());
        }
        let find = |row: usize, col: usize| {
            let (lo, hi) = (row_start[row], row_start[row + 1]);
            lo + cols[lo..hi].binary_search(&col).expect("entry in the filled pattern")
        };
        let mut jac_pos = Vec::with_capacity(pattern.cols.len());
        for i in 0..n {
            for &j in &pattern.cols[pattern.row_start[i]..pattern.row_start[i + 1]] {
                jac_pos.push(find(inv[i], inv[j]));
            }
        }
        let nnz = cols.len();
        SparseLu { n, perm, inv, row_start, cols, diag, vals: vec![0.0; nnz], jac_pos, work: vec![0.0; n] }
    }

    /// Number of stored entries of L and U together (the filled pattern).
    pub(super) fn nnz(&self) -> usize {
        self.cols.len()
    }

    /// Factorises `diag(d) - jac` (jac laid out with the pattern given to `new`). False when a
    /// pivot is zero, tiny against its row, or not finite: the matrix is (numerically) singular
    /// for this elimination order, and [`SparseLu::solve`] must not be used.
    pub(super) fn factor(&mut self, d: &[f64], jac: &Csr) -> bool {
        self.vals.fill(0.0);
        for (i, &di) in d.iter().enumerate() {
            self.vals[self.diag[self.inv[i]]] += di;
        }
        for (&p, &v) in self.jac_pos.iter().zip(&jac.vals) {
            self.vals[p] -= v;
        }
        let (cols, vals, work) = (&self.cols, &mut self.vals, &mut self.work);
        for k in 0..self.n {
            let row = self.row_start[k]..self.row_start[k + 1];
            let mut rmax: f64 = 0.0;
            for p in row.clone() {
                work[cols[p]] = vals[p];
                rmax = rmax.max(vals[p].abs());
            }
            // Row k minus multiples of the finished rows j < k (its L part, ascending); the
            // filled pattern guarantees row j's U columns are all in row k.
            for p in self.row_start[k]..self.diag[k] {
                let j = cols[p];
                let l = work[j] / vals[self.diag[j]];
                work[j] = l;
                for q in self.diag[j] + 1..self.row_start[j + 1] {
                    work[cols[q]] -= l * vals[q];
                }
            }
            for p in row {
                vals[p] = work[cols[p]];
            }
            let pivot = vals[self.diag[k]];
            if !pivot.is_finite() || pivot.abs() <= TINY_PIVOT * rmax || pivot == 0.0 {
                return false;
            }
        }
        true
    }

    /// Solves `A x = b` in place with the last successful factorisation.
    pub(super) fn solve(&mut self, b: &mut [f64]) {
        let x = &mut self.work;
        for (k, &i) in self.perm.iter().enumerate() {
            x[k] = b[i];
        }
        for k in 0..self.n {
            let mut s = x[k];
            for p in self.row_start[k]..self.diag[k] {
                s -= self.vals[p] * x[self.cols[p]];
            }
            x[k] = s;
        }
        for k in (0..self.n).rev() {
            let mut s = x[k];
            for p in self.diag[k] + 1..self.row_start[k + 1] {
                s -= self.vals[p] * x[self.cols[p]];
            }
            x[k] = s / self.vals[self.diag[k]];
        }
        for (k, &i) in self.perm.iter().enumerate() {
            b[i] = x[k];
        }
    }
}

/// A minimum-degree order of the graph `adj` (sorted neighbour lists, no self loops), ties to
/// the smaller index, by explicit elimination (each eliminated vertex's neighbours become a
/// clique). `None` when the cliques would cost more than `budget` set insertions (a dense graph,
/// where the order matters less and the cliques cost O(n^3)).
fn min_degree(adj: &[Vec<usize>], mut budget: usize) -> Option<Vec<usize>> {
    let n = adj.len();
    let mut g: Vec<BTreeSet<usize>> = adj.iter().map(|a| a.iter().copied().collect()).collect();
    let mut heap: BinaryHeap<Reverse<(usize, usize)>> = (0..n).map(|v| Reverse((g[v].len(), v))).collect();
    let mut eliminated = vec![false; n];
    let mut perm = Vec::with_capacity(n);
    while let Some(Reverse((deg, v))) = heap.pop() {
        if eliminated[v] || deg != g[v].len() {
            continue;
        }
        let cost = deg * deg;
        if cost > budget {
            return None;
        }
        budget -= cost;
        eliminated[v] = true;
        perm.push(v);
        let nbrs: Vec<usize> = std::mem::take(&mut g[v]).into_iter().collect();
        for &a in &nbrs {
            g[a].remove(&v);
            for &b in &nbrs {
                if a != b {
                    g[a].insert(b);
                }
            }
        }
        for &a in &nbrs {
            heap.push(Reverse((g[a].len(), a)));
        }
    }
    Some(perm)
}

/// Whether `p` is a well-formed `n`-by-`n` pattern: `row_start` of length n + 1, ascending from
/// 0 to the number of entries, columns below n and strictly ascending within each row, and one
/// value per entry.
pub(super) fn valid_pattern(p: &Csr, n: usize) -> bool {
    if p.n != n || p.row_start.len() != n + 1 || p.row_start[0] != 0 || p.row_start[n] != p.cols.len() {
        return false;
    }
    if p.vals.len() != p.cols.len() {
        return false;
    }
    for i in 0..n {
        let (lo, hi) = (p.row_start[i], p.row_start[i + 1]);
        if lo > hi || hi > p.cols.len() {
            return false;
        }
        let row = &p.cols[lo..hi];
        if row.iter().any(|&c| c >= n) || row.windows(2).any(|w| w[0] >= w[1]) {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn csr(n: usize, entries: &[(usize, usize, f64)]) -> Csr {
        let mut e = entries.to_vec();
        e.sort_by_key(|&(i, j, _)| (i, j));
        let mut row_start = vec![0; n + 1];
        for &(i, _, _) in &e {
            row_start[i + 1] += 1;
        }
        for i in 0..n {
            row_start[i + 1] += row_start[i];
        }
        Csr { n, row_start, cols: e.iter().map(|x| x.1).collect(), vals: e.iter().map(|x| x.2).collect() }
    }

    /// (diag(d) - J) x for checking residuals.
    fn apply(d: &[f64], j: &Csr, x: &[f64]) -> Vec<f64> {
        (0..j.n)
            .map(|i| {
                let mut s = d[i] * x[i];
                for p in j.row_start[i]..j.row_start[i + 1] {
                    s -= j.vals[p] * x[j.cols[p]];
                }
                s
            })
            .collect()
    }

    #[test]
    fn solves_unsymmetric_systems() {
        // A ring with a hub (neuron 0 reads every other, every other reads 0 and its successor).
        let n = 40;
        let mut entries = Vec::new();
        for i in 1..n {
            entries.push((0, i, 0.3 / i as f64));
            entries.push((i, 0, -0.7));
            entries.push((i, 1 + i % (n - 1), 0.9));
            entries.push((i, i, 0.5));
        }
        let j = csr(n, &entries);
        assert!(valid_pattern(&j, n));
        let d: Vec<f64> = (0..n).map(|i| 3.0 + (i % 3) as f64).collect();
        let mut lu = SparseLu::new(&j);
        // Minimum degree puts the hub last, so the fill is O(n) (the ring's), not O(n^2).
        assert!(lu.nnz() < 8 * n, "fill {}", lu.nnz());
        assert!(lu.factor(&d, &j));
        let x_true: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b = apply(&d, &j, &x_true);
        lu.solve(&mut b);
        for (a, e) in b.iter().zip(&x_true) {
            assert!((a - e).abs() < 1e-12, "{a} vs {e}");
        }
        // Refactorising with other values reuses the layout.
        let d2: Vec<f64> = d.iter().map(|v| v * 10.0).collect();
        assert!(lu.factor(&d2, &j));
        let mut b = apply(&d2, &j, &x_true);
        lu.solve(&mut b);
        for (a, e) in b.iter().zip(&x_true) {
            assert!((a - e).abs() < 1e-12, "{a} vs {e}");
        }
    }

    #[test]
    fn integrator_chain_and_oscillator() {
        // rhs0 = y0 + y1, rhs1 = -y0 + y1: diag(d) - J = [[d-1, -1], [1, d-1]].
        let j = csr(2, &[(0, 0, 1.0), (0, 1, 1.0), (1, 0, -1.0), (1, 1, 1.0)]);
        let mut lu = SparseLu::new(&j);
        for d in [1.004, 1.4, 5.0] {
            assert!(lu.factor(&[d, d], &j));
            let mut b = [1.0, 2.0];
            lu.solve(&mut b);
            let r = apply(&[d, d], &j, &b);
            assert!((r[0] - 1.0).abs() < 1e-12 && (r[1] - 2.0).abs() < 1e-12, "{r:?}");
        }
    }

    #[test]
    fn singular_pivot_is_reported() {
        // diag(1) - [[1]] = 0.
        let j = csr(1, &[(0, 0, 1.0)]);
        let mut lu = SparseLu::new(&j);
        assert!(!lu.factor(&[1.0], &j));
        assert!(!lu.factor(&[f64::NAN], &j));
        assert!(lu.factor(&[2.0], &j));
        // An empty pattern: diag(d) alone.
        let j = csr(3, &[]);
        let mut lu = SparseLu::new(&j);
        assert!(lu.factor(&[1.0, 2.0, 4.0], &j));
        let mut b = [1.0, 1.0, 1.0];
        lu.solve(&mut b);
        assert_eq!(b, [1.0, 0.5, 0.25]);
    }

    #[test]
    fn dense_graphs_fall_back_to_degree_order_and_still_solve() {
        // Every row reads the first 120 columns (a hub's broadcast, chained through a dead
        // neuron) and its neighbour: a complete block, too dense for explicit elimination.
        let n = 300;
        let mut entries = Vec::new();
        for i in 0..n {
            for j in 0..120 {
                entries.push((i, j, 0.01 * ((i * 7 + j * 3) % 11) as f64 - 0.05));
            }
            if i >= 120 {
                entries.push((i, i, 0.5));
                entries.push((i, (i + 1) % n, 0.2));
            }
        }
        let j = csr(n, &entries);
        let complete: Vec<Vec<usize>> = (0..50).map(|v| (0..50).filter(|&u| u != v).collect()).collect();
        assert!(min_degree(&complete, 10_000).is_none());
        assert_eq!(min_degree(&complete, 100_000).map(|p| p.len()), Some(50));
        let mut lu = SparseLu::new(&j);
        let d = vec![4.0; n];
        assert!(lu.factor(&d, &j));
        let x_true: Vec<f64> = (0..n).map(|i| (i as f64 * 0.11).cos()).collect();
        let mut b = apply(&d, &j, &x_true);
        lu.solve(&mut b);
        for (a, e) in b.iter().zip(&x_true) {
            assert!((a - e).abs() < 1e-11, "{a} vs {e}");
        }
    }

    #[test]
    fn malformed_patterns_are_rejected() {
        let good = csr(2, &[(0, 1, 1.0), (1, 0, 1.0)]);
        assert!(valid_pattern(&good, 2));
        assert!(!valid_pattern(&good, 3));
        let mut bad = good.clone();
        bad.cols[0] = 5;
        assert!(!valid_pattern(&bad, 2));
        let mut bad = good.clone();
        bad.row_start = vec![0, 2, 1];
        assert!(!valid_pattern(&bad, 2));
        let mut bad = good.clone();
        bad.vals.pop();
        assert!(!valid_pattern(&bad, 2));
        let bad = Csr { n: 2, row_start: vec![0, 2, 2], cols: vec![1, 0], vals: vec![0.0; 2] };
        assert!(!valid_pattern(&bad, 2));
    }
}
