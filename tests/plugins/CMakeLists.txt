# Plugin tests: fixture plugins (one per way a load can be refused, and a few that misbehave), the
# registry and shipped-plugin CMocka suites, the default-scan test, the custom plugin example built
# in-tree, and the install test (cmake --install, then examples/custom_plugin built against it).
include(${PROJECT_SOURCE_DIR}/plugins/common/XsqPlugin.cmake)

set(XSQ_FIXTURE_ROOT ${CMAKE_CURRENT_BINARY_DIR}/fixtures)
set(XSQ_FIXTURE_SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/fixtures/fixture.c)

# xsq_fixture(<name> <folder> <definition> [extra xsq_add_plugin arguments])
function(xsq_fixture name folder definition)
  xsq_add_plugin(NAME ${name} TARGET xsq_fixture_${folder}_${name} NO_INSTALL
    SOURCES ${XSQ_FIXTURE_SOURCE}
    OUTPUT_DIRECTORY ${XSQ_FIXTURE_ROOT}/${folder}
    DEFINITIONS ${definition} ${ARGN})
  set_property(GLOBAL APPEND PROPERTY XSQ_FIXTURE_TARGETS xsq_fixture_${folder}_${name})
endfunction()

# refused/: every file here is refused, each with its own status.
file(MAKE_DIRECTORY ${XSQ_FIXTURE_ROOT}/refused ${XSQ_FIXTURE_ROOT}/behave)
file(WRITE ${XSQ_FIXTURE_ROOT}/refused/libxsq_garbage.so "this is not an ELF shared object\n")
xsq_add_plugin(NAME noentry TARGET xsq_fixture_refused_noentry NO_INSTALL
  SOURCES ${XSQ_FIXTURE_SOURCE} OUTPUT_DIRECTORY ${XSQ_FIXTURE_ROOT}/refused
  DEFINITIONS FIXTURE_NOENTRY
  VERSION_SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/fixtures/noentry.map)
set_property(GLOBAL APPEND PROPERTY XSQ_FIXTURE_TARGETS xsq_fixture_refused_noentry)
xsq_fixture(empty refused FIXTURE_EMPTY)
xsq_fixture(abi refused FIXTURE_ABI)
xsq_fixture(size refused FIXTURE_SIZE)
xsq_fixture(missing refused FIXTURE_MISSING)
xsq_fixture(badname refused FIXTURE_BADNAME)
# dup_a/ and dup_b/: the same name twice; the first folder wins.
xsq_fixture(dup dup_a FIXTURE_DUP FIXTURE_COPY="a")
xsq_fixture(dup dup_b FIXTURE_DUP FIXTURE_COPY="b")
# behave/: valid libraries whose functions misbehave, and files a scan must not open.
xsq_fixture(createfail behave FIXTURE_CREATEFAIL)
xsq_fixture(nan behave FIXTURE_NAN)
xsq_fixture(over behave FIXTURE_OVER)
xsq_fixture(contract behave FIXTURE_CONTRACT)
xsq_fixture(two behave FIXTURE_TWO)
# oldsize/: a descriptor of the ABI 1.0 size whose (unread) jaccard_bound would abort.
file(MAKE_DIRECTORY ${XSQ_FIXTURE_ROOT}/oldsize)
xsq_fixture(oldsize oldsize FIXTURE_OLDSIZE)
file(WRITE ${XSQ_FIXTURE_ROOT}/behave/garbage.so "not named libxsq_*.so: a scan ignores it\n")
file(WRITE ${XSQ_FIXTURE_ROOT}/behave/libxsq_garbage.so.1 "not ending in .so: ignored\n")
# crash/: libraries that would crash, end or hang a host that loaded them: the out-of-process
# probe refuses each (test_probe.c).
file(MAKE_DIRECTORY ${XSQ_FIXTURE_ROOT}/crash)
xsq_fixture(badptr crash FIXTURE_BADPTR)
xsq_fixture(abort crash FIXTURE_ABORT)
xsq_fixture(exit crash FIXTURE_EXIT)
xsq_fixture(hang crash FIXTURE_HANG)
# fork/: a library whose evaluate() forks a child that outlives the call (test_probe.c).
file(MAKE_DIRECTORY ${XSQ_FIXTURE_ROOT}/fork)
xsq_fixture(fork fork FIXTURE_FORK)
# custom/: the plugin of examples/custom_plugin, built in-tree.
xsq_add_plugin(NAME manhattan TARGET xsq_fixture_custom_manhattan NO_INSTALL
  SOURCES ${PROJECT_SOURCE_DIR}/examples/custom_plugin/manhattan.c
  OUTPUT_DIRECTORY ${XSQ_FIXTURE_ROOT}/custom)
set_property(GLOBAL APPEND PROPERTY XSQ_FIXTURE_TARGETS xsq_fixture_custom_manhattan)
get_property(XSQ_FIXTURE_TARGETS GLOBAL PROPERTY XSQ_FIXTURE_TARGETS)

set(XSQ_SHIPPED_PLUGINS xsq_plugin_inverse_distance xsq_plugin_gaussian xsq_plugin_jaccard
    xsq_plugin_mixed)

file(GLOB XSQ_PLUGIN_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
foreach(src ${XSQ_PLUGIN_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(plugins_${name} ${src})
  target_link_libraries(plugins_${name} PRIVATE xsq::xsq cmocka::cmocka Threads::Threads m)
  target_compile_options(plugins_${name} PRIVATE ${XSQ_WARNINGS})
  target_compile_definitions(plugins_${name} PRIVATE
    XSQ_TEST_FIXTURE_DIR="${XSQ_FIXTURE_ROOT}"
    XSQ_TEST_PLUGIN_DIR="${XSQ_PLUGIN_BUILD_DIR}"
    XSQ_TEST_LIB_DIR="${CMAKE_LIBRARY_OUTPUT_DIRECTORY}")
  add_dependencies(plugins_${name} ${XSQ_FIXTURE_TARGETS} ${XSQ_SHIPPED_PLUGINS})
  add_test(NAME plugins.${name} COMMAND plugins_${name})
  set_tests_properties(plugins.${name} PROPERTIES LABELS plugins)
endforeach()

# The custom plugin example's program, built in-tree against libxsq and the in-tree plugin.
add_executable(plugins_custom_plugin_demo ${PROJECT_SOURCE_DIR}/examples/custom_plugin/demo.c)
target_link_libraries(plugins_custom_plugin_demo PRIVATE xsq::xsq)
target_compile_options(plugins_custom_plugin_demo PRIVATE ${XSQ_WARNINGS})
add_dependencies(plugins_custom_plugin_demo xsq_fixture_custom_manhattan)
add_test(NAME plugins.custom_plugin_in_tree COMMAND plugins_custom_plugin_demo)
set_tests_properties(plugins.custom_plugin_in_tree PROPERTIES LABELS plugins
  ENVIRONMENT "XSQ_PLUGIN_PATH=${XSQ_FIXTURE_ROOT}/custom")

# The command-line tool on the build tree: a scan from XSQ_PLUGIN_PATH, and a check.
if(TARGET xsq-plugins)
  add_test(NAME plugins.tool_list COMMAND xsq-plugins list)
  set_tests_properties(plugins.tool_list PROPERTIES LABELS plugins
    ENVIRONMENT "XSQ_PLUGIN_PATH=${XSQ_PLUGIN_BUILD_DIR}:${XSQ_FIXTURE_ROOT}/refused"
    PASS_REGULAR_EXPRESSION "inverse_distance.*refused.*libxsq_abi.so.*plugin ABI mismatch")
  add_test(NAME plugins.tool_check COMMAND xsq-plugins check gaussian "sigma_s=0.5;sigma_a=2")
  set_tests_properties(plugins.tool_check PROPERTIES LABELS plugins
    ENVIRONMENT "XSQ_PLUGIN_PATH=${XSQ_PLUGIN_BUILD_DIR}" PASS_REGULAR_EXPRESSION "gaussian: ok")
  add_test(NAME plugins.tool_check_jaccard COMMAND xsq-plugins check jaccard parts=state)
  set_tests_properties(plugins.tool_check_jaccard PROPERTIES LABELS plugins
    ENVIRONMENT "XSQ_PLUGIN_PATH=${XSQ_PLUGIN_BUILD_DIR}"
    PASS_REGULAR_EXPRESSION "jaccard: Jaccard bound J\\(0.50\\) = 0.5, J\\(0.80\\) = 0.8, J\\(0.95\\) = 0.95 \\(neighbourhoods.*jaccard: ok .*determinism, Jaccard bound\\)")
  add_test(NAME plugins.tool_check_violation COMMAND xsq-plugins check over_fixture)
  set_tests_properties(plugins.tool_check_violation PROPERTIES LABELS plugins
    ENVIRONMENT "XSQ_PLUGIN_PATH=${XSQ_FIXTURE_ROOT}/behave"
    PASS_REGULAR_EXPRESSION "over_fixture.*breaks the contract \\(range\\).* = 1.5 is not")
  # The reported defect: a truncated plugin (a partly copied install) killed any process that
  # scanned it (SIGBUS). The probe refuses it and the tool lists it.
  add_test(NAME plugins.tool_truncated
    COMMAND sh -c "d=$(mktemp -d) && head -c 3000 \"$1\" > \"$d/libxsq_trunc.so\" && XSQ_PLUGIN_PATH=\"$d\" \"$2\" list; rc=$?; rm -rf \"$d\"; exit $rc"
            sh $<TARGET_FILE:xsq_plugin_gaussian> $<TARGET_FILE:xsq-plugins>)
  set_tests_properties(plugins.tool_truncated PROPERTIES LABELS plugins
    PASS_REGULAR_EXPRESSION "libxsq_trunc.so: loading or calling it crashed the plugin probe with signal 7 \\(SIGBUS")
  # --version: the version built against and the one loaded, both this project's.
  string(REPLACE "." "\\." xsq_version_re "${PROJECT_VERSION}")
  add_test(NAME plugins.tool_version COMMAND xsq-plugins --version)
  set_tests_properties(plugins.tool_version PROPERTIES LABELS plugins
    PASS_REGULAR_EXPRESSION "^xsq-plugins ${xsq_version_re} \\(libxsq ${xsq_version_re} loaded, ABI [0-9]+\\)")
endif()

# Install test: cmake --install into a temporary prefix, build examples/custom_plugin against it
# with find_package(xsq), run it, and run the installed xsq-plugins with XSQ_PLUGIN_PATH unset.
add_test(NAME plugins.install
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${CMAKE_BINARY_DIR}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_test
    -DCONFIG=$<CONFIG>
    -DGENERATOR=${CMAKE_GENERATOR}
    -DC_COMPILER=${CMAKE_C_COMPILER}
    -DC_FLAGS=${CMAKE_C_FLAGS}
    -DEXE_LINKER_FLAGS=${CMAKE_EXE_LINKER_FLAGS}
    -DSANITIZE=${XSQ_SANITIZE}
    -DTSAN=${XSQ_TSAN}
    -DLIBDIR=${CMAKE_INSTALL_LIBDIR}
    -DPYTHON=${XSQ_PYTHON}
    -DPYTHON_INSTALL_DIR=${XSQ_PYTHON_INSTALL_DIR}
    "-DPYTHON_ENV=${XSQ_PYTHON_SANITIZER_ENV}"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/install_test.cmake)
set_tests_properties(plugins.install PROPERTIES LABELS "plugins;install" TIMEOUT 600
  RUN_SERIAL TRUE)

# The registry suite loads and evaluates plugins from several threads (.ci/sanitize tsan).
set_property(TEST plugins.test_registry APPEND PROPERTY LABELS concurrency)
