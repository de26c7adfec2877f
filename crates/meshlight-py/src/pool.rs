//! The module's own thread pool, in place of rayon's global one.
//!
//! Its size is `set_num_threads(n)`'s when that was called, else
//! `MESHLIGHT_NUM_THREADS`, else the caps that engines set for the libraries
//! they host (`RAYON_NUM_THREADS`, then `OMP_NUM_THREADS`: Dask sets the
//! latter to 1 in its workers, Ray to the task's CPUs), else the CPUs this
//! process may run on.
//!
//! A `fork()`ed child has none of its parent's threads, so a pool made
//! before the fork would wait for ever on workers that are not there (as
//! rayon's global pool does). The pool therefore remembers the process that
//! built it, and a call in another process builds a fresh one; the parent's
//! is leaked there, never dropped, since dropping it would signal threads
//! that do not exist.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use rayon::ThreadPool;

struct Built {
    pid: u32,
    pool: Arc<ThreadPool>,
}

static POOL: Mutex<Option<Built>> = Mutex::new(None);
/// `set_num_threads`'s choice; 0 when it was not called.
static CHOSEN: AtomicUsize = AtomicUsize::new(0);

/// A positive thread count from an environment variable.
fn env_count(name: &str) -> Option<usize> {
    std::env::var(name)
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok())
        .filter(|&n| n > 0)
}

/// The pool size when nothing was chosen, and where it came from.
pub fn default_threads() -> (usize, &'static str) {
    for name in [
        "MESHLIGHT_NUM_THREADS",
        "RAYON_NUM_THREADS",
        "OMP_NUM_THREADS",
    ] {
        if let Some(n) = env_count(name) {
            return (n, name);
        }
    }
    let cpus = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    (cpus, "cpus")
}

fn build(threads: usize) -> Result<ThreadPool, String> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("meshlight-{i}"))
        .build()
        .map_err(|e| format!("building the thread pool: {e}"))
}

/// The pool of this process, built on first use (and again after a fork).
pub fn pool() -> Result<Arc<ThreadPool>, String> {
    let pid = std::process::id();
    let mut slot = POOL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some(b) = slot.as_ref() {
        if b.pid == pid {
            return Ok(Arc::clone(&b.pool));
        }
        // Built by the parent before a fork: its threads are not here.
        std::mem::forget(slot.take());
    }
    let threads = match CHOSEN.load(Ordering::Relaxed) {
        0 => default_threads().0,
        n => n,
    };
    let pool = Arc::new(build(threads)?);
    *slot = Some(Built {
        pid,
        pool: Arc::clone(&pool),
    });
    Ok(pool)
}

/// Sets the pool size for the calls that follow (0: the default again).
/// The current pool, if any, is let go once running calls finish with it.
pub fn set_threads(n: usize) {
    CHOSEN.store(n, Ordering::Relaxed);
    let pid = std::process::id();
    let mut slot = POOL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some(b) = slot.take()
        && b.pid != pid
    {
        std::mem::forget(b);
    }
}

/// Runs `f` in a pool: this process's, or when `threads` is given, one of
/// that size made for this call.
pub fn run<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> Result<T, String> {
    match threads {
        Some(n) => Ok(build(n.max(1))?.install(f)),
        None => Ok(pool()?.install(f)),
    }
}
