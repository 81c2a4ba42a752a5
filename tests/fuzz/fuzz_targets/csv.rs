#![no_main]
//! Measurement CSV through `api::csv::read_columns` and the fits / signal spectrum after it.
#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::csv(data));
