//! Raw declarations of libxsq's C ABI, `xsq/xsq.h`, one for one: the opaque handle types, the
//! status codes, the callback types, `xsq_pair` and every exported function. Everything here is
//! `unsafe` to call and follows the header's rules (ownership, caller-allocated buffers, threads);
//! the `xsq` crate is the safe layer over it.
//!
//! The declarations cannot drift from the header: the test `tests/header.rs` writes, from
//! [`declarations`], a C file in which the C compiler checks the type of every function against
//! the header (`__builtin_types_compatible_p`), and the names against the library's exported
//! symbols (`tests/capi/exported_symbols.txt`).
#![allow(non_camel_case_types)]

use std::marker::{PhantomData, PhantomPinned};
use std::os::raw::{c_char, c_int, c_void};

/// `xsq_status`: an enum in C (values 0 to 24, append-only), passed as an `int`-sized integer.
/// A newtype rather than a Rust `enum`, so a code added by a newer libxsq is a value, not
/// undefined behaviour.
#[repr(transparent)]
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
pub struct xsq_status(pub c_int);

macro_rules! statuses {
    ($($name:ident = $value:expr),* $(,)?) => {
        $(pub const $name: xsq_status = xsq_status($value);)*
        /// Every status code with its C name, in order (checked against the header by a test).
        #[doc(hidden)]
        pub const STATUS_CODES: &[(&str, xsq_status)] = &[$((stringify!($name), $name)),*];
    };
}

statuses! {
    XSQ_OK = 0,
    XSQ_ERR_NULL_ARGUMENT = 1,
    XSQ_ERR_INVALID_ARGUMENT = 2,
    XSQ_ERR_OUT_OF_RANGE = 3,
    XSQ_ERR_UNKNOWN_KEY = 4,
    XSQ_ERR_WRONG_TYPE = 5,
    XSQ_ERR_PARSE = 6,
    XSQ_ERR_IO = 7,
    XSQ_ERR_BUFFER_TOO_SMALL = 8,
    XSQ_ERR_CALLBACK = 9,
    XSQ_ERR_NUMERIC = 10,
    XSQ_ERR_UNKNOWN_NAME = 11,
    XSQ_ERR_OUT_OF_MEMORY = 12,
    XSQ_ERR_INTERNAL = 13,
    XSQ_ERR_PLUGIN_NOT_LOADABLE = 14,
    XSQ_ERR_PLUGIN_NO_ENTRY = 15,
    XSQ_ERR_PLUGIN_ABI_MISMATCH = 16,
    XSQ_ERR_PLUGIN_STRUCT_SIZE = 17,
    XSQ_ERR_PLUGIN_MISSING_FUNCTION = 18,
    XSQ_ERR_PLUGIN_INVALID_NAME = 19,
    XSQ_ERR_PLUGIN_DUPLICATE = 20,
    XSQ_ERR_PLUGIN_CREATE = 21,
    XSQ_ERR_PLUGIN_CONTRACT = 22,
    XSQ_ERR_STATE = 23,
    XSQ_ERR_CANCELLED = 24,
}

/// The ABI major these declarations were written for (`XSQ_ABI_VERSION` of `xsq/version.h`).
pub const XSQ_ABI_VERSION: i32 = 1;

macro_rules! opaque {
    ($($name:ident),*) => {
        $(
            /// An opaque handle type of the C ABI, only ever used behind a pointer.
            #[repr(C)]
            pub struct $name {
                _opaque: [u8; 0],
                _not_send_sync_unpin: PhantomData<(*mut u8, PhantomPinned)>,
            }
        )*
    };
}
opaque!(xsq_config, xsq_env, xsq_agent, xsq_registry, xsq_similarity, xsq_env_spec);

/// One state-action pair (`xsq/pair.h`): the state's features and the action's features,
/// borrowed for the duration of a call.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct xsq_pair {
    pub state: *const f64,
    pub state_len: usize,
    pub action: *const f64,
    pub action_len: usize,
}

/// The similarity structure of an environment (`xsq/registry.h`,
/// `xsq_env_similarity_structure`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct xsq_similarity_structure {
    pub threshold: f64,
    pub value_range: f64,
    pub pairs: i64,
    pub similar_pairs: i64,
    pub has_value_gap: i32,
    pub value_gap: f64,
    pub similar_states: i64,
    pub has_action_agreement: i32,
    pub action_agreement: f64,
    pub mean_neighbours: f64,
    pub min_neighbours: i64,
    pub max_neighbours: i64,
    pub isolated_pairs: i64,
}

pub type xsq_eval_fn =
    Option<unsafe extern "C" fn(user: *mut c_void, step: i64, mean_return: f64) -> c_int>;
pub type xsq_progress_fn = Option<unsafe extern "C" fn(user: *mut c_void, step: i64) -> c_int>;
pub type xsq_env_reset_fn =
    Option<unsafe extern "C" fn(user: *mut c_void, random: u64, out_state: *mut i32) -> c_int>;
pub type xsq_env_step_fn = Option<
    unsafe extern "C" fn(
        user: *mut c_void,
        state: i32,
        action: i32,
        random: u64,
        out_next_state: *mut i32,
        out_reward: *mut f64,
        out_terminated: *mut i32,
    ) -> c_int,
>;
pub type xsq_env_step_flags_fn = Option<
    unsafe extern "C" fn(
        user: *mut c_void,
        state: i32,
        action: i32,
        random: u64,
        out_next_state: *mut i32,
        out_reward: *mut f64,
        out_terminated: *mut i32,
        out_catastrophe: *mut i32,
    ) -> c_int,
>;
pub type xsq_similarity_evaluate_fn = Option<
    unsafe extern "C" fn(
        user: *mut c_void,
        p: *const xsq_pair,
        batch: *const xsq_pair,
        n: usize,
        out: *mut f64,
    ) -> c_int,
>;
pub type xsq_similarity_radius_fn =
    Option<unsafe extern "C" fn(user: *mut c_void, delta: f64, out_radius: *mut f64) -> c_int>;
pub type xsq_user_destroy_fn = Option<unsafe extern "C" fn(user: *mut c_void)>;

/// The C type of each Rust type used in the declarations, as C source text, for the header test.
#[doc(hidden)]
pub mod ctype {
    use super::*;

    pub trait CType {
        fn c_type() -> String;
    }

    macro_rules! named {
        ($($rust:ty => $c:expr),* $(,)?) => {
            $(impl CType for $rust {
                fn c_type() -> String {
                    $c.to_string()
                }
            })*
        };
    }
    // c_int is i32 and maps to int32_t, which is int, so the callbacks' `int` results check too.
    named! {
        () => "void", c_void => "void", c_char => "char", i32 => "int32_t", i64 => "int64_t",
        u32 => "uint32_t", u64 => "uint64_t", usize => "size_t", f64 => "double",
        xsq_status => "xsq_status", xsq_pair => "xsq_pair", xsq_config => "xsq_config",
        xsq_env => "xsq_env", xsq_agent => "xsq_agent", xsq_registry => "xsq_registry",
        xsq_similarity => "xsq_similarity", xsq_env_spec => "xsq_env_spec",
        xsq_similarity_structure => "xsq_similarity_structure",
    }

    fn pointer_to(pointee: String, constant: bool) -> String {
        let qualifier = if constant { " const" } else { "" };
        if pointee.contains("(*)") {
            format!("__typeof__({}){}*", pointee, qualifier)
        } else {
            format!("{}{}*", pointee, qualifier)
        }
    }
    impl<T: CType> CType for *const T {
        fn c_type() -> String {
            pointer_to(T::c_type(), true)
        }
    }
    impl<T: CType> CType for *mut T {
        fn c_type() -> String {
            pointer_to(T::c_type(), false)
        }
    }

    /// `R (*)(A, B)`: the type of a pointer to a function.
    pub fn function_pointer(result: String, params: Vec<String>) -> String {
        let params = if params.is_empty() { "void".to_string() } else { params.join(", ") };
        format!("{} (*)({})", result, params)
    }
    macro_rules! callbacks {
        ($(($($param:ident),*))*) => {
            $(impl<R: CType $(, $param: CType)*> CType for Option<unsafe extern "C" fn($($param),*) -> R> {
                fn c_type() -> String {
                    function_pointer(R::c_type(), vec![$($param::c_type()),*])
                }
            })*
        };
    }
    callbacks! { (A) (A, B) (A, B, C) (A, B, C, D) (A, B, C, D, E) (A, B, C, D, E, F) (A, B, C, D, E, F, G) (A, B, C, D, E, F, G, H) }
}

macro_rules! result_type {
    () => {
        ()
    };
    ($result:ty) => {
        $result
    };
}

/// Declares the functions in one `extern "C"` block and, from the same tokens, the table of their
/// C types that the header test compiles.
macro_rules! declare {
    ($($(#[$meta:meta])* pub fn $name:ident($($param:ident: $type:ty),* $(,)?) $(-> $result:ty)?;)*) => {
        extern "C" {
            $($(#[$meta])* pub fn $name($($param: $type),*) $(-> $result)?;)*
        }
        /// Every declared function with the C type of a pointer to it, e.g.
        /// `("xsq_env_seed", "xsq_status (*)(xsq_env*, uint64_t)")`.
        #[doc(hidden)]
        pub fn declarations() -> Vec<(&'static str, String)> {
            vec![$((
                stringify!($name),
                ctype::function_pointer(
                    <result_type!($($result)?) as ctype::CType>::c_type(),
                    vec![$(<$type as ctype::CType>::c_type()),*],
                ),
            )),*]
        }
    };
}

declare! {
    // xsq/common.h
    pub fn xsq_last_error() -> *const c_char;
    pub fn xsq_status_string(status: xsq_status) -> *const c_char;
    pub fn xsq_version_number() -> i32;
    pub fn xsq_version_string() -> *const c_char;
    pub fn xsq_abi_version() -> i32;

    // xsq/config.h
    pub fn xsq_config_create(out: *mut *mut xsq_config) -> xsq_status;
    pub fn xsq_config_destroy(config: *mut xsq_config);
    pub fn xsq_config_set_f64(config: *mut xsq_config, key: *const c_char, value: f64) -> xsq_status;
    pub fn xsq_config_set_i64(config: *mut xsq_config, key: *const c_char, value: i64) -> xsq_status;
    pub fn xsq_config_set_bool(config: *mut xsq_config, key: *const c_char, value: i32) -> xsq_status;
    pub fn xsq_config_set_str(config: *mut xsq_config, key: *const c_char, value: *const c_char) -> xsq_status;
    pub fn xsq_config_set_from_string(config: *mut xsq_config, key: *const c_char, text: *const c_char) -> xsq_status;
    pub fn xsq_config_get_f64(config: *const xsq_config, key: *const c_char, out: *mut f64) -> xsq_status;
    pub fn xsq_config_get_i64(config: *const xsq_config, key: *const c_char, out: *mut i64) -> xsq_status;
    pub fn xsq_config_get_bool(config: *const xsq_config, key: *const c_char, out: *mut i32) -> xsq_status;
    pub fn xsq_config_get_str(config: *const xsq_config, key: *const c_char, buffer: *mut c_char, buffer_len: usize, out_len: *mut usize) -> xsq_status;
    pub fn xsq_config_key_count() -> i32;
    pub fn xsq_config_key_info(index: i32, out_name: *mut *const c_char, out_type: *mut *const c_char, out_doc: *mut *const c_char) -> xsq_status;

    // xsq/env.h
    pub fn xsq_env_create_scenario(scenario: i32, config: *const xsq_config, out: *mut *mut xsq_env) -> xsq_status;
    pub fn xsq_env_create_map_string(map: *const c_char, config: *const xsq_config, out: *mut *mut xsq_env) -> xsq_status;
    pub fn xsq_env_create_map_file(path: *const c_char, config: *const xsq_config, out: *mut *mut xsq_env) -> xsq_status;
    pub fn xsq_env_create_mdp_string(text: *const c_char, config: *const xsq_config, out: *mut *mut xsq_env) -> xsq_status;
    pub fn xsq_env_create_mdp_file(path: *const c_char, config: *const xsq_config, out: *mut *mut xsq_env) -> xsq_status;
    pub fn xsq_env_write_mdp(env: *const xsq_env, buffer: *mut c_char, buffer_len: usize, out_len: *mut usize) -> xsq_status;
    pub fn xsq_env_layout(env: *const xsq_env, state: i32, buffer: *mut c_char, buffer_len: usize, out_len: *mut usize) -> xsq_status;
    pub fn xsq_env_type_count() -> i32;
    pub fn xsq_env_type_name(index: i32) -> *const c_char;
    pub fn xsq_env_create(name: *const c_char, config: *const xsq_config, out: *mut *mut xsq_env) -> xsq_status;
    pub fn xsq_env_set_callback_error(message: *const c_char);
    pub fn xsq_env_failure_return(env: *const xsq_env, out_has: *mut i32, out_value: *mut f64) -> xsq_status;
    pub fn xsq_env_create_callbacks(num_states: i32, num_actions: i32, state_features: *const f64, state_dim: i32, action_features: *const f64, action_dim: i32, max_steps: i32, reset: xsq_env_reset_fn, step: xsq_env_step_fn, user: *mut c_void, out: *mut *mut xsq_env) -> xsq_status;
    pub fn xsq_env_destroy(env: *mut xsq_env);
    pub fn xsq_env_num_states(env: *const xsq_env, out: *mut i32) -> xsq_status;
    pub fn xsq_env_num_actions(env: *const xsq_env, out: *mut i32) -> xsq_status;
    pub fn xsq_env_max_steps(env: *const xsq_env, out: *mut i32) -> xsq_status;
    pub fn xsq_env_state_dim(env: *const xsq_env, out: *mut i32) -> xsq_status;
    pub fn xsq_env_action_dim(env: *const xsq_env, out: *mut i32) -> xsq_status;
    pub fn xsq_env_state_features(env: *const xsq_env, buffer: *mut f64, buffer_len: usize, out_len: *mut usize) -> xsq_status;
    pub fn xsq_env_action_features(env: *const xsq_env, buffer: *mut f64, buffer_len: usize, out_len: *mut usize) -> xsq_status;
    pub fn xsq_env_grid_size(env: *const xsq_env, out_rows: *mut i32, out_cols: *mut i32) -> xsq_status;
    pub fn xsq_env_state_id(env: *const xsq_env, row: i32, col: i32, out: *mut i32) -> xsq_status;
    pub fn xsq_env_state_coords(env: *const xsq_env, state: i32, out_row: *mut i32, out_col: *mut i32) -> xsq_status;
    pub fn xsq_env_start_state(env: *const xsq_env, out: *mut i32) -> xsq_status;
    pub fn xsq_env_solve(env: *const xsq_env, gamma: f64, q_buffer: *mut f64, q_len: usize, out_optimal_return: *mut f64) -> xsq_status;
    pub fn xsq_env_has_model(env: *const xsq_env, out: *mut i32) -> xsq_status;
    pub fn xsq_env_is_terminal(env: *const xsq_env, state: i32, out: *mut i32) -> xsq_status;
    pub fn xsq_env_start_distribution(env: *const xsq_env, states: *mut i32, probabilities: *mut f64, len: usize, out_len: *mut usize) -> xsq_status;
    pub fn xsq_env_outcomes(env: *const xsq_env, state: i32, action: i32, next_states: *mut i32, probabilities: *mut f64, rewards: *mut f64, terminated: *mut i32, len: usize, out_len: *mut usize) -> xsq_status;
    pub fn xsq_env_finite_horizon_value(env: *const xsq_env, horizon: i32, out: *mut f64) -> xsq_status;
    pub fn xsq_env_seed(env: *mut xsq_env, seed: u64) -> xsq_status;
    pub fn xsq_env_reset(env: *mut xsq_env, out_state: *mut i32) -> xsq_status;
    pub fn xsq_env_step(env: *mut xsq_env, action: i32, out_state: *mut i32, out_reward: *mut f64, out_terminated: *mut i32, out_truncated: *mut i32) -> xsq_status;
    pub fn xsq_env_step_catastrophe(env: *mut xsq_env, action: i32, out_state: *mut i32, out_reward: *mut f64, out_terminated: *mut i32, out_truncated: *mut i32, out_catastrophe: *mut i32) -> xsq_status;
    pub fn xsq_env_create_callbacks_flags(num_states: i32, num_actions: i32, state_features: *const f64, state_dim: i32, action_features: *const f64, action_dim: i32, max_steps: i32, reset: xsq_env_reset_fn, step: xsq_env_step_flags_fn, user: *mut c_void, out: *mut *mut xsq_env) -> xsq_status;

    // xsq/agent.h
    pub fn xsq_agent_algorithm_count() -> i32;
    pub fn xsq_agent_algorithm_name(index: i32) -> *const c_char;
    pub fn xsq_agent_create(algorithm: *const c_char, env: *const xsq_env, config: *const xsq_config, out: *mut *mut xsq_agent) -> xsq_status;
    pub fn xsq_agent_create_with_registry(algorithm: *const c_char, env: *const xsq_env, config: *const xsq_config, registry: *const xsq_registry, out: *mut *mut xsq_agent) -> xsq_status;
    pub fn xsq_agent_create_with_similarity(algorithm: *const c_char, env: *const xsq_env, config: *const xsq_config, similarity: *const xsq_similarity, out: *mut *mut xsq_agent) -> xsq_status;
    pub fn xsq_agent_destroy(agent: *mut xsq_agent);
    pub fn xsq_agent_num_states(agent: *const xsq_agent, out: *mut i32) -> xsq_status;
    pub fn xsq_agent_num_actions(agent: *const xsq_agent, out: *mut i32) -> xsq_status;
    pub fn xsq_agent_steps(agent: *const xsq_agent, out: *mut i64) -> xsq_status;
    pub fn xsq_agent_train_catastrophes(agent: *const xsq_agent, out: *mut i64) -> xsq_status;
    pub fn xsq_agent_epsilon(agent: *const xsq_agent, out: *mut f64) -> xsq_status;
    pub fn xsq_agent_seed(agent: *mut xsq_agent, seed: u64) -> xsq_status;
    pub fn xsq_agent_act(agent: *mut xsq_agent, state: i32, out_action: *mut i32) -> xsq_status;
    pub fn xsq_agent_act_greedy(agent: *mut xsq_agent, state: i32, out_action: *mut i32) -> xsq_status;
    pub fn xsq_agent_update(agent: *mut xsq_agent, state: i32, action: i32, reward: f64, next_state: i32, terminated: i32) -> xsq_status;
    pub fn xsq_agent_update_next(agent: *mut xsq_agent, state: i32, action: i32, reward: f64, next_state: i32, terminated: i32, next_action: i32, next_greedy: i32) -> xsq_status;
    pub fn xsq_agent_get_q(agent: *const xsq_agent, buffer: *mut f64, buffer_len: usize, out_len: *mut usize) -> xsq_status;
    pub fn xsq_agent_set_q(agent: *mut xsq_agent, values: *const f64, len: usize) -> xsq_status;
    pub fn xsq_agent_get_q_value(agent: *const xsq_agent, state: i32, action: i32, out: *mut f64) -> xsq_status;
    pub fn xsq_agent_train(agent: *mut xsq_agent, env: *mut xsq_env, options: *const xsq_config, on_eval: xsq_eval_fn, user: *mut c_void) -> xsq_status;
    pub fn xsq_agent_train_progress(agent: *mut xsq_agent, env: *mut xsq_env, options: *const xsq_config, on_eval: xsq_eval_fn, on_progress: xsq_progress_fn, progress_every: i64, user: *mut c_void) -> xsq_status;
    pub fn xsq_agent_train_resume(agent: *mut xsq_agent, env: *mut xsq_env, steps: i64, on_eval: xsq_eval_fn, on_progress: xsq_progress_fn, progress_every: i64, user: *mut c_void) -> xsq_status;
    pub fn xsq_agent_save(agent: *const xsq_agent, path: *const c_char) -> xsq_status;
    pub fn xsq_agent_load(path: *const c_char, env: *const xsq_env, out: *mut *mut xsq_agent) -> xsq_status;
    pub fn xsq_agent_load_with_registry(path: *const c_char, env: *const xsq_env, registry: *const xsq_registry, out: *mut *mut xsq_agent) -> xsq_status;
    pub fn xsq_agent_load_with_similarity(path: *const c_char, env: *const xsq_env, similarity: *const xsq_similarity, out: *mut *mut xsq_agent) -> xsq_status;
    pub fn xsq_agent_algorithm(agent: *const xsq_agent, out: *mut *const c_char) -> xsq_status;
    pub fn xsq_agent_needs_next_action(agent: *const xsq_agent, out: *mut i32) -> xsq_status;
    pub fn xsq_agent_evaluate(agent: *const xsq_agent, env: *mut xsq_env, episodes: i32, seed: u64, out_mean_return: *mut f64) -> xsq_status;

    // xsq/registry.h
    pub fn xsq_registry_create(out: *mut *mut xsq_registry) -> xsq_status;
    pub fn xsq_registry_destroy(registry: *mut xsq_registry);
    pub fn xsq_registry_default(out: *mut *mut xsq_registry) -> xsq_status;
    pub fn xsq_registry_load(registry: *mut xsq_registry, path: *const c_char) -> xsq_status;
    pub fn xsq_registry_scan(registry: *mut xsq_registry, out_added: *mut i32) -> xsq_status;
    pub fn xsq_registry_scan_folder(registry: *mut xsq_registry, folder: *const c_char, out_added: *mut i32) -> xsq_status;
    pub fn xsq_registry_search_path(buffer: *mut c_char, buffer_len: usize, out_len: *mut usize) -> xsq_status;
    pub fn xsq_registry_num_loaded(registry: *const xsq_registry, out: *mut i32) -> xsq_status;
    pub fn xsq_registry_loaded(registry: *const xsq_registry, index: i32, out_name: *mut *const c_char, out_description: *mut *const c_char, out_version: *mut *const c_char, out_path: *mut *const c_char) -> xsq_status;
    pub fn xsq_registry_num_refused(registry: *const xsq_registry, out: *mut i32) -> xsq_status;
    pub fn xsq_registry_refused(registry: *const xsq_registry, index: i32, out_path: *mut *const c_char, out_status: *mut xsq_status, out_message: *mut *const c_char) -> xsq_status;
    pub fn xsq_similarity_create(registry: *const xsq_registry, name: *const c_char, params: *const c_char, out: *mut *mut xsq_similarity) -> xsq_status;
    pub fn xsq_similarity_destroy(similarity: *mut xsq_similarity);
    pub fn xsq_similarity_name(similarity: *const xsq_similarity, out: *mut *const c_char) -> xsq_status;
    pub fn xsq_similarity_evaluate(similarity: *const xsq_similarity, p: *const xsq_pair, batch: *const xsq_pair, n: usize, out: *mut f64) -> xsq_status;
    pub fn xsq_similarity_radius(similarity: *const xsq_similarity, delta: f64, out_has_radius: *mut i32, out_radius: *mut f64) -> xsq_status;
    pub fn xsq_similarity_jaccard_bound(similarity: *const xsq_similarity, delta: f64, out_has_bound: *mut i32, out_bound: *mut f64) -> xsq_status;
    pub fn xsq_similarity_check(similarity: *const xsq_similarity, state_features: *const f64, num_states: i32, state_dim: i32, action_features: *const f64, num_actions: i32, action_dim: i32, samples: i32, seed: u64) -> xsq_status;
    pub fn xsq_similarity_check_env(similarity: *const xsq_similarity, env: *const xsq_env, samples: i32, seed: u64) -> xsq_status;
    pub fn xsq_env_similarity_structure(env: *const xsq_env, similarity: *const xsq_similarity, threshold: f64, gamma: f64, out: *mut xsq_similarity_structure) -> xsq_status;
    pub fn xsq_similarity_create_callback(name: *const c_char, evaluate: xsq_similarity_evaluate_fn, radius: xsq_similarity_radius_fn, user: *mut c_void, destroy: xsq_user_destroy_fn, out: *mut *mut xsq_similarity) -> xsq_status;
    pub fn xsq_similarity_set_callback_error(message: *const c_char);

    // xsq/experimental.h (with XSQ_EXPERIMENTAL_API): may change or go away in any minor release;
    // declared so that every exported name is, not wrapped by the safe crate.
    pub fn xsq_experimental_first_stable_maximum(returns: *const f64, n: usize, eval_every: i64, window: usize, out_reward: *mut f64, out_index: *mut usize, out_step: *mut i64) -> xsq_status;
    pub fn xsq_experimental_env_spec_parse(text: *const c_char, out: *mut *mut xsq_env_spec) -> xsq_status;
    pub fn xsq_experimental_env_spec_destroy(spec: *mut xsq_env_spec);
    pub fn xsq_experimental_env_spec_name(spec: *const xsq_env_spec, out: *mut *const c_char) -> xsq_status;
    pub fn xsq_experimental_env_spec_count(spec: *const xsq_env_spec, out: *mut i32) -> xsq_status;
    pub fn xsq_experimental_env_spec_value(spec: *const xsq_env_spec, index: i32, out_key: *mut *const c_char, out_value: *mut *const c_char) -> xsq_status;
    pub fn xsq_experimental_env_create_spec(text: *const c_char, base: *const xsq_config, out: *mut *mut xsq_env) -> xsq_status;
}
