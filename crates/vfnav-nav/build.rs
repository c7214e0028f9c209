//! Puts an rpath to libtorch on this package's test binaries: in a workspace build the
//! descriptor crate it depends on has its `torch` feature (the shared script in
//! `crates/vfnav-policy/rpath.rs`).
include!("../vfnav-policy/rpath.rs");
