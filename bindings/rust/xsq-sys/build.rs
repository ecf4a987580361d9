//! Links libxsq: from the folder in XSQ_LIB_DIR (CMake sets it to the build's lib folder), else
//! wherever the linker finds -lxsq (an installed libxsq).
fn main() {
    println!("cargo:rerun-if-env-changed=XSQ_LIB_DIR");
    if let Ok(dir) = std::env::var("XSQ_LIB_DIR") {
        if !dir.is_empty() {
            println!("cargo:rustc-link-search=native={}", dir);
        }
    }
    println!("cargo:rustc-link-lib=dylib=xsq");
}
