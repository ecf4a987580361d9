# The ABI promise, checked with libabigail (Debian package abigail-tools): the ABI of the built
# libxsq.so.1 (its exported functions with the types of the public headers, from the debug
# information of the C ABI's objects, which are compiled with -g) and of the plugin ABI (a plugin
# built from plugins/gaussian with -g: xsq_plugin_entry and the types of xsq/sys/plugin.h) are
# compared with the baselines committed here (libxsq.abi, plugin.abi, written by abidw at the
# release). Any change but an addition fails (abi.library, abi.plugin), with abidiff's report;
# abi.symbols checks that the baseline's symbols are all in tests/capi/exported_symbols.txt (which
# capi.exported_symbols checks against the library). The experimental tier (xsq_experimental_*,
# xsq/experimental.h) is outside the promise (suppressions.txt). Update the baselines at a release:
#   cmake --build build --target xsq_abi_baseline
# The plain build checks the ABI; the sanitizer and fuzz builds (.ci/sanitize) do not.
if(XSQ_SANITIZE OR XSQ_TSAN OR XSQ_FUZZ)
  return()
endif()
find_program(XSQ_ABIDW abidw)
find_program(XSQ_ABIDIFF abidiff)
if(NOT XSQ_ABIDW OR NOT XSQ_ABIDIFF)
  message(FATAL_ERROR "abidw and abidiff not found: the ABI tests (tests/abi) need libabigail's "
                      "tools: apt-get install abigail-tools (or configure with -DXSQ_BUILD_TESTS=OFF)")
endif()

include(${PROJECT_SOURCE_DIR}/plugins/common/XsqPlugin.cmake)
# The plugin ABI's probe: the gaussian plugin, built again with debug information (not installed,
# not in the plugin folder).
xsq_add_plugin(NAME abi_probe TARGET xsq_abi_probe_plugin NO_INSTALL
               OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
               SOURCES ${PROJECT_SOURCE_DIR}/plugins/gaussian/gaussian.c)
target_compile_options(xsq_abi_probe_plugin PRIVATE -g -fdebug-prefix-map=${PROJECT_SOURCE_DIR}/=)

set(XSQ_ABI_LIB_HEADERS ${PROJECT_SOURCE_DIR}/capi/include/xsq)
set(XSQ_ABI_PLUGIN_HEADERS ${PROJECT_SOURCE_DIR}/plugins/abi/include/xsq)
set(xsq_abi_common -DABIDW=${XSQ_ABIDW} -DABIDIFF=${XSQ_ABIDIFF}
    -DSUPPRESSIONS=${CMAKE_CURRENT_SOURCE_DIR}/suppressions.txt)

add_test(NAME abi.library
  COMMAND ${CMAKE_COMMAND} ${xsq_abi_common} -DMODE=check -DBINARY=$<TARGET_FILE:xsq>
          "-DHEADERS=${XSQ_ABI_LIB_HEADERS}|${CMAKE_BINARY_DIR}/capi/include/xsq|${XSQ_ABI_PLUGIN_HEADERS}"
          -DBASELINE=${CMAKE_CURRENT_SOURCE_DIR}/libxsq.abi
          -DCURRENT=${CMAKE_CURRENT_BINARY_DIR}/libxsq.current.abi
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_abi.cmake)
add_test(NAME abi.plugin
  COMMAND ${CMAKE_COMMAND} ${xsq_abi_common} -DMODE=check
          -DBINARY=$<TARGET_FILE:xsq_abi_probe_plugin> -DHEADERS=${XSQ_ABI_PLUGIN_HEADERS}
          -DBASELINE=${CMAKE_CURRENT_SOURCE_DIR}/plugin.abi
          -DCURRENT=${CMAKE_CURRENT_BINARY_DIR}/plugin.current.abi
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_abi.cmake)
add_test(NAME abi.symbols
  COMMAND ${CMAKE_COMMAND} -DMODE=symbols -DBASELINE=${CMAKE_CURRENT_SOURCE_DIR}/libxsq.abi
          -DEXPECTED=${PROJECT_SOURCE_DIR}/tests/capi/exported_symbols.txt
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_abi.cmake)
set_tests_properties(abi.library abi.plugin abi.symbols PROPERTIES LABELS abi)

# cmake --build build --target xsq_abi_baseline: write the baselines from this build (at a
# release, after checking abi.library's report: the new baseline is the promise from then on).
add_custom_target(xsq_abi_baseline
  COMMAND ${CMAKE_COMMAND} ${xsq_abi_common} -DMODE=baseline -DBINARY=$<TARGET_FILE:xsq>
          "-DHEADERS=${XSQ_ABI_LIB_HEADERS}|${CMAKE_BINARY_DIR}/capi/include/xsq|${XSQ_ABI_PLUGIN_HEADERS}"
          -DBASELINE=${CMAKE_CURRENT_SOURCE_DIR}/libxsq.abi
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_abi.cmake
  COMMAND ${CMAKE_COMMAND} ${xsq_abi_common} -DMODE=baseline
          -DBINARY=$<TARGET_FILE:xsq_abi_probe_plugin> -DHEADERS=${XSQ_ABI_PLUGIN_HEADERS}
          -DBASELINE=${CMAKE_CURRENT_SOURCE_DIR}/plugin.abi
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_abi.cmake
  DEPENDS xsq xsq_abi_probe_plugin
  COMMENT "Writing the ABI baselines tests/abi/libxsq.abi and tests/abi/plugin.abi"
  VERBATIM)
