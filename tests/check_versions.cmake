# The release number is the same everywhere it is written (docs/compatibility.md, "At a release"):
# CMake's project(VERSION) (VERSION here), CITATION.cff, the Python package, the Rust crates and
# the latest release heading of CHANGELOG.md.
set(files
  "CITATION.cff|^version: (.*)$"
  "bindings/python/xsq/_version.py|^VERSION = \"(.*)\"$"
  "bindings/rust/xsq/Cargo.toml|^version = \"(.*)\"$"
  "bindings/rust/xsq-sys/Cargo.toml|^version = \"(.*)\"$"
  "CHANGELOG.md|^## ([0-9]+\\.[0-9]+\\.[0-9]+) .*$")
set(bad "")
foreach(entry ${files})
  string(REPLACE "|" ";" parts "${entry}")
  list(GET parts 0 file)
  list(GET parts 1 regex)
  file(STRINGS ${ROOT}/${file} lines REGEX "${regex}")
  if(NOT lines)
    string(APPEND bad "\n  ${file}: no line matches '${regex}'")
    continue()
  endif()
  list(GET lines 0 first)
  string(REGEX REPLACE "${regex}" "\\1" found "${first}")
  if(NOT found STREQUAL VERSION)
    string(APPEND bad "\n  ${file}: ${found}")
  endif()
endforeach()
if(bad)
  message(FATAL_ERROR "the release is ${VERSION} (CMakeLists.txt) but:${bad}")
endif()
message(STATUS "every file says ${VERSION}")
