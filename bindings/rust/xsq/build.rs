//! Gives this package's binaries (tests, examples) an rpath to the folder of libxsq that xsq-sys
//! links (its `DEP_XSQ_LIBDIR`, from pkg-config's xsq.pc or XSQ_LIB_DIR), so `cargo test` and
//! `cargo run --example` need no LD_LIBRARY_PATH. Cargo passes link arguments to the package's own
//! binaries only: a program of yours that depends on `xsq` needs libxsq where the dynamic loader
//! looks (/usr, or /usr/local after ldconfig) or an rpath of its own (docs/rust.md).
fn main() {
    println!("cargo:rerun-if-env-changed=DEP_XSQ_LIBDIR");
    if let Ok(dir) = std::env::var("DEP_XSQ_LIBDIR") {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{}", dir);
    }
}
