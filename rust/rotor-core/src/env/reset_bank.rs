//! The reset bank (`reset_bank=N`, issue 13): N episode starts shared by every env of the
//! process with the same configuration, each built once, lazily, and reused.
//!
//! Entry i is, bit for bit, the [`EpisodeSnapshot`] of a fresh episode right after a direct
//! `reset(seed = s_i)` with no options, where s_i = [`entry_seed`]\(i) is a fixed function of
//! i alone (SplitMix64). A banked reset draws i uniformly in [0, N) from the env's own stream,
//! restores entry i, keeps the env's stream and reseeds the simulation's sensor-noise generator
//! from it ([`super::Episode::reset`]). So one episode's start (speed, unbalance, phase, fault
//! duration and the state they lead to) is distributed exactly as a direct reset's; what
//! changes is that episodes share N starts, sampled with replacement.
//!
//! Sharing: banks live in a process-wide registry keyed by [`BankKey`] — a hash of everything
//! that determines an entry (the format version, the core's source fingerprint and the CPU's
//! SIMD level, the task and every [`EnvConfig`] field but `reset_bank`/`reset_bank_dir`, the
//! rotor, the simulation options and the baseline controller) — plus N and the cache
//! directory. Entries are built at most once (per-entry lock; an env drawing an entry another
//! env is building waits for it) from a pristine copy of the episode, so their content does not
//! depend on the thread count, the batch size or which env built them.
//!
//! Disk cache (`reset_bank_dir`): entry i of key k is `<dir>/<k>/<i>.json` (format version,
//! key, index, seed and snapshot; written atomically by rename, read back only if all match).
//! A second process with the same key starts warm. The key includes a hash of the core's
//! sources (build.rs), so a rebuilt simulator with other physics never reads stale entries.

use super::config::EnvConfig;
use super::episode::{Episode, EpisodeSnapshot, ResetOptions};
use crate::error::RotorError;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use crate::sim::SharedMaps;
use std::sync::{Arc, Mutex, OnceLock};

/// Version of the entry format and of the key's content; part of the key.
pub const FORMAT_VERSION: u32 = 1;

/// Largest `reset_bank`.
pub const MAX_ENTRIES: usize = 1 << 20;

/// Salt of the entry seeds ("rotorbnk").
const SALT: u64 = 0x726f_746f_7262_6e6b;

/// SplitMix64's output function.
fn splitmix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The seed s_i of entry i: output i + 1 of a SplitMix64 stream seeded with the bank salt.
pub fn entry_seed(i: u64) -> u64 {
    splitmix64(SALT.wrapping_add(i.wrapping_add(1).wrapping_mul(0x9e37_79b9_7f4a_7c15)))
}

/// FNV-1a, 128 bits: a stable hash (the same in every process and build) for the key.
fn fnv1a_128(bytes: &[u8]) -> u128 {
    const PRIME: u128 = 0x0000_0000_0100_0000_0000_0000_0000_013b;
    let mut h: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
    for &b in bytes {
        h ^= b as u128;
        h = h.wrapping_mul(PRIME);
    }
    h
}

/// What the floating-point results may depend on besides the sources: the SIMD level the
/// kernels dispatch to at run time (`multiversion` in the integrator).
fn cpu_level() -> String {
    #[cfg(target_arch = "x86_64")]
    {
        let f = [
            ("avx512f", std::arch::is_x86_feature_detected!("avx512f")),
            ("avx512vl", std::arch::is_x86_feature_detected!("avx512vl")),
            ("avx2", std::arch::is_x86_feature_detected!("avx2")),
            ("fma", std::arch::is_x86_feature_detected!("fma")),
        ];
        let on: Vec<&str> = f.iter().filter(|(_, on)| *on).map(|(n, _)| *n).collect();
        format!("x86_64 {}", on.join("+"))
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        std::env::consts::ARCH.to_string()
    }
}

/// The identity of a bank's entries: the hex hash of the text of everything that determines
/// them (see the module docs); `text` is kept for the cache directory's `key.txt`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct BankKey {
    pub hash: String,
    text: String,
}

impl BankKey {
    /// The key of `episode`'s entries (its configuration, rotor, simulation options and
    /// baseline controller, as built: call on a fresh episode).
    pub fn of(episode: &Episode) -> Self {
        let config = EnvConfig { reset_bank: 0, reset_bank_dir: None, ..episode.config().clone() };
        let config = serde_json::to_string(&config).expect("the configuration serialises");
        let rotor = serde_json::to_string(episode.simulation().rotor()).expect("the rotor serialises");
        // Debug prints every f64 in its shortest round-trip form: as exact as serialising.
        let text = format!(
            "rotor_gym reset bank, format {FORMAT_VERSION}\nrotor-core {} sources {}\ncpu {}\nsalt {SALT:#x}\ntask {:?}\nconfig {config}\nrotor {rotor}\nsimulation options {:?}\nbaseline {:?}\n",
            env!("CARGO_PKG_VERSION"),
            env!("ROTOR_CORE_SOURCE_HASH"),
            cpu_level(),
            episode.config().task,
            episode.simulation().options(),
            episode.baseline(),
        );
        Self { hash: format!("{:032x}", fnv1a_128(text.as_bytes())), text }
    }
}

struct Entry {
    value: OnceLock<Arc<EpisodeSnapshot>>,
    /// The period maps the entry's simulation held at its end (modal bases, free-flight maps),
    /// kept alive so that episodes restored from it find them in the shared caches instead of
    /// rebuilding them (an eigen-decomposition per speed); bitwise the same maps either way.
    maps: OnceLock<SharedMaps>,
    building: Mutex<()>,
}

/// N lazily built episode starts of one key (see the module docs).
pub struct ResetBank {
    key: BankKey,
    /// A fresh episode of the key (no bank of its own): each entry is built on a copy.
    template: Mutex<Episode>,
    entries: Vec<Entry>,
    dir: Option<PathBuf>,
    /// Entries simulated by this bank (not read from disk).
    builds: AtomicUsize,
}

impl std::fmt::Debug for ResetBank {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ResetBank").field("key", &self.key.hash).field("entries", &self.entries.len()).field("filled", &self.filled()).field("dir", &self.dir).finish()
    }
}

/// On disk: one entry.
#[derive(serde::Serialize, serde::Deserialize)]
struct DiskEntry {
    format: u32,
    key: String,
    index: u64,
    seed: u64,
    snapshot: EpisodeSnapshot,
}

type Registry = HashMap<(String, usize, Option<PathBuf>), Arc<ResetBank>>;
static BANKS: Mutex<Option<Registry>> = Mutex::new(None);

impl ResetBank {
    /// The process's bank of `template`'s key with `n` entries and this cache directory (created
    /// on first use): shared by every episode asking for the same.
    pub fn shared(template: &Episode, n: usize, dir: Option<&str>) -> Result<Arc<Self>, RotorError> {
        let key = BankKey::of(template);
        let dir = dir.map(|d| Path::new(d).join(&key.hash));
        let mut guard = BANKS.lock().unwrap_or_else(|p| p.into_inner());
        let registry = guard.get_or_insert_with(HashMap::new);
        let id = (key.hash.clone(), n, dir.clone());
        if let Some(bank) = registry.get(&id) {
            return Ok(bank.clone());
        }
        let bank = Self::create(template, key, n, dir)?;
        registry.insert(id, bank.clone());
        Ok(bank)
    }

    /// A bank of its own (not in the registry): tests build several of one key.
    pub(crate) fn create(template: &Episode, key: BankKey, n: usize, dir: Option<PathBuf>) -> Result<Arc<Self>, RotorError> {
        if let Some(d) = &dir {
            let io = |e: std::io::Error| RotorError::InvalidArgument { name: "reset_bank_dir", expected: "a directory that can be created and written".into(), got: format!("{}: {e}", d.display()) };
            std::fs::create_dir_all(d).map_err(io)?;
            let key_file = d.join("key.txt");
            if !key_file.exists() {
                write_atomically(&key_file, key.text.as_bytes()).map_err(io)?;
            }
        }
        let entries = (0..n).map(|_| Entry { value: OnceLock::new(), maps: OnceLock::new(), building: Mutex::new(()) }).collect();
        Ok(Arc::new(Self { key, template: Mutex::new(template.clone()), entries, dir, builds: AtomicUsize::new(0) }))
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    pub fn key(&self) -> &BankKey {
        &self.key
    }

    /// Entries built (or read from disk) so far.
    pub fn filled(&self) -> usize {
        self.entries.iter().filter(|e| e.value.get().is_some()).count()
    }

    /// Entries this bank simulated (the others of [`ResetBank::filled`] came from disk).
    pub fn builds(&self) -> usize {
        self.builds.load(Ordering::Relaxed)
    }

    /// Entry i: from memory, else from the disk cache, else built (once: concurrent callers
    /// wait for the first). An error (e.g. an interrupted build) leaves it unbuilt.
    pub fn entry(&self, i: usize) -> Result<Arc<EpisodeSnapshot>, RotorError> {
        let e = &self.entries[i];
        if let Some(s) = e.value.get() {
            return Ok(s.clone());
        }
        let _building = e.building.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(s) = e.value.get() {
            return Ok(s.clone());
        }
        let snapshot = match self.load(i) {
            Some(s) => s,
            None => {
                let (s, maps) = self.build_with_maps(i)?;
                let _ = e.maps.set(maps);
                self.save(i, &s);
                s
            }
        };
        let s = Arc::new(snapshot);
        let _ = e.value.set(s.clone());
        Ok(s)
    }

    /// Entry i as a direct reset builds it: a fresh episode reset with seed s_i, no options.
    pub fn build(&self, i: usize) -> Result<EpisodeSnapshot, RotorError> {
        self.build_with_maps(i).map(|(s, _)| s)
    }

    fn build_with_maps(&self, i: usize) -> Result<(EpisodeSnapshot, SharedMaps), RotorError> {
        let mut episode = self.template.lock().unwrap_or_else(|p| p.into_inner()).clone();
        episode.reset(Some(entry_seed(i as u64)), &ResetOptions::default())?;
        self.builds.fetch_add(1, Ordering::Relaxed);
        Ok((episode.snapshot(), episode.simulation().shared_maps()))
    }

    /// The period maps entry i keeps alive (built in this process; none if read from disk).
    pub fn entry_maps(&self, i: usize) -> Option<&SharedMaps> {
        self.entries[i].maps.get()
    }

    fn path(&self, i: usize) -> Option<PathBuf> {
        self.dir.as_ref().map(|d| d.join(format!("{i}.json")))
    }

    fn load(&self, i: usize) -> Option<EpisodeSnapshot> {
        let text = std::fs::read(self.path(i)?).ok()?;
        let d: DiskEntry = serde_json::from_slice(&text).ok()?;
        (d.format == FORMAT_VERSION && d.key == self.key.hash && d.index == i as u64 && d.seed == entry_seed(i as u64)).then_some(d.snapshot)
    }

    /// Best effort: a cache that cannot be written only costs the next process the build.
    fn save(&self, i: usize, snapshot: &EpisodeSnapshot) {
        let Some(path) = self.path(i) else { return };
        let d = DiskEntry { format: FORMAT_VERSION, key: self.key.hash.clone(), index: i as u64, seed: entry_seed(i as u64), snapshot: snapshot.clone() };
        if let Ok(text) = serde_json::to_vec(&d) {
            let _ = write_atomically(&path, &text);
        }
    }
}

/// Writes via a temporary file in the same directory and a rename, so that readers (other
/// processes) see the whole file or none.
fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension(format!("tmp.{}.{:?}", std::process::id(), std::thread::current().id()).replace(['(', ')'], ""));
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entry_seeds_are_distinct_and_fixed() {
        let seeds: std::collections::HashSet<u64> = (0..10_000).map(entry_seed).collect();
        assert_eq!(seeds.len(), 10_000);
        assert_eq!(entry_seed(0), entry_seed(0));
        assert_ne!(entry_seed(0), entry_seed(1));
    }

    #[test]
    fn fnv_128_matches_the_reference_values() {
        // FNV-1a 128 of "" is the offset basis; of "a", the published test vector.
        assert_eq!(fnv1a_128(b""), 0x6c62272e07bb014262b821756295c58d);
        assert_eq!(fnv1a_128(b"a"), 0xd228cb696f1a8caf78912b704e4a8964);
    }
}
