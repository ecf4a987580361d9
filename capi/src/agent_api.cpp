#include <cmath>
#include <memory>
#include <new>
#include <string>

#include "capi_internal.hpp"
#include "handles.hpp"
#include "xsq/core/checkpoint.hpp"
#include "xsq/core/training.hpp"

using xsq::ErrorCode;
using xsq::fail;
using xsq::capi::ok;

#include "registry_internal.hpp"

namespace xsq::capi {
// The process-wide registry's factory (default_similarity.cpp).
SimilarityFactory default_similarity_factory();
}  // namespace xsq::capi

namespace {
xsq_agent* new_agent(const char* algorithm, const xsq_env& env, const xsq_config* config,
                     const xsq::SimilarityFactory& similarities) {
  const xsq::Config& cfg = xsq::capi::config_or_default(config);
  auto h = std::make_unique<xsq_agent>();
  h->agent = xsq::make_agent(algorithm, *env.env, cfg, similarities);
  h->rng.reseed(static_cast<uint64_t>(cfg.get_int("seed")));
  h->config = cfg;
  h->env_description = xsq::describe_environment(*env.env);
  return h.release();
}

// xsq_agent_load*: the agent of the checkpoint at `path` for `env`.
xsq_agent* load_agent(const char* path, const xsq_env& env,
                      const xsq::SimilarityFactory& similarities, bool given) {
  xsq::LoadedCheckpoint c = xsq::load_checkpoint(path, *env.env, similarities, given);
  auto h = std::make_unique<xsq_agent>();
  h->agent = std::move(c.agent);
  h->rng = c.extras.act;
  h->config = std::move(c.extras.config);
  h->env_description = xsq::describe_environment(*env.env);
  h->similarity_handle = std::move(c.extras.similarity_handle);
  h->session = std::move(c.extras.session);
  if (h->session) h->session_env = h->env_description;
  return h.release();
}

// A factory that resolves every name to `similarity` (xsq_agent_*_with_similarity).
xsq::SimilarityFactory given_factory(const xsq_similarity& similarity) {
  std::shared_ptr<xsq::Similarity> f = similarity.similarity;
  return [f](const std::string&, const std::string&) { return f; };
}
}  // namespace

extern "C" {

XSQ_API int32_t xsq_agent_algorithm_count(void) {
  return static_cast<int32_t>(xsq::agent_algorithms().size());
}

XSQ_API const char* xsq_agent_algorithm_name(int32_t index) {
  const auto& names = xsq::agent_algorithms();
  if (index < 0 || static_cast<size_t>(index) >= names.size()) return nullptr;
  return names[static_cast<size_t>(index)].c_str();
}

XSQ_API xsq_status xsq_agent_create(const char* algorithm, const xsq_env* env,
                                    const xsq_config* config, xsq_agent** out) {
  XSQ_TRY("xsq_agent_create") {
    XSQ_CHECK_NOT_NULL(algorithm);
    XSQ_CHECK_NOT_NULL(env);
    XSQ_CHECK_NOT_NULL(out);
    *out = new_agent(algorithm, *env, config, xsq::capi::default_similarity_factory());
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_agent_create_with_registry(const char* algorithm, const xsq_env* env,
                                                  const xsq_config* config,
                                                  const xsq_registry* registry, xsq_agent** out) {
  XSQ_TRY("xsq_agent_create_with_registry") {
    XSQ_CHECK_NOT_NULL(algorithm);
    XSQ_CHECK_NOT_NULL(env);
    XSQ_CHECK_NOT_NULL(registry);
    XSQ_CHECK_NOT_NULL(out);
    *out = new_agent(algorithm, *env, config, xsq::capi::factory_of(registry));
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_agent_create_with_similarity(const char* algorithm, const xsq_env* env,
                                                    const xsq_config* config,
                                                    const xsq_similarity* similarity,
                                                    xsq_agent** out) {
  XSQ_TRY("xsq_agent_create_with_similarity") {
    XSQ_CHECK_NOT_NULL(algorithm);
    XSQ_CHECK_NOT_NULL(env);
    XSQ_CHECK_NOT_NULL(similarity);
    XSQ_CHECK_NOT_NULL(out);
    const xsq::Config& cfg = xsq::capi::config_or_default(config);
    for (const char* key : {"similarity", "similarity.params"})
      if (cfg.is_set(key))
        fail(ErrorCode::InvalidArgument,
             std::string("configuration key '") + key + "' is set ('" + cfg.get_string(key) +
                 "') but the similarity is given as a handle ('" + similarity->name +
                 "'): leave 'similarity' and 'similarity.params' unset");
    // Every name resolves to the given instance, which the agent then shares.
    xsq_agent* a = new_agent(algorithm, *env, config, given_factory(*similarity));
    a->similarity_handle = similarity->name;
    *out = a;
    return ok();
  }
  XSQ_CATCH
}

XSQ_API void xsq_agent_destroy(xsq_agent* agent) {
  delete agent;
}

XSQ_API xsq_status xsq_agent_num_states(const xsq_agent* agent, int32_t* out) {
  XSQ_TRY("xsq_agent_num_states") {
    XSQ_CHECK_NOT_NULL(agent);
    XSQ_CHECK_NOT_NULL(out);
    *out = agent->agent->num_states();
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_agent_num_actions(const xsq_agent* agent, int32_t* out) {
  XSQ_TRY("xsq_agent_num_actions") {
    XSQ_CHECK_NOT_NULL(agent);
    XSQ_CHECK_NOT_NULL(out);
    *out = agent->agent->num_actions();
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_agent_steps(const xsq_agent* agent, int64_t* out) {
  XSQ_TRY("xsq_agent_steps") {
    XSQ_CHECK_NOT_NULL(agent);
    XSQ_CHECK_NOT_NULL(out);
    *out = agent->agent->steps();
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_agent_train_catastrophes(const xsq_agent* agent, int64_t* out) {
  XSQ_TRY("xsq_agent_train_catastrophes") {
    XSQ_CHECK_NOT_NULL(agent);
    XSQ_CHECK_NOT_NULL(out);
    *out = agent->session ? agent->session->catastrophes : 0;
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_agent_epsilon(const xsq_agent* agent, double* out) {
  XSQ_TRY("xsq_agent_epsilon") {
    XSQ_CHECK_NOT_NULL(agent);
    XSQ_CHECK_NOT_NULL(out);
    *out = agent->agent->epsilon();
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_agent_seed(xsq_agent* agent, uint64_t seed) {
  XSQ_TRY("xsq_agent_seed") {
    XSQ_CHECK_NOT_NULL(agent);
    agent->rng.reseed(seed);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_agent_act(xsq_agent* agent, int32_t state, int32_t* out_action) {
  XSQ_TRY("xsq_agent_act") {
    XSQ_CHECK_NOT_NULL(agent);
    XSQ_CHECK_NOT_NULL(out_action);
    *out_action = agent->agent->act(state, agent->rng);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_agent_act_greedy(xsq_agent* agent, int32_t state, int32_t* out_action) {
  XSQ_TRY("xsq_agent_act_greedy") {
    XSQ_CHECK_NOT_NULL(agent);
    XSQ_CHECK_NOT_NULL(out_action);
    *out_action = agent->agent->act_greedy(state, agent->rng);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_agent_update(xsq_agent* agent, int32_t state, int32_t action, double reward,
                                    int32_t next_state, int32_t terminated) {
  XSQ_TRY("xsq_agent_update") {
    XSQ_CHECK_NOT_NULL(agent);
    agent->agent->update({state, action, reward, next_state, terminated != 0});
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_agent_update_next(xsq_agent* agent, int32_t state, int32_t action,
                                         double reward, int32_t next_state, int32_t terminated,
                                         int32_t next_action, int32_t next_greedy) {
  XSQ_TRY("xsq_agent_update_next") {
    XSQ_CHECK_NOT_NULL(agent);
    xsq::Transition t{state, action, reward, next_state, terminated != 0};
    t.next_action = next_action;
    t.next_greedy = next_greedy != 0;
    agent->agent->update(t);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_agent_get_q(const xsq_agent* agent, double* buffer, size_t buffer_len,
                                   size_t* out_len) {
  XSQ_TRY("xsq_agent_get_q") {
    XSQ_CHECK_NOT_NULL(agent);
    const xsq::QTable& q = agent->agent->q();
    xsq::capi::copy_out(q.data(), static_cast<size_t>(q.size()), buffer, buffer_len, out_len);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_agent_set_q(xsq_agent* agent, const double* values, size_t len) {
  XSQ_TRY("xsq_agent_set_q") {
    XSQ_CHECK_NOT_NULL(agent);
    XSQ_CHECK_NOT_NULL(values);
    xsq::QTable& q = agent->agent->q();
    if (len != static_cast<size_t>(q.size()))
      fail(ErrorCode::InvalidArgument, "len is " + std::to_string(len) + " but the table holds " +
                                           std::to_string(q.size()) + " values");
    for (size_t i = 0; i < len; ++i)
      if (!std::isfinite(values[i]))
        fail(ErrorCode::Numeric, "values[" + std::to_string(i) + "] is not finite");
    std::memcpy(q.data(), values, len * sizeof(double));
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_agent_get_q_value(const xsq_agent* agent, int32_t state, int32_t action,
                                         double* out) {
  XSQ_TRY("xsq_agent_get_q_value") {
    XSQ_CHECK_NOT_NULL(agent);
    XSQ_CHECK_NOT_NULL(out);
    xsq::check_id(state, agent->agent->num_states(), "state");
    xsq::check_id(action, agent->agent->num_actions(), "action");
    *out = agent->agent->q()(state, action);
    return ok();
  }
  XSQ_CATCH
}

}  // extern "C"

// The helpers of the training calls have C++ linkage: TrainCallbacks is no C type.
namespace {

// The C callbacks of a training call as the core's (on_progress NULL: no progress calls).
struct TrainCallbacks {
  xsq::EvalCallback on_eval;
  xsq::Progress progress;
};

TrainCallbacks train_callbacks(xsq_eval_fn on_eval, xsq_progress_fn on_progress,
                               int64_t progress_every, void* user) {
  TrainCallbacks c;
  if (on_eval != nullptr)
    c.on_eval = [on_eval, user](const xsq::EvalPoint& p) {
      return on_eval(user, p.step, p.mean_return) == 0;
    };
  if (on_progress != nullptr) {
    if (progress_every < 1) fail(ErrorCode::OutOfRange, "progress_every must be >= 1");
    c.progress.every = progress_every;
    c.progress.fn = [on_progress, user](int64_t step) { return on_progress(user, step) == 0; };
  }
  return c;
}

// xsq_agent_train and xsq_agent_train_progress (on_progress NULL: no progress calls); `name`
// starts the error messages.
xsq_status train_agent(const char* name, xsq_agent* agent, xsq_env* env, const xsq_config* options,
                       xsq_eval_fn on_eval, xsq_progress_fn on_progress, int64_t progress_every,
                       void* user) {
  XSQ_TRY(name) {
    XSQ_CHECK_NOT_NULL(agent);
    XSQ_CHECK_NOT_NULL(env);
    const xsq::Config& cfg = xsq::capi::config_or_default(options);
    const xsq::TrainOptions o = xsq::train_options_from_config(cfg);
    const TrainCallbacks c = train_callbacks(on_eval, on_progress, progress_every, user);
    agent->session.emplace();
    agent->session_env = xsq::describe_environment(*env->env);
    xsq::train(*agent->agent, *env->env, o, c.on_eval, c.progress, &*agent->session);
    return ok();
  }
  XSQ_CATCH
}

}  // namespace

extern "C" {

XSQ_API xsq_status xsq_agent_train(xsq_agent* agent, xsq_env* env, const xsq_config* options,
                                   xsq_eval_fn on_eval, void* user) {
  return train_agent("xsq_agent_train", agent, env, options, on_eval, nullptr, 0, user);
}

XSQ_API xsq_status xsq_agent_train_progress(xsq_agent* agent, xsq_env* env,
                                            const xsq_config* options, xsq_eval_fn on_eval,
                                            xsq_progress_fn on_progress, int64_t progress_every,
                                            void* user) {
  return train_agent("xsq_agent_train_progress", agent, env, options, on_eval, on_progress,
                     progress_every, user);
}

XSQ_API xsq_status xsq_agent_train_resume(xsq_agent* agent, xsq_env* env, int64_t steps,
                                          xsq_eval_fn on_eval, xsq_progress_fn on_progress,
                                          int64_t progress_every, void* user) {
  XSQ_TRY("xsq_agent_train_resume") {
    XSQ_CHECK_NOT_NULL(agent);
    XSQ_CHECK_NOT_NULL(env);
    if (steps < 0) fail(ErrorCode::OutOfRange, "steps must be >= 0");
    if (!agent->session)
      fail(ErrorCode::State,
           "the agent has no training run to resume: it was never trained with xsq_agent_train "
           "(or was loaded from a checkpoint saved without one); start one with xsq_agent_train");
    xsq::check_environment(agent->session_env, *env->env,
                           "the training run to resume ran on another environment",
                           "resume it on that environment");
    const TrainCallbacks c = train_callbacks(on_eval, on_progress, progress_every, user);
    xsq::train_resume(*agent->agent, *env->env, *agent->session, steps, c.on_eval, c.progress);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_agent_save(const xsq_agent* agent, const char* path) {
  XSQ_TRY("xsq_agent_save") {
    XSQ_CHECK_NOT_NULL(agent);
    XSQ_CHECK_NOT_NULL(path);
    xsq::CheckpointExtras extras;
    extras.config = agent->config;
    extras.similarity_handle = agent->similarity_handle;
    extras.act = agent->rng;
    // A run on another environment than the agent's cannot be resumed after loading: left out.
    if (agent->session && agent->session_env == agent->env_description)
      extras.session = agent->session;
    xsq::save_checkpoint(path, *agent->agent, agent->env_description, extras);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_agent_load(const char* path, const xsq_env* env, xsq_agent** out) {
  XSQ_TRY("xsq_agent_load") {
    XSQ_CHECK_NOT_NULL(path);
    XSQ_CHECK_NOT_NULL(env);
    XSQ_CHECK_NOT_NULL(out);
    *out = load_agent(path, *env, xsq::capi::default_similarity_factory(), false);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_agent_load_with_registry(const char* path, const xsq_env* env,
                                                const xsq_registry* registry, xsq_agent** out) {
  XSQ_TRY("xsq_agent_load_with_registry") {
    XSQ_CHECK_NOT_NULL(path);
    XSQ_CHECK_NOT_NULL(env);
    XSQ_CHECK_NOT_NULL(registry);
    XSQ_CHECK_NOT_NULL(out);
    *out = load_agent(path, *env, xsq::capi::factory_of(registry), false);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_agent_load_with_similarity(const char* path, const xsq_env* env,
                                                  const xsq_similarity* similarity,
                                                  xsq_agent** out) {
  XSQ_TRY("xsq_agent_load_with_similarity") {
    XSQ_CHECK_NOT_NULL(path);
    XSQ_CHECK_NOT_NULL(env);
    XSQ_CHECK_NOT_NULL(similarity);
    XSQ_CHECK_NOT_NULL(out);
    *out = load_agent(path, *env, given_factory(*similarity), true);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_agent_algorithm(const xsq_agent* agent, const char** out) {
  XSQ_TRY("xsq_agent_algorithm") {
    XSQ_CHECK_NOT_NULL(agent);
    XSQ_CHECK_NOT_NULL(out);
    const std::string name = agent->agent->algorithm();
    *out = nullptr;
    for (const std::string& n : xsq::agent_algorithms())
      if (n == name) *out = n.c_str();
    if (*out == nullptr) fail(ErrorCode::Internal, "algorithm '" + name + "' is not registered");
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_agent_needs_next_action(const xsq_agent* agent, int32_t* out) {
  XSQ_TRY("xsq_agent_needs_next_action") {
    XSQ_CHECK_NOT_NULL(agent);
    XSQ_CHECK_NOT_NULL(out);
    *out = agent->agent->needs_next_action() ? 1 : 0;
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_agent_evaluate(const xsq_agent* agent, xsq_env* env, int32_t episodes,
                                      uint64_t seed, double* out_mean_return) {
  XSQ_TRY("xsq_agent_evaluate") {
    XSQ_CHECK_NOT_NULL(agent);
    XSQ_CHECK_NOT_NULL(env);
    XSQ_CHECK_NOT_NULL(out_mean_return);
    if (episodes < 1) fail(ErrorCode::OutOfRange, "episodes must be >= 1");
    xsq::Rng rng(seed);
    *out_mean_return = xsq::evaluate_greedy(*agent->agent, *env->env, episodes, rng);
    return ok();
  }
  XSQ_CATCH
}

}  // extern "C"
