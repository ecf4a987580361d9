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
//! Run by ctest (rust.header), which sets XSQ_CC, XSQ_INCLUDE_DIRS (':'-separated) and
//! XSQ_EXPORTED_SYMBOLS.

use std::collections::BTreeSet;
use std::ffi::CStr;
use std::path::PathBuf;
use std::process::Command;

fn env(name: &str) -> String {
    std::env::var(name).unwrap_or_else(|_| {
        panic!("{} is not set: run this test through ctest (ctest -R rust.header)", name)
    })
}

fn c_checks(declarations: &[(&'static str, String)]) -> String {
    // The experimental tier is declared too (its opt-in macro), and the deprecated constructors'
    // addresses are taken without their warnings.
    let mut c = String::from(
        "#define XSQ_EXPERIMENTAL_API\n#define XSQ_NO_DEPRECATION_WARNINGS\n#include <stddef.h>\n#include \"xsq/xsq.h\"\n#include \"xsq/experimental.h\"\n\n",
    );
    for (name, ty) in declarations {
        c += &format!(
            "_Static_assert(__builtin_types_compatible_p(__typeof__(&{name}), {ty}),\n               \"{name}: the Rust declaration is {ty}\");\n"
        );
    }
    for (name, code) in xsq_sys::STATUS_CODES {
        c += &format!("_Static_assert({name} == {}, \"{name} is {} in Rust\");\n", code.0, code.0);
    }
    c += &format!(
        "_Static_assert(sizeof(xsq_status) == {}, \"xsq_status is not int-sized\");\n",
        std::mem::size_of::<xsq_sys::xsq_status>()
    );
    let pair = xsq_sys::xsq_pair { state: std::ptr::null(), state_len: 0, action: std::ptr::null(), action_len: 0 };
    let base = &pair as *const _ as usize;
    let offsets = [
        ("state", &pair.state as *const _ as usize - base),
        ("state_len", &pair.state_len as *const _ as usize - base),
        ("action", &pair.action as *const _ as usize - base),
        ("action_len", &pair.action_len as *const _ as usize - base),
    ];
    for (field, offset) in offsets {
        c += &format!("_Static_assert(offsetof(xsq_pair, {field}) == {offset}, \"xsq_pair.{field} is at {offset} in Rust\");\n");
    }
    c += &format!(
        "_Static_assert(sizeof(xsq_pair) == {0}, \"xsq_pair is {0} bytes in Rust\");\n",
        std::mem::size_of::<xsq_sys::xsq_pair>()
    );
    c += &format!(
        "_Static_assert(XSQ_ABI_VERSION == {0}, \"xsq-sys is written for ABI {0}\");\n",
        xsq_sys::XSQ_ABI_VERSION
    );
    c
}

/// Compiles `source` (syntax only) against the headers; returns the compiler's success and output.
fn compile(file: &str, source: &str) -> (bool, String) {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let path = dir.join(file);
    std::fs::write(&path, source).unwrap();
    let mut cmd = Command::new(env("XSQ_CC"));
    cmd.args(["-std=gnu11", "-fsyntax-only", "-Wall", "-Werror"]);
    for include in env("XSQ_INCLUDE_DIRS").split(':').filter(|s| !s.is_empty()) {
        cmd.arg(format!("-I{}", include));
    }
    let out = cmd.arg(&path).output().expect("cannot run the C compiler XSQ_CC");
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
    let text = std::fs::read_to_string(env("XSQ_EXPORTED_SYMBOLS")).unwrap();
    let exported: BTreeSet<&str> = text.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
    let declarations = xsq_sys::declarations();
    let declared: BTreeSet<&str> = declarations.iter().map(|(name, _)| *name).collect();
    assert_eq!(declared.len(), declarations.len(), "a function is declared twice");
    let missing: Vec<_> = exported.difference(&declared).collect();
    let extra: Vec<_> = declared.difference(&exported).collect();
    assert!(missing.is_empty() && extra.is_empty(), "not declared: {:?}; not exported: {:?}", missing, extra);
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
    assert_eq!(text, unknown, "the library knows status {}, which xsq-sys does not declare", next.0);
    assert_eq!(unsafe { xsq_sys::xsq_abi_version() }, xsq_sys::XSQ_ABI_VERSION);
}
