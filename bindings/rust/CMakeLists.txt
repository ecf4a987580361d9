# The Rust binding, built by Debian's cargo offline (no dependencies; Cargo.lock is committed and
# --locked keeps it as it is). Everything cargo writes goes to the build folder: its target folder
# and CARGO_HOME (so a read-only HOME and the user's ~/.cargo play no part). xsq-sys's build script
# finds the build's libxsq through the build folder's xsq.pc (PKG_CONFIG_PATH=<build>/lib/pkgconfig,
# the way docs/rust.md documents) and gives the binaries an rpath to it.
set(XSQ_RUST_TARGET_DIR ${CMAKE_BINARY_DIR}/rust-target)
set(xsq_rustflags "")
if(XSQ_WERROR)
  set(xsq_rustflags "-D warnings")
endif()
set(xsq_cargo_env RUSTC=${XSQ_RUSTC} RUSTDOC=${XSQ_RUSTDOC}
    CARGO_HOME=${CMAKE_BINARY_DIR}/cargo-home
    --unset=XSQ_LIB_DIR PKG_CONFIG_PATH=${CMAKE_LIBRARY_OUTPUT_DIRECTORY}/pkgconfig
    "RUSTFLAGS=${xsq_rustflags}")
set(xsq_cargo ${CMAKE_COMMAND} -E env ${xsq_cargo_env} CARGO_TARGET_DIR=${XSQ_RUST_TARGET_DIR}
    ${XSQ_CARGO})
set(xsq_cargo_args --offline --locked -j 2 --manifest-path ${CMAKE_CURRENT_SOURCE_DIR}/Cargo.toml)

# Builds both crates, their tests and the example (cargo decides what is stale).
add_custom_target(xsq_rust ALL
  COMMAND ${xsq_cargo} test --no-run --quiet ${xsq_cargo_args}
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
  COMMENT "cargo: the Rust binding (bindings/rust)" VERBATIM)
add_dependencies(xsq_rust xsq)

if(XSQ_BUILD_TESTS)
  # xsq-sys against the header (tests/header.rs compiles its checks with the C compiler; the header
  # folders come from the build folder's xsq.pc), and its names against the checked-in list.
  add_test(NAME rust.header
    COMMAND ${CMAKE_COMMAND} -E env XSQ_CC=${CMAKE_C_COMPILER} --unset=XSQ_INCLUDE_DIRS
            XSQ_EXPORTED_SYMBOLS=${PROJECT_SOURCE_DIR}/tests/capi/exported_symbols.txt
            ${xsq_cargo} test ${xsq_cargo_args} -p xsq-sys)
  # The safe layer (the shipped plugins from beside the build's libxsq.so, as with no variable).
  add_test(NAME rust.binding
    COMMAND ${CMAKE_COMMAND} -E env --unset=XSQ_PLUGIN_DIR
            ${xsq_cargo} test ${xsq_cargo_args} -p xsq)
  set_tests_properties(rust.header rust.binding PROPERTIES LABELS rust RESOURCE_LOCK cargo)
  # The conformance suite's Rust driver (tests/conformance/README.md; also run by rust.binding).
  add_test(NAME conformance.rust
    COMMAND ${CMAKE_COMMAND} -E env
            XSQ_CONFORMANCE=${PROJECT_SOURCE_DIR}/tests/conformance/scenarios.txt
            ${xsq_cargo} test ${xsq_cargo_args} -p xsq --test conformance -- --nocapture)
  set_tests_properties(conformance.rust PROPERTIES LABELS "conformance;rust" RESOURCE_LOCK cargo)
  if(XSQ_BUILD_EXAMPLES)  # examples/train_xsq.c is the reference
    add_test(NAME rust.same_as_c
      COMMAND ${CMAKE_COMMAND} -DREFERENCE=$<TARGET_FILE:xsq_train_xsq>
              -DPROGRAM=${XSQ_RUST_TARGET_DIR}/debug/examples/train_xsq "-DARGS=3;80000"
              -P ${PROJECT_SOURCE_DIR}/tests/check_same_output.cmake)
    set_tests_properties(rust.same_as_c PROPERTIES LABELS "rust;examples")
  endif()
endif()

# The lint checks (label lint): rustfmt and clippy, Debian's (packages rustfmt and rust-clippy),
# from XSQ_TOOLCHAIN_DIR like rustc and cargo; each is reported as skipped, naming the package,
# where it is missing. cargo finds its fmt and clippy subcommands, and they find rustfmt and
# clippy-driver's rustc, on PATH, so XSQ_TOOLCHAIN_DIR goes first on it (a rustup toolchain
# earlier on PATH would otherwise be used, or mixed with Debian's).
if(XSQ_BUILD_TESTS)
  find_program(XSQ_CARGO_FMT cargo-fmt PATHS ${XSQ_TOOLCHAIN_DIR} NO_DEFAULT_PATH)
  find_program(XSQ_RUSTFMT rustfmt PATHS ${XSQ_TOOLCHAIN_DIR} NO_DEFAULT_PATH)
  find_program(XSQ_CARGO_CLIPPY cargo-clippy PATHS ${XSQ_TOOLCHAIN_DIR} NO_DEFAULT_PATH)
  set(xsq_toolchain_first sh -c [=[PATH="$0:$PATH" exec "$@"]=] ${XSQ_TOOLCHAIN_DIR})
  # The sources are formatted as rustfmt formats them (bindings/rust/rustfmt.toml).
  if(XSQ_CARGO_FMT AND XSQ_RUSTFMT)
    add_test(NAME rust.fmt
      COMMAND ${xsq_toolchain_first} ${xsq_cargo} fmt --check
      WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  else()
    add_test(NAME rust.fmt COMMAND ${CMAKE_COMMAND} -E echo
             "rust.fmt skipped: rustfmt is not installed in ${XSQ_TOOLCHAIN_DIR} (apt-get install rustfmt)")
  endif()
  # clippy on both crates, their tests and the example, every warning an error. Its own target
  # folder: a check build beside rust-target would make cargo rebuild the real one.
  if(XSQ_CARGO_CLIPPY)
    add_test(NAME rust.clippy
      COMMAND ${xsq_toolchain_first} ${CMAKE_COMMAND} -E env ${xsq_cargo_env}
              CARGO_TARGET_DIR=${CMAKE_BINARY_DIR}/rust-clippy-target ${XSQ_CARGO}
              clippy ${xsq_cargo_args} --all-targets -- -D warnings
      WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  else()
    add_test(NAME rust.clippy COMMAND ${CMAKE_COMMAND} -E echo
             "rust.clippy skipped: clippy is not installed in ${XSQ_TOOLCHAIN_DIR} (apt-get install rust-clippy)")
  endif()
  set_tests_properties(rust.fmt rust.clippy PROPERTIES SKIP_REGULAR_EXPRESSION "rust\\.[a-z]+ skipped: ")
  set_tests_properties(rust.fmt PROPERTIES LABELS "rust;lint;format")
  set_tests_properties(rust.clippy PROPERTIES LABELS "rust;lint")
endif()
