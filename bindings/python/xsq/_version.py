"""The package's release, equal to libxsq's (CMakeLists.txt project(VERSION); a test checks it
against the loaded library's xsq.version()). Read by pyproject.toml for the pip metadata."""

VERSION = "1.0.0"
