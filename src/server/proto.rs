//! The generated gRPC code of `proto/bearing/v1/bearing.proto` (build.rs: protox +
//! tonic-prost-build) and its encoded descriptor set (for server reflection).

/// Package `bearing.v1`: messages, the `BearingDynamics` server and client.
#[allow(clippy::all, clippy::pedantic, missing_docs)]
pub mod v1 {
    tonic::include_proto!("bearing.v1");
}

/// The encoded `FileDescriptorSet` of the proto (reflection serves it).
pub const FILE_DESCRIPTOR_SET: &[u8] =
    include_bytes!(concat!(env!("OUT_DIR"), "/bearing_descriptor.bin"));
