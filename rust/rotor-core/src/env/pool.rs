//! The thread pool of the environment batches, safe across `fork`.
//!
//! A forked child (e.g. stable-baselines3's `SubprocVecEnv` with the `fork` start method)
//! inherits rayon's pool *object* but not its threads: using the global pool there deadlocks.
//! Batches therefore run on a pool owned by the current process id; a child builds its own on
//! first use and leaks the parent's copy (whose threads do not exist in the child). Thread count:
//! `RAYON_NUM_THREADS` if set, else all available cores.

use rayon::{ThreadPool, ThreadPoolBuilder};
use std::sync::{Arc, Mutex};

static POOL: Mutex<Option<(u32, Arc<ThreadPool>)>> = Mutex::new(None);

/// The current process's pool.
pub fn pool() -> Arc<ThreadPool> {
    let pid = std::process::id();
    let mut guard = POOL.lock().unwrap_or_else(|p| p.into_inner());
    if let Some((owner, pool)) = guard.as_ref() {
        if *owner == pid {
            return pool.clone();
        }
    }
    if let Some(inherited) = guard.take() {
        std::mem::forget(inherited);
    }
    let threads = std::env::var("RAYON_NUM_THREADS").ok().and_then(|v| v.parse::<usize>().ok()).unwrap_or(0);
    let pool = Arc::new(ThreadPoolBuilder::new().num_threads(threads).thread_name(|i| format!("rotor-env-{i}")).build().expect("building a thread pool"));
    *guard = Some((pid, pool.clone()));
    pool
}
