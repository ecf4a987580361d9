#include <new>
#include <string>
#include <vector>

#include "capi_internal.hpp"
#include "handles.hpp"
#include "xsq/core/environment_registry.hpp"
#include "xsq/core/gridworld.hpp"
#include "xsq/core/mdp_file.hpp"
#include "xsq/core/value_iteration.hpp"

using xsq::ErrorCode;
using xsq::fail;
using xsq::capi::ok;

xsq_env* xsq::capi::wrap_env(std::unique_ptr<xsq::Environment> env) {
  auto h = std::make_unique<xsq_env>();
  h->env = std::move(env);
  h->episode = std::make_unique<xsq::Episode>(*h->env);
  return h.release();
}

namespace {

xsq_env* wrap(std::unique_ptr<xsq::Environment> env) {
  return xsq::capi::wrap_env(std::move(env));
}

xsq_env* make_grid(xsq::GridMap map, xsq::GridOptions base, const xsq_config* config) {
  const xsq::GridOptions opts =
      xsq::grid_options_from_config(xsq::capi::config_or_default(config), base);
  return wrap(std::make_unique<xsq::GridWorld>(std::move(map), opts));
}

// The environment of the grid calls: one whose states each have a cell of its layout (the grid
// world), asked through the interface.
const xsq::Environment& require_grid(const xsq_env* env) {
  if (!env->env->one_state_per_cell())
    fail(ErrorCode::InvalidArgument,
         "env is not a grid world (its states do not each have a cell of a 2-D layout)");
  return *env->env;
}

// The one start state of a grid-like environment's model.
int32_t start_state_of(const xsq::Environment& g) {
  const xsq::FiniteModel* m = g.model();
  const std::vector<xsq::StartState> starts =
      m != nullptr ? m->start_distribution() : std::vector<xsq::StartState>{};
  if (starts.size() != 1) fail(ErrorCode::InvalidArgument, "env has no single start state");
  return starts[0].state;
}

std::pair<int32_t, int32_t> layout_size(const xsq::Environment& g) {
  const std::vector<std::string> rows = g.layout();
  return {static_cast<int32_t>(rows.size()),
          rows.empty() ? 0 : static_cast<int32_t>(rows[0].size())};
}

// The exact model of `env`, or XSQ_ERR_INVALID_ARGUMENT saying it has none.
const xsq::FiniteModel& model_of(const xsq_env* env) {
  const xsq::FiniteModel* m = env->env->model();
  if (m == nullptr)
    fail(ErrorCode::InvalidArgument,
         "env has no exact model (it was made from callbacks, or is a classic-control task)");
  return *m;
}

// For n entries to copy into caller-allocated arrays of `len` entries: sets *out_len (if not
// NULL) to n and returns whether to write them (`any`: some array is given), failing when an
// array is given and len < n.
bool rows_to_write(size_t n, size_t len, size_t* out_len, bool any) {
  if (out_len != nullptr) *out_len = n;
  if (!any) return false;
  if (len < n)
    fail(ErrorCode::BufferTooSmall,
         "len is " + std::to_string(len) + " but " + std::to_string(n) + " entries are needed");
  return true;
}

}  // namespace

extern "C" {

XSQ_API xsq_status xsq_env_create_scenario(int32_t scenario, const xsq_config* config,
                                           xsq_env** out) {
  XSQ_TRY("xsq_env_create_scenario") {
    XSQ_CHECK_NOT_NULL(out);
    const xsq::GridOptions base = xsq::scenario_options(scenario);
    *out = make_grid(xsq::GridMap::parse(xsq::builtin_base_map(), "<scenario>"), base, config);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_create_map_string(const char* map, const xsq_config* config,
                                             xsq_env** out) {
  XSQ_TRY("xsq_env_create_map_string") {
    XSQ_CHECK_NOT_NULL(map);
    XSQ_CHECK_NOT_NULL(out);
    *out = make_grid(xsq::GridMap::parse(map, "<string>"), {}, config);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_create_map_file(const char* path, const xsq_config* config,
                                           xsq_env** out) {
  XSQ_TRY("xsq_env_create_map_file") {
    XSQ_CHECK_NOT_NULL(path);
    XSQ_CHECK_NOT_NULL(out);
    *out = make_grid(xsq::GridMap::load(path), {}, config);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_create_mdp_string(const char* text, const xsq_config* config,
                                             xsq_env** out) {
  XSQ_TRY("xsq_env_create_mdp_string") {
    XSQ_CHECK_NOT_NULL(text);
    XSQ_CHECK_NOT_NULL(out);
    (void)config;
    *out = wrap(std::make_unique<xsq::TabularMdp>(xsq::parse_mdp(text, "<string>")));
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_create_mdp_file(const char* path, const xsq_config* config,
                                           xsq_env** out) {
  XSQ_TRY("xsq_env_create_mdp_file") {
    XSQ_CHECK_NOT_NULL(path);
    XSQ_CHECK_NOT_NULL(out);
    (void)config;
    *out = wrap(std::make_unique<xsq::TabularMdp>(xsq::read_mdp_file(path)));
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_write_mdp(const xsq_env* env, char* buffer, size_t buffer_len,
                                     size_t* out_len) {
  XSQ_TRY("xsq_env_write_mdp") {
    XSQ_CHECK_NOT_NULL(env);
    xsq::capi::copy_string(xsq::write_mdp_string(*env->env), buffer, buffer_len, out_len);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_layout(const xsq_env* env, int32_t state, char* buffer,
                                  size_t buffer_len, size_t* out_len) {
  XSQ_TRY("xsq_env_layout") {
    XSQ_CHECK_NOT_NULL(env);
    // layout_of checks the state id.
    const std::vector<std::string> rows =
        state == -1 ? env->env->layout() : env->env->layout_of(state);
    std::string text;
    for (const std::string& row : rows) text += row + '\n';
    xsq::capi::copy_string(text, buffer, buffer_len, out_len);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API int32_t xsq_env_type_count(void) {
  return static_cast<int32_t>(xsq::environment_types().size());
}

XSQ_API const char* xsq_env_type_name(int32_t index) {
  const auto& types = xsq::environment_types();
  if (index < 0 || static_cast<size_t>(index) >= types.size()) return nullptr;
  return types[static_cast<size_t>(index)].name.c_str();
}

XSQ_API xsq_status xsq_env_create(const char* name, const xsq_config* config, xsq_env** out) {
  XSQ_TRY("xsq_env_create") {
    XSQ_CHECK_NOT_NULL(name);
    XSQ_CHECK_NOT_NULL(out);
    *out = wrap(xsq::make_environment(name, xsq::capi::config_or_default(config)));
    return ok();
  }
  XSQ_CATCH
}

namespace {

// xsq_env_create_callbacks and xsq_env_create_callbacks_flags: exactly one of `step` and
// `step_flags` is set (checked by the caller); the flags' version also reads the catastrophe.
xsq_status create_callbacks(const char* fn, int32_t num_states, int32_t num_actions,
                            const double* state_features, int32_t state_dim,
                            const double* action_features, int32_t action_dim, int32_t max_steps,
                            xsq_env_reset_fn reset, xsq_env_step_fn step,
                            xsq_env_step_flags_fn step_flags, void* user, xsq_env** out) {
  XSQ_TRY(fn) {
    XSQ_CHECK_NOT_NULL(reset);
    if (step_flags == nullptr) XSQ_CHECK_NOT_NULL(step);
    XSQ_CHECK_NOT_NULL(out);
    if (num_states < 1) fail(ErrorCode::OutOfRange, "num_states must be >= 1");
    if (num_actions < 1) fail(ErrorCode::OutOfRange, "num_actions must be >= 1");
    if (state_dim < 0) fail(ErrorCode::OutOfRange, "state_dim must be >= 0");
    if (action_dim < 0) fail(ErrorCode::OutOfRange, "action_dim must be >= 0");
    if (max_steps < 0) fail(ErrorCode::OutOfRange, "max_steps must be >= 0");
    if (state_dim > 0) XSQ_CHECK_NOT_NULL(state_features);
    if (action_dim > 0) XSQ_CHECK_NOT_NULL(action_features);
    xsq::Matrix xs(num_states, state_dim), ms(num_actions, action_dim);
    if (state_dim > 0)
      std::memcpy(xs.data(), state_features, sizeof(double) * num_states * state_dim);
    if (action_dim > 0)
      std::memcpy(ms.data(), action_features, sizeof(double) * num_actions * action_dim);
    if (!xs.allFinite()) fail(ErrorCode::Numeric, "state_features contain a NaN or infinity");
    if (!ms.allFinite()) fail(ErrorCode::Numeric, "action_features contain a NaN or infinity");
    // A failed callback's message (xsq_env_set_callback_error), after what failed.
    const auto reason = [] {
      const std::string m = xsq::capi::take_callback_error();
      return m.empty() ? m : ": " + m;
    };
    auto reset_fn = [reset, user, reason](xsq::Rng& rng) {
      int32_t s = -1;
      xsq::capi::clear_callback_error();
      const int rc = reset(user, rng.next_u64(), &s);
      if (rc != 0)
        fail(ErrorCode::Callback, "reset callback returned " + std::to_string(rc) + reason());
      return s;
    };
    auto step_fn = [step, step_flags, user, reason](int32_t s, int32_t a, xsq::Rng& rng) {
      xsq::StepResult r;
      int32_t next = -1, terminated = 0, catastrophe = 0;
      double reward = 0.0;
      xsq::capi::clear_callback_error();
      const int rc =
          step_flags != nullptr
              ? step_flags(user, s, a, rng.next_u64(), &next, &reward, &terminated, &catastrophe)
              : step(user, s, a, rng.next_u64(), &next, &reward, &terminated);
      if (rc != 0)
        fail(ErrorCode::Callback, "step callback returned " + std::to_string(rc) + " for state " +
                                      std::to_string(s) + ", action " + std::to_string(a) +
                                      reason());
      r.next_state = next;
      r.reward = reward;
      r.terminated = terminated != 0;
      r.catastrophe = catastrophe != 0;
      return r;
    };
    *out = wrap(std::make_unique<xsq::CallbackEnvironment>(std::move(xs), std::move(ms), max_steps,
                                                           reset_fn, step_fn));
    return ok();
  }
  XSQ_CATCH
}

}  // namespace

XSQ_API xsq_status xsq_env_create_callbacks(int32_t num_states, int32_t num_actions,
                                            const double* state_features, int32_t state_dim,
                                            const double* action_features, int32_t action_dim,
                                            int32_t max_steps, xsq_env_reset_fn reset,
                                            xsq_env_step_fn step, void* user, xsq_env** out) {
  return create_callbacks("xsq_env_create_callbacks", num_states, num_actions, state_features,
                          state_dim, action_features, action_dim, max_steps, reset, step, nullptr,
                          user, out);
}

XSQ_API xsq_status xsq_env_create_callbacks_flags(int32_t num_states, int32_t num_actions,
                                                  const double* state_features, int32_t state_dim,
                                                  const double* action_features, int32_t action_dim,
                                                  int32_t max_steps, xsq_env_reset_fn reset,
                                                  xsq_env_step_flags_fn step, void* user,
                                                  xsq_env** out) {
  // A NULL `step` leaves both callbacks NULL: create_callbacks names it "step".
  return create_callbacks("xsq_env_create_callbacks_flags", num_states, num_actions, state_features,
                          state_dim, action_features, action_dim, max_steps, reset, nullptr, step,
                          user, out);
}

XSQ_API void xsq_env_set_callback_error(const char* message) {
  xsq::capi::set_callback_error(message);
}

XSQ_API void xsq_env_destroy(xsq_env* env) {
  delete env;
}

#define XSQ_ENV_INT_GETTER(fn, expr)                        \
  XSQ_API xsq_status fn(const xsq_env* env, int32_t* out) { \
    XSQ_TRY(#fn) {                                          \
      XSQ_CHECK_NOT_NULL(env);                              \
      XSQ_CHECK_NOT_NULL(out);                              \
      *out = static_cast<int32_t>(expr);                    \
      return ok();                                          \
    }                                                       \
    XSQ_CATCH                                               \
  }

XSQ_ENV_INT_GETTER(xsq_env_num_states, env->env->num_states())
XSQ_ENV_INT_GETTER(xsq_env_num_actions, env->env->num_actions())
XSQ_ENV_INT_GETTER(xsq_env_max_steps, env->env->max_steps())
XSQ_ENV_INT_GETTER(xsq_env_state_dim, env->env->state_features().cols())
XSQ_ENV_INT_GETTER(xsq_env_action_dim, env->env->action_features().cols())
XSQ_ENV_INT_GETTER(xsq_env_start_state, start_state_of(require_grid(env)))

XSQ_API xsq_status xsq_env_failure_return(const xsq_env* env, int32_t* out_has, double* out_value) {
  XSQ_TRY("xsq_env_failure_return") {
    XSQ_CHECK_NOT_NULL(env);
    XSQ_CHECK_NOT_NULL(out_has);
    XSQ_CHECK_NOT_NULL(out_value);
    const std::optional<double> r = env->env->failure_return();
    *out_has = r.has_value() ? 1 : 0;
    *out_value = r.value_or(0.0);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_state_features(const xsq_env* env, double* buffer, size_t buffer_len,
                                          size_t* out_len) {
  XSQ_TRY("xsq_env_state_features") {
    XSQ_CHECK_NOT_NULL(env);
    const xsq::Matrix& m = env->env->state_features();
    xsq::capi::copy_out(m.data(), static_cast<size_t>(m.size()), buffer, buffer_len, out_len);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_action_features(const xsq_env* env, double* buffer, size_t buffer_len,
                                           size_t* out_len) {
  XSQ_TRY("xsq_env_action_features") {
    XSQ_CHECK_NOT_NULL(env);
    const xsq::Matrix& m = env->env->action_features();
    xsq::capi::copy_out(m.data(), static_cast<size_t>(m.size()), buffer, buffer_len, out_len);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_grid_size(const xsq_env* env, int32_t* out_rows, int32_t* out_cols) {
  XSQ_TRY("xsq_env_grid_size") {
    XSQ_CHECK_NOT_NULL(env);
    XSQ_CHECK_NOT_NULL(out_rows);
    XSQ_CHECK_NOT_NULL(out_cols);
    const auto size = layout_size(require_grid(env));
    *out_rows = size.first;
    *out_cols = size.second;
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_state_id(const xsq_env* env, int32_t row, int32_t col, int32_t* out) {
  XSQ_TRY("xsq_env_state_id") {
    XSQ_CHECK_NOT_NULL(env);
    XSQ_CHECK_NOT_NULL(out);
    *out = *require_grid(env).layout_state(row, col);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_state_coords(const xsq_env* env, int32_t state, int32_t* out_row,
                                        int32_t* out_col) {
  XSQ_TRY("xsq_env_state_coords") {
    XSQ_CHECK_NOT_NULL(env);
    XSQ_CHECK_NOT_NULL(out_row);
    XSQ_CHECK_NOT_NULL(out_col);
    const xsq::Environment& g = require_grid(env);
    xsq::check_id(state, g.num_states(), "state");
    const auto rc = *g.layout_cell(state);
    *out_row = rc.first;
    *out_col = rc.second;
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_solve(const xsq_env* env, double gamma, double* q_buffer, size_t q_len,
                                 double* out_optimal_return) {
  XSQ_TRY("xsq_env_solve") {
    XSQ_CHECK_NOT_NULL(env);
    const xsq::Environment& g = *env->env;
    if (g.model() == nullptr)
      fail(ErrorCode::InvalidArgument,
           "env has no exact model (it is neither a grid world nor a registered environment "
           "with one: it was made from callbacks)");
    if (!(gamma >= 0.0 && gamma <= 1.0))
      fail(ErrorCode::OutOfRange, "gamma must be in [0, 1] (1: only for a proper problem)");
    const size_t need = static_cast<size_t>(g.num_states()) * static_cast<size_t>(g.num_actions());
    if (q_buffer != nullptr && q_len < need)
      fail(ErrorCode::BufferTooSmall,
           "q_len is " + std::to_string(q_len) + " but " + std::to_string(need) + " are needed");
    if (q_buffer == nullptr && q_len != 0) XSQ_CHECK_NOT_NULL(q_buffer);
    const xsq::Solution sol = xsq::solve(g, gamma);
    if (q_buffer != nullptr) std::memcpy(q_buffer, sol.q.data(), need * sizeof(double));
    if (out_optimal_return != nullptr) *out_optimal_return = sol.optimal_return;
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_has_model(const xsq_env* env, int32_t* out) {
  XSQ_TRY("xsq_env_has_model") {
    XSQ_CHECK_NOT_NULL(env);
    XSQ_CHECK_NOT_NULL(out);
    *out = env->env->model() != nullptr ? 1 : 0;
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_is_terminal(const xsq_env* env, int32_t state, int32_t* out) {
  XSQ_TRY("xsq_env_is_terminal") {
    XSQ_CHECK_NOT_NULL(env);
    XSQ_CHECK_NOT_NULL(out);
    const xsq::FiniteModel& m = model_of(env);
    xsq::check_id(state, env->env->num_states(), "state");
    *out = m.is_terminal(state) ? 1 : 0;
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_start_distribution(const xsq_env* env, int32_t* states,
                                              double* probabilities, size_t len, size_t* out_len) {
  XSQ_TRY("xsq_env_start_distribution") {
    XSQ_CHECK_NOT_NULL(env);
    const std::vector<xsq::StartState> starts = model_of(env).start_distribution();
    if (rows_to_write(starts.size(), len, out_len, states != nullptr || probabilities != nullptr))
      for (size_t i = 0; i < starts.size(); ++i) {
        if (states != nullptr) states[i] = starts[i].state;
        if (probabilities != nullptr) probabilities[i] = starts[i].probability;
      }
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_outcomes(const xsq_env* env, int32_t state, int32_t action,
                                    int32_t* next_states, double* probabilities, double* rewards,
                                    int32_t* terminated, size_t len, size_t* out_len) {
  XSQ_TRY("xsq_env_outcomes") {
    XSQ_CHECK_NOT_NULL(env);
    const xsq::FiniteModel& m = model_of(env);
    xsq::check_id(state, env->env->num_states(), "state");
    xsq::check_id(action, env->env->num_actions(), "action");
    std::vector<xsq::Outcome> out;
    m.outcomes(state, action, out);
    const bool any = next_states != nullptr || probabilities != nullptr || rewards != nullptr ||
                     terminated != nullptr;
    if (rows_to_write(out.size(), len, out_len, any))
      for (size_t i = 0; i < out.size(); ++i) {
        if (next_states != nullptr) next_states[i] = out[i].next_state;
        if (probabilities != nullptr) probabilities[i] = out[i].probability;
        if (rewards != nullptr) rewards[i] = out[i].reward;
        if (terminated != nullptr) terminated[i] = out[i].terminated ? 1 : 0;
      }
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_finite_horizon_value(const xsq_env* env, int32_t horizon, double* out) {
  XSQ_TRY("xsq_env_finite_horizon_value") {
    XSQ_CHECK_NOT_NULL(env);
    XSQ_CHECK_NOT_NULL(out);
    model_of(env);
    if (horizon < 0)
      fail(ErrorCode::OutOfRange, "horizon must be >= 0, got " + std::to_string(horizon));
    *out = xsq::finite_horizon_value(*env->env, horizon);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_seed(xsq_env* env, uint64_t seed) {
  XSQ_TRY("xsq_env_seed") {
    XSQ_CHECK_NOT_NULL(env);
    env->rng.reseed(seed);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_reset(xsq_env* env, int32_t* out_state) {
  XSQ_TRY("xsq_env_reset") {
    XSQ_CHECK_NOT_NULL(env);
    XSQ_CHECK_NOT_NULL(out_state);
    *out_state = env->episode->reset(env->rng);
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_step(xsq_env* env, int32_t action, int32_t* out_state,
                                double* out_reward, int32_t* out_terminated,
                                int32_t* out_truncated) {
  XSQ_TRY("xsq_env_step") {
    XSQ_CHECK_NOT_NULL(env);
    const xsq::Episode::Outcome o = env->episode->step(action, env->rng);
    if (out_state != nullptr) *out_state = o.state;
    if (out_reward != nullptr) *out_reward = o.reward;
    if (out_terminated != nullptr) *out_terminated = o.terminated ? 1 : 0;
    if (out_truncated != nullptr) *out_truncated = o.truncated ? 1 : 0;
    return ok();
  }
  XSQ_CATCH
}

XSQ_API xsq_status xsq_env_step_catastrophe(xsq_env* env, int32_t action, int32_t* out_state,
                                            double* out_reward, int32_t* out_terminated,
                                            int32_t* out_truncated, int32_t* out_catastrophe) {
  XSQ_TRY("xsq_env_step_catastrophe") {
    XSQ_CHECK_NOT_NULL(env);
    const xsq::Episode::Outcome o = env->episode->step(action, env->rng);
    if (out_state != nullptr) *out_state = o.state;
    if (out_reward != nullptr) *out_reward = o.reward;
    if (out_terminated != nullptr) *out_terminated = o.terminated ? 1 : 0;
    if (out_truncated != nullptr) *out_truncated = o.truncated ? 1 : 0;
    if (out_catastrophe != nullptr) *out_catastrophe = o.catastrophe ? 1 : 0;
    return ok();
  }
  XSQ_CATCH
}

}  // extern "C"
