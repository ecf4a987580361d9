# The Go binding (cgo), built by Debian's go offline: no module proxy (GOPROXY=off, no
# dependencies), and the build cache and GOPATH inside the build folder (HOME may be read-only).
# cgo gets the headers and the build's libxsq.so, with an rpath to it, from the build folder's
# xsq.pc (`#cgo pkg-config: xsq`, PKG_CONFIG_PATH=<build>/lib/pkgconfig: the way docs/go.md
# documents, with an install's xsq.pc).
set(xsq_go_env ${CMAKE_COMMAND} -E env GOCACHE=${CMAKE_BINARY_DIR}/go/cache
    GOPATH=${CMAKE_BINARY_DIR}/go/path GOFLAGS=-mod=mod GOPROXY=off GO111MODULE=on CGO_ENABLED=1
    PKG_CONFIG_PATH=${CMAKE_LIBRARY_OUTPUT_DIRECTORY}/pkgconfig --unset=CGO_CFLAGS
    --unset=CGO_LDFLAGS ${XSQ_GO})
set(XSQ_GO_EXAMPLE ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/xsq_go_train_xsq)
set(XSQ_GO_TESTS ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/xsq_go_tests)

# The example and the test binary (go decides what is stale).
add_custom_target(xsq_go ALL
  COMMAND ${xsq_go_env} build -p 2 -o ${XSQ_GO_EXAMPLE} ./examples/train_xsq
  COMMAND ${xsq_go_env} test -p 2 -c -o ${XSQ_GO_TESTS} .
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
  COMMENT "go: the Go binding (bindings/go)" VERBATIM)
add_dependencies(xsq_go xsq)

if(XSQ_BUILD_TESTS)
  add_test(NAME go.binding COMMAND ${XSQ_GO_TESTS} -test.count=1
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  # The shipped plugins from beside the build's libxsq.so (as with no variable); the exported names
  # from the checked-in list.
  set_tests_properties(go.binding PROPERTIES LABELS go ENVIRONMENT
    "XSQ_EXPORTED_SYMBOLS=${PROJECT_SOURCE_DIR}/tests/capi/exported_symbols.txt")
  # The conformance suite's Go driver (tests/conformance/README.md; also run by go.binding).
  add_test(NAME conformance.go COMMAND ${XSQ_GO_TESTS} -test.count=1 -test.v
           -test.run ^TestConformance$ WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(conformance.go PROPERTIES LABELS "conformance;go" ENVIRONMENT
    "XSQ_CONFORMANCE=${PROJECT_SOURCE_DIR}/tests/conformance/scenarios.txt")
  # go vet beside gofmt (label lint): the binding, its tests and the example.
  add_test(NAME go.vet COMMAND ${xsq_go_env} vet ./...
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(go.vet PROPERTIES LABELS "go;lint")
  add_test(NAME go.fmt COMMAND ${CMAKE_COMMAND} -DGOFMT=${XSQ_GOFMT}
           -DDIR=${CMAKE_CURRENT_SOURCE_DIR} -P ${PROJECT_SOURCE_DIR}/tests/check_gofmt.cmake)
  set_tests_properties(go.fmt PROPERTIES LABELS "go;format")
  if(XSQ_BUILD_EXAMPLES)  # examples/train_xsq.c is the reference
    add_test(NAME go.same_as_c
      COMMAND ${CMAKE_COMMAND} -DREFERENCE=$<TARGET_FILE:xsq_train_xsq> -DPROGRAM=${XSQ_GO_EXAMPLE}
              "-DARGS=3;80000" -P ${PROJECT_SOURCE_DIR}/tests/check_same_output.cmake)
    set_tests_properties(go.same_as_c PROPERTIES LABELS "go;examples")
  endif()
endif()
