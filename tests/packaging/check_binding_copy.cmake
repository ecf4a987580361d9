# Run by ctest (packaging.rust, packaging.go): the Rust or Go binding used as docs/rust.md and
# docs/go.md say, from a copy outside the source tree, against an install:
#   1. cmake --install BUILD_DIR --prefix <tmp>/prefix;
#   2. bindings/<LANG> copied to <tmp>/<LANG>;
#   3. there, with Debian's toolchain first on PATH, a fresh HOME (so ~/.cargo, ~/go, pip's and
#      libxsq's caches are new), no LD_LIBRARY_PATH, no XSQ_* variable and no CGO_*/RUSTFLAGS,
#      only PKG_CONFIG_PATH=<tmp>/prefix/<libdir>/pkgconfig:
#        rust: cargo test --offline
#        go:   go test ./...          (GOPROXY=off: nothing may be fetched)
#   4. the example built there prints the C example's numbers bit for bit (REFERENCE), with an
#      rpath into the prefix; for Go, a program of another module (tests/packaging/go-consumer)
#      that requires the binding by its module path with a local replace builds and trains.
# <tmp> is a new folder under $TMPDIR (else /tmp), removed when the test passes.
foreach(v LANG BUILD_DIR SOURCE_DIR LIBDIR TOOLCHAIN_DIR REFERENCE)
  if(NOT ${v})
    message(FATAL_ERROR "check_binding_copy.cmake: -D${v}=... is required")
  endif()
endforeach()

if(DEFINED ENV{TMPDIR} AND IS_DIRECTORY "$ENV{TMPDIR}")
  set(tmp_root "$ENV{TMPDIR}")
else()
  set(tmp_root /tmp)
endif()
string(RANDOM LENGTH 10 suffix)
set(work ${tmp_root}/xsq-packaging-${LANG}-${suffix})
file(REAL_PATH "${SOURCE_DIR}" source_real)
file(MAKE_DIRECTORY ${work}/home)
file(REAL_PATH "${work}" work)
string(FIND "${work}/" "${source_real}/" inside)
if(inside EQUAL 0)
  message(FATAL_ERROR "the temporary folder ${work} is inside the source tree ${source_real}")
endif()

set(clean_env --unset=LD_LIBRARY_PATH --unset=LD_PRELOAD --unset=XSQ_LIB_DIR --unset=XSQ_CC
    --unset=XSQ_INCLUDE_DIRS --unset=XSQ_EXPORTED_SYMBOLS --unset=XSQ_PLUGIN_DIR
    --unset=XSQ_PLUGIN_PATH --unset=XSQ_PLUGIN_CACHE --unset=XSQ_PLUGIN_PROBE
    --unset=XSQ_CONFORMANCE --unset=XSQ_LIBRARY --unset=CGO_CFLAGS --unset=CGO_LDFLAGS
    --unset=RUSTFLAGS --unset=CARGO_HOME --unset=CARGO_TARGET_DIR --unset=RUSTC --unset=GOFLAGS
    --unset=GOPATH --unset=GOCACHE --unset=GOMODCACHE --unset=PKG_CONFIG_LIBDIR
    --unset=XDG_CACHE_HOME HOME=${work}/home "PATH=${TOOLCHAIN_DIR}:$ENV{PATH}"
    PKG_CONFIG_PATH=${work}/prefix/${LIBDIR}/pkgconfig)

function(run)
  cmake_parse_arguments(ARG "" "WHAT;DIR" "COMMAND" ${ARGN})
  string(TIMESTAMP start "%s")
  execute_process(COMMAND ${CMAKE_COMMAND} -E env ${clean_env} ${ARG_COMMAND}
                  WORKING_DIRECTORY ${ARG_DIR} RESULT_VARIABLE rc OUTPUT_VARIABLE out
                  ERROR_VARIABLE err)
  string(TIMESTAMP end "%s")
  math(EXPR seconds "${end} - ${start}")
  message(STATUS "${ARG_WHAT} (in ${ARG_DIR}, ${seconds} s):\n${out}${err}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${ARG_WHAT} failed (${rc}); the folder is kept: ${work}")
  endif()
  set(RUN_OUTPUT "${out}${err}" PARENT_SCOPE)
endfunction()

execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${work}/prefix
                RESULT_VARIABLE rc OUTPUT_QUIET)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cmake --install ${BUILD_DIR} --prefix ${work}/prefix failed (${rc})")
endif()
file(COPY ${SOURCE_DIR}/bindings/${LANG} DESTINATION ${work} PATTERN target EXCLUDE)

if(LANG STREQUAL "rust")
  run(WHAT "cargo test --offline" DIR ${work}/rust COMMAND cargo test --offline)
  if(NOT RUN_OUTPUT MATCHES "test result: ok\\. [1-9][0-9]* passed")
    message(FATAL_ERROR "cargo test ran no test")
  endif()
  set(example ${work}/rust/target/debug/examples/train_xsq)
elseif(LANG STREQUAL "go")
  run(WHAT "go test ./..." DIR ${work}/go COMMAND ${CMAKE_COMMAND} -E env GOPROXY=off
      go test ./...)
  if(NOT RUN_OUTPUT MATCHES "ok[ \t]+github.com/libxsq/libxsq/bindings/go")
    message(FATAL_ERROR "go test did not test the module github.com/libxsq/libxsq/bindings/go")
  endif()
  set(example ${work}/train_xsq)
  run(WHAT "go build ./examples/train_xsq" DIR ${work}/go
      COMMAND ${CMAKE_COMMAND} -E env GOPROXY=off go build -o ${example} ./examples/train_xsq)
  file(COPY ${CMAKE_CURRENT_LIST_DIR}/go-consumer DESTINATION ${work})
  run(WHAT "go run . (a module that requires the binding, with a local replace)"
      DIR ${work}/go-consumer COMMAND ${CMAKE_COMMAND} -E env GOPROXY=off go run .)
  if(NOT RUN_OUTPUT MATCHES "greedy return 94\n")
    message(FATAL_ERROR "the consumer module did not train to scenario 1's optimum (94)")
  endif()
else()
  message(FATAL_ERROR "check_binding_copy.cmake: LANG is rust or go, not '${LANG}'")
endif()

# The example: an rpath into the prefix, and the C example's numbers.
# (xsq.pc's libdir is relative to the .pc file: <prefix>/lib/pkgconfig/../..//lib.)
run(WHAT "readelf -d ${example}" DIR ${work} COMMAND readelf -d ${example})
if(NOT RUN_OUTPUT MATCHES "(RPATH|RUNPATH)[^\n]*${work}/prefix/")
  message(FATAL_ERROR "${example} has no rpath into ${work}/prefix")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -E env ${clean_env} ${CMAKE_COMMAND}
                        -DREFERENCE=${REFERENCE} -DPROGRAM=${example} "-DARGS=3;80000"
                        -P ${SOURCE_DIR}/tests/check_same_output.cmake
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "${example} against ${REFERENCE}:\n${out}${err}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the example differs from the C one; the folder is kept: ${work}")
endif()
file(REMOVE_RECURSE ${work})
message(STATUS "packaging.${LANG} passed")
