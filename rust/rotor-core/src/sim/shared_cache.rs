//! Values built once and shared by every holder, keyed by what they depend on: the
//! spin-dependent matrices of a batch of environments (D = C + ΩG, the HHT iteration matrices,
//! the free-flight period map) are held once per distinct spin speed, not once per env.
//!
//! Entries are weak: a value lives while some simulation holds it. Builds run outside the lock
//! (a concurrent duplicate build is discarded in favour of the first one stored); every build
//! of a key computes the same bits, so sharing never changes results.

use std::collections::HashMap;
use std::hash::Hash;
use std::sync::{Arc, Mutex, Weak};

#[derive(Debug)]
pub struct SharedCache<K, V> {
    map: Mutex<HashMap<K, Weak<V>>>,
}

impl<K, V> Default for SharedCache<K, V> {
    fn default() -> Self {
        Self { map: Mutex::new(HashMap::new()) }
    }
}

impl<K: Hash + Eq + Copy, V> SharedCache<K, V> {
    fn lookup(&self, key: &K) -> Option<Arc<V>> {
        self.map.lock().unwrap_or_else(|p| p.into_inner()).get(key).and_then(Weak::upgrade)
    }

    /// The shared value for `key`, built by `build` if no holder has it; `None` (not cached)
    /// if the build fails.
    pub fn get_or_try_build(&self, key: K, build: impl FnOnce() -> Option<V>) -> Option<Arc<V>> {
        if let Some(v) = self.lookup(&key) {
            return Some(v);
        }
        let built = Arc::new(build()?);
        let mut map = self.map.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(existing) = map.get(&key).and_then(Weak::upgrade) {
            return Some(existing);
        }
        map.retain(|_, w| w.strong_count() > 0);
        map.insert(key, Arc::downgrade(&built));
        Some(built)
    }

    /// Makes `value` the shared value for `key` unless a live one is there (a value built
    /// elsewhere from the same model: every build of a key computes the same bits).
    pub fn adopt(&self, key: K, value: &Arc<V>) {
        let mut map = self.map.lock().unwrap_or_else(|p| p.into_inner());
        if map.get(&key).and_then(Weak::upgrade).is_none() {
            map.insert(key, Arc::downgrade(value));
        }
    }

    /// [`SharedCache::get_or_try_build`] for a build that cannot fail.
    pub fn get_or_build(&self, key: K, build: impl FnOnce() -> V) -> Arc<V> {
        self.get_or_try_build(key, || Some(build())).expect("infallible build")
    }
}

/// Bytes of an `Arc`'d payload apportioned to one of its holders.
pub fn apportioned(bytes: usize, arc_strong_count: usize) -> usize {
    bytes / arc_strong_count.max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shares_while_held_and_rebuilds_after_release() {
        let cache: SharedCache<u64, Vec<f64>> = SharedCache::default();
        let mut builds = 0;
        let a = cache.get_or_build(1, || { builds += 1; vec![1.0; 4] });
        let b = cache.get_or_build(1, || { builds += 1; vec![2.0; 4] });
        assert!(Arc::ptr_eq(&a, &b));
        assert_eq!(builds, 1);
        let c = cache.get_or_build(2, || { builds += 1; vec![3.0; 4] });
        assert_eq!((builds, c[0]), (2, 3.0));
        drop((a, b));
        let d = cache.get_or_build(1, || { builds += 1; vec![4.0; 4] });
        assert_eq!((builds, d[0]), (3, 4.0), "released values are rebuilt");
        assert!(cache.get_or_try_build(3, || None).is_none(), "failed builds are not cached");
    }
}
