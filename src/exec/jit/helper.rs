//! A second core for the big sums: one helper thread for the whole process, which takes pieces
//! of a job while the calling thread takes the others.
//!
//! A job is `f(0)`, …, `f(pieces - 1)`: pieces that write disjoint outputs (a layer's rows, a
//! block of gradient sums), so the bits do not depend on who runs which piece, or on whether
//! the helper runs any. Each thread claims its next piece from one atomic ticket; the caller
//! returns once every piece is done. The caller never waits for the helper to *start*: a helper
//! that is asleep or busy elsewhere just claims nothing, and the caller runs every piece itself.
//!
//! The helper spins for [`SPIN`] after its last piece (a step's next layer comes within
//! microseconds), then parks until the next job. `RNNC_THREADS=1` keeps everything on the
//! calling thread, as does a machine with one core. Only one caller at a time gets the helper;
//! the others run their pieces alone.

use std::cell::UnsafeCell;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock, TryLockError};
use std::thread::{self, Thread};
use std::time::{Duration, Instant};

/// How long the helper spins for the next job before it parks.
const SPIN: Duration = Duration::from_micros(200);

/// A job's pieces, with the lifetime erased: valid while any of its pieces can be claimed or
/// is running (the caller waits for both before it returns).
type Job = *const (dyn Fn(usize) + Sync + 'static);

/// What the caller and the helper share.
struct Shared {
    /// The job's number (bits 32..64), and its pieces left to claim: from bit 0..16 (the
    /// caller's next) up to bits 16..32 (one past the helper's next).
    ticket: AtomicU64,
    /// Pieces of the current job that the helper has finished.
    finished: AtomicUsize,
    /// Whether a piece panicked on the helper.
    panicked: AtomicBool,
    /// The current job: written only when no piece is claimable or running.
    job: UnsafeCell<Option<Job>>,
    /// Whether the helper is parked (or about to park), so the caller must unpark it.
    sleeping: AtomicBool,
}

// SAFETY: `job` is written by the caller holding the helper's lock only while no piece of the
// previous job is claimable or running (`Helper::run` waits for that), and read by the helper
// only after it has claimed a piece of the current job, which the ticket's release/acquire
// orders after the write.
unsafe impl Sync for Shared {}
// SAFETY: as for `Sync`: the job pointer is only dereferenced under the ticket's protocol.
unsafe impl Send for Shared {}

/// The helper thread, and the number of the last job given to it.
struct Helper {
    shared: Arc<Shared>,
    thread: Thread,
    seq: u32,
}

/// The process's helper: `None` on one core or with `RNNC_THREADS=1`, or if it could not start.
fn helper() -> Option<&'static Mutex<Helper>> {
    static HELPER: OnceLock<Option<Mutex<Helper>>> = OnceLock::new();
    HELPER
        .get_or_init(|| {
            let one = std::env::var("RNNC_THREADS").is_ok_and(|v| v.trim() == "1");
            let cores = thread::available_parallelism().map_or(1, |n| n.get());
            if one || cores < 2 {
                return None;
            }
            let shared = Arc::new(Shared {
                ticket: AtomicU64::new(0),
                finished: AtomicUsize::new(0),
                panicked: AtomicBool::new(false),
                job: UnsafeCell::new(None),
                sleeping: AtomicBool::new(false),
            });
            let theirs = Arc::clone(&shared);
            let handle = thread::Builder::new().name("rnnc-helper".into()).spawn(move || work(&theirs)).ok()?;
            Some(Mutex::new(Helper { shared, thread: handle.thread().clone(), seq: 0 }))
        })
        .as_ref()
}

/// A buffer that the pieces of one job share between threads: each piece writes only its own
/// elements, and reads only elements that no piece of the job writes.
#[derive(Clone, Copy)]
pub(crate) struct Disjoint(*mut f64);

// SAFETY: see `Disjoint`: within a job no element is written by one piece and read or written
// by another, and the job's caller holds the buffer borrowed until every piece is done.
unsafe impl Send for Disjoint {}
unsafe impl Sync for Disjoint {}

impl Disjoint {
    /// `buf`, for the pieces of a job that [`split`] runs before `buf`'s borrow ends.
    pub(crate) fn new(buf: &mut [f64]) -> Self {
        Disjoint(buf.as_mut_ptr())
    }

    /// Element `k`.
    ///
    /// # Safety
    /// `k` is below the buffer's length, and no other piece writes element `k`.
    #[inline(always)]
    pub(crate) unsafe fn get(self, k: usize) -> f64 {
        // SAFETY: the caller's promise.
        unsafe { *self.0.add(k) }
    }

    /// Sets element `k`.
    ///
    /// # Safety
    /// `k` is below the buffer's length, and no other piece reads or writes element `k`.
    #[inline(always)]
    pub(crate) unsafe fn set(self, k: usize, v: f64) {
        // SAFETY: the caller's promise.
        unsafe { *self.0.add(k) = v }
    }

    /// The `len` elements from `o`.
    ///
    /// # Safety
    /// `o + len` is at most the buffer's length, no other piece touches these elements, and
    /// the slice is dropped before the job ends.
    #[inline(always)]
    pub(crate) unsafe fn slice<'a>(self, o: usize, len: usize) -> &'a mut [f64] {
        // SAFETY: the caller's promise.
        unsafe { std::slice::from_raw_parts_mut(self.0.add(o), len) }
    }
}

/// Runs `f(0..pieces)`, each piece once, on this thread and the helper (when it is free), and
/// returns when all are done. The pieces must be independent: their order is not defined.
pub(crate) fn split(pieces: usize, f: &(dyn Fn(usize) + Sync)) {
    if pieces > 1
        && let Some(h) = helper()
    {
        // A job that panicked left the helper idle and its state consistent (`Helper::run`
        // waits for the helper before it unwinds), so a poisoned lock is taken all the same.
        let h = match h.try_lock() {
            Ok(h) => Some(h),
            Err(TryLockError::Poisoned(p)) => Some(p.into_inner()),
            Err(TryLockError::WouldBlock) => None,
        };
        if let Some(mut h) = h {
            return h.run(pieces, f);
        }
    }
    (0..pieces).for_each(f);
}

/// Runs `f` on each of `items` (on this thread and the helper, as [`split`]), and returns when
/// all are done: for work on disjoint parts of buffers, such as `chunks_mut`.
pub(crate) fn split_each<T: Send>(items: Vec<T>, f: impl Fn(T) + Sync) {
    if items.len() < 2 {
        return items.into_iter().for_each(f);
    }
    // Each piece takes its own item: the locks are never contended.
    let items: Vec<Mutex<Option<T>>> = items.into_iter().map(|t| Mutex::new(Some(t))).collect();
    split(items.len(), &|i| {
        if let Some(t) = items[i].lock().ok().and_then(|mut t| t.take()) {
            f(t);
        }
    });
}

impl Helper {
    fn run(&mut self, pieces: usize, f: &(dyn Fn(usize) + Sync)) {
        let s = &*self.shared;
        // More pieces than the ticket holds run on this thread, after the others.
        let shared_pieces = pieces.min(0xFFFF);
        self.seq = self.seq.wrapping_add(1);
        // SAFETY: only the lifetime is erased; `f` outlives every use, since this returns only
        // when no piece is claimable or running.
        let job: Job = unsafe { std::mem::transmute::<*const (dyn Fn(usize) + Sync + '_), Job>(f) };
        // SAFETY: no piece of the previous job is claimable (its ticket is used up) or running
        // (the previous call waited for `finished`), so the helper does not read `job` now.
        unsafe { *s.job.get() = Some(job) };
        s.finished.store(0, Ordering::Relaxed);
        s.ticket.store((u64::from(self.seq) << 32) | ((shared_pieces as u64) << 16), Ordering::SeqCst);
        if s.sleeping.load(Ordering::SeqCst) {
            self.thread.unpark();
        }
        // Pieces claimed here, run or not: a panic here must not unwind `f` away while the
        // helper may still be running one of its pieces, so the rest are claimed unrun and the
        // helper's awaited before the panic goes on.
        let mut mine = 0;
        let ran = catch_unwind(AssertUnwindSafe(|| {
            while let Some(i) = claim(&s.ticket, false) {
                mine += 1;
                f(i);
            }
        }));
        if ran.is_err() {
            while claim(&s.ticket, false).is_some() {
                mine += 1;
            }
        }
        while s.finished.load(Ordering::Acquire) + mine < shared_pieces {
            std::hint::spin_loop();
        }
        // Read (and cleared) before any unwinding, so that it never fails a later job.
        let helper_panicked = s.panicked.swap(false, Ordering::Relaxed);
        if let Err(p) = ran {
            std::panic::resume_unwind(p);
        }
        (shared_pieces..pieces).for_each(f);
        if helper_panicked {
            panic!("a piece of a split job panicked on the helper thread");
        }
    }
}

/// Whether `ticket` has a piece left to claim.
fn claimable(ticket: u64) -> bool {
    ticket & 0xFFFF < (ticket >> 16) & 0xFFFF
}

/// Claims the next piece of the current job, if one is left: the caller takes them from the
/// front, the helper from the back, so that each core mostly sums the same pieces from job to
/// job and keeps their weights in its own cache.
fn claim(ticket: &AtomicU64, from_back: bool) -> Option<usize> {
    let mut t = ticket.load(Ordering::Acquire);
    while claimable(t) {
        let (next, piece) = if from_back { (t - (1 << 16), (t >> 16) & 0xFFFF) } else { (t + 1, t & 0xFFFF) };
        let piece = if from_back { piece - 1 } else { piece };
        match ticket.compare_exchange_weak(t, next, Ordering::AcqRel, Ordering::Acquire) {
            Ok(_) => return Some(piece as usize),
            Err(now) => t = now,
        }
    }
    None
}

/// The helper's loop: wait for a claimable piece (spinning, then parked), run what it can claim.
fn work(s: &Shared) {
    loop {
        let mut since = Instant::now();
        let mut spins = 0u32;
        while !claimable(s.ticket.load(Ordering::Acquire)) {
            std::hint::spin_loop();
            spins = spins.wrapping_add(1);
            if spins.is_multiple_of(128) && since.elapsed() > SPIN {
                s.sleeping.store(true, Ordering::SeqCst);
                if !claimable(s.ticket.load(Ordering::SeqCst)) {
                    thread::park();
                }
                s.sleeping.store(false, Ordering::SeqCst);
                since = Instant::now();
            }
        }
        while let Some(i) = claim(&s.ticket, true) {
            // SAFETY: a claimed piece's job was written before its ticket (see `Shared`), and
            // stays valid until the piece is counted in `finished`.
            if let Some(job) = unsafe { *s.job.get() } {
                // SAFETY: as above: the caller's `f` is alive until this piece is finished.
                let f = unsafe { &*job };
                if catch_unwind(AssertUnwindSafe(|| f(i))).is_err() {
                    s.panicked.store(true, Ordering::Relaxed);
                }
            }
            s.finished.fetch_add(1, Ordering::Release);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicU32;

    #[test]
    fn every_piece_runs_once_whoever_runs_it() {
        for pieces in [0, 1, 2, 7, 300] {
            for _ in 0..200 {
                let counts: Vec<AtomicU32> = (0..pieces).map(|_| AtomicU32::new(0)).collect();
                split(pieces, &|i| {
                    counts[i].fetch_add(1, Ordering::Relaxed);
                });
                assert!(counts.iter().all(|c| c.load(Ordering::Relaxed) == 1), "{pieces} pieces");
            }
        }
    }

    #[test]
    fn the_helper_takes_pieces_when_there_is_one() {
        let Some(_) = helper() else { return };
        let me = thread::current().id();
        let elsewhere = AtomicU32::new(0);
        // Other tests may hold the helper for a while (they run in parallel): try until it
        // takes a piece, for ten seconds at most.
        let start = Instant::now();
        while elsewhere.load(Ordering::Relaxed) == 0 && start.elapsed() < Duration::from_secs(10) {
            split(64, &|_| {
                // A piece long enough for a parked helper to wake before the caller is done.
                let t = Instant::now();
                while t.elapsed() < Duration::from_micros(5) {
                    std::hint::spin_loop();
                }
                if thread::current().id() != me {
                    elsewhere.fetch_add(1, Ordering::Relaxed);
                }
            });
        }
        assert!(elsewhere.load(Ordering::Relaxed) > 0, "the helper took no piece in 10 s");
    }

    #[test]
    fn a_piece_that_panics_fails_the_job_and_the_next_job_runs() {
        // The first piece or the last (the caller's and the helper's first claims), or both.
        for bad in [&[0][..], &[63], &[0, 63]] {
            let ran = catch_unwind(|| {
                split(64, &|i| {
                    if bad.contains(&i) {
                        panic!("piece {i}");
                    }
                })
            });
            assert!(ran.is_err(), "pieces {bad:?} panicked, and the job did not");
            let counts: Vec<AtomicU32> = (0..64).map(|_| AtomicU32::new(0)).collect();
            split(64, &|i| {
                counts[i].fetch_add(1, Ordering::Relaxed);
            });
            assert!(counts.iter().all(|c| c.load(Ordering::Relaxed) == 1));
        }
    }

    #[test]
    fn each_item_is_given_to_one_piece() {
        let mut data: Vec<u64> = (0..1000).collect();
        split_each(data.chunks_mut(64).collect(), |c| c.iter_mut().for_each(|x| *x = *x * 3 + 1));
        assert!(data.iter().enumerate().all(|(i, &x)| x == i as u64 * 3 + 1));
    }

    #[test]
    fn callers_on_many_threads_each_get_their_pieces_done() {
        thread::scope(|scope| {
            for t in 0..4u64 {
                scope.spawn(move || {
                    for round in 0..100u64 {
                        let out: Vec<AtomicU64> = (0..9).map(|_| AtomicU64::new(0)).collect();
                        split(9, &|i| out[i].store(t * 1000 + round + i as u64, Ordering::Relaxed));
                        for (i, o) in out.iter().enumerate() {
                            assert_eq!(o.load(Ordering::Relaxed), t * 1000 + round + i as u64);
                        }
                    }
                });
            }
        });
    }
}
