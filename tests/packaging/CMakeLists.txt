# The Rust and Go bindings as their users take them (docs/rust.md, docs/go.md): copies of
# bindings/rust and bindings/go outside the source tree, tested by `cargo test --offline` and
# `go test ./...` against an install of this build found through pkg-config alone
# (check_binding_copy.cmake). Label packaging (left out of the sanitizer runs: the toolchains'
# programs are not instrumented).
set(xsq_packaging_langs)
if(XSQ_BUILD_RUST)
  list(APPEND xsq_packaging_langs rust)
endif()
if(XSQ_BUILD_GO)
  list(APPEND xsq_packaging_langs go)
endif()
if(xsq_packaging_langs AND XSQ_BUILD_EXAMPLES)  # examples/train_xsq.c is the reference
  foreach(lang ${xsq_packaging_langs})
    add_test(NAME packaging.${lang}
      COMMAND ${CMAKE_COMMAND} -DLANG=${lang} -DBUILD_DIR=${PROJECT_BINARY_DIR}
              -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DLIBDIR=${CMAKE_INSTALL_LIBDIR}
              -DTOOLCHAIN_DIR=${XSQ_TOOLCHAIN_DIR} -DREFERENCE=$<TARGET_FILE:xsq_train_xsq>
              -P ${CMAKE_CURRENT_SOURCE_DIR}/check_binding_copy.cmake)
    set_tests_properties(packaging.${lang} PROPERTIES LABELS "packaging;${lang};install"
                         TIMEOUT 900)
  endforeach()
endif()
