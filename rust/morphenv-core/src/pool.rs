//! All of the crate's threading, in two shapes:
//! - [`Pool`], a persistent pool of worker threads for scoped jobs: one job at a time, split into
//!   chunks the workers and the calling thread run together. [`EnvBatch`](crate::batch::EnvBatch)
//!   steps its chunks of envs on it, step after step, so its threads are kept between calls;
//! - [`parallel_map`], scoped threads for one call's independent, long items (the episodes of
//!   [`evaluate`](crate::evaluate)), started and joined by that call, cancellable between items.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;

use crate::error::{Error, Result};

pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// How long a worker keeps polling for the next job after finishing one before it blocks, and how
/// long the caller polls for the workers to finish before it blocks. Back-to-back batch steps then
/// skip the condition-variable round trip (10 to 20 us per wake-up on a virtual machine), while an
/// idle pool costs no CPU beyond this window.
const SPIN: std::time::Duration = std::time::Duration::from_micros(50);

/// Worker threads that run the chunks of one job at a time and wait in between.
pub(crate) struct Pool {
    shared: Arc<Shared>,
    handles: Vec<JoinHandle<()>>,
    /// The process that started the workers: after a `fork` the child has none of them.
    pub(crate) pid: u32,
}

#[derive(Default)]
struct Shared {
    state: Mutex<PoolState>,
    /// Mirrors of `state.generation` and `state.remaining`, for polling without the lock.
    generation: AtomicU64,
    remaining: AtomicUsize,
    work: Condvar,
    done: Condvar,
}

/// A job's function with its lifetime erased; see [`Pool::run`] for why that is sound.
#[derive(Clone, Copy)]
struct JobRef(&'static (dyn Fn(usize) + Sync));

#[derive(Default)]
struct PoolState {
    generation: u64,
    job: Option<JobRef>,
    /// Chunks `0..total` of the current job go to the workers; `next` is the next to hand out.
    next: usize,
    total: usize,
    /// Chunks not finished yet (handed out or not).
    remaining: usize,
    panic: Option<Box<dyn std::any::Any + Send>>,
    shutdown: bool,
}

impl Shared {
    /// Hands out the next chunk of the current job, if any: `(index, job)`.
    fn claim(s: &mut PoolState) -> Option<(usize, JobRef)> {
        (s.next < s.total).then(|| {
            s.next += 1;
            (s.next - 1, s.job.expect("a job while chunks remain"))
        })
    }

    /// Runs chunk `i` of `job` and records its completion (and its panic, if any).
    fn execute(&self, i: usize, job: JobRef) {
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| (job.0)(i)));
        let mut s = lock(&self.state);
        if let Err(payload) = result {
            s.panic.get_or_insert(payload);
        }
        s.remaining -= 1;
        self.remaining.store(s.remaining, Ordering::Release);
        if s.remaining == 0 {
            self.done.notify_all();
        }
    }
}

/// Polls `ready` for up to [`SPIN`]; true as soon as it holds.
fn spin_until(ready: impl Fn() -> bool) -> bool {
    let start = std::time::Instant::now();
    let mut polls = 0u32;
    while !ready() {
        polls += 1;
        if polls.is_multiple_of(64) {
            if start.elapsed() >= SPIN {
                return false;
            }
            // Leave the core to a thread that has work, if the cores are oversubscribed.
            std::thread::yield_now();
        }
        std::hint::spin_loop();
    }
    true
}

impl Pool {
    pub(crate) fn new() -> Self {
        Pool {
            shared: Arc::default(),
            handles: Vec::new(),
            pid: std::process::id(),
        }
    }

    pub(crate) fn ensure(&mut self, workers: usize) {
        while self.handles.len() < workers {
            let shared = Arc::clone(&self.shared);
            let handle = std::thread::Builder::new()
                .name(format!("morphenv-batch-{}", self.handles.len()))
                .spawn(move || worker(&shared))
                .expect("spawning a batch worker thread");
            self.handles.push(handle);
        }
    }

    /// Runs `job(i)` for `i` in `0..=workers`: `0..workers` on the pool (the caller helps with
    /// those no worker has picked up yet), `workers` on the calling thread, and returns when all
    /// are done. A panic in any of them is caught and handed back (the calling thread's own first),
    /// for the caller to report as an error; the pool stays ready for the next job.
    pub(crate) fn run(&self, workers: usize, job: &(dyn Fn(usize) + Sync)) -> std::thread::Result<()> {
        // SAFETY: the erased reference is only called by workers for a chunk they claimed under
        // the lock while this job was current, and this function does not return (even when `job`
        // panics on this thread) before `remaining` is 0, i.e. every claimed chunk has finished;
        // then the job is cleared under the lock. So no call outlives the borrow of `job`.
        let erased: &'static (dyn Fn(usize) + Sync) = unsafe { std::mem::transmute(job) };
        let shared = &*self.shared;
        {
            let mut s = lock(&shared.state);
            s.generation = s.generation.wrapping_add(1);
            s.job = Some(JobRef(erased));
            s.next = 0;
            s.total = workers;
            s.remaining = workers;
            s.panic = None;
            shared.remaining.store(workers, Ordering::Release);
            shared.generation.store(s.generation, Ordering::Release);
        }
        shared.work.notify_all();
        let mine = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| job(workers)));
        // Help with the chunks no worker has claimed yet, then wait for the others.
        loop {
            let claimed = Shared::claim(&mut lock(&shared.state));
            match claimed {
                Some((i, job)) => shared.execute(i, job),
                None => break,
            }
        }
        if !spin_until(|| shared.remaining.load(Ordering::Acquire) == 0) {
            let mut s = lock(&shared.state);
            while s.remaining > 0 {
                s = shared.done.wait(s).unwrap_or_else(|e| e.into_inner());
            }
        }
        let theirs = {
            let mut s = lock(&shared.state);
            s.job = None;
            s.panic.take()
        };
        mine?;
        theirs.map_or(Ok(()), Err)
    }
}

fn worker(shared: &Shared) {
    let mut seen = 0u64;
    // Poll before blocking only while jobs come back to back (the last idle gap was under
    // `SPIN`): a pool driven from Python, where a policy runs between steps, then never burns CPU
    // polling, while a tight stepping loop skips the wake-up latency.
    let mut poll = true;
    let mut s = lock(&shared.state);
    loop {
        if s.shutdown {
            return;
        }
        if s.generation != seen {
            if let Some((i, job)) = Shared::claim(&mut s) {
                drop(s);
                shared.execute(i, job);
                s = lock(&shared.state);
                continue;
            }
            seen = s.generation;
        }
        drop(s);
        let idle = std::time::Instant::now();
        let woke = poll && spin_until(|| shared.generation.load(Ordering::Acquire) != seen);
        s = lock(&shared.state);
        if !woke {
            while s.generation == seen && !s.shutdown {
                s = shared.work.wait(s).unwrap_or_else(|e| e.into_inner());
            }
        }
        poll = idle.elapsed() < SPIN;
    }
}

impl Drop for Pool {
    fn drop(&mut self) {
        if self.pid != std::process::id() {
            // A forked copy: its workers do not exist here, and joining them would never return.
            std::mem::forget(std::mem::take(&mut self.handles));
            return;
        }
        lock(&self.shared.state).shutdown = true;
        self.shared.work.notify_all();
        for h in self.handles.drain(..) {
            let _ = h.join();
        }
    }
}

/// `f(i)` for `i` in `0..n` on `threads` threads (0: one per core), each result in its own slot:
/// the output is in index order whatever the scheduling. Threads take the next index as they
/// finish, so uneven items balance. `cancel` is read before every item; a cancelled call is a
/// [`Error::State`] named `call`.
pub(crate) fn parallel_map<T: Send>(
    call: &str,
    n: usize,
    threads: usize,
    cancel: &AtomicBool,
    f: impl Fn(usize) -> Result<T> + Sync,
) -> Result<Vec<T>> {
    if n == 0 {
        return Ok(Vec::new());
    }
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    let threads = if threads == 0 { cores } else { threads }.clamp(1, n);
    let slots: Vec<Mutex<Option<Result<T>>>> = (0..n).map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    let work = || {
        loop {
            if cancel.load(Ordering::Relaxed) {
                return;
            }
            let i = next.fetch_add(1, Ordering::Relaxed);
            if i >= n {
                return;
            }
            let outcome = f(i);
            *lock(&slots[i]) = Some(outcome);
        }
    };
    let joined = std::thread::scope(|scope| {
        // A thread that cannot be spawned leaves its share to the others: the result is the same.
        let helpers: Vec<_> = (1..threads)
            .filter_map(|t| {
                std::thread::Builder::new()
                    .name(format!("morphenv-evaluate-{t}"))
                    .spawn_scoped(scope, work)
                    .ok()
            })
            .collect();
        let mine = std::panic::catch_unwind(std::panic::AssertUnwindSafe(work));
        let mut panicked = mine.err();
        for h in helpers {
            if let Err(payload) = h.join() {
                panicked.get_or_insert(payload);
            }
        }
        match panicked {
            Some(payload) => Err(Error::from_panic(&*payload)),
            None => Ok(()),
        }
    });
    joined?;
    if cancel.load(Ordering::Relaxed) {
        return Err(Error::state(call, "interrupted before every episode had run"));
    }
    slots
        .into_iter()
        .map(|slot| {
            slot.into_inner().unwrap_or_else(|e| e.into_inner()).unwrap_or_else(|| {
                Err(Error::Internal {
                    message: "an episode was never run".into(),
                })
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs one job of `workers + 1` chunks that counts the runs of each chunk and panics in chunk
    /// `panic_at`; the pool's verdict and the counts.
    fn counted_job(pool: &Pool, workers: usize, panic_at: Option<usize>) -> (std::thread::Result<()>, Vec<usize>) {
        let counts: Vec<AtomicUsize> = (0..=workers).map(|_| AtomicUsize::new(0)).collect();
        let result = pool.run(workers, &|i| {
            counts[i].fetch_add(1, Ordering::Relaxed);
            if panic_at == Some(i) {
                panic!("chunk {i} failed on purpose");
            }
        });
        (result, counts.iter().map(|c| c.load(Ordering::Relaxed)).collect())
    }

    #[test]
    fn a_panicking_chunk_comes_back_as_an_error_and_the_pool_keeps_working() {
        let mut pool = Pool::new();
        pool.ensure(3);
        // A worker's chunk, the last worker's, and the calling thread's own.
        for panic_at in [0, 2, 3] {
            let (result, counts) = counted_job(&pool, 3, Some(panic_at));
            let message = Error::from_panic(&*result.expect_err("the panic is handed back")).to_string();
            assert!(message.contains(&format!("chunk {panic_at} failed on purpose")), "{message}");
            assert_eq!(counts, [1; 4], "the other chunks still ran, each once");
            let (result, counts) = counted_job(&pool, 3, None);
            assert!(result.is_ok(), "the next job after a panic in chunk {panic_at}");
            assert_eq!(counts, [1; 4]);
        }
    }

    #[test]
    fn jobs_back_to_back_with_changing_worker_counts_run_every_chunk_once() {
        let mut pool = Pool::new();
        for round in 0..500 {
            let workers = [0, 1, 3, 2, 5, 1, 4][round % 7];
            pool.ensure(workers);
            let (result, counts) = counted_job(&pool, workers, None);
            assert!(result.is_ok());
            assert_eq!(counts, vec![1; workers + 1], "round {round}, {workers} workers");
        }
        assert_eq!(pool.handles.len(), 5, "workers are started once and kept");
    }
}
