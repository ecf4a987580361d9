//! The Rust declarations against the C header, checked by the C compiler rather than by parsing C.
//!
//! From `xsq_sys::declarations()` (generated from the same tokens as the `extern "C"` block) this
//! test writes a C file that includes `xsq/xsq.h` and `xsq/experimental.h` and asserts, for every function,
//! `__builtin_types_compatible_p(__typeof__(&f), <the Rust declaration's C type>)`: return type,
//! parameter count, each parameter's type with its pointer levels and `const`ness, and the
//! callbacks' full signatures. The same file checks the status codes' values, `xsq_pair`'s layout
//! and the ABI major. The names are compared with tests/capi/exported_symbols.txt (which another
//! test keeps equal to what libxsq.so exports), so a function added to the header and the library
//! but not here fails too. A control run shows the compiler rejects a declaration with a wrong
//! integer width or a dropped `const`.
//!
//! `cargo test` runs it with no variable: the C compiler is `XSQ_CC`, else `CC`, else `cc`; the
//! header folders `XSQ_INCLUDE_DIRS` (':'-separated), else those of pkg-config's xsq.pc (the build
//! script's); the exported names `XSQ_EXPORTED_SYMBOLS` (ctest gives tests/capi/exported_symbols.txt),
//! else what `nm -D` reads in the libxsq.so.1 this process loaded.

use std::collections::BTreeSet;
use std::ffi::CStr;
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

fn c_compiler() -> String {
    std::env::var("XSQ_CC").or_else(|_| std::env::var("CC")).unwrap_or_else(|_| "cc".to_string())
}

fn include_dirs() -> String {
    if let Ok(dirs) = std::env::var("XSQ_INCLUDE_DIRS") {
        return dirs;
    }
    if env!("XSQ_SYS_FOUND_BY") != "pkg-config" {
        panic!(
            "XSQ_INCLUDE_DIRS is not set, and xsq-sys was linked through {}, which names no header \
             folder: set XSQ_INCLUDE_DIRS to the folders of xsq/xsq.h, xsq/version.h and \
             xsq/sys/plugin.h (':'-separated), or let pkg-config's xsq.pc give them (docs/rust.md)",
            env!("XSQ_SYS_FOUND_BY")
        );
    }
    env!("XSQ_SYS_INCLUDE_DIRS").to_string() // empty for /usr/include, which the compiler reads
}

/// The file of the libxsq.so this process loaded, from /proc/self/maps.
fn loaded_library() -> String {
    assert_eq!(unsafe { xsq_sys::xsq_abi_version() }, xsq_sys::XSQ_ABI_VERSION);
    let maps = std::fs::read_to_string("/proc/self/maps").expect("cannot read /proc/self/maps");
    maps.lines()
        .filter_map(|line| line.find('/').map(|i| &line[i..]))
        .find(|path| {
            Path::new(path)
                .file_name()
                .map_or(false, |n| n.to_string_lossy().starts_with("libxsq.so"))
        })
        .expect("no libxsq.so is mapped in this process")
        .to_string()
}

/// The names libxsq exports: XSQ_EXPORTED_SYMBOLS's lines, else the defined dynamic symbols of the
/// library loaded (as tests/capi/check_symbols.cmake reads them; the version node XSQ_1 left out).
fn exported_names() -> Vec<String> {
    if let Ok(path) = std::env::var("XSQ_EXPORTED_SYMBOLS") {
        let text = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("XSQ_EXPORTED_SYMBOLS={}: {}", path, e));
        return text.lines().map(str::trim).filter(|l| !l.is_empty()).map(String::from).collect();
    }
    let lib = loaded_library();
    let out =
        Command::new("nm").args(["-D", "--defined-only"]).arg(&lib).output().unwrap_or_else(|e| {
            panic!(
            "cannot run nm on {} ({}): install binutils, or set XSQ_EXPORTED_SYMBOLS to the source \
             tree's tests/capi/exported_symbols.txt",
            lib, e
        )
        });
    assert!(
        out.status.success(),
        "nm -D --defined-only {}: {}",
        lib,
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let names: Vec<String> = text
        .lines()
        .filter_map(|line| {
            let fields: Vec<&str> = line.split_whitespace().collect();
            match fields.as_slice() {
                [_, kind, name] if *kind != "A" => {
                    Some(name.split('@').next().unwrap().to_string())
                }
                _ => None,
            }
        })
        .collect();
    assert!(!names.is_empty(), "nm -D found no symbol in {}", lib);
    names
}

fn c_checks(declarations: &[(&'static str, String)]) -> String {
    // The experimental tier is declared too (its opt-in macro), and the deprecated constructors'
    // addresses are taken without their warnings.
    let mut c = String::from(
        "#define XSQ_EXPERIMENTAL_API\n#define XSQ_NO_DEPRECATION_WARNINGS\n#include <stddef.h>\n#include \"xsq/xsq.h\"\n#include \"xsq/experimental.h\"\n\n",
    );
    for (name, ty) in declarations {
        writeln!(
            c,
            "_Static_assert(__builtin_types_compatible_p(__typeof__(&{name}), {ty}),\n               \"{name}: the Rust declaration is {ty}\");"
        ).unwrap();
    }
    for (name, code) in xsq_sys::STATUS_CODES {
        writeln!(c, "_Static_assert({name} == {}, \"{name} is {} in Rust\");", code.0, code.0)
            .unwrap();
    }
    writeln!(
        c,
        "_Static_assert(sizeof(xsq_status) == {}, \"xsq_status is not int-sized\");",
        std::mem::size_of::<xsq_sys::xsq_status>()
    )
    .unwrap();
    let pair = xsq_sys::xsq_pair {
        state: std::ptr::null(),
        state_len: 0,
        action: std::ptr::null(),
        action_len: 0,
    };
    let base = &pair as *const _ as usize;
    let offsets = [
        ("state", &pair.state as *const _ as usize - base),
        ("state_len", &pair.state_len as *const _ as usize - base),
        ("action", &pair.action as *const _ as usize - base),
        ("action_len", &pair.action_len as *const _ as usize - base),
    ];
    for (field, offset) in offsets {
        writeln!(c, "_Static_assert(offsetof(xsq_pair, {field}) == {offset}, \"xsq_pair.{field} is at {offset} in Rust\");").unwrap();
    }
    writeln!(
        c,
        "_Static_assert(sizeof(xsq_pair) == {0}, \"xsq_pair is {0} bytes in Rust\");",
        std::mem::size_of::<xsq_sys::xsq_pair>()
    )
    .unwrap();
    writeln!(
        c,
        "_Static_assert(XSQ_ABI_VERSION == {0}, \"xsq-sys is written for ABI {0}\");",
        xsq_sys::XSQ_ABI_VERSION
    )
    .unwrap();
    c
}

/// Compiles `source` (syntax only) against the headers; returns the compiler's success and output.
fn compile(file: &str, source: &str) -> (bool, String) {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let path = dir.join(file);
    std::fs::write(&path, source).unwrap();
    let compiler = c_compiler();
    let mut cmd = Command::new(&compiler);
    cmd.args(["-std=gnu11", "-fsyntax-only", "-Wall", "-Werror"]);
    for include in include_dirs().split(':').filter(|s| !s.is_empty()) {
        cmd.arg(format!("-I{}", include));
    }
    let out = cmd.arg(&path).output().unwrap_or_else(|e| {
        panic!("cannot run the C compiler {} ({}): set XSQ_CC (or CC) to one", compiler, e)
    });
    (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn every_declaration_has_the_type_of_the_header() {
    let declarations = xsq_sys::declarations();
    let (ok, errors) = compile("xsq_sys_header_check.c", &c_checks(&declarations));
    assert!(ok, "the Rust declarations differ from xsq/xsq.h:\n{}", errors);
}

#[test]
fn the_check_rejects_a_wrong_width_and_a_dropped_const() {
    let mut declarations = xsq_sys::declarations();
    for (name, ty) in declarations.iter_mut() {
        if *name == "xsq_env_seed" {
            assert_eq!(ty, "xsq_status (*)(xsq_env*, uint64_t)");
            *ty = "xsq_status (*)(xsq_env*, uint32_t)".to_string();
        }
        if *name == "xsq_agent_get_q" {
            assert_eq!(ty, "xsq_status (*)(xsq_agent const*, double*, size_t, size_t*)");
            *ty = ty.replace("xsq_agent const*", "xsq_agent*");
        }
    }
    let (ok, errors) = compile("xsq_sys_header_control.c", &c_checks(&declarations));
    assert!(!ok, "the compiler accepted altered declarations");
    assert!(errors.contains("xsq_env_seed: the Rust declaration is"), "{}", errors);
    assert!(errors.contains("xsq_agent_get_q: the Rust declaration is"), "{}", errors);
    assert_eq!(errors.matches("the Rust declaration is").count(), 2, "{}", errors);
}

#[test]
fn every_exported_function_is_declared_once() {
    let names = exported_names();
    let exported: BTreeSet<&str> = names.iter().map(String::as_str).collect();
    let declarations = xsq_sys::declarations();
    let declared: BTreeSet<&str> = declarations.iter().map(|(name, _)| *name).collect();
    assert_eq!(declared.len(), declarations.len(), "a function is declared twice");
    let missing: Vec<_> = exported.difference(&declared).collect();
    let extra: Vec<_> = declared.difference(&exported).collect();
    assert!(
        missing.is_empty() && extra.is_empty(),
        "not declared: {:?}; not exported: {:?}",
        missing,
        extra
    );
}

#[test]
fn the_status_codes_are_all_the_library_knows() {
    // The codes are dense from 0; the library names each one and none after the last.
    let unknown = unsafe { CStr::from_ptr(xsq_sys::xsq_status_string(xsq_sys::xsq_status(-1))) };
    for (i, (_, code)) in xsq_sys::STATUS_CODES.iter().enumerate() {
        assert_eq!(code.0, i as i32);
        let text = unsafe { CStr::from_ptr(xsq_sys::xsq_status_string(*code)) };
        assert_ne!(text, unknown, "status {} has no text in the library", code.0);
    }
    let next = xsq_sys::xsq_status(xsq_sys::STATUS_CODES.len() as i32);
    let text = unsafe { CStr::from_ptr(xsq_sys::xsq_status_string(next)) };
    assert_eq!(
        text, unknown,
        "the library knows status {}, which xsq-sys does not declare",
        next.0
    );
    assert_eq!(unsafe { xsq_sys::xsq_abi_version() }, xsq_sys::XSQ_ABI_VERSION);
}
