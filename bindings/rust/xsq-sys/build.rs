//! Links libxsq as pkg-config's `xsq.pc` describes it: `cmake --install` writes the file to
//! `<prefix>/lib/pkgconfig` (found with no configuration for /usr and /usr/local, else with
//! `PKG_CONFIG_PATH=<prefix>/lib/pkgconfig`), and a build folder has one for its own library in
//! `<build>/lib/pkgconfig` (docs/rust.md). `XSQ_LIB_DIR`, the 1.0.0 way, still names a folder
//! holding libxsq.so instead (it takes precedence; the header test then needs XSQ_INCLUDE_DIRS).
//!
//! Every binary of this package gets an rpath to that folder, so its tests run with no
//! LD_LIBRARY_PATH; the folder is handed to the crates that depend on this one as
//! `DEP_XSQ_LIBDIR` (the `xsq` crate's build script gives its own binaries the same rpath).
//! `XSQ_SYS_INCLUDE_DIRS` (compile time, ':'-separated) is xsq.pc's header folders and
//! `XSQ_SYS_FOUND_BY` how the library was found, for tests/header.rs.
use std::process::Command;

fn pkg_config(args: &[&str]) -> Result<String, String> {
    let program = std::env::var("PKG_CONFIG").unwrap_or_else(|_| "pkg-config".to_string());
    let out = Command::new(&program).arg("--print-errors").args(args).arg("xsq").output().map_err(
        |e| format!("cannot run {} ({}; Debian: apt-get install pkg-config)", program, e),
    )?;
    if !out.status.success() {
        let why = String::from_utf8_lossy(&out.stderr).trim().to_string();
        return Err(if why.is_empty() {
            format!("{} {} xsq failed", program, args.join(" "))
        } else {
            why
        });
    }
    Ok(String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    for var in [
        "XSQ_LIB_DIR",
        "PKG_CONFIG",
        "PKG_CONFIG_PATH",
        "PKG_CONFIG_LIBDIR",
        "PKG_CONFIG_SYSROOT_DIR",
    ] {
        println!("cargo:rerun-if-env-changed={}", var);
    }
    let (libdir, includes, found_by) = match std::env::var("XSQ_LIB_DIR") {
        Ok(dir) if !dir.is_empty() => (dir, String::new(), "XSQ_LIB_DIR"),
        _ => {
            let found = pkg_config(&["--variable=libdir"]).and_then(|libdir| {
                let cflags = pkg_config(&["--cflags-only-I"])?;
                Ok((libdir, cflags))
            });
            match found {
                Ok((libdir, cflags)) if !libdir.is_empty() => {
                    let dirs: Vec<&str> = cflags.split_whitespace().filter_map(|f| f.strip_prefix("-I")).collect();
                    (libdir, dirs.join(":"), "pkg-config")
                }
                Ok(_) => panic!("xsq-sys: pkg-config's xsq.pc has no libdir variable"),
                Err(why) => panic!(
                    "xsq-sys: libxsq was not found through pkg-config:\n  {}\n\
                     Install libxsq (cmake --install build --prefix PREFIX) and run cargo with \
                     PKG_CONFIG_PATH=PREFIX/lib/pkgconfig (nothing is needed for /usr and /usr/local), \
                     or use a build folder's library with PKG_CONFIG_PATH=BUILD/lib/pkgconfig \
                     (docs/rust.md)",
                    why.replace('\n', "\n  ")
                ),
            }
        }
    };
    println!("cargo:rustc-link-search=native={}", libdir);
    println!("cargo:rustc-link-lib=dylib=xsq");
    println!("cargo:rustc-link-arg=-Wl,-rpath,{}", libdir);
    println!("cargo:rustc-env=XSQ_SYS_INCLUDE_DIRS={}", includes);
    println!("cargo:rustc-env=XSQ_SYS_FOUND_BY={}", found_by);
    println!("cargo:libdir={}", libdir);
}
