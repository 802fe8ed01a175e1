//! The worker pool libapriltag spreads a detection over, owned by alight so that it cannot call
//! a task read from freed memory.
//!
//! # Why
//! libapriltag 3.3 (Debian 12) creates its pool (`td->wp`, `common/workerpool.c`) in the first
//! detection with `nthreads > 1` and adds each stage's tasks to it without a lock, expecting the
//! workers to be asleep until `workerpool_run` wakes them. They are not always: a worker that
//! starts late (the pool is created inside the same detection that fills it) or wakes
//! spuriously takes a task while tasks are still being added, keeps a pointer into the task
//! array across the array's reallocation, and calls a function pointer read from the freed
//! block. alight's simulations died of it three times (SIGSEGV with the instruction pointer on
//! the heap). Upstream knows both races (AprilRobotics/apriltag issue 70, fixed for 3.4 in pull
//! request 339); Debian's 3.3 has neither fix, and the library does not export its pool
//! functions, so they cannot be replaced from outside.
//!
//! # How
//! The library touches `td->wp` only through `workerpool_add_task` (append to `tasks`, no lock),
//! `workerpool_run` (`end_count = 0`; lock; broadcast `startcond`; wait on `endcond` until
//! `end_count >= nthreads`; unlock; `taskspos = 0`; clear `tasks`), `workerpool_run_single`
//! (when `nthreads == 1`) and `workerpool_get_nthreads`, and it makes a pool of its own only
//! when `td->wp` is null or `td->nthreads` differs from the pool's. So [`WorkerPool`] lays out
//! the 3.3 struct, `td->wp` points at it, and its own workers keep one rule: they read the task
//! array only while a run is in progress, which `end_count < nthreads` says (the library resets
//! it after the last task was added; the workers hold it below `nthreads` until every task has
//! returned), and they copy a task out under the lock instead of keeping a pointer into the
//! array. The last worker to find no task left and none running sets `end_count = nthreads`:
//! that ends the run and hides the array again. A worker woken between runs finds
//! `end_count == nthreads` and sleeps on.
//!
//! The library never sees a pool it did not make: [`crate::Detector`] keeps `td->nthreads` equal
//! to the pool's and clears `td->wp` before `apriltag_detector_destroy`, so the library's
//! `workerpool_destroy` (which would join threads it never created) is never called on it.

use crate::ffi::ZArray;
use crate::VisionError;
use std::cell::UnsafeCell;
use std::os::raw::{c_int, c_void};
use std::ptr::{self, addr_of_mut};
use std::thread::JoinHandle;

/// `struct workerpool` of libapriltag 3.3 (`common/workerpool.c`, private to the library; the
/// layout is that of the Debian 12 package). The pthread types come from `libc`, so the layout
/// holds on every target the library is built for.
#[repr(C)]
pub(crate) struct RawPool {
    pub(crate) nthreads: c_int,
    pub(crate) tasks: *mut ZArray,
    pub(crate) taskspos: c_int,
    pub(crate) threads: *mut libc::pthread_t,
    pub(crate) status: *mut c_int,
    pub(crate) mutex: libc::pthread_mutex_t,
    pub(crate) startcond: libc::pthread_cond_t,
    pub(crate) endcond: libc::pthread_cond_t,
    pub(crate) end_count: c_int,
}

/// `struct task` of `common/workerpool.c`: the element of `tasks`.
#[repr(C)]
#[derive(Clone, Copy)]
pub(crate) struct RawTask {
    pub(crate) f: Option<unsafe extern "C" fn(*mut c_void)>,
    pub(crate) p: *mut c_void,
}

/// The library's struct first (`td->wp` points at it), then what alight's workers add. Every
/// field after construction is read and written under `raw.mutex` only, except where the
/// library itself writes without it (see the module documentation).
#[repr(C)]
struct Shared {
    raw: RawPool,
    /// Workers inside a task.
    busy: c_int,
    /// Set once, by `Drop`: the workers return.
    shutdown: bool,
}

/// A worker pool in libapriltag's layout with workers that never read the task array outside a
/// run. One per detector; not shared.
pub(crate) struct WorkerPool {
    /// Boxed: the library and the workers hold its address, and pthread objects must not move.
    shared: Box<UnsafeCell<Shared>>,
    workers: Vec<JoinHandle<()>>,
}

/// The raw pointer a worker thread is started with.
struct SharedPtr(*mut Shared);

// SAFETY: the pointee outlives every worker (`Drop` joins them before freeing it) and is only
// accessed under its mutex, or by the library on the detecting thread while no run is in
// progress and the workers keep off the task array.
unsafe impl Send for SharedPtr {}

/// A worker's stack: glibc's default for a thread created by `pthread_create`, which is what
/// the library's own workers get; the tasks were written for it.
const WORKER_STACK_BYTES: usize = 8 << 20;

impl WorkerPool {
    /// A pool of `threads` workers (`1` starts none: the library runs the tasks on the
    /// detecting thread).
    pub(crate) fn new(threads: u32) -> Result<WorkerPool, VisionError> {
        let nthreads = c_int::try_from(threads)
            .ok()
            .filter(|&n| n >= 1)
            .ok_or_else(|| VisionError::BadSettings {
                field: "threads",
                reason: format!("{threads} is not a worker count"),
            })?;
        let tasks = Box::into_raw(Box::new(ZArray {
            el_sz: std::mem::size_of::<RawTask>(),
            size: 0,
            alloc: 0,
            data: ptr::null_mut(),
        }));
        let shared = Box::new(UnsafeCell::new(Shared {
            raw: RawPool {
                nthreads,
                tasks,
                taskspos: 0,
                threads: ptr::null_mut(),
                status: ptr::null_mut(),
                mutex: libc::PTHREAD_MUTEX_INITIALIZER,
                startcond: libc::PTHREAD_COND_INITIALIZER,
                endcond: libc::PTHREAD_COND_INITIALIZER,
                // No run in progress: the library's first run resets it.
                end_count: nthreads,
            },
            busy: 0,
            shutdown: false,
        }));
        let mut pool = WorkerPool {
            shared,
            workers: Vec::new(),
        };
        if nthreads > 1 {
            for i in 0..nthreads {
                let shared = SharedPtr(pool.shared.get());
                let spawned = std::thread::Builder::new()
                    .name(format!("apriltag-{i}"))
                    .stack_size(WORKER_STACK_BYTES)
                    // SAFETY: see `SharedPtr`.
                    .spawn(move || unsafe { work(shared) });
                match spawned {
                    Ok(handle) => pool.workers.push(handle),
                    // `pool` drops here: the workers started so far are stopped and joined.
                    Err(e) => return Err(VisionError::WorkerPool(e.to_string())),
                }
            }
        }
        Ok(pool)
    }

    /// The address to store in `td->wp`.
    pub(crate) fn as_raw(&self) -> *mut c_void {
        self.shared.get().cast()
    }

    /// The worker count the library reads (`workerpool_get_nthreads`).
    pub(crate) fn threads(&self) -> u32 {
        // SAFETY: `nthreads` is written once, before any worker starts.
        let n = unsafe { (*self.shared.get()).raw.nthreads };
        n as u32
    }
}

/// A worker: tasks while a run is in progress, asleep otherwise.
///
/// # Safety
/// `shared` points to a live, initialized [`Shared`] that outlives the thread.
unsafe fn work(shared: SharedPtr) {
    let s = shared.0;
    // SAFETY: (the whole body) every access to `*s` is under `raw.mutex`, which this thread
    // holds except while it runs a task; fields are reached through raw pointers, never
    // references, because the library writes some of them from the detecting thread.
    unsafe {
        let raw = addr_of_mut!((*s).raw);
        let mutex = addr_of_mut!((*raw).mutex);
        libc::pthread_mutex_lock(mutex);
        loop {
            if (*s).shutdown {
                break;
            }
            if (*raw).end_count < (*raw).nthreads {
                let tasks = (*raw).tasks;
                let pos = (*raw).taskspos;
                if pos < (*tasks).size {
                    let task = ptr::read(
                        (*tasks)
                            .data
                            .add(pos as usize * std::mem::size_of::<RawTask>())
                            .cast::<RawTask>(),
                    );
                    (*raw).taskspos = pos + 1;
                    (*s).busy += 1;
                    libc::pthread_mutex_unlock(mutex);
                    // The library's destroy sends null tasks to stop its own workers; it is
                    // never called on this pool, and a null task is skipped all the same.
                    if let Some(f) = task.f {
                        f(task.p);
                    }
                    libc::pthread_mutex_lock(mutex);
                    (*s).busy -= 1;
                    continue;
                }
                if (*s).busy == 0 {
                    // Every task has returned: the run is over.
                    (*raw).end_count = (*raw).nthreads;
                    libc::pthread_cond_broadcast(addr_of_mut!((*raw).endcond));
                }
            }
            libc::pthread_cond_wait(addr_of_mut!((*raw).startcond), mutex);
        }
        libc::pthread_mutex_unlock(mutex);
    }
}

impl Drop for WorkerPool {
    fn drop(&mut self) {
        let s = self.shared.get();
        // SAFETY: no run is in progress (runs happen inside a detect call, which holds the
        // detector mutably); the workers are stopped and joined before the pthread objects and
        // the task array are freed.
        unsafe {
            let raw = addr_of_mut!((*s).raw);
            let mutex = addr_of_mut!((*raw).mutex);
            libc::pthread_mutex_lock(mutex);
            (*s).shutdown = true;
            libc::pthread_cond_broadcast(addr_of_mut!((*raw).startcond));
            libc::pthread_mutex_unlock(mutex);
            for worker in self.workers.drain(..) {
                // A worker cannot panic (it calls C and touches plain fields).
                let _ = worker.join();
            }
            libc::pthread_mutex_destroy(mutex);
            libc::pthread_cond_destroy(addr_of_mut!((*raw).startcond));
            libc::pthread_cond_destroy(addr_of_mut!((*raw).endcond));
            let tasks = (*raw).tasks;
            // The library grows the array with realloc.
            libc::free((*tasks).data.cast());
            drop(Box::from_raw(tasks));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    use std::sync::mpsc;
    use std::time::Duration;

    /// What `workerpool_add_task` does in 3.3 (zarray_add: grow by doubling from 8 with
    /// realloc, copy, then count), without a lock, as the library does.
    unsafe fn add_task(pool: &WorkerPool, f: unsafe extern "C" fn(*mut c_void), p: *mut c_void) {
        // SAFETY: the caller holds the pool between runs (no worker reads the task array), as
        // the library's own caller does; the array is the pool's live zarray.
        unsafe {
            let za = (*pool.shared.get()).raw.tasks;
            if (*za).size + 1 > (*za).alloc {
                let mut alloc = (*za).alloc.max(8);
                while alloc < (*za).size + 1 {
                    alloc *= 2;
                }
                (*za).data = libc::realloc((*za).data.cast(), alloc as usize * (*za).el_sz).cast();
                assert!(!(*za).data.is_null());
                (*za).alloc = alloc;
            }
            let slot = (*za).data.add((*za).size as usize * (*za).el_sz);
            ptr::write(slot.cast::<RawTask>(), RawTask { f: Some(f), p });
            (*za).size += 1;
        }
    }

    /// What `workerpool_run` does in 3.3 for `nthreads > 1`.
    unsafe fn run(pool: &WorkerPool) {
        // SAFETY: the pool is live and initialised; the counters are touched under its mutex
        // or, after the workers are done, by this thread alone, as in the library.
        unsafe {
            let raw = addr_of_mut!((*pool.shared.get()).raw);
            (*raw).end_count = 0;
            libc::pthread_mutex_lock(addr_of_mut!((*raw).mutex));
            libc::pthread_cond_broadcast(addr_of_mut!((*raw).startcond));
            while (*raw).end_count < (*raw).nthreads {
                libc::pthread_cond_wait(addr_of_mut!((*raw).endcond), addr_of_mut!((*raw).mutex));
            }
            libc::pthread_mutex_unlock(addr_of_mut!((*raw).mutex));
            (*raw).taskspos = 0;
            (*(*raw).tasks).size = 0;
        }
    }

    /// A spurious wake-up of every sleeping worker, as `pthread_cond_wait` may deliver.
    unsafe fn wake_all(pool: &WorkerPool) {
        // SAFETY: the pool's mutex and condition variable are live and initialised.
        unsafe {
            let raw = addr_of_mut!((*pool.shared.get()).raw);
            libc::pthread_mutex_lock(addr_of_mut!((*raw).mutex));
            libc::pthread_cond_broadcast(addr_of_mut!((*raw).startcond));
            libc::pthread_mutex_unlock(addr_of_mut!((*raw).mutex));
        }
    }

    struct Round {
        started: AtomicBool,
        early: AtomicUsize,
        done: AtomicUsize,
    }

    unsafe extern "C" fn task(p: *mut c_void) {
        // SAFETY: `p` is the test's `Round`, alive until the run returns.
        let round = unsafe { &*(p as *const Round) };
        if !round.started.load(Ordering::SeqCst) {
            round.early.fetch_add(1, Ordering::SeqCst);
        }
        std::thread::yield_now();
        round.done.fetch_add(1, Ordering::SeqCst);
    }

    /// Runs `body` on another thread and fails the test if it has not finished in time (a
    /// pool that loses a wake-up would hang the test instead).
    fn within(limit: Duration, body: impl FnOnce() + Send + 'static) {
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            body();
            let _ = tx.send(());
        });
        rx.recv_timeout(limit)
            .expect("the pool finished its runs before the deadline");
    }

    #[test]
    fn workers_woken_while_tasks_are_added_run_nothing_before_the_run() {
        within(Duration::from_secs(120), || {
            for threads in [2, 4, 8] {
                let pool = WorkerPool::new(threads).expect("pool");
                for _ in 0..200 {
                    let round = Round {
                        started: AtomicBool::new(false),
                        early: AtomicUsize::new(0),
                        done: AtomicUsize::new(0),
                    };
                    let p = &round as *const Round as *mut c_void;
                    // 100 tasks: the array is reallocated four times while workers are woken.
                    // SAFETY: the pool is alive; `round` outlives the run.
                    unsafe {
                        for i in 0..100 {
                            add_task(&pool, task, p);
                            if i % 10 == 0 {
                                wake_all(&pool);
                            }
                        }
                        round.started.store(true, Ordering::SeqCst);
                        run(&pool);
                    }
                    assert_eq!(round.early.load(Ordering::SeqCst), 0, "{threads} workers");
                    // The run returned only after every task had.
                    assert_eq!(round.done.load(Ordering::SeqCst), 100, "{threads} workers");
                }
            }
        });
    }

    #[test]
    fn a_run_without_tasks_returns_and_a_pool_without_runs_drops() {
        within(Duration::from_secs(60), || {
            let pool = WorkerPool::new(4).expect("pool");
            // SAFETY: the pool is alive.
            unsafe { run(&pool) };
            drop(pool);
            drop(WorkerPool::new(3).expect("pool"));
            assert_eq!(WorkerPool::new(1).expect("pool").threads(), 1);
        });
    }

    #[test]
    fn the_library_fills_and_empties_the_declared_task_array() {
        // A pool the library makes itself with one thread starts no worker, so reading it back
        // races with nothing: its fields sit where `RawPool` puts them.
        use crate::ffi::{self, Family, ImageU8};
        let fam = Family::create(alight_core::TagFamily::Tag16h5).expect("family");
        let mut pixels: Vec<u8> = (0..64 * 64)
            .map(|i| ((i % 64 / 8 + i / 512) % 2 * 200) as u8)
            .collect();
        // SAFETY: create/destroy pair; the image outlives the detection; `fam` outlives `td`.
        unsafe {
            let td = ffi::apriltag_detector_create();
            assert!(!td.is_null());
            assert!(
                (*td).wp.is_null(),
                "3.3 makes its pool in the first detection"
            );
            ffi::apriltag_detector_add_family_bits(td, fam.as_ptr(), 0);
            (*td).nthreads = 1;
            let mut im = ImageU8 {
                width: 64,
                height: 64,
                stride: 64,
                buf: pixels.as_mut_ptr(),
            };
            let list = ffi::apriltag_detector_detect(td, &mut im);
            assert!(!list.is_null());
            ffi::apriltag_detections_destroy(list);
            let wp = (*td).wp as *const RawPool;
            assert!(!wp.is_null());
            assert_eq!((*wp).nthreads, 1);
            let tasks = (*wp).tasks;
            assert!(!tasks.is_null());
            assert_eq!((*tasks).el_sz, std::mem::size_of::<RawTask>());
            // The stages' tasks went through the array (it grew) and were cleared after.
            assert!((*tasks).alloc >= 8, "alloc {}", (*tasks).alloc);
            assert_eq!((*tasks).size, 0);
            assert_eq!((*wp).taskspos, 0);
            assert!((*wp).threads.is_null());
            assert_eq!((*wp).end_count, 0);
            ffi::apriltag_detector_destroy(td);
        }
    }

    #[test]
    fn zero_workers_is_refused() {
        assert!(matches!(
            WorkerPool::new(0),
            Err(VisionError::BadSettings {
                field: "threads",
                ..
            })
        ));
    }
}
