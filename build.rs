//! Compiles `proto/bearing/v1/bearing.proto` with protox (a pure-Rust protobuf compiler, so no
//! system `protoc` is needed) and hands the descriptor set to tonic-prost-build. The encoded
//! descriptor set is also written to `OUT_DIR/bearing_descriptor.bin` for server reflection.

use prost::Message;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    const PROTO: &str = "proto/bearing/v1/bearing.proto";
    println!("cargo:rerun-if-changed={PROTO}");
    println!("cargo:rerun-if-changed=build.rs");
    let fds = protox::compile([PROTO], ["proto"])?;
    let out = PathBuf::from(std::env::var("OUT_DIR")?);
    std::fs::write(out.join("bearing_descriptor.bin"), fds.encode_to_vec())?;
    tonic_prost_build::configure()
        .build_server(true)
        .build_client(true)
        .compile_fds(fds)?;
    Ok(())
}
