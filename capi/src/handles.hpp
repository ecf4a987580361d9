// Internal to the C ABI: what the opaque handles hold.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "xsq/core/agent.hpp"
#include "xsq/core/config.hpp"
#include "xsq/core/environment.hpp"
#include "xsq/core/rng.hpp"
#include "xsq/core/training.hpp"

struct xsq_config {
  xsq::Config config;
};

struct xsq_env {
  std::unique_ptr<xsq::Environment> env;
  xsq::Rng rng{0};  // the handle's episode stream
  std::unique_ptr<xsq::Episode> episode;
};

struct xsq_agent {
  std::unique_ptr<xsq::Agent> agent;
  xsq::Rng rng{0};  // xsq_agent_act's stream
  // What a checkpoint needs besides the agent (checkpoint.hpp): the configuration it was made
  // from, the name of the similarity handle it was given (empty: the configuration named it), the
  // training loop of the last xsq_agent_train / xsq_agent_train_resume call and a description of
  // the environment it ran on (describe_environment).
  xsq::Config config;
  std::string env_description;  // of the environment it was created for
  std::string similarity_handle;
  std::optional<xsq::TrainSession> session;
  std::string session_env;
};

namespace xsq::capi {
// The configuration behind a possibly-NULL handle (an empty one for NULL).
inline const Config& config_or_default(const xsq_config* c) {
  static const Config empty;
  return c != nullptr ? c->config : empty;
}
// A new handle owning `env`, with its episode (the caller owns it; free with xsq_env_destroy).
xsq_env* wrap_env(std::unique_ptr<Environment> env);
}  // namespace xsq::capi
