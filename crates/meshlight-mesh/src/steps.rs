//! Long work cut into steps, for a caller without threads (a browser page):
//! the work is an `async fn` that awaits [`Pause::point`] between its passes
//! (and between chunks of its biggest loops), and the caller polls it once a
//! frame. Under [`Pause::never`] no point ever stops, and [`finish`] runs
//! the work to its end in one poll, exactly as the plain function would.
//!
//! ```
//! use meshlight_mesh::steps::{Pause, finish};
//! async fn count(pause: &Pause) -> u32 {
//!     let mut n = 0;
//!     for _ in 0..3 {
//!         n += 1;
//!         pause.point().await;
//!     }
//!     n
//! }
//! assert_eq!(finish(count(&Pause::never())), 3);
//! // A slice of zero stops at every point: three polls stop, the fourth ends.
//! let pause = Pause::every(std::time::Duration::ZERO);
//! let mut work = std::pin::pin!(count(&pause));
//! let mut polls = 1;
//! while meshlight_mesh::steps::poll_once(work.as_mut(), &pause).is_none() {
//!     polls += 1;
//! }
//! assert_eq!((polls, pause.stops()), (4, 3));
//! ```

use std::future::Future;
use std::pin::Pin;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering::Relaxed};
use std::task::{Context, Poll, Waker};
use std::time::Duration;

use web_time::Instant;

/// When work that runs in steps stops for the caller: after a slice of time
/// since the step began ([`Pause::begin`]), or never.
#[derive(Debug)]
pub struct Pause {
    /// The time a step may take; `None`: no step ever stops.
    slice: Option<Duration>,
    /// What the clock counts from.
    epoch: Instant,
    /// When the step under way began, in nanoseconds from `epoch`.
    begun: AtomicU64,
    /// Items a chunked loop does between two points.
    chunk: usize,
    /// How many times a point has stopped (for tests and logs).
    stops: AtomicUsize,
}

/// Items a chunked loop does between two points when steps stop: small
/// enough that a chunk of the heaviest loops (the neighbour search) takes
/// tens of milliseconds on one core.
const CHUNK: usize = 1 << 15;

impl Pause {
    /// No step ever stops: the work runs to its end in one poll.
    #[must_use]
    pub fn never() -> Pause {
        Pause {
            slice: None,
            epoch: Instant::now(),
            begun: AtomicU64::new(0),
            chunk: usize::MAX,
            stops: AtomicUsize::new(0),
        }
    }

    /// Each step stops at the first point reached after `slice` (zero: at
    /// every point).
    #[must_use]
    pub fn every(slice: Duration) -> Pause {
        Pause {
            slice: Some(slice),
            chunk: CHUNK,
            ..Pause::never()
        }
    }

    /// The same, with chunked loops doing `chunk` items between points (at
    /// least one).
    #[must_use]
    pub fn with_chunk(self, chunk: usize) -> Pause {
        Pause {
            chunk: if self.slice.is_some() {
                chunk.max(1)
            } else {
                usize::MAX
            },
            ..self
        }
    }

    /// Whether any step may stop.
    #[must_use]
    pub fn stepped(&self) -> bool {
        self.slice.is_some()
    }

    /// Marks the start of a step: the slice counts from now.
    pub fn begin(&self) {
        let ns = u64::try_from(self.epoch.elapsed().as_nanos()).unwrap_or(u64::MAX);
        self.begun.store(ns, Relaxed);
    }

    /// Whether the step under way has had its slice.
    #[must_use]
    pub fn due(&self) -> bool {
        self.slice.is_some_and(|s| {
            let now = u64::try_from(self.epoch.elapsed().as_nanos()).unwrap_or(u64::MAX);
            Duration::from_nanos(now.saturating_sub(self.begun.load(Relaxed))) >= s
        })
    }

    /// A place where the work may stop: a future that is pending once when
    /// the step has had its slice, and ready at once otherwise.
    #[must_use]
    pub fn point(&self) -> Point<'_> {
        Point {
            pause: self,
            stopped: false,
        }
    }

    /// Items a chunked loop does between two points (`usize::MAX` under
    /// [`Pause::never`]: the whole loop at once, on all cores).
    #[must_use]
    pub fn chunk(&self) -> usize {
        self.chunk
    }

    /// How many times a point has stopped so far.
    #[must_use]
    pub fn stops(&self) -> usize {
        self.stops.load(Relaxed)
    }
}

/// The future of [`Pause::point`].
#[derive(Debug)]
pub struct Point<'a> {
    pause: &'a Pause,
    stopped: bool,
}

impl Future for Point<'_> {
    type Output = ();

    fn poll(mut self: Pin<&mut Self>, _cx: &mut Context<'_>) -> Poll<()> {
        if self.stopped || !self.pause.due() {
            return Poll::Ready(());
        }
        self.stopped = true;
        self.pause.stops.fetch_add(1, Relaxed);
        // Nothing wakes it: the caller polls again at its next step.
        Poll::Pending
    }
}

/// Polls `work` for one step (the slice counted from now): its output once
/// it has ended, else `None`.
pub fn poll_once<F: Future + ?Sized>(work: Pin<&mut F>, pause: &Pause) -> Option<F::Output> {
    pause.begin();
    match work.poll(&mut Context::from_waker(Waker::noop())) {
        Poll::Ready(out) => Some(out),
        Poll::Pending => None,
    }
}

/// Runs `work` to its end here, step after step (one step when its pause is
/// [`Pause::never`]).
pub fn finish<F: Future>(work: F) -> F::Output {
    let mut work = std::pin::pin!(work);
    let mut cx = Context::from_waker(Waker::noop());
    loop {
        if let Poll::Ready(out) = work.as_mut().poll(&mut cx) {
            return out;
        }
    }
}

/// The ranges `0..len` in chunks of `pause.chunk()` (one range under
/// [`Pause::never`]; none when `len` is 0).
pub fn chunks(len: usize, pause: &Pause) -> impl Iterator<Item = std::ops::Range<usize>> {
    let step = pause.chunk().max(1);
    (0..len.div_ceil(step)).map(move |c| c * step..len.min(c.saturating_mul(step) + step))
}

#[cfg(test)]
mod tests {
    use super::{Pause, chunks, finish, poll_once};
    use std::time::Duration;

    #[test]
    fn a_pause_stops_only_when_its_slice_is_spent() {
        let never = Pause::never();
        assert!(!never.due() && !never.stepped());
        assert_eq!(never.chunk(), usize::MAX);
        let long = Pause::every(Duration::from_secs(3600));
        long.begin();
        assert!(!long.due());
        let zero = Pause::every(Duration::ZERO);
        zero.begin();
        assert!(zero.due());
        // Ten points in a long slice: one step.
        let work = async {
            for _ in 0..10 {
                long.point().await;
            }
            7
        };
        let mut work = std::pin::pin!(work);
        assert_eq!(poll_once(work.as_mut(), &long), Some(7));
        assert_eq!(long.stops(), 0);
        // Finish runs a stepped work to its end too.
        let work = async {
            for _ in 0..5 {
                zero.point().await;
            }
            9
        };
        assert_eq!(finish(work), 9);
        assert_eq!(zero.stops(), 5);
    }

    #[test]
    fn chunks_cover_the_range_once() {
        let never = Pause::never();
        assert_eq!(chunks(10, &never).collect::<Vec<_>>(), vec![0..10]);
        assert_eq!(chunks(0, &never).count(), 0);
        let p = Pause::every(Duration::ZERO).with_chunk(4);
        assert_eq!(chunks(10, &p).collect::<Vec<_>>(), vec![0..4, 4..8, 8..10]);
        assert_eq!(chunks(8, &p).collect::<Vec<_>>(), vec![0..4, 4..8]);
        // A chunk size asked of a pause that never stops is ignored.
        assert_eq!(Pause::never().with_chunk(3).chunk(), usize::MAX);
    }
}
