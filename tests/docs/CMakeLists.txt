# The worked examples of docs/adding-an-algorithm.md and docs/adding-an-environment.md, built and
# run as written: the blocks marked "<!-- example: PATH -->" are extracted at build time
# (extract_examples.cmake), compiled with the core into xsq_docs_examples beside
# test_docs_examples.cpp, and run (test docs.examples).
set(XSQ_EXAMPLE_DOCS ${PROJECT_SOURCE_DIR}/docs/adding-an-algorithm.md
                     ${PROJECT_SOURCE_DIR}/docs/adding-an-environment.md)
set(XSQ_EXAMPLE_DIR ${CMAKE_CURRENT_BINARY_DIR}/examples)
# The files the pages hold, from their markers (a new marker reconfigures).
set(XSQ_EXAMPLE_SOURCES)
foreach(doc ${XSQ_EXAMPLE_DOCS})
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${doc})
  file(STRINGS ${doc} markers REGEX "^<!-- example: [^ ]+ -->$")
  foreach(m ${markers})
    string(REGEX REPLACE "^<!-- example: ([^ ]+) -->$" "\\1" path "${m}")
    get_filename_component(name ${path} NAME)
    list(APPEND XSQ_EXAMPLE_SOURCES ${XSQ_EXAMPLE_DIR}/${name})
    # A file a contributor has added to the tree as the page shows (core/src/...) is in the core
    # already: compiled again here it would register its algorithm or environment twice.
    if(NOT (path MATCHES "^core/" AND EXISTS ${PROJECT_SOURCE_DIR}/${path}))
      list(APPEND XSQ_EXAMPLE_BUILT ${XSQ_EXAMPLE_DIR}/${name})
    endif()
  endforeach()
endforeach()
string(REPLACE ";" "|" xsq_example_docs_arg "${XSQ_EXAMPLE_DOCS}")  # one argument
add_custom_command(
  OUTPUT ${XSQ_EXAMPLE_SOURCES}
  COMMAND ${CMAKE_COMMAND} -DDOCS=${xsq_example_docs_arg} -DOUT=${XSQ_EXAMPLE_DIR}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/extract_examples.cmake
  DEPENDS ${XSQ_EXAMPLE_DOCS} ${CMAKE_CURRENT_SOURCE_DIR}/extract_examples.cmake
  COMMENT "Extracting the worked examples of docs/adding-an-*.md"
  VERBATIM)
add_executable(xsq_docs_examples test_docs_examples.cpp ${XSQ_EXAMPLE_BUILT})
# Extract them all, the ones left out above included.
add_custom_target(xsq_docs_examples_extracted DEPENDS ${XSQ_EXAMPLE_SOURCES})
add_dependencies(xsq_docs_examples xsq_docs_examples_extracted)
target_link_libraries(xsq_docs_examples PRIVATE xsq::core GTest::gtest_main)
target_compile_options(xsq_docs_examples PRIVATE ${XSQ_WARNINGS})
# As in tests/core, where the pages put their tests (test_util.hpp).
target_include_directories(xsq_docs_examples PRIVATE ${PROJECT_SOURCE_DIR}/tests/core)
target_compile_definitions(xsq_docs_examples PRIVATE
  XSQ_TEST_FIXTURES="${PROJECT_SOURCE_DIR}/tests/fixtures")
add_test(NAME docs.examples COMMAND xsq_docs_examples)
set_tests_properties(docs.examples PROPERTIES LABELS "core;examples")

# The documentation site in headless Chromium (test_site_browser.py): the home page, the C API,
# the keys reference and the search for xsq.delta render, with no console message; skipped
# (exit 77, naming the reason) where chromium is missing or the site is not built
# (XSQ_BUILD_DOCS=OFF, or a sanitizer build: docs/CMakeLists.txt). Screenshots go to
# /tmp/site-shots.
if(XSQ_PYTHON)
  if(TARGET docs)
    set(xsq_site_built ON)
  else()
    set(xsq_site_built OFF)
  endif()
  add_test(NAME docs.site_browser
    COMMAND ${XSQ_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_site_browser.py
            --site ${CMAKE_BINARY_DIR}/docs/site --built ${xsq_site_built})
  set_tests_properties(docs.site_browser PROPERTIES LABELS docs SKIP_RETURN_CODE 77 TIMEOUT 600)
endif()
