// Internal to the C ABI: what the opaque handles hold.
#pragma once

#include <memory>

#include "xsq/core/agent.hpp"
#include "xsq/core/config.hpp"
#include "xsq/core/environment.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/rng.hpp"

struct xsq_config {
  xsq::Config config;
};

struct xsq_env {
  std::unique_ptr<xsq::Environment> env;
  const xsq::GridWorld* grid = nullptr;  // env as a grid world, or nullptr
  xsq::Rng rng{0};                       // the handle's episode stream
  std::unique_ptr<xsq::Episode> episode;
};

struct xsq_agent {
  std::unique_ptr<xsq::Agent> agent;
  xsq::Rng rng{0};  // xsq_agent_act's stream
};

namespace xsq::capi {
// The configuration behind a possibly-NULL handle (an empty one for NULL).
inline const Config& config_or_default(const xsq_config* c) {
  static const Config empty;
  return c != nullptr ? c->config : empty;
}
}  // namespace xsq::capi
