//! ROTOR_CORE_SOURCE_HASH: a fingerprint (FNV-1a 64) of every file under src/ and of the
//! workspace's Cargo.lock (the dependency versions), so that caches of simulated results (the
//! reset bank's disk cache) are keyed by the code that made them.

use std::path::Path;

fn visit(dir: &Path, files: &mut Vec<std::path::PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            visit(&p, files);
        } else {
            files.push(p);
        }
    }
}

fn main() {
    println!("cargo:rerun-if-changed=src");
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let root = manifest.join("src");
    let mut files = Vec::new();
    visit(&root, &mut files);
    files.sort();
    let lock = manifest.join("../../Cargo.lock");
    if lock.exists() {
        println!("cargo:rerun-if-changed=../../Cargo.lock");
        files.push(lock);
    }
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    };
    for f in &files {
        let rel = f.strip_prefix(&root).map(Path::to_path_buf).unwrap_or_else(|_| f.file_name().map(Into::into).unwrap_or_default());
        eat(rel.to_string_lossy().as_bytes());
        eat(&[0]);
        eat(&std::fs::read(f).unwrap_or_default());
        eat(&[0]);
    }
    println!("cargo:rustc-env=ROTOR_CORE_SOURCE_HASH={h:016x}");
}
