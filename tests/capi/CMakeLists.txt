# CMocka suite for the C ABI: every tests/capi/test_*.c is one executable linking only libxsq.so and
# the public headers.
file(GLOB XSQ_CAPI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
foreach(src ${XSQ_CAPI_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(capi_${name} ${src})
  target_link_libraries(capi_${name} PRIVATE xsq::xsq cmocka::cmocka Threads::Threads m)
  target_compile_options(capi_${name} PRIVATE ${XSQ_WARNINGS})
  target_compile_definitions(capi_${name} PRIVATE
    XSQ_TEST_FIXTURES="${PROJECT_SOURCE_DIR}/tests/fixtures")
  add_test(NAME capi.${name} COMMAND capi_${name})
  set_tests_properties(capi.${name} PROPERTIES LABELS capi)
endforeach()

# Header tests: every public header (xsq.h, the plugin author's xsq/sys/plugin.h and its old
# spelling xsq/plugin.h, xsq/pair.h, xsq/experimental.h) compiles as strict C99 and as C++17, alone
# and together; xsq.h alone declares none of the plugin author's names (header_umbrella.c).
foreach(t header_c99 header_umbrella)
  add_executable(capi_${t} ${t}.c)
  target_link_libraries(capi_${t} PRIVATE xsq::xsq)
  target_compile_options(capi_${t} PRIVATE -std=c99 -pedantic-errors -Wall -Wextra -Werror)
  set_target_properties(capi_${t} PROPERTIES C_EXTENSIONS OFF)
endforeach()
foreach(t header_cxx header_umbrella_cxx)
  add_executable(capi_${t} ${t}.cpp)
  target_link_libraries(capi_${t} PRIVATE xsq::xsq)
  target_compile_options(capi_${t} PRIVATE -pedantic-errors -Wall -Wextra -Werror)
endforeach()
target_include_directories(capi_header_umbrella_cxx PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
foreach(t header_c99 header_cxx header_umbrella header_umbrella_cxx)
  add_test(NAME capi.${t} COMMAND capi_${t})
  set_tests_properties(capi.${t} PROPERTIES LABELS capi)
endforeach()

# Compile-time checks (tests/capi/check_compile.cmake): xsq/experimental.h without its opt-in
# macro stops with an #error naming it; the deprecated constructors warn under -Werror, each
# naming its replacement, and XSQ_NO_DEPRECATION_WARNINGS silences them.
set(xsq_header_flags -std=c99 -pedantic-errors -Wall -Wextra -Werror
    -I${PROJECT_SOURCE_DIR}/capi/include -I${PROJECT_BINARY_DIR}/capi/include
    -I${PROJECT_SOURCE_DIR}/plugins/abi/include)
list(JOIN xsq_header_flags "|" xsq_header_flags_arg)
function(xsq_compile_check name source expect regex)
  add_test(NAME capi.${name}
    COMMAND ${CMAKE_COMMAND} -DCOMPILER=${CMAKE_C_COMPILER} -DSOURCE=${source} -DEXPECT=${expect}
            "-DFLAGS=${xsq_header_flags_arg}${ARGN}" "-DREGEX=${regex}"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_compile.cmake)
  set_tests_properties(capi.${name} PROPERTIES LABELS capi)
endfunction()
xsq_compile_check(header_experimental_opt_in ${CMAKE_CURRENT_SOURCE_DIR}/header_experimental_off.c
  fail "#error.*may change or go away in any minor release.*define XSQ_EXPERIMENTAL_API")
xsq_compile_check(header_deprecated ${CMAKE_CURRENT_SOURCE_DIR}/header_deprecated.c fail
  "xsq_env_create_scenario.*deprecated.*env[.]grid[.]scenario|xsq_env_create_map_file.*deprecated.*env[.]grid[.]map|xsq_env_create_mdp_file.*deprecated.*env[.]mdp[.]file")
# The control: header_umbrella.c with the plugin header forced in fails on its conflicting names.
xsq_compile_check(header_umbrella_control ${CMAKE_CURRENT_SOURCE_DIR}/header_umbrella.c fail
  "xsq_plugin_entry" "|-include|xsq/sys/plugin.h")
xsq_compile_check(header_deprecated_silenced ${CMAKE_CURRENT_SOURCE_DIR}/header_deprecated.c ok
  "" "|-DXSQ_NO_DEPRECATION_WARNINGS")

# Exported symbols: nm -D --defined-only of libxsq.so equals the checked-in list.
add_test(NAME capi.exported_symbols
  COMMAND ${CMAKE_COMMAND} -DLIB=$<TARGET_FILE:xsq>
          -DEXPECTED=${CMAKE_CURRENT_SOURCE_DIR}/exported_symbols.txt
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_symbols.cmake)
set_tests_properties(capi.exported_symbols PROPERTIES LABELS capi)

# The tests that run threads, which CI also runs under ThreadSanitizer (.ci/sanitize tsan).
set_property(TEST capi.test_threads APPEND PROPERTY LABELS concurrency)
