// What a plugin registry lists (xsq/core/plugin_registry.hpp): the similarity functions it loaded
// and the files (or descriptors) it refused.
#pragma once

#include <string>

#include "xsq/core/error.hpp"

namespace xsq {

// One similarity function the registry can create.
struct PluginInfo {
  std::string name;
  std::string description;
  std::string version;
  std::string path;  // canonical path of the library
};

// A file (or one descriptor of it) that was refused, with the error a load() would throw.
struct PluginRefusal {
  std::string path;
  ErrorCode code;
  std::string message;  // starts with the path
};

}  // namespace xsq
