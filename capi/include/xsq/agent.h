/* libxsq C ABI: agents, training and evaluation. Included by xsq.h.
 *
 * Algorithms by name: "q" (Q-learning); the similarity-based ones ("qlsmooth_obs", "qlsmooth_act",
 * "qs", "xsq") are listed by xsq_agent_algorithm_count / xsq_agent_algorithm_name when built in.
 * Hyperparameters come from a configuration (NULL for the defaults of docs/protocol.md): alpha,
 * gamma, epsilon.schedule, epsilon.start, epsilon.end, epsilon.steps, seed, and the keys of each
 * algorithm.
 *
 * Thread safety: distinct agents may be used concurrently (also with distinct environments); one
 * agent is used by one thread at a time. */
#ifndef XSQ_AGENT_H
#define XSQ_AGENT_H

#include "xsq/common.h"
#include "xsq/config.h"
#include "xsq/env.h"
#include "xsq/registry.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct xsq_agent xsq_agent;

XSQ_API int32_t xsq_agent_algorithm_count(void);
/* Static string, or NULL when index is out of range. */
XSQ_API const char* xsq_agent_algorithm_name(int32_t index);

/* An agent for `env`'s state and action sets (env is read, not kept). Caller owns *out; free with
 * xsq_agent_destroy. An unknown algorithm is XSQ_ERR_UNKNOWN_NAME naming it; a bad value is an
 * error naming its key. */
XSQ_API xsq_status xsq_agent_create(const char* algorithm, const xsq_env* env,
                                    const xsq_config* config, xsq_agent** out);
/* The same, resolving the `similarity` key through `registry` (its loaded plugins) instead of the
 * process-wide registry that xsq_agent_create uses (scanned on first need: XSQ_PLUGIN_PATH, else
 * the folder of libxsq.so and the install prefix). The agent keeps what it needs of the plugin
 * alive; the registry may be destroyed first. */
XSQ_API xsq_status xsq_agent_create_with_registry(const char* algorithm, const xsq_env* env,
                                                  const xsq_config* config,
                                                  const xsq_registry* registry, xsq_agent** out);
/* The same, with the similarity instance `similarity` (a plugin's from xsq_similarity_create, or a
 * callback's from xsq_similarity_create_callback) instead of the `similarity` key: the
 * configuration must then leave `similarity` and `similarity.params` unset
 * (XSQ_ERR_INVALID_ARGUMENT naming the key otherwise). The agent shares the instance: the handle
 * may be destroyed first, and several agents may share one instance (see registry.h for what that
 * means for callbacks and threads). An algorithm that uses no similarity function ("q",
 * "qlsmooth_obs", "qlsmooth_act") ignores it. */
XSQ_API xsq_status xsq_agent_create_with_similarity(const char* algorithm, const xsq_env* env,
                                                    const xsq_config* config,
                                                    const xsq_similarity* similarity,
                                                    xsq_agent** out);
/* Accepts NULL. */
XSQ_API void xsq_agent_destroy(xsq_agent* agent);

XSQ_API xsq_status xsq_agent_num_states(const xsq_agent* agent, int32_t* out);
XSQ_API xsq_status xsq_agent_num_actions(const xsq_agent* agent, int32_t* out);
/* Learning steps taken, and epsilon at that count. */
XSQ_API xsq_status xsq_agent_steps(const xsq_agent* agent, int64_t* out);
XSQ_API xsq_status xsq_agent_epsilon(const xsq_agent* agent, double* out);

/* Seeds the agent's own stream used by xsq_agent_act / xsq_agent_act_greedy (the config key
 * "seed" at creation). */
XSQ_API xsq_status xsq_agent_seed(xsq_agent* agent, uint64_t seed);
/* Epsilon-greedy (at the schedule's current epsilon) or greedy action in `state`; ties broken
 * uniformly at random. */
XSQ_API xsq_status xsq_agent_act(xsq_agent* agent, int32_t state, int32_t* out_action);
XSQ_API xsq_status xsq_agent_act_greedy(xsq_agent* agent, int32_t state, int32_t* out_action);
/* One learning step on the transition (state, action, reward, next_state, terminated). A time-limit
 * truncation is not a termination: pass terminated = 0 and the step bootstraps. A finite reward
 * that makes a new Q-value of the state's row not finite (1.7e308 + 0.99 * 1.7e308 overflows) is
 * XSQ_ERR_NUMERIC naming the state, action and reward: the row is left as it was before the step
 * and the step is not counted. */
XSQ_API xsq_status xsq_agent_update(xsq_agent* agent, int32_t state, int32_t action, double reward,
                                    int32_t next_state, int32_t terminated);
/* The same step with the action chosen in next_state (SARSA order: chosen by the behaviour policy
 * before this update), for the algorithms that need it; next_action = -1 means "not given" and is
 * what xsq_agent_update passes. next_greedy (0 or not) says whether next_action was a greedy
 * action of the table when it was chosen. Off-policy algorithms (every one shipped today) ignore
 * both, so this gives the same table as xsq_agent_update. A next_action outside [-1, num_actions)
 * is XSQ_ERR_OUT_OF_RANGE naming next_action; next_action = -1 on a non-terminal step of an
 * algorithm that needs it is XSQ_ERR_INVALID_ARGUMENT.
 *
 * Plain arguments rather than a struct with a struct_size field: the plugin descriptor stays the
 * ABI's one public struct (its layout pinned by static_asserts), every argument of a step is a
 * scalar that C, ctypes and other FFIs pass without a declared layout, and a future field of a
 * transition gets a new function, as this one was added beside xsq_agent_update within ABI 1. */
XSQ_API xsq_status xsq_agent_update_next(xsq_agent* agent, int32_t state, int32_t action,
                                         double reward, int32_t next_state, int32_t terminated,
                                         int32_t next_action, int32_t next_greedy);

/* Copies the Q-table (num_states x num_actions, row-major) into the caller-allocated `buffer` of
 * `buffer_len` doubles; *out_len (may be NULL) receives the count needed. buffer may be NULL with
 * buffer_len 0 to query. */
XSQ_API xsq_status xsq_agent_get_q(const xsq_agent* agent, double* buffer, size_t buffer_len,
                                   size_t* out_len);
/* Replaces the Q-table with num_states x num_actions finite doubles, row-major (copied). */
XSQ_API xsq_status xsq_agent_set_q(xsq_agent* agent, const double* values, size_t len);
XSQ_API xsq_status xsq_agent_get_q_value(const xsq_agent* agent, int32_t state, int32_t action,
                                         double* out);

/* Called after each evaluation with the learning steps taken and the mean test return. Return 0 to
 * go on, anything else to stop training early (xsq_agent_train then returns XSQ_OK). */
typedef int (*xsq_eval_fn)(void* user, int64_t step, double mean_return);

/* The in-library training loop (docs/protocol.md): options from `options` (may be NULL):
 * train.steps (80000), train.eval_every (500, 0 = no evaluation), train.eval_episodes (21),
 * train.eval_at_start (true), train.seed (0). Every run with the same agent configuration, options
 * and seed gives the same Q-table and curve. `on_eval` may be NULL; `user` is passed to it. Each
 * call starts a new run from train.seed (a new episode, an evaluation at step 0); the agent keeps
 * the run's state when the call ends, for xsq_agent_train_resume and xsq_agent_save. Neither
 * training nor its evaluations step the handle's own episode (xsq_env_reset, xsq_env_step): an
 * environment that keeps its episode's continuous state (the classic-control tasks,
 * docs/environments-control.md) is trained and evaluated on copies. */
XSQ_API xsq_status xsq_agent_train(xsq_agent* agent, xsq_env* env, const xsq_config* options,
                                   xsq_eval_fn on_eval, void* user);
/* Called by xsq_agent_train_progress every progress_every learning steps with the steps taken.
 * Return 0 to go on, anything else to cancel training. */
typedef int (*xsq_progress_fn)(void* user, int64_t step);

/* xsq_agent_train with a progress callback, e.g. to cancel a long run on an interrupt. on_progress
 * (may be NULL: then this is xsq_agent_train) is called after every progress_every-th learning
 * step (progress_every >= 1, else XSQ_ERR_OUT_OF_RANGE naming it); when it returns non-zero,
 * training stops between two steps with XSQ_ERR_CANCELLED. The agent keeps what it learned up to
 * that step and stays usable (act, update, train again). An on_eval returning non-zero stops
 * training normally (XSQ_OK), as in xsq_agent_train. `user` is passed to both callbacks. */
XSQ_API xsq_status xsq_agent_train_progress(xsq_agent* agent, xsq_env* env,
                                            const xsq_config* options, xsq_eval_fn on_eval,
                                            xsq_progress_fn on_progress, int64_t progress_every,
                                            void* user);
/* *out = 1 when the agent's algorithm needs the next action in its updates (on-policy, SARSA
 * order: pass it with xsq_agent_update_next), else 0 (every algorithm shipped today). */
XSQ_API xsq_status xsq_agent_needs_next_action(const xsq_agent* agent, int32_t* out);
/* Goes on with the training run of the last xsq_agent_train, xsq_agent_train_progress or
 * xsq_agent_train_resume call on this agent (or the one its checkpoint held) for `steps` more
 * learning steps: the same episode, random streams, step count and evaluation schedule, as if the
 * first call had been given the sum of the budgets. xsq_agent_train(n) then
 * xsq_agent_train_resume(m) gives the Q-table of xsq_agent_train(n + m) bit for bit, and the
 * evaluations (at the run's step counts: no evaluation at the start) are the rest of its curve;
 * also across xsq_agent_save / xsq_agent_load. xsq_agent_train itself always starts a new run
 * from its train.seed (a second call does not continue the first: use this function). `env` must
 * be the run's environment (XSQ_ERR_INVALID_ARGUMENT naming the difference); no run to resume, or
 * a run whose last call failed midway (an error of a callback, say), is XSQ_ERR_STATE. Callbacks as
 * in xsq_agent_train_progress (on_progress may be NULL; progress steps count the whole run). */
XSQ_API xsq_status xsq_agent_train_resume(xsq_agent* agent, xsq_env* env, int64_t steps,
                                          xsq_eval_fn on_eval, xsq_progress_fn on_progress,
                                          int64_t progress_every, void* user);

/* The catastrophes (docs/algorithms.md, "Catastrophes") among the learning steps of the agent's
 * training run (its last xsq_agent_train or xsq_agent_train_progress call and the
 * xsq_agent_train_resume calls since) into *out; 0 before any training. A checkpoint does not carry
 * the count: the run of a loaded agent counts from 0. */
XSQ_API xsq_status xsq_agent_train_catastrophes(const xsq_agent* agent, int64_t* out);

/* Checkpoints (docs/howto/checkpoints.md). xsq_agent_save writes everything that decides the
 * agent's future numbers to `path`: its algorithm and configuration, Q-table(s), step count, random
 * streams (xsq_agent_act's, double_q's roles), threshold state (the td averages, the visits
 * counts), and the training run of its last train call (see xsq_agent_train_resume), with a
 * description of its environment, in a versioned binary format with an FNV-1a 64 checksum. The file
 * is replaced crash-safely (a temporary file in the same folder, fsync, rename, fsync of the
 * folder): after a crash `path` holds the old checkpoint or the new one, never a mix. XSQ_ERR_IO
 * names the path and the reason. */
XSQ_API xsq_status xsq_agent_save(const xsq_agent* agent, const char* path);
/* Recreates the agent of the checkpoint at `path` for `env`, which must be the environment it was
 * saved for (same sizes, max_steps, features, exact model and layout: XSQ_ERR_INVALID_ARGUMENT
 * naming the difference otherwise; a callback environment's dynamics cannot be compared). Its
 * similarity is resolved by name as at creation, through the process-wide registry (or
 * `registry`); an agent created with a similarity handle needs xsq_agent_load_with_similarity and
 * a handle of the same name. A file that is not a regular file or is over 1 GiB is XSQ_ERR_IO /
 * XSQ_ERR_PARSE; a truncated, corrupted (checksum), foreign (magic) or newer (version) file is
 * XSQ_ERR_PARSE naming the path and what is wrong. Caller owns *out. */
XSQ_API xsq_status xsq_agent_load(const char* path, const xsq_env* env, xsq_agent** out);
XSQ_API xsq_status xsq_agent_load_with_registry(const char* path, const xsq_env* env,
                                                const xsq_registry* registry, xsq_agent** out);
XSQ_API xsq_status xsq_agent_load_with_similarity(const char* path, const xsq_env* env,
                                                  const xsq_similarity* similarity,
                                                  xsq_agent** out);
/* The agent's algorithm name ("q", ...), a static string (as xsq_agent_algorithm_name's). */
XSQ_API xsq_status xsq_agent_algorithm(const xsq_agent* agent, const char** out);

/* Mean undiscounted return of `episodes` greedy episodes on `env` (its own episodes), with random
 * tie-breaks and dynamics from `seed`. An env whose states and actions are not the agent's is
 * XSQ_ERR_INVALID_ARGUMENT naming both shapes, as for xsq_agent_train. */
XSQ_API xsq_status xsq_agent_evaluate(const xsq_agent* agent, xsq_env* env, int32_t episodes,
                                      uint64_t seed, double* out_mean_return);

#ifdef __cplusplus
}
#endif

#endif
