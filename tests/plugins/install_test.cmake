# Run by ctest (plugins.install): installs the build tree into a temporary prefix, builds
# examples/custom_plugin against it with find_package(xsq), runs the example with XSQ_PLUGIN_PATH
# pointing at the plugin it built, and runs the installed xsq-plugins with XSQ_PLUGIN_PATH unset,
# which must find the four shipped plugins in <prefix>/lib/xsq/plugins.
foreach(v BUILD_DIR SOURCE_DIR WORK_DIR)
  if(NOT ${v})
    message(FATAL_ERROR "install_test.cmake: -D${v}=... is required")
  endif()
endforeach()

function(run)
  cmake_parse_arguments(ARG "" "WHAT" "COMMAND" ${ARGN})
  execute_process(COMMAND ${ARG_COMMAND} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  message(STATUS "${ARG_WHAT}:\n${out}${err}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${ARG_WHAT} failed (${rc}): ${ARG_COMMAND}")
  endif()
  set(RUN_OUTPUT "${out}${err}" PARENT_SCOPE)
endfunction()

set(prefix ${WORK_DIR}/prefix)
set(example_build ${WORK_DIR}/custom_plugin)
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})

set(config_args)
if(CONFIG)
  set(config_args --config ${CONFIG})
endif()
run(WHAT "cmake --install" COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix}
    ${config_args})

set(flags ${C_FLAGS})
set(ldflags ${EXE_LINKER_FLAGS})
if(SANITIZE)
  string(APPEND flags " -fsanitize=address,undefined -fno-omit-frame-pointer")
  string(APPEND ldflags " -fsanitize=address,undefined")
endif()
if(TSAN)
  string(APPEND flags " -fsanitize=thread -fno-omit-frame-pointer")
  string(APPEND ldflags " -fsanitize=thread")
endif()
set(generator_args)
if(GENERATOR)
  set(generator_args -G ${GENERATOR})
endif()
set(build_type Release)
if(CONFIG)
  set(build_type ${CONFIG})
endif()
# Both tiers of the client's headers and the plugin author's, under their new and old spellings.
foreach(h xsq.h experimental.h pair.h plugin.h sys/plugin.h)
  if(NOT EXISTS ${prefix}/include/xsq/${h})
    message(FATAL_ERROR "xsq/${h} was not installed into ${prefix}/include")
  endif()
endforeach()
run(WHAT "configure examples/custom_plugin"
    COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR}/examples/custom_plugin -B ${example_build}
            ${generator_args} -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=${build_type}
            -DCMAKE_C_COMPILER=${C_COMPILER} "-DCMAKE_C_FLAGS=${flags}"
            "-DCMAKE_EXE_LINKER_FLAGS=${ldflags}" "-DCMAKE_MODULE_LINKER_FLAGS=${ldflags}")
run(WHAT "build examples/custom_plugin" COMMAND ${CMAKE_COMMAND} --build ${example_build})

file(GLOB plugin ${example_build}/libxsq_*.so)
if(NOT plugin)
  message(FATAL_ERROR "examples/custom_plugin built no libxsq_*.so in ${example_build}")
endif()
run(WHAT "custom_plugin_demo"
    COMMAND ${CMAKE_COMMAND} -E env XSQ_PLUGIN_PATH=${example_build}
            ${example_build}/custom_plugin_demo)
if(NOT RUN_OUTPUT MATCHES "manhattan")
  message(FATAL_ERROR "custom_plugin_demo did not report the manhattan similarity")
endif()
if(RUN_OUTPUT MATCHES "xsq agent with similarity=manhattan: ([0-9]+) steps")
  message(STATUS "custom plugin trained an agent")
else()
  message(FATAL_ERROR "custom_plugin_demo did not train an XSQ agent with the manhattan plugin")
endif()

find_program(tool xsq-plugins PATHS ${prefix}/bin NO_DEFAULT_PATH)
if(NOT tool)
  message(FATAL_ERROR "xsq-plugins was not installed into ${prefix}/bin")
endif()
run(WHAT "installed xsq-plugins list (XSQ_PLUGIN_PATH unset)"
    COMMAND ${CMAKE_COMMAND} -E env --unset=XSQ_PLUGIN_PATH ${tool} list)
foreach(name inverse_distance gaussian jaccard mixed)
  if(NOT RUN_OUTPUT MATCHES "${name} +[^\n]*${prefix}/[^\n]*/xsq/plugins/libxsq_${name}.so")
    message(FATAL_ERROR "the installed xsq-plugins did not find ${name} under ${prefix}")
  endif()
endforeach()
run(WHAT "installed xsq-plugins check inverse_distance"
    COMMAND ${CMAKE_COMMAND} -E env --unset=XSQ_PLUGIN_PATH ${tool} check inverse_distance)
# pkg-config: the installed xsq.pc points into this prefix even though the build was configured
# for another one.
find_program(pkgconfig pkg-config)
if(pkgconfig)
  run(WHAT "pkg-config --cflags --libs xsq"
      COMMAND ${CMAKE_COMMAND} -E env PKG_CONFIG_PATH=${prefix}/${LIBDIR}/pkgconfig
              ${pkgconfig} --cflags --libs xsq)
  string(REGEX MATCH "-I([^ \n]+)" _ "${RUN_OUTPUT}")
  if(NOT EXISTS "${CMAKE_MATCH_1}/xsq/xsq.h" OR NOT RUN_OUTPUT MATCHES "-lxsq")
    message(FATAL_ERROR "xsq.pc does not point at ${prefix}: ${RUN_OUTPUT}")
  endif()
endif()
# The Python package: installed into <prefix>/<PYTHON_INSTALL_DIR>/xsq, it finds the installed
# libxsq.so.1 with XSQ_LIBRARY unset (the _paths.py the install wrote), imported from another folder
# with only PYTHONPATH pointing at the installed package's folder, and trains a tiny agent.
if(PYTHON)
  if(IS_ABSOLUTE "${PYTHON_INSTALL_DIR}")
    message(FATAL_ERROR "install_test.cmake needs a relative XSQ_PYTHON_INSTALL_DIR")
  endif()
  set(pydir ${prefix}/${PYTHON_INSTALL_DIR})
  if(NOT EXISTS ${pydir}/xsq/__init__.py OR NOT EXISTS ${pydir}/xsq/_paths.py
     OR NOT EXISTS ${pydir}/xsq/py.typed)
    message(FATAL_ERROR "the Python package was not installed into ${pydir}/xsq")
  endif()
  set(elsewhere ${WORK_DIR}/elsewhere)
  file(MAKE_DIRECTORY ${elsewhere})
  execute_process(COMMAND ${CMAKE_COMMAND} -E env --unset=XSQ_LIBRARY --unset=LD_LIBRARY_PATH
                          PYTHONPATH=${pydir} ${PYTHON_ENV} ${PYTHON} ${SOURCE_DIR}/tests/python/check_installed.py
                  WORKING_DIRECTORY ${elsewhere}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  message(STATUS "installed Python package:\n${out}${err}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "the installed Python package failed (${rc})")
  endif()
  if(NOT out MATCHES "loaded ${prefix}/")
    message(FATAL_ERROR "the installed Python package did not load the installed libxsq")
  endif()
endif()
message(STATUS "install test passed")
