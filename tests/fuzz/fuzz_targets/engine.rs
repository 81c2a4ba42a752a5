#![no_main]
//! The engine on arbitrary valid-typed models and options, through the service layer.
#[path = "../harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::engine(data));
