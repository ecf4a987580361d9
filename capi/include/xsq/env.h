/* libxsq C ABI: environments. Included by xsq.h.
 *
 * An environment is a finite MDP: one of the library's registered environments, created by name
 * (xsq_env_create; the grid world of docs/gridworld.md is "grid"), a grid world from a map, or one
 * given by C callbacks. The environment handle also holds one running episode (xsq_env_reset /
 * xsq_env_step, Gymnasium-style) with its own random stream; training and evaluation through
 * xsq_agent_train and xsq_agent_evaluate use their own episodes and streams and do not disturb it.
 *
 * Grid options come from a configuration (NULL for the defaults): env.cell_size, env.actions
 * (4, 5, 8 or 9), env.slip, env.features (unit, cells, fine), env.action_features (vector, length),
 * env.max_steps.
 *
 * Thread safety: distinct environments may be used concurrently; one environment is used by one
 * thread at a time (xsq_agent_train reads it). */
#ifndef XSQ_ENV_H
#define XSQ_ENV_H

#include "xsq/common.h"
#include "xsq/config.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct xsq_env xsq_env;

/* Built-in scenario 1, 2 or 3: the base map at cell size k, 8 actions, unit features. Keys set in
 * `config` (may be NULL) override the scenario's options. Caller owns *out; free with
 * xsq_env_destroy. Deprecated (kept, and working, within ABI 1): xsq_env_create("grid", config)
 * with env.grid.scenario set to 1, 2 or 3 makes the same environment. */
XSQ_DEPRECATED("use xsq_env_create(\"grid\", config) with env.grid.scenario = 1, 2 or 3")
XSQ_API xsq_status xsq_env_create_scenario(int32_t scenario, const xsq_config* config,
                                           xsq_env** out);
/* A grid world from map text (docs/reference/map-format.md). A bad map gives XSQ_ERR_PARSE with the
 * line, column and character where the fault has a place (a missing start or goal has none). */
XSQ_API xsq_status xsq_env_create_map_string(const char* map, const xsq_config* config,
                                             xsq_env** out);
/* A grid world from a map file. XSQ_ERR_IO names the path; parse errors start with it. Deprecated
 * (kept within ABI 1): xsq_env_create("grid", config) with env.grid.map set to the path. */
XSQ_DEPRECATED("use xsq_env_create(\"grid\", config) with env.grid.map = the map file's path")
XSQ_API xsq_status xsq_env_create_map_file(const char* path, const xsq_config* config,
                                           xsq_env** out);
/* Any finite MDP from text in the "xsq-mdp 1" format (docs/mdp-format.md), with its exact model
 * (xsq_env_solve works on it). A bad text gives XSQ_ERR_PARSE "<source>: line L: <field>: ...",
 * where the source is "<string>" or the path; a file that cannot be read is XSQ_ERR_IO naming the
 * path. Texts over 256 MiB are XSQ_ERR_PARSE naming the cap. `config` may be NULL; no key applies
 * to a file's MDP yet (reserved). Caller owns *out; free with xsq_env_destroy. */
XSQ_API xsq_status xsq_env_create_mdp_string(const char* text, const xsq_config* config,
                                             xsq_env** out);
/* The same from a file. Deprecated (kept within ABI 1): xsq_env_create("mdp", config) with
 * env.mdp.file set to the path reads the same file into the same environment. */
XSQ_DEPRECATED("use xsq_env_create(\"mdp\", config) with env.mdp.file = the file's path")
XSQ_API xsq_status xsq_env_create_mdp_file(const char* path, const xsq_config* config,
                                           xsq_env** out);
/* Writes `env` (which must have an exact model: else XSQ_ERR_INVALID_ARGUMENT) in the "xsq-mdp 1"
 * format with its terminating NUL into the caller-allocated `buffer` of `buffer_len` bytes and its
 * length without the NUL into *out_len (if not NULL). buffer may be NULL when buffer_len is 0, to
 * query the length. A short buffer gives XSQ_ERR_BUFFER_TOO_SMALL with *out_len set. */
XSQ_API xsq_status xsq_env_write_mdp(const xsq_env* env, char* buffer, size_t buffer_len,
                                     size_t* out_len);

/* The environment's 2-D layout as text, one line per row, each ended by '\n', in the characters
 * of its docs (grid world: its fine map, . open, # obstacle, ~ cliff, S start, G goal;
 * cliffwalking and frozenlake: their cells; taxi: Gymnasium's map), with the cell of `state` (the
 * taxi's for taxi) shown as '@'; state = -1 marks nothing. For a state, taxi adds one line below
 * the map naming the passenger's place and the destination ("passenger at Y, destination R",
 * "passenger in the taxi, destination R", "passenger delivered at R"). An environment without a
 * layout (a callback or "xsq-mdp 1" environment) gives the empty text. Written with its
 * terminating NUL into the caller-allocated `buffer` of `buffer_len` bytes, its length without the
 * NUL into *out_len (if not NULL); buffer may be NULL with buffer_len 0 to query the length, and a
 * short buffer gives XSQ_ERR_BUFFER_TOO_SMALL with *out_len set. A state outside
 * [-1, num_states) is XSQ_ERR_OUT_OF_RANGE naming it. */
XSQ_API xsq_status xsq_env_layout(const xsq_env* env, int32_t state, char* buffer,
                                  size_t buffer_len, size_t* out_len);

/* The registered environments ("grid", ...): xsq_env_type_count names, each a static string, or
 * NULL when index is out of range. */
XSQ_API int32_t xsq_env_type_count(void);
XSQ_API const char* xsq_env_type_name(int32_t index);
/* A registered environment by name, its keys taken from `config` (may be NULL: the defaults; a key
 * of the environment that is out of its range is XSQ_ERR_OUT_OF_RANGE or XSQ_ERR_INVALID_ARGUMENT
 * naming it). An unknown name is XSQ_ERR_UNKNOWN_NAME listing the known ones. "grid" is the grid
 * world on the built-in base map with its env.* keys (env.cell_size defaults to 1). Caller owns
 * *out; free with xsq_env_destroy. */
XSQ_API xsq_status xsq_env_create(const char* name, const xsq_config* config, xsq_env** out);

/* Callbacks of a user MDP. `random` is 64 random bits from libxsq's stream, so a stochastic MDP is
 * reproducible from the seed. Return 0 on success, anything else to fail the calling function with
 * XSQ_ERR_CALLBACK (training stops). */
typedef int (*xsq_env_reset_fn)(void* user, uint64_t random, int32_t* out_state);
typedef int (*xsq_env_step_fn)(void* user, int32_t state, int32_t action, uint64_t random,
                               int32_t* out_next_state, double* out_reward,
                               int32_t* out_terminated);

/* A user MDP with num_states states and num_actions actions. state_features is num_states x
 * state_dim and action_features num_actions x action_dim, row-major; both are copied. max_steps
 * truncates episodes (0: never; greedy evaluation then needs it > 0). `user` is borrowed: it must
 * outlive the environment. Callbacks run on the thread that called into libxsq. */
XSQ_API xsq_status xsq_env_create_callbacks(int32_t num_states, int32_t num_actions,
                                            const double* state_features, int32_t state_dim,
                                            const double* action_features, int32_t action_dim,
                                            int32_t max_steps, xsq_env_reset_fn reset,
                                            xsq_env_step_fn step, void* user, xsq_env** out);
/* A step callback that also tells whether the step was a catastrophe (docs/algorithms.md,
 * "Catastrophes"): *out_catastrophe non-zero. Both flags start at 0; the rest is as
 * xsq_env_step_fn. */
typedef int (*xsq_env_step_flags_fn)(void* user, int32_t state, int32_t action, uint64_t random,
                                     int32_t* out_next_state, double* out_reward,
                                     int32_t* out_terminated, int32_t* out_catastrophe);
/* xsq_env_create_callbacks with a step callback that flags catastrophes, which training counts
 * (xsq_agent_train_catastrophes) and the safe propagation rule reads (xsq.propagation.safe). */
XSQ_API xsq_status xsq_env_create_callbacks_flags(int32_t num_states, int32_t num_actions,
                                                  const double* state_features, int32_t state_dim,
                                                  const double* action_features, int32_t action_dim,
                                                  int32_t max_steps, xsq_env_reset_fn reset,
                                                  xsq_env_step_flags_fn step, void* user,
                                                  xsq_env** out);
/* Records the message of a failing reset or step callback (copied), reported after "reset
 * callback returned N" / "step callback returned N for state S, action A: " in xsq_last_error().
 * Call it on the thread of the failing callback, before returning non-zero; a callback that
 * fails without calling it gives the message without a reason. */
XSQ_API void xsq_env_set_callback_error(const char* message);
/* Accepts NULL. */
XSQ_API void xsq_env_destroy(xsq_env* env);

XSQ_API xsq_status xsq_env_num_states(const xsq_env* env, int32_t* out);
XSQ_API xsq_status xsq_env_num_actions(const xsq_env* env, int32_t* out);
XSQ_API xsq_status xsq_env_max_steps(const xsq_env* env, int32_t* out);
/* The return of an episode that never succeeds, which the experiment protocol uses to count a run
 * as failed (its first stable maximum at or below it; docs/protocol.md): -200 in the grid world
 * (max_steps x the lowest reward), -max_steps in cliffwalking and taxi (a truncated episode that
 * only paid the step cost), 0 in frozenlake. *out_has is 0 (and *out_value 0) when there is none:
 * an environment without an exact model (callbacks) or without truncation. */
XSQ_API xsq_status xsq_env_failure_return(const xsq_env* env, int32_t* out_has, double* out_value);
XSQ_API xsq_status xsq_env_state_dim(const xsq_env* env, int32_t* out);
XSQ_API xsq_status xsq_env_action_dim(const xsq_env* env, int32_t* out);
/* Copies the num_states x state_dim (num_actions x action_dim) features, row-major, into the
 * caller-allocated `buffer` of `buffer_len` doubles; *out_len (if not NULL) receives the number
 * needed. buffer may be NULL with buffer_len 0 to query; a short buffer is
 * XSQ_ERR_BUFFER_TOO_SMALL. */
XSQ_API xsq_status xsq_env_state_features(const xsq_env* env, double* buffer, size_t buffer_len,
                                          size_t* out_len);
XSQ_API xsq_status xsq_env_action_features(const xsq_env* env, double* buffer, size_t buffer_len,
                                           size_t* out_len);

/* Grid worlds only (XSQ_ERR_INVALID_ARGUMENT otherwise). Fine-grid size; state id of fine cell
 * (row, col), -1 when that cell is not a state (obstacle, cliff) and XSQ_ERR_OUT_OF_RANGE when it
 * is off the grid; the cell of a state; the start state. */
XSQ_API xsq_status xsq_env_grid_size(const xsq_env* env, int32_t* out_rows, int32_t* out_cols);
XSQ_API xsq_status xsq_env_state_id(const xsq_env* env, int32_t row, int32_t col, int32_t* out);
XSQ_API xsq_status xsq_env_state_coords(const xsq_env* env, int32_t state, int32_t* out_row,
                                        int32_t* out_col);
XSQ_API xsq_status xsq_env_start_state(const xsq_env* env, int32_t* out);
/* Value iteration on the environment's exact model (grid worlds and registered environments that
 * have one; XSQ_ERR_INVALID_ARGUMENT for an environment made from callbacks): writes Q* (num_states
 * x num_actions, row-major) into the caller-allocated q_buffer (may be NULL with q_len 0) and the
 * optimal expected return of one episode from the start into *out_optimal_return (may be NULL).
 * gamma is in [0, 1] (XSQ_ERR_OUT_OF_RANGE otherwise). gamma = 1 (since 1.1; before, [0, 1))
 * needs a proper problem, checked before iterating: no action a policy can repeat for ever without
 * ending the episode pays a positive reward, and from every state where no policy can end the
 * episode every reward is 0; otherwise XSQ_ERR_INVALID_ARGUMENT names the state, action and
 * reward ("gamma = 1 needs a proper problem ..."). All built-in environments with a model are
 * proper. */
XSQ_API xsq_status xsq_env_solve(const xsq_env* env, double gamma, double* q_buffer, size_t q_len,
                                 double* out_optimal_return);

/* The exact model (since 1.1). Every call below but xsq_env_has_model gives
 * XSQ_ERR_INVALID_ARGUMENT for an environment without one (callbacks, classic control) and
 * XSQ_ERR_OUT_OF_RANGE naming a state or action id outside [0, num_states) or [0, num_actions).
 *
 * *out is 1 when env has an exact model, 0 when not. */
XSQ_API xsq_status xsq_env_has_model(const xsq_env* env, int32_t* out);
/* *out is 1 when `state` is terminal, else 0: an episode never acts from a terminal state (a step
 * into it ends the episode) and its values are 0, whatever outcomes the model lists for it. */
XSQ_API xsq_status xsq_env_is_terminal(const xsq_env* env, int32_t state, int32_t* out);
/* The start distribution (what xsq_env_reset draws from): *out_len (if not NULL) gets the number
 * of start states; the caller-allocated arrays `states` and `probabilities` (each may be NULL: not
 * written) of `len` entries get them, probabilities > 0 summing to 1. Query the count with both
 * NULL; a len below it with an array given is XSQ_ERR_BUFFER_TOO_SMALL. */
XSQ_API xsq_status xsq_env_start_distribution(const xsq_env* env, int32_t* states,
                                              double* probabilities, size_t len, size_t* out_len);
/* The outcomes of `action` in `state`, in the model's order (what xsq_env_step samples from):
 * outcome i moves to next_states[i] with probability probabilities[i] (> 0; they sum to 1), pays
 * rewards[i] and ends the episode when terminated[i] is 1. Several outcomes may share a next state
 * (Gymnasium's slippery FrozenLake lists a move into a wall and a slip into it apart). The four
 * caller-allocated arrays of `len` entries may each be NULL (not written); *out_len (if not NULL)
 * gets the number of outcomes: query it with all four NULL. A len below it with an array given is
 * XSQ_ERR_BUFFER_TOO_SMALL. */
XSQ_API xsq_status xsq_env_outcomes(const xsq_env* env, int32_t state, int32_t action,
                                    int32_t* next_states, double* probabilities, double* rewards,
                                    int32_t* terminated, size_t len, size_t* out_len);
/* The optimal expected undiscounted return within `horizon` steps from the start distribution
 * (finite-horizon value iteration, the best policy allowed to depend on the steps left): the
 * runner's "optimum" with horizon = max_steps (FrozenLake 4x4 0.7442, 8x8 0.9132). horizon 0
 * gives 0; a negative horizon is XSQ_ERR_OUT_OF_RANGE naming it. */
XSQ_API xsq_status xsq_env_finite_horizon_value(const xsq_env* env, int32_t horizon, double* out);

/* Seeds the handle's episode stream (0 at creation). */
XSQ_API xsq_status xsq_env_seed(xsq_env* env, uint64_t seed);
/* Starts an episode; writes its first state. */
XSQ_API xsq_status xsq_env_reset(xsq_env* env, int32_t* out_state);
/* One step of the running episode. XSQ_ERR_STATE before reset or after the episode ended. Any out
 * pointer may be NULL. */
XSQ_API xsq_status xsq_env_step(xsq_env* env, int32_t action, int32_t* out_state,
                                double* out_reward, int32_t* out_terminated,
                                int32_t* out_truncated);

/* xsq_env_step that also writes whether the step was a catastrophe of the environment (the
 * cliff of cliffwalking and of a grid world's cliff cells, a frozenlake hole, CartPole's failure, a
 * flagged outcome of an "xsq-mdp 2" file or of a flags callback; docs/algorithms.md,
 * "Catastrophes") into *out_catastrophe (1 or 0). Any out pointer may be NULL. */
XSQ_API xsq_status xsq_env_step_catastrophe(xsq_env* env, int32_t action, int32_t* out_state,
                                            double* out_reward, int32_t* out_terminated,
                                            int32_t* out_truncated, int32_t* out_catastrophe);

#ifdef __cplusplus
}
#endif

#endif
