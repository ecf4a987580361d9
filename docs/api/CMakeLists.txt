# The API reference (docs/api/Doxyfile.in): target xsq_api_docs, part of the default build, HTML
# in <build>/docs/api/html, installed to share/doc/xsq/api. With XSQ_WERROR a Doxygen warning
# fails the build, so CI checks the headers' documentation.
find_program(XSQ_DOXYGEN doxygen)
xsq_require(XSQ_DOXYGEN "Doxygen (for the API reference; or configure with -DXSQ_BUILD_DOCS=OFF)"
            doxygen)
set(XSQ_API_DOCS_DIR ${CMAKE_CURRENT_BINARY_DIR})
# Doxygen's XML, for Breathe (docs/CMakeLists.txt, the site).
set(XSQ_API_DOCS_XML_DIR ${CMAKE_CURRENT_BINARY_DIR}/xml PARENT_SCOPE)
set(xsq_api_headers
    ${PROJECT_SOURCE_DIR}/capi/include/xsq/xsq.h
    ${PROJECT_SOURCE_DIR}/capi/include/xsq/common.h
    ${PROJECT_SOURCE_DIR}/capi/include/xsq/config.h
    ${PROJECT_SOURCE_DIR}/capi/include/xsq/env.h
    ${PROJECT_SOURCE_DIR}/capi/include/xsq/agent.h
    ${PROJECT_SOURCE_DIR}/capi/include/xsq/registry.h
    ${PROJECT_BINARY_DIR}/capi/include/xsq/version.h
    ${PROJECT_SOURCE_DIR}/plugins/abi/include/xsq/pair.h
    ${PROJECT_SOURCE_DIR}/plugins/abi/include/xsq/sys/plugin.h
    ${PROJECT_SOURCE_DIR}/plugins/abi/include/xsq/plugin.h)
file(GLOB xsq_api_extra_headers CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/capi/include/xsq/*.h)
list(APPEND xsq_api_headers ${xsq_api_extra_headers})
list(REMOVE_DUPLICATES xsq_api_headers)
list(JOIN xsq_api_headers " " XSQ_API_DOCS_INPUT)
string(APPEND XSQ_API_DOCS_INPUT " ${PROJECT_SOURCE_DIR}/docs/api/mainpage.md")
if(XSQ_WERROR)
  set(XSQ_API_DOCS_WARN_AS_ERROR FAIL_ON_WARNINGS)
else()
  set(XSQ_API_DOCS_WARN_AS_ERROR NO)
endif()
configure_file(Doxyfile.in ${CMAKE_CURRENT_BINARY_DIR}/Doxyfile @ONLY)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/html/index.html ${CMAKE_CURRENT_BINARY_DIR}/xml/index.xml
  COMMAND ${XSQ_DOXYGEN} ${CMAKE_CURRENT_BINARY_DIR}/Doxyfile
  DEPENDS ${xsq_api_headers} ${CMAKE_CURRENT_SOURCE_DIR}/mainpage.md
          ${CMAKE_CURRENT_BINARY_DIR}/Doxyfile
  COMMENT "API reference (Doxygen): ${CMAKE_CURRENT_BINARY_DIR}/html/index.html"
  VERBATIM)
add_custom_target(xsq_api_docs ALL DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/html/index.html)
install(DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/html/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/api)
