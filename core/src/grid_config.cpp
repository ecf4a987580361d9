#include "xsq/core/grid_config.hpp"

#include <limits>
#include <string>

#include "xsq/core/error.hpp"

namespace xsq {

namespace {
int32_t to_int32(const Config& cfg, const char* key) {
  const int64_t v = cfg.get_int(key);
  if (v < std::numeric_limits<int32_t>::min() || v > std::numeric_limits<int32_t>::max())
    fail(ErrorCode::OutOfRange, std::string(key) + " = " + std::to_string(v) + " is out of range");
  return static_cast<int32_t>(v);
}
}  // namespace

// The range checks of GridWorld's constructor, repeated here so that the message names the key.
GridOptions grid_options_from_config(const Config& cfg, GridOptions o) {
  if (cfg.is_set("env.cell_size")) {
    o.cell_size = to_int32(cfg, "env.cell_size");
    if (o.cell_size < 1)
      fail(ErrorCode::OutOfRange, "env.cell_size must be >= 1, got " + std::to_string(o.cell_size));
  }
  if (cfg.is_set("env.actions")) {
    o.actions = to_int32(cfg, "env.actions");
    if (o.actions != 4 && o.actions != 5 && o.actions != 8 && o.actions != 9)
      fail(ErrorCode::InvalidArgument,
           "env.actions must be 4, 5, 8 or 9, got " + std::to_string(o.actions));
  }
  if (cfg.is_set("env.slip")) {
    o.slip = cfg.get_double("env.slip");
    if (!(o.slip >= 0.0 && o.slip <= 1.0))
      fail(ErrorCode::OutOfRange, "env.slip must be in [0, 1], got " + std::to_string(o.slip));
  }
  if (cfg.is_set("env.max_steps")) {
    o.max_steps = to_int32(cfg, "env.max_steps");
    if (o.max_steps < 1)
      fail(ErrorCode::OutOfRange, "env.max_steps must be >= 1, got " + std::to_string(o.max_steps));
  }
  if (cfg.is_set("env.features"))
    o.features = parse_state_features(cfg.get_string("env.features"), "env.features");
  if (cfg.is_set("env.action_features"))
    o.action_features =
        parse_action_features(cfg.get_string("env.action_features"), "env.action_features");
  return o;
}

}  // namespace xsq
