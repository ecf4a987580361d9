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

# Header test: xsq.h and plugin.h compile as strict C99 and as C++17, alone and together.
add_executable(capi_header_c99 header_c99.c)
target_link_libraries(capi_header_c99 PRIVATE xsq::xsq)
target_compile_options(capi_header_c99 PRIVATE -std=c99 -pedantic-errors -Wall -Wextra -Werror)
set_target_properties(capi_header_c99 PROPERTIES C_EXTENSIONS OFF)
add_executable(capi_header_cxx header_cxx.cpp)
target_link_libraries(capi_header_cxx PRIVATE xsq::xsq)
target_compile_options(capi_header_cxx PRIVATE -pedantic-errors -Wall -Wextra -Werror)
add_test(NAME capi.header_c99 COMMAND capi_header_c99)
add_test(NAME capi.header_cxx COMMAND capi_header_cxx)

# Exported symbols: nm -D --defined-only of libxsq.so equals the checked-in list.
add_test(NAME capi.exported_symbols
  COMMAND ${CMAKE_COMMAND} -DLIB=$<TARGET_FILE:xsq>
          -DEXPECTED=${CMAKE_CURRENT_SOURCE_DIR}/exported_symbols.txt
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_symbols.cmake)
set_tests_properties(capi.header_c99 capi.header_cxx capi.exported_symbols PROPERTIES LABELS capi)

# The tests that run threads, which CI also runs under ThreadSanitizer (.ci/sanitize tsan).
set_property(TEST capi.test_threads APPEND PROPERTY LABELS concurrency)
