//! Replays the committed fuzz corpora (`tests/fuzz/corpus/<target>/`) through the very
//! functions the cargo-fuzz targets run (`tests/fuzz/harness.rs`), so CI checks every input the
//! fuzzer kept — the regressions of the bugs it found included — with the stable toolchain and
//! no fuzzing tool. A panic in the harness is a broken invariant (README "Fuzzing").

#[path = "fuzz/harness.rs"]
mod harness;

use arbitrary::{Arbitrary, Unstructured};
use std::collections::BTreeMap;
use std::path::PathBuf;

fn corpus(target: &str) -> Vec<(String, Vec<u8>)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("tests/fuzz/corpus/{target}"));
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&p).unwrap())
        })
        .collect();
    files.sort();
    assert!(
        files.len() >= 10,
        "{target}: only {} corpus files",
        files.len()
    );
    files
}

/// Runs `f` on one input, naming the file if it panics.
fn replay(target: &str, name: &str, data: &[u8], f: impl FnOnce(&[u8])) {
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(data)));
    if let Err(p) = r {
        let msg = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        panic!("tests/fuzz/corpus/{target}/{name}: {msg}");
    }
}

#[test]
fn request_corpus() {
    // Every request type, both accepted and refused bodies, must be in the corpus.
    let mut seen: BTreeMap<(&str, bool), usize> = BTreeMap::new();
    for (name, data) in corpus("request") {
        // `harness::request` is exactly this.
        replay("request", &name, &data, |d| {
            if let Some((&sel, body)) = d.split_first() {
                let k = harness::request_kind(sel);
                let kind = harness::REQUEST_KINDS[k];
                *seen
                    .entry((kind, harness::check_request(k, body)))
                    .or_default() += 1;
            }
        });
    }
    for kind in harness::REQUEST_KINDS {
        for ok in [true, false] {
            assert!(
                seen.contains_key(&(kind, ok)),
                "no {kind} input with valid = {ok}: {seen:?}"
            );
        }
    }
}

#[test]
fn engine_corpus() {
    let mut seen: BTreeMap<&str, usize> = BTreeMap::new();
    for (name, data) in corpus("engine") {
        // `harness::engine` is exactly this.
        replay("engine", &name, &data, |d| {
            if let Ok(input) = harness::EngineInput::arbitrary_take_rest(Unstructured::new(d)) {
                *seen.entry(harness::run_engine(&input)).or_default() += 1;
            }
        });
    }
    for op in ["solve", "spectrum", "compare", "simulate", "sweep"] {
        assert!(
            seen.contains_key(op),
            "no {op} input in the engine corpus: {seen:?}"
        );
    }
}

#[test]
fn csv_corpus() {
    for (name, data) in corpus("csv") {
        replay("csv", &name, &data, harness::csv);
    }
}
