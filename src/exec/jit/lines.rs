//! [`Lines`]: an `f64` buffer on cache lines, for the vector kernels' loads.

/// A zeroed `f64` buffer that starts on a 64-byte boundary, so that 8 numbers at an index that is
/// a multiple of 8 are one cache line (and 4 numbers half of one), never split across two.
#[derive(Clone)]
pub(crate) struct Lines {
    lines: Vec<Line>,
    len: usize,
}

#[repr(C, align(64))]
#[derive(Clone, Copy)]
struct Line([f64; 8]);

impl Lines {
    /// `len` zeros.
    pub(crate) fn zeros(len: usize) -> Lines {
        Lines { lines: vec![Line([0.0; 8]); len.div_ceil(8)], len }
    }

    /// A copy of `v`.
    pub(crate) fn from(v: &[f64]) -> Lines {
        let mut l = Lines::zeros(v.len());
        l.copy_from_slice(v);
        l
    }
}

impl std::ops::Deref for Lines {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        // SAFETY: `Line` is `repr(C)` around `[f64; 8]` (64 bytes, no padding), so the lines are
        // `8 * lines.len() >= len` contiguous, initialised f64s.
        unsafe { std::slice::from_raw_parts(self.lines.as_ptr().cast(), self.len) }
    }
}

impl std::ops::DerefMut for Lines {
    fn deref_mut(&mut self) -> &mut [f64] {
        // SAFETY: as for `Deref`, and `&mut self` makes the borrow unique.
        unsafe { std::slice::from_raw_parts_mut(self.lines.as_mut_ptr().cast(), self.len) }
    }
}
