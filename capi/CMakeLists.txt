# libxsq.so: the stable C ABI over the core. Only xsq_* symbols are exported (hidden visibility,
# XSQ_API, and the linker version script libxsq.map).
configure_file(include/xsq/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/include/xsq/version.h @ONLY)

file(GLOB XSQ_CAPI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(xsq SHARED ${XSQ_CAPI_SOURCES})
add_library(xsq::xsq ALIAS xsq)
target_include_directories(xsq PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(xsq PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_definitions(xsq PRIVATE XSQ_BUILDING_LIBRARY)
# -g: the debug information of the C ABI's objects (its extern "C" wrappers) describes the public
# headers' types and the exported functions' signatures, which the ABI check (tests/abi) compares
# with its baseline; it changes no code. The source paths in it are relative to the project.
target_compile_options(xsq PRIVATE ${XSQ_WARNINGS} -g
                       -fdebug-prefix-map=${PROJECT_SOURCE_DIR}/=
                       -fdebug-prefix-map=${PROJECT_BINARY_DIR}/=build/)
# PUBLIC: xsq/registry.h includes xsq/pair.h. xsq::experiment gives the experimental tier
# (xsq/experimental.h) the protocol's metric; only the archive members it needs are linked.
target_link_libraries(xsq PUBLIC xsq::plugin_abi PRIVATE xsq::core xsq::experiment)
set_target_properties(xsq PROPERTIES
  VERSION ${PROJECT_VERSION}
  SOVERSION ${XSQ_ABI_VERSION}
  LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/libxsq.map)
target_link_options(xsq PRIVATE
  -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/libxsq.map -Wl,-z,defs)

# Install: library, headers (experimental.h too; xsq/sys/plugin.h, xsq/pair.h and xsq/plugin.h come
# from plugins/abi, also into include/xsq), CMake package (find_package(xsq) gives xsq::xsq, and
# xsq::plugin_abi for the plugin headers alone), pkg-config.
include(CMakePackageConfigHelpers)
install(TARGETS xsq EXPORT xsqTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/xsq DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/include/xsq/version.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/xsq)
install(EXPORT xsqTargets NAMESPACE xsq:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/xsq)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/xsqConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/xsqConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/xsq)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/xsqConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/xsqConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/xsqConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/xsq)
# The prefix relative to the .pc file, so that `cmake --install --prefix DIR` gives a right file.
file(RELATIVE_PATH XSQ_PC_PREFIX_FROM_PCDIR "${CMAKE_INSTALL_FULL_LIBDIR}/pkgconfig"
     "${CMAKE_INSTALL_PREFIX}")
# Libs carries -Wl,-rpath,${libdir}: a program linked with `pkg-config --libs xsq` (cgo's
# `#cgo pkg-config: xsq`, the Rust build script) finds libxsq.so.1 where it is installed, whatever
# the prefix, with no LD_LIBRARY_PATH.
configure_file(${PROJECT_SOURCE_DIR}/cmake/xsq.pc.in ${CMAKE_CURRENT_BINARY_DIR}/xsq.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/xsq.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
# The same for the build folder, in the layout of an install: PKG_CONFIG_PATH=<build>/lib/pkgconfig
# gives the build's libxsq (the Rust and Go bindings' CMake builds use it; docs/rust.md).
set(XSQ_PC_BUILD_LIBDIR ${CMAKE_LIBRARY_OUTPUT_DIRECTORY})
configure_file(${PROJECT_SOURCE_DIR}/cmake/xsq-build-tree.pc.in
               ${CMAKE_LIBRARY_OUTPUT_DIRECTORY}/pkgconfig/xsq.pc @ONLY)
