# The documentation (XSQ_BUILD_DOCS): the API reference with Doxygen (api/: HTML, and the XML that
# Breathe reads) and the documentation site with Sphinx, MyST, Breathe and furo (target `docs`,
# part of the default build): docs/ is staged into the build tree with the pages generated from
# the built library and runner (_ext/stage_site.py), then built with warnings as errors and every
# cross-reference and link checked (-W --keep-going -n) into ${build}/docs/site/index.html.
# Nothing is written into the source tree.
add_subdirectory(api)

# The site imports libxsq into /usr/bin/python3 (autodoc, the generated pages): a sanitized
# libxsq cannot load into the uninstrumented interpreter without its runtime preloaded, so a
# sanitizer build leaves the site out (the API reference is still built).
if(XSQ_SANITIZE OR XSQ_TSAN)
  message(STATUS "XSQ_SANITIZE/XSQ_TSAN: the documentation site (target docs) is not built")
  return()
endif()

set(xsq_docs_off "\nor leave the documentation out with -DXSQ_BUILD_DOCS=OFF")
find_program(XSQ_DOCS_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
xsq_require(XSQ_DOCS_PYTHON "/usr/bin/python3 for the documentation site" python3 "${xsq_docs_off}")
# Each module the site needs, with the Debian package that provides it (numpy: the package xsq,
# which autodoc imports and which lists the keys, algorithms and environments).
foreach(pair sphinx:python3-sphinx myst_parser:python3-myst-parser breathe:python3-breathe
             furo:furo numpy:python3-numpy)
  string(REPLACE ":" ";" pair ${pair})
  list(GET pair 0 module)
  list(GET pair 1 package)
  execute_process(COMMAND ${XSQ_DOCS_PYTHON} -c "import ${module}" RESULT_VARIABLE xsq_no_module
                  OUTPUT_QUIET ERROR_QUIET)
  if(xsq_no_module)
    set(xsq_have_module FALSE)
  else()
    set(xsq_have_module TRUE)
  endif()
  xsq_require(xsq_have_module "the Python module ${module} (for the documentation site)" ${package}
              "${xsq_docs_off}")
endforeach()
if(NOT TARGET xsq-experiment)
  message(FATAL_ERROR "The documentation site lists the runner's options: it needs the runner "
                      "(-DXSQ_BUILD_APPS=ON), or leave the documentation out with -DXSQ_BUILD_DOCS=OFF")
endif()

set(XSQ_SITE_STAGE ${CMAKE_CURRENT_BINARY_DIR}/site-src)
set(XSQ_SITE_DIR ${CMAKE_CURRENT_BINARY_DIR}/site CACHE INTERNAL "The built documentation site")
set(xsq_site_stamp ${CMAKE_CURRENT_BINARY_DIR}/site.stamp)
# Every file of docs/ but Doxygen's folder: a page added or removed reconfigures.
file(GLOB_RECURSE xsq_site_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(FILTER xsq_site_sources EXCLUDE REGEX "^${CMAKE_CURRENT_SOURCE_DIR}/api/|/__pycache__/")
file(GLOB xsq_site_python CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bindings/python/xsq/*.py)
set(xsq_site_env
  PYTHONPATH=${PROJECT_SOURCE_DIR}/bindings/python
  XSQ_LIBRARY=$<TARGET_FILE:xsq>
  XSQ_PLUGIN_CACHE=off
  PYTHONDONTWRITEBYTECODE=1
  XSQ_SOURCE_DIR=${PROJECT_SOURCE_DIR}
  XSQ_DOXYGEN_XML=${XSQ_API_DOCS_XML_DIR}
  XSQ_VERSION=${PROJECT_VERSION})
# -E: a fresh environment every time (Sphinx does not see Doxygen's XML change); the whole site
# takes seconds.
add_custom_command(
  OUTPUT ${xsq_site_stamp}
  COMMAND ${CMAKE_COMMAND} -E env ${xsq_site_env}
          ${XSQ_DOCS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/_ext/stage_site.py
          --source ${CMAKE_CURRENT_SOURCE_DIR} --stage ${XSQ_SITE_STAGE}
          --runner $<TARGET_FILE:xsq-experiment>
  COMMAND ${CMAKE_COMMAND} -E env ${xsq_site_env}
          ${XSQ_DOCS_PYTHON} -m sphinx -W --keep-going -n -q -E -b html
          -d ${CMAKE_CURRENT_BINARY_DIR}/site-doctrees ${XSQ_SITE_STAGE} ${XSQ_SITE_DIR}
  COMMAND ${CMAKE_COMMAND} -E touch ${xsq_site_stamp}
  DEPENDS ${xsq_site_sources} ${xsq_site_python} ${XSQ_API_DOCS_XML_DIR}/index.xml
          ${PROJECT_SOURCE_DIR}/apps/xsq-experiment/SUMMARY_SCHEMA.md
          xsq xsq-experiment
  COMMENT "Documentation site (Sphinx): ${XSQ_SITE_DIR}/index.html"
  VERBATIM)
add_custom_target(docs ALL DEPENDS ${xsq_site_stamp})
add_dependencies(docs xsq_api_docs)
install(DIRECTORY ${XSQ_SITE_DIR}/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/site
        PATTERN .buildinfo EXCLUDE PATTERN .doctrees EXCLUDE)
