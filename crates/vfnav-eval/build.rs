//! Puts an rpath to libtorch on every binary of this package (the shared script in
//! `crates/vfnav-policy/rpath.rs`).
include!("../vfnav-policy/rpath.rs");
