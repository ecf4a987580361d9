# cmake --install installs the Python package (bindings/python/xsq) into
# <prefix>/${XSQ_PYTHON_INSTALL_DIR}/xsq with a generated _paths.py that records where the library
# is, relative to the package, so the installed package finds <prefix>/<libdir>/libxsq.so.1 with
# no environment variable (and the prefix can be moved). Debian's interpreter searches
# /usr/lib/python3/dist-packages; another prefix needs PYTHONPATH=<prefix>/lib/python3/dist-packages.
# pip installs the same folder with its own copy of the library and the plugins (setup.py,
# docs/python.md).
set(XSQ_PYTHON_INSTALL_DIR "lib/python3/dist-packages" CACHE STRING
    "Where cmake --install puts the Python package xsq (relative to the prefix, or absolute)")

# The package's release is the project's (xsq/_version.py feeds pip's metadata).
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/xsq/_version.py xsq_py_version REGEX "^VERSION = ")
if(NOT xsq_py_version STREQUAL "VERSION = \"${PROJECT_VERSION}\"")
  message(FATAL_ERROR "bindings/python/xsq/_version.py says ${xsq_py_version}; the project is "
                      "${PROJECT_VERSION}: update it")
endif()

install(DIRECTORY xsq DESTINATION ${XSQ_PYTHON_INSTALL_DIR}
        PATTERN "__pycache__" EXCLUDE PATTERN "_paths.py" EXCLUDE)
install(CODE "
  set(xsq_pydir \"${XSQ_PYTHON_INSTALL_DIR}\")
  set(xsq_libdir \"${CMAKE_INSTALL_LIBDIR}\")
  if(NOT IS_ABSOLUTE \"\${xsq_pydir}\")
    set(xsq_pydir \"\${CMAKE_INSTALL_PREFIX}/\${xsq_pydir}\")
  endif()
  if(NOT IS_ABSOLUTE \"\${xsq_libdir}\")
    set(xsq_libdir \"\${CMAKE_INSTALL_PREFIX}/\${xsq_libdir}\")
  endif()
  file(RELATIVE_PATH xsq_rel \"\${xsq_pydir}/xsq\" \"\${xsq_libdir}\")
  message(STATUS \"Installing: \$ENV{DESTDIR}\${xsq_pydir}/xsq/_paths.py (LIBDIR = \${xsq_rel})\")
  file(WRITE \"\$ENV{DESTDIR}\${xsq_pydir}/xsq/_paths.py\"
       \"\\\"\\\"\\\"Written by cmake --install: the folder of libxsq.so.1, relative to this package.\\\"\\\"\\\"\\n\\nLIBDIR = \\\"\${xsq_rel}\\\"\\n\")
")
