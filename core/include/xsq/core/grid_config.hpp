// Grid-world options from configuration keys (env.*).
#pragma once

#include "xsq/core/config.hpp"
#include "xsq/core/gridworld.hpp"

namespace xsq {

// `base` with every env.* key that is set in `cfg` applied over it (errors name the key).
GridOptions grid_options_from_config(const Config& cfg, GridOptions base = {});

}  // namespace xsq
