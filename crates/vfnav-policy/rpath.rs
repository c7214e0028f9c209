// The build script of every package whose binaries load libtorch (`include!`d by their build.rs):
// an rpath to libtorch on them, so that `vfnav` and the tests run without LD_LIBRARY_PATH.
// `LIBTORCH` comes from `.cargo/config.toml` (made by `cargo xtask setup`); the path is resolved
// so that libtorch finds the CUDA libraries beside it.
fn main() {
    println!("cargo:rerun-if-env-changed=LIBTORCH");
    if let Ok(dir) = std::env::var("LIBTORCH") {
        let lib = std::path::Path::new(&dir).join("lib");
        let lib = lib.canonicalize().unwrap_or(lib);
        println!("cargo:rustc-link-arg=-Wl,-rpath,{}", lib.display());
    }
}
