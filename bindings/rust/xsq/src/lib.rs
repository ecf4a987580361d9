//! A safe binding of libxsq, similarity-based tabular reinforcement learning, over its C ABI
//! (`xsq/xsq.h`, declared by the `xsq-sys` crate).
//!
//! Each handle type owns its C handle and destroys it on drop. Every fallible call returns
//! [`Result`], whose [`Error`] carries the status and the message of `xsq_last_error()`, read on
//! the thread of the call before anything else touches libxsq. Caller-allocated buffers are
//! slices (`*_into` methods) or `Vec`s the binding sizes with a length query.
//!
//! Threads, as the header says: distinct handles may be used from different threads, one handle by
//! one thread at a time. So [`Config`], [`Env`] and [`Agent`] are `Send` but not `Sync`;
//! [`Registry`] and [`Similarity`] are `Send` and `Sync` (a registry serialises loads inside, a
//! similarity instance may be evaluated from several threads at once, so a closure given to
//! [`Similarity::from_fn`] must be `Send + Sync`).
//!
//! ```no_run
//! let env = xsq::Env::scenario(3, None)?;
//! let mut agent = xsq::Agent::new("xsq", &env, None)?;
//! let mut env = env;
//! let mut options = xsq::Config::new()?;
//! options.set("train.steps", 20000)?;
//! agent.train_with(&mut env, Some(&options), |step, mean_return| {
//!     println!("{} {}", step, mean_return);
//!     true // go on
//! })?;
//! println!("greedy return {}", agent.evaluate(&mut env, 21, 0)?);
//! # Ok::<(), xsq::Error>(())
//! ```

use std::any::Any;
use std::ffi::{CStr, CString};
use std::fmt;
use std::marker::PhantomData;
use std::os::raw::{c_char, c_int, c_void};
use std::os::unix::ffi::OsStrExt;
use std::panic::{self, AssertUnwindSafe};
use std::path::Path;
use std::ptr;

pub use xsq_sys as sys;
use xsq_sys::xsq_status;

/// A status code of the C ABI (`xsq_status`); codes are append-only.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
pub struct Status(pub i32);

impl Status {
    pub const OK: Status = Status(0);
    pub const NULL_ARGUMENT: Status = Status(1);
    pub const INVALID_ARGUMENT: Status = Status(2);
    pub const OUT_OF_RANGE: Status = Status(3);
    pub const UNKNOWN_KEY: Status = Status(4);
    pub const WRONG_TYPE: Status = Status(5);
    pub const PARSE: Status = Status(6);
    pub const IO: Status = Status(7);
    pub const BUFFER_TOO_SMALL: Status = Status(8);
    pub const CALLBACK: Status = Status(9);
    pub const NUMERIC: Status = Status(10);
    pub const UNKNOWN_NAME: Status = Status(11);
    pub const OUT_OF_MEMORY: Status = Status(12);
    pub const INTERNAL: Status = Status(13);
    pub const PLUGIN_NOT_LOADABLE: Status = Status(14);
    pub const PLUGIN_NO_ENTRY: Status = Status(15);
    pub const PLUGIN_ABI_MISMATCH: Status = Status(16);
    pub const PLUGIN_STRUCT_SIZE: Status = Status(17);
    pub const PLUGIN_MISSING_FUNCTION: Status = Status(18);
    pub const PLUGIN_INVALID_NAME: Status = Status(19);
    pub const PLUGIN_DUPLICATE: Status = Status(20);
    pub const PLUGIN_CREATE: Status = Status(21);
    pub const PLUGIN_CONTRACT: Status = Status(22);
    pub const STATE: Status = Status(23);
    pub const CANCELLED: Status = Status(24);

    /// The library's fixed text for the code (`xsq_status_string`).
    pub fn text(self) -> String {
        unsafe { text_of(sys::xsq_status_string(xsq_status(self.0))) }
    }
}

/// A failed call: the status and the message that names what was wrong.
#[derive(Clone, PartialEq, Eq, Debug)]
pub struct Error {
    pub status: Status,
    pub message: String,
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({})", self.message, self.status.text())
    }
}

impl std::error::Error for Error {}

pub type Result<T> = std::result::Result<T, Error>;

/// Copies a borrowed C string ("" for NULL).
unsafe fn text_of(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        CStr::from_ptr(p).to_string_lossy().into_owned()
    }
}

/// Ok for XSQ_OK, else the error with `xsq_last_error()`, read at once on this thread.
fn check(status: xsq_status) -> Result<()> {
    if status == sys::XSQ_OK {
        return Ok(());
    }
    Err(Error { status: Status(status.0), message: unsafe { text_of(sys::xsq_last_error()) } })
}

/// The value a getter of the C ABI writes into its out-parameter.
fn get<H, T: Default>(
    handle: *const H,
    getter: unsafe extern "C" fn(*const H, *mut T) -> xsq_status,
) -> Result<T> {
    let mut out = T::default();
    check(unsafe { getter(handle, &mut out) })?;
    Ok(out)
}

/// The static names of a list of the C ABI (environments, algorithms).
fn names(count: i32, name: unsafe extern "C" fn(i32) -> *const c_char) -> Vec<String> {
    (0..count).map(|i| unsafe { text_of(name(i)) }).collect()
}

/// An error the binding finds before calling libxsq, in the library's words.
fn invalid(message: String) -> Error {
    Error { status: Status::INVALID_ARGUMENT, message }
}

/// A C string for `text`; a NUL inside cannot cross the ABI, and is an error naming `what`.
fn c_string(what: &str, text: &str) -> Result<CString> {
    CString::new(text).map_err(|e| {
        invalid(format!("xsq: {} contains a NUL byte at {}: {:?}", what, e.nul_position(), text))
    })
}

fn c_path(what: &str, path: &Path) -> Result<CString> {
    CString::new(path.as_os_str().as_bytes()).map_err(|e| {
        invalid(format!("xsq: {} contains a NUL byte at {}: {:?}", what, e.nul_position(), path))
    })
}

/// Text from a call that writes into a caller-allocated buffer: a length query, then the text.
fn read_text(mut call: impl FnMut(*mut c_char, usize, *mut usize) -> xsq_status) -> Result<String> {
    let mut len = 0usize;
    check(call(ptr::null_mut(), 0, &mut len))?;
    let mut buffer = vec![0u8; len + 1];
    check(call(buffer.as_mut_ptr() as *mut c_char, buffer.len(), &mut len))?;
    buffer.truncate(len);
    Ok(String::from_utf8_lossy(&buffer).into_owned())
}

/// Doubles from a call that writes into a caller-allocated buffer, sized by a length query.
fn read_doubles(
    mut call: impl FnMut(*mut f64, usize, *mut usize) -> xsq_status,
) -> Result<Vec<f64>> {
    let mut len = 0usize;
    check(call(ptr::null_mut(), 0, &mut len))?;
    let mut buffer = vec![0.0; len];
    check(call(buffer.as_mut_ptr(), buffer.len(), &mut len))?;
    Ok(buffer)
}

/// The version of the library loaded ("1.0.0").
pub fn version() -> String {
    unsafe { text_of(sys::xsq_version_string()) }
}

/// The ABI major of the library loaded; the binding is written for [`sys::XSQ_ABI_VERSION`].
pub fn abi_version() -> i32 {
    unsafe { sys::xsq_abi_version() }
}

/// A value for [`Config::set`].
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    F64(f64),
    I64(i64),
    Bool(bool),
    Str(String),
}

impl From<f64> for Value {
    fn from(v: f64) -> Value {
        Value::F64(v)
    }
}
impl From<i64> for Value {
    fn from(v: i64) -> Value {
        Value::I64(v)
    }
}
impl From<i32> for Value {
    fn from(v: i32) -> Value {
        Value::I64(v.into())
    }
}
impl From<bool> for Value {
    fn from(v: bool) -> Value {
        Value::Bool(v)
    }
}
impl From<&str> for Value {
    fn from(v: &str) -> Value {
        Value::Str(v.to_string())
    }
}
impl From<String> for Value {
    fn from(v: String) -> Value {
        Value::Str(v)
    }
}

/// One configuration key of the schema.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct KeyInfo {
    pub name: String,
    /// "int", "f64", "str" or "bool".
    pub type_name: String,
    pub doc: String,
}

/// Typed key/value configuration (`xsq_config`); unset keys have their defaults.
pub struct Config {
    raw: *mut sys::xsq_config,
}

// One configuration is used by one thread at a time: it may move, not be shared.
unsafe impl Send for Config {}

impl Config {
    pub fn new() -> Result<Config> {
        let mut raw = ptr::null_mut();
        check(unsafe { sys::xsq_config_create(&mut raw) })?;
        Ok(Config { raw })
    }

    /// Sets `key` to `value` (an integer is accepted for a number key).
    pub fn set(&mut self, key: &str, value: impl Into<Value>) -> Result<()> {
        let k = c_string("key", key)?;
        let status = match value.into() {
            Value::F64(v) => unsafe { sys::xsq_config_set_f64(self.raw, k.as_ptr(), v) },
            Value::I64(v) => unsafe { sys::xsq_config_set_i64(self.raw, k.as_ptr(), v) },
            Value::Bool(v) => unsafe { sys::xsq_config_set_bool(self.raw, k.as_ptr(), v.into()) },
            Value::Str(v) => {
                let v = c_string("value", &v)?;
                unsafe { sys::xsq_config_set_str(self.raw, k.as_ptr(), v.as_ptr()) }
            }
        };
        check(status)
    }

    /// Sets `key` from text parsed by the key's type ("0.5", "80000", "true", "linear").
    pub fn set_from_string(&mut self, key: &str, text: &str) -> Result<()> {
        let (k, t) = (c_string("key", key)?, c_string("text", text)?);
        check(unsafe { sys::xsq_config_set_from_string(self.raw, k.as_ptr(), t.as_ptr()) })
    }

    pub fn get_f64(&self, key: &str) -> Result<f64> {
        let (k, mut out) = (c_string("key", key)?, 0.0);
        check(unsafe { sys::xsq_config_get_f64(self.raw, k.as_ptr(), &mut out) })?;
        Ok(out)
    }

    pub fn get_i64(&self, key: &str) -> Result<i64> {
        let (k, mut out) = (c_string("key", key)?, 0);
        check(unsafe { sys::xsq_config_get_i64(self.raw, k.as_ptr(), &mut out) })?;
        Ok(out)
    }

    pub fn get_bool(&self, key: &str) -> Result<bool> {
        let (k, mut out) = (c_string("key", key)?, 0);
        check(unsafe { sys::xsq_config_get_bool(self.raw, k.as_ptr(), &mut out) })?;
        Ok(out != 0)
    }

    /// Any key's value as text.
    pub fn get_str(&self, key: &str) -> Result<String> {
        let k = c_string("key", key)?;
        read_text(|b, n, len| unsafe { sys::xsq_config_get_str(self.raw, k.as_ptr(), b, n, len) })
    }

    /// Every key the library knows, with its type and one-line description.
    pub fn keys() -> Result<Vec<KeyInfo>> {
        let count = unsafe { sys::xsq_config_key_count() };
        (0..count)
            .map(|i| {
                let (mut name, mut ty, mut doc) = (ptr::null(), ptr::null(), ptr::null());
                check(unsafe { sys::xsq_config_key_info(i, &mut name, &mut ty, &mut doc) })?;
                Ok(unsafe {
                    KeyInfo { name: text_of(name), type_name: text_of(ty), doc: text_of(doc) }
                })
            })
            .collect()
    }

    pub fn as_ptr(&self) -> *const sys::xsq_config {
        self.raw
    }
}

impl Drop for Config {
    fn drop(&mut self) {
        unsafe { sys::xsq_config_destroy(self.raw) }
    }
}

fn config_ptr(config: Option<&Config>) -> *const sys::xsq_config {
    config.map_or(ptr::null(), Config::as_ptr)
}

/// What one step of an episode gave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    pub state: i32,
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
}

/// A finite MDP written in Rust, for [`Env::from_model`]. `random` is 64 bits from libxsq's
/// stream, so a stochastic model is reproducible from the seed. An `Err` (or a panic) fails the
/// calling function with CALLBACK; the binding adds the `Err`'s text to libxsq's message (the C
/// ABI has no error channel for environment callbacks) and raises a panic again once libxsq has
/// returned.
pub trait Model: Send {
    /// The first state of an episode.
    fn reset(&mut self, random: u64) -> std::result::Result<i32, String>;
    /// (next_state, reward, terminated) for taking `action` in `state`.
    fn step(
        &mut self,
        state: i32,
        action: i32,
        random: u64,
    ) -> std::result::Result<(i32, f64, bool), String>;
}

/// A model behind the `user` pointer of its environment, and the panic it last raised.
struct ModelState {
    model: Box<dyn Model>,
    panic: Option<Box<dyn Any + Send>>,
}

impl ModelState {
    fn run<T>(
        &mut self,
        f: impl FnOnce(&mut dyn Model) -> std::result::Result<T, String>,
    ) -> Option<T> {
        let model = &mut *self.model;
        match panic::catch_unwind(AssertUnwindSafe(|| f(model))) {
            Ok(Ok(value)) => Some(value),
            Ok(Err(message)) => {
                // libxsq adds it to its message (xsq_env_set_callback_error).
                callback_failed(&message, sys::xsq_env_set_callback_error);
                None
            }
            Err(payload) => {
                self.panic = Some(payload);
                None
            }
        }
    }
}

unsafe extern "C" fn model_reset(user: *mut c_void, random: u64, out_state: *mut i32) -> c_int {
    let state = &mut *(user as *mut ModelState);
    match state.run(|m| m.reset(random)) {
        Some(s) => {
            *out_state = s;
            0
        }
        None => 1,
    }
}

unsafe extern "C" fn model_step(
    user: *mut c_void,
    s: i32,
    a: i32,
    random: u64,
    out_next: *mut i32,
    out_reward: *mut f64,
    out_terminated: *mut i32,
) -> c_int {
    let state = &mut *(user as *mut ModelState);
    match state.run(|m| m.step(s, a, random)) {
        Some((next, reward, terminated)) => {
            *out_next = next;
            *out_reward = reward;
            *out_terminated = terminated.into();
            0
        }
        None => 1,
    }
}

/// A finite MDP (`xsq_env`) with one running episode of its own.
pub struct Env {
    raw: *mut sys::xsq_env,
    // The model of Env::from_model: libxsq borrows it, so it lives as long as the handle (the
    // handle is destroyed first, in Drop, then this field).
    model: Option<Box<ModelState>>,
}

// One environment is used by one thread at a time.
unsafe impl Send for Env {}

type EnvCreate = unsafe extern "C" fn(
    *const c_char,
    *const sys::xsq_config,
    *mut *mut sys::xsq_env,
) -> xsq_status;

impl Env {
    fn made(create: impl FnOnce(*mut *mut sys::xsq_env) -> xsq_status) -> Result<Env> {
        let mut raw = ptr::null_mut();
        check(create(&mut raw))?;
        Ok(Env { raw, model: None })
    }

    fn from_text(
        create: EnvCreate,
        what: &str,
        text: &str,
        config: Option<&Config>,
    ) -> Result<Env> {
        let t = c_string(what, text)?;
        Env::made(|out| unsafe { create(t.as_ptr(), config_ptr(config), out) })
    }

    fn from_file(create: EnvCreate, path: &Path, config: Option<&Config>) -> Result<Env> {
        let p = c_path("path", path)?;
        Env::made(|out| unsafe { create(p.as_ptr(), config_ptr(config), out) })
    }

    /// Built-in scenario 1, 2 or 3; keys in `config` override its options.
    pub fn scenario(scenario: i32, config: Option<&Config>) -> Result<Env> {
        Env::made(|out| unsafe { sys::xsq_env_create_scenario(scenario, config_ptr(config), out) })
    }

    /// A registered environment by name ([`Env::types`] lists them).
    pub fn create(name: &str, config: Option<&Config>) -> Result<Env> {
        Env::from_text(sys::xsq_env_create, "name", name, config)
    }

    /// A grid world from map text (docs/reference/map-format.md).
    pub fn from_map(map: &str, config: Option<&Config>) -> Result<Env> {
        Env::from_text(sys::xsq_env_create_map_string, "map", map, config)
    }

    pub fn from_map_file(path: impl AsRef<Path>, config: Option<&Config>) -> Result<Env> {
        Env::from_file(sys::xsq_env_create_map_file, path.as_ref(), config)
    }

    /// Any finite MDP in the "xsq-mdp 1" text format (docs/mdp-format.md).
    pub fn from_mdp(text: &str, config: Option<&Config>) -> Result<Env> {
        Env::from_text(sys::xsq_env_create_mdp_string, "text", text, config)
    }

    pub fn from_mdp_file(path: impl AsRef<Path>, config: Option<&Config>) -> Result<Env> {
        Env::from_file(sys::xsq_env_create_mdp_file, path.as_ref(), config)
    }

    /// Any finite MDP from a Rust [`Model`]: num_states x state_dim state features and
    /// num_actions x action_dim action features, row-major (copied; the dims are the slices'
    /// lengths over the counts), episodes truncated after max_steps (0: never).
    pub fn from_model(
        num_states: i32,
        num_actions: i32,
        state_features: &[f64],
        action_features: &[f64],
        max_steps: i32,
        model: impl Model + 'static,
    ) -> Result<Env> {
        let dim = |what: &str, features: &[f64], rows: i32| -> Result<i32> {
            if rows <= 0 {
                return Ok(0); // libxsq names the bad count
            }
            if features.len() % rows as usize != 0 {
                return Err(invalid(format!(
                    "xsq: {} {} features are not {} rows",
                    features.len(),
                    what,
                    rows
                )));
            }
            i32::try_from(features.len() / rows as usize)
                .map_err(|_| invalid(format!("xsq: too many {} features", what)))
        };
        let (sd, ad) = (
            dim("state", state_features, num_states)?,
            dim("action", action_features, num_actions)?,
        );
        let mut state = Box::new(ModelState { model: Box::new(model), panic: None });
        let user = &mut *state as *mut ModelState as *mut c_void;
        let mut raw = ptr::null_mut();
        check(unsafe {
            sys::xsq_env_create_callbacks(
                num_states,
                num_actions,
                state_features.as_ptr(),
                sd,
                action_features.as_ptr(),
                ad,
                max_steps,
                Some(model_reset),
                Some(model_step),
                user,
                &mut raw,
            )
        })?;
        Ok(Env { raw, model: Some(state) })
    }

    /// The result of a call that may have run the model's callbacks: a model's panic is raised
    /// again (a model's `Err` text is already in libxsq's message).
    fn finish(&mut self, status: xsq_status) -> Result<()> {
        let result = check(status);
        if let Some(state) = self.model.as_mut() {
            if let Some(payload) = state.panic.take() {
                panic::resume_unwind(payload);
            }
        }
        result
    }

    /// The names of the registered environments.
    pub fn types() -> Vec<String> {
        names(unsafe { sys::xsq_env_type_count() }, sys::xsq_env_type_name)
    }

    pub fn num_states(&self) -> Result<i32> {
        get(self.raw, sys::xsq_env_num_states)
    }
    /// The return of an episode that never succeeds, by which the experiment protocol counts a
    /// run as failed (-200 in the grid world); None when the environment has none (no exact
    /// model, or no truncation).
    pub fn failure_return(&self) -> Result<Option<f64>> {
        let (mut has, mut value) = (0i32, 0.0f64);
        check(unsafe { sys::xsq_env_failure_return(self.raw, &mut has, &mut value) })?;
        Ok(if has != 0 { Some(value) } else { None })
    }
    pub fn num_actions(&self) -> Result<i32> {
        get(self.raw, sys::xsq_env_num_actions)
    }
    pub fn max_steps(&self) -> Result<i32> {
        get(self.raw, sys::xsq_env_max_steps)
    }
    pub fn state_dim(&self) -> Result<i32> {
        get(self.raw, sys::xsq_env_state_dim)
    }
    pub fn action_dim(&self) -> Result<i32> {
        get(self.raw, sys::xsq_env_action_dim)
    }
    /// Grid worlds only: the start state.
    pub fn start_state(&self) -> Result<i32> {
        get(self.raw, sys::xsq_env_start_state)
    }

    /// The num_states x state_dim state features, row-major.
    pub fn state_features(&self) -> Result<Vec<f64>> {
        read_doubles(|b, n, len| unsafe { sys::xsq_env_state_features(self.raw, b, n, len) })
    }

    /// The same into `out`; returns the count written. A short slice is BUFFER_TOO_SMALL.
    pub fn state_features_into(&self, out: &mut [f64]) -> Result<usize> {
        let mut len = 0;
        check(unsafe {
            sys::xsq_env_state_features(self.raw, out.as_mut_ptr(), out.len(), &mut len)
        })?;
        Ok(len)
    }

    /// The num_actions x action_dim action features, row-major.
    pub fn action_features(&self) -> Result<Vec<f64>> {
        read_doubles(|b, n, len| unsafe { sys::xsq_env_action_features(self.raw, b, n, len) })
    }

    /// Grid worlds only: (rows, cols) of the fine grid.
    pub fn grid_size(&self) -> Result<(i32, i32)> {
        let (mut rows, mut cols) = (0, 0);
        check(unsafe { sys::xsq_env_grid_size(self.raw, &mut rows, &mut cols) })?;
        Ok((rows, cols))
    }

    /// Grid worlds only: the state of fine cell (row, col), None when the cell is not a state.
    pub fn state_id(&self, row: i32, col: i32) -> Result<Option<i32>> {
        let mut out = 0;
        check(unsafe { sys::xsq_env_state_id(self.raw, row, col, &mut out) })?;
        Ok(if out < 0 { None } else { Some(out) })
    }

    /// Grid worlds only: the (row, col) of a state.
    pub fn state_coords(&self, state: i32) -> Result<(i32, i32)> {
        let (mut row, mut col) = (0, 0);
        check(unsafe { sys::xsq_env_state_coords(self.raw, state, &mut row, &mut col) })?;
        Ok((row, col))
    }

    /// Value iteration on the exact model: Q* (num_states x num_actions, row-major) and the
    /// optimal expected return of one episode.
    pub fn solve(&self, gamma: f64) -> Result<(Vec<f64>, f64)> {
        let n = self.num_states()? as usize * self.num_actions()? as usize;
        let (mut q, mut optimum) = (vec![0.0; n], 0.0);
        check(unsafe {
            sys::xsq_env_solve(self.raw, gamma, q.as_mut_ptr(), q.len(), &mut optimum)
        })?;
        Ok((q, optimum))
    }

    /// The 2-D layout as text, `state`'s cell shown as '@'.
    pub fn layout(&self, state: Option<i32>) -> Result<String> {
        let s = state.unwrap_or(-1);
        read_text(|b, n, len| unsafe { sys::xsq_env_layout(self.raw, s, b, n, len) })
    }

    /// The environment in the "xsq-mdp 1" format.
    pub fn write_mdp(&self) -> Result<String> {
        read_text(|b, n, len| unsafe { sys::xsq_env_write_mdp(self.raw, b, n, len) })
    }

    pub fn seed(&mut self, seed: u64) -> Result<()> {
        check(unsafe { sys::xsq_env_seed(self.raw, seed) })
    }

    /// Starts an episode; returns its first state.
    pub fn reset(&mut self) -> Result<i32> {
        let mut out = 0;
        let status = unsafe { sys::xsq_env_reset(self.raw, &mut out) };
        self.finish(status)?;
        Ok(out)
    }

    /// One step of the running episode (STATE before reset or after the episode ended).
    pub fn step(&mut self, action: i32) -> Result<Step> {
        let (mut state, mut reward, mut terminated, mut truncated) = (0, 0.0, 0, 0);
        let status = unsafe {
            sys::xsq_env_step(
                self.raw,
                action,
                &mut state,
                &mut reward,
                &mut terminated,
                &mut truncated,
            )
        };
        self.finish(status)?;
        Ok(Step { state, reward, terminated: terminated != 0, truncated: truncated != 0 })
    }

    pub fn as_ptr(&self) -> *const sys::xsq_env {
        self.raw
    }
}

impl Drop for Env {
    fn drop(&mut self) {
        unsafe { sys::xsq_env_destroy(self.raw) }
    }
}

/// The state of a training run's callbacks, behind the `user` pointer.
struct Training<E, P> {
    on_eval: E,
    on_progress: Option<P>,
    panic: Option<Box<dyn Any + Send>>,
}

unsafe extern "C" fn eval_trampoline<E: FnMut(i64, f64) -> bool, P>(
    user: *mut c_void,
    step: i64,
    mean_return: f64,
) -> c_int {
    let t = &mut *(user as *mut Training<E, P>);
    match panic::catch_unwind(AssertUnwindSafe(|| (t.on_eval)(step, mean_return))) {
        Ok(go_on) => c_int::from(!go_on),
        Err(payload) => {
            t.panic = Some(payload); // stop training; the panic resumes after libxsq returns
            1
        }
    }
}

unsafe extern "C" fn progress_trampoline<E, P: FnMut(i64) -> bool>(
    user: *mut c_void,
    step: i64,
) -> c_int {
    let t = &mut *(user as *mut Training<E, P>);
    let on_progress = t.on_progress.as_mut().expect("a progress callback without its closure");
    match panic::catch_unwind(AssertUnwindSafe(|| on_progress(step))) {
        Ok(go_on) => c_int::from(!go_on),
        Err(payload) => {
            t.panic = Some(payload);
            1
        }
    }
}

/// A learning agent (`xsq_agent`): Q-learning ("q") or one of the similarity-based algorithms.
pub struct Agent {
    raw: *mut sys::xsq_agent,
}

// One agent is used by one thread at a time. A similarity it shares is Sync (see Similarity).
unsafe impl Send for Agent {}

impl Agent {
    fn made(create: impl FnOnce(*mut *mut sys::xsq_agent) -> xsq_status) -> Result<Agent> {
        let mut raw = ptr::null_mut();
        check(create(&mut raw))?;
        Ok(Agent { raw })
    }

    /// An agent for `env`'s states and actions (env is read, not kept); hyperparameters from
    /// `config`, the `similarity` key resolved through the process-wide registry.
    pub fn new(algorithm: &str, env: &Env, config: Option<&Config>) -> Result<Agent> {
        let a = c_string("algorithm", algorithm)?;
        Agent::made(|out| unsafe {
            sys::xsq_agent_create(a.as_ptr(), env.raw, config_ptr(config), out)
        })
    }

    /// The same, resolving the `similarity` key through `registry`.
    pub fn with_registry(
        algorithm: &str,
        env: &Env,
        config: Option<&Config>,
        registry: &Registry,
    ) -> Result<Agent> {
        let a = c_string("algorithm", algorithm)?;
        Agent::made(|out| unsafe {
            sys::xsq_agent_create_with_registry(
                a.as_ptr(),
                env.raw,
                config_ptr(config),
                registry.raw,
                out,
            )
        })
    }

    /// The same with the similarity instance `similarity`, which the agent shares.
    pub fn with_similarity(
        algorithm: &str,
        env: &Env,
        config: Option<&Config>,
        similarity: &Similarity,
    ) -> Result<Agent> {
        let a = c_string("algorithm", algorithm)?;
        Agent::made(|out| unsafe {
            sys::xsq_agent_create_with_similarity(
                a.as_ptr(),
                env.raw,
                config_ptr(config),
                similarity.raw,
                out,
            )
        })
    }

    /// The algorithm names built in.
    pub fn algorithms() -> Vec<String> {
        names(unsafe { sys::xsq_agent_algorithm_count() }, sys::xsq_agent_algorithm_name)
    }

    pub fn num_states(&self) -> Result<i32> {
        get(self.raw, sys::xsq_agent_num_states)
    }

    pub fn num_actions(&self) -> Result<i32> {
        get(self.raw, sys::xsq_agent_num_actions)
    }

    /// Learning steps taken.
    pub fn steps(&self) -> Result<i64> {
        get(self.raw, sys::xsq_agent_steps)
    }

    /// Epsilon at the current step count.
    pub fn epsilon(&self) -> Result<f64> {
        get(self.raw, sys::xsq_agent_epsilon)
    }

    /// Whether updates need the next action ([`Agent::update_next`]).
    pub fn needs_next_action(&self) -> Result<bool> {
        Ok(get(self.raw, sys::xsq_agent_needs_next_action)? != 0)
    }

    /// Seeds the stream of [`Agent::act`] and [`Agent::act_greedy`].
    pub fn seed(&mut self, seed: u64) -> Result<()> {
        check(unsafe { sys::xsq_agent_seed(self.raw, seed) })
    }

    /// An epsilon-greedy action in `state`.
    pub fn act(&mut self, state: i32) -> Result<i32> {
        let mut out = 0;
        check(unsafe { sys::xsq_agent_act(self.raw, state, &mut out) })?;
        Ok(out)
    }

    /// A greedy action in `state` (ties broken at random).
    pub fn act_greedy(&mut self, state: i32) -> Result<i32> {
        let mut out = 0;
        check(unsafe { sys::xsq_agent_act_greedy(self.raw, state, &mut out) })?;
        Ok(out)
    }

    /// One learning step on (state, action, reward, next_state, terminated).
    pub fn update(
        &mut self,
        state: i32,
        action: i32,
        reward: f64,
        next_state: i32,
        terminated: bool,
    ) -> Result<()> {
        check(unsafe {
            sys::xsq_agent_update(self.raw, state, action, reward, next_state, terminated.into())
        })
    }

    /// The same with the action chosen in next_state (None: not given) and whether it was greedy.
    // The arguments of xsq_agent_update_next, one for one; this signature is the 1.0 API.
    #[allow(clippy::too_many_arguments)]
    pub fn update_next(
        &mut self,
        state: i32,
        action: i32,
        reward: f64,
        next_state: i32,
        terminated: bool,
        next_action: Option<i32>,
        next_greedy: bool,
    ) -> Result<()> {
        let next = next_action.unwrap_or(-1);
        check(unsafe {
            sys::xsq_agent_update_next(
                self.raw,
                state,
                action,
                reward,
                next_state,
                terminated.into(),
                next,
                next_greedy.into(),
            )
        })
    }

    /// The Q-table, num_states x num_actions, row-major.
    pub fn q_table(&self) -> Result<Vec<f64>> {
        read_doubles(|b, n, len| unsafe { sys::xsq_agent_get_q(self.raw, b, n, len) })
    }

    /// The Q-table into `out`; returns the count written. A short slice is BUFFER_TOO_SMALL.
    pub fn q_table_into(&self, out: &mut [f64]) -> Result<usize> {
        let mut len = 0;
        check(unsafe { sys::xsq_agent_get_q(self.raw, out.as_mut_ptr(), out.len(), &mut len) })?;
        Ok(len)
    }

    /// Replaces the Q-table (num_states x num_actions finite values).
    pub fn set_q_table(&mut self, values: &[f64]) -> Result<()> {
        check(unsafe { sys::xsq_agent_set_q(self.raw, values.as_ptr(), values.len()) })
    }

    pub fn q_value(&self, state: i32, action: i32) -> Result<f64> {
        let mut out = 0.0;
        check(unsafe { sys::xsq_agent_get_q_value(self.raw, state, action, &mut out) })?;
        Ok(out)
    }

    /// The in-library training loop (docs/protocol.md) with its options (train.steps, ...).
    pub fn train(&mut self, env: &mut Env, options: Option<&Config>) -> Result<()> {
        let status = unsafe {
            sys::xsq_agent_train(self.raw, env.raw, config_ptr(options), None, ptr::null_mut())
        };
        env.finish(status)
    }

    /// The same, calling `on_eval(step, mean_return)` after each evaluation; returning false
    /// stops training early (Ok). A panic in it stops training and resumes once libxsq returns.
    pub fn train_with<E: FnMut(i64, f64) -> bool>(
        &mut self,
        env: &mut Env,
        options: Option<&Config>,
        on_eval: E,
    ) -> Result<()> {
        self.run(env, options, on_eval, None::<(i64, fn(i64) -> bool)>)
    }

    /// The same with `on_progress(steps)` every `every` learning steps; returning false cancels
    /// (CANCELLED), the agent keeping what it learned.
    pub fn train_progress<E: FnMut(i64, f64) -> bool, P: FnMut(i64) -> bool>(
        &mut self,
        env: &mut Env,
        options: Option<&Config>,
        on_eval: E,
        every: i64,
        on_progress: P,
    ) -> Result<()> {
        self.run(env, options, on_eval, Some((every, on_progress)))
    }

    fn run<E: FnMut(i64, f64) -> bool, P: FnMut(i64) -> bool>(
        &mut self,
        env: &mut Env,
        options: Option<&Config>,
        on_eval: E,
        progress: Option<(i64, P)>,
    ) -> Result<()> {
        let (agent, options) = (self.raw, config_ptr(options));
        Agent::run_training(env, on_eval, progress, |env, eval, progress_fn, every, user| unsafe {
            sys::xsq_agent_train_progress(agent, env, options, eval, progress_fn, every, user)
        })
    }

    /// Goes on with the training run of the agent's last train call (or the run its checkpoint
    /// holds, [`Agent::load`]) for `steps` more learning steps: the same episode, random streams
    /// and evaluation schedule, so that `train(n)` then `train_resume(m)` gives the table of
    /// `train(n + m)` bit for bit. `env` must be the run's environment (INVALID_ARGUMENT naming
    /// the difference); no run to resume is STATE.
    pub fn train_resume(&mut self, env: &mut Env, steps: i64) -> Result<()> {
        self.train_resume_with(env, steps, |_, _| true)
    }

    /// The same, calling `on_eval` after each evaluation (the rest of `train(n + m)`'s curve).
    pub fn train_resume_with<E: FnMut(i64, f64) -> bool>(
        &mut self,
        env: &mut Env,
        steps: i64,
        on_eval: E,
    ) -> Result<()> {
        self.resume(env, steps, on_eval, None::<(i64, fn(i64) -> bool)>)
    }

    /// The same with `on_progress`, as in [`Agent::train_progress`] (steps count the whole run).
    pub fn train_resume_progress<E: FnMut(i64, f64) -> bool, P: FnMut(i64) -> bool>(
        &mut self,
        env: &mut Env,
        steps: i64,
        on_eval: E,
        every: i64,
        on_progress: P,
    ) -> Result<()> {
        self.resume(env, steps, on_eval, Some((every, on_progress)))
    }

    fn resume<E: FnMut(i64, f64) -> bool, P: FnMut(i64) -> bool>(
        &mut self,
        env: &mut Env,
        steps: i64,
        on_eval: E,
        progress: Option<(i64, P)>,
    ) -> Result<()> {
        let agent = self.raw;
        Agent::run_training(env, on_eval, progress, |env, eval, progress_fn, every, user| unsafe {
            sys::xsq_agent_train_resume(agent, env, steps, eval, progress_fn, every, user)
        })
    }

    /// Runs a training call with the callbacks behind `user`; a panic of theirs or of `env`'s
    /// model resumes once libxsq has returned.
    fn run_training<E: FnMut(i64, f64) -> bool, P: FnMut(i64) -> bool>(
        env: &mut Env,
        on_eval: E,
        progress: Option<(i64, P)>,
        call: impl FnOnce(
            *mut sys::xsq_env,
            sys::xsq_eval_fn,
            sys::xsq_progress_fn,
            i64,
            *mut c_void,
        ) -> xsq_status,
    ) -> Result<()> {
        let (every, on_progress, progress_fn): (i64, Option<P>, sys::xsq_progress_fn) =
            match progress {
                Some((every, p)) => (every, Some(p), Some(progress_trampoline::<E, P>)),
                None => (1, None, None),
            };
        let mut t = Training { on_eval, on_progress, panic: None };
        let user = &mut t as *mut Training<E, P> as *mut c_void;
        let status = call(env.raw, Some(eval_trampoline::<E, P>), progress_fn, every, user);
        if let Some(payload) = t.panic {
            panic::resume_unwind(payload);
        }
        env.finish(status)
    }

    /// Writes a checkpoint of the agent to `path` (docs/howto/checkpoints.md): everything that decides
    /// its future numbers, with the training run of its last train call, replaced crash-safely
    /// (the old checkpoint or the new one, never a mix). IO names the path and the reason.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let p = c_path("path", path.as_ref())?;
        check(unsafe { sys::xsq_agent_save(self.raw, p.as_ptr()) })
    }

    /// Recreates the agent of the checkpoint at `path` for `env`, which must be the environment
    /// it was saved for (INVALID_ARGUMENT naming the difference); its similarity is resolved by
    /// name through the process-wide registry. A damaged, foreign or newer file is PARSE naming
    /// the path and what is wrong.
    pub fn load(path: impl AsRef<Path>, env: &Env) -> Result<Agent> {
        let p = c_path("path", path.as_ref())?;
        Agent::made(|out| unsafe { sys::xsq_agent_load(p.as_ptr(), env.raw, out) })
    }

    /// The same, resolving the similarity through `registry`.
    pub fn load_with_registry(
        path: impl AsRef<Path>,
        env: &Env,
        registry: &Registry,
    ) -> Result<Agent> {
        let p = c_path("path", path.as_ref())?;
        Agent::made(|out| unsafe {
            sys::xsq_agent_load_with_registry(p.as_ptr(), env.raw, registry.raw, out)
        })
    }

    /// The same for an agent created with a similarity instance ([`Agent::with_similarity`]):
    /// `similarity` must have the saved one's name.
    pub fn load_with_similarity(
        path: impl AsRef<Path>,
        env: &Env,
        similarity: &Similarity,
    ) -> Result<Agent> {
        let p = c_path("path", path.as_ref())?;
        Agent::made(|out| unsafe {
            sys::xsq_agent_load_with_similarity(p.as_ptr(), env.raw, similarity.raw, out)
        })
    }

    /// The agent's algorithm name ("q", "xsq", ...).
    pub fn algorithm(&self) -> Result<String> {
        let mut out: *const c_char = ptr::null();
        check(unsafe { sys::xsq_agent_algorithm(self.raw, &mut out) })?;
        Ok(unsafe { text_of(out) })
    }

    /// Mean undiscounted return of `episodes` greedy episodes on `env`, from `seed`.
    pub fn evaluate(&self, env: &mut Env, episodes: i32, seed: u64) -> Result<f64> {
        let mut out = 0.0;
        let status =
            unsafe { sys::xsq_agent_evaluate(self.raw, env.raw, episodes, seed, &mut out) };
        env.finish(status)?;
        Ok(out)
    }

    pub fn as_ptr(&self) -> *const sys::xsq_agent {
        self.raw
    }
}

impl Drop for Agent {
    fn drop(&mut self) {
        unsafe { sys::xsq_agent_destroy(self.raw) }
    }
}

/// A similarity function loaded by a registry.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PluginInfo {
    pub name: String,
    pub description: String,
    pub version: String,
    pub path: String,
}

/// A library a registry refused, with the status a load returned and its message.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Refusal {
    pub path: String,
    pub error: Error,
}

/// A similarity plugin registry (`xsq_registry`).
pub struct Registry {
    raw: *mut sys::xsq_registry,
    owned: bool,
}

// A registry may be used from several threads at once (loads and scans are serialised inside).
unsafe impl Send for Registry {}
unsafe impl Sync for Registry {}

impl Registry {
    /// An empty registry.
    pub fn new() -> Result<Registry> {
        let mut raw = ptr::null_mut();
        check(unsafe { sys::xsq_registry_create(&mut raw) })?;
        Ok(Registry { raw, owned: true })
    }

    /// The process-wide registry, scanned on first use; borrowed, never destroyed.
    pub fn default() -> Result<Registry> {
        let mut raw = ptr::null_mut();
        check(unsafe { sys::xsq_registry_default(&mut raw) })?;
        Ok(Registry { raw, owned: false })
    }

    /// Loads the plugin library at `path`.
    pub fn load(&self, path: impl AsRef<Path>) -> Result<()> {
        let p = c_path("path", path.as_ref())?;
        check(unsafe { sys::xsq_registry_load(self.raw, p.as_ptr()) })
    }

    /// Scans the search path; returns the number of similarity functions added.
    pub fn scan(&self) -> Result<i32> {
        let mut added = 0;
        check(unsafe { sys::xsq_registry_scan(self.raw, &mut added) })?;
        Ok(added)
    }

    /// Scans one folder; returns the number of similarity functions added.
    pub fn scan_folder(&self, folder: impl AsRef<Path>) -> Result<i32> {
        let (f, mut added) = (c_path("folder", folder.as_ref())?, 0);
        check(unsafe { sys::xsq_registry_scan_folder(self.raw, f.as_ptr(), &mut added) })?;
        Ok(added)
    }

    /// The folders [`Registry::scan`] reads, joined with ':'.
    pub fn search_path() -> Result<String> {
        read_text(|b, n, len| unsafe { sys::xsq_registry_search_path(b, n, len) })
    }

    pub fn loaded(&self) -> Result<Vec<PluginInfo>> {
        let mut n = 0;
        check(unsafe { sys::xsq_registry_num_loaded(self.raw, &mut n) })?;
        (0..n)
            .map(|i| {
                let (mut name, mut description, mut version, mut path) =
                    (ptr::null(), ptr::null(), ptr::null(), ptr::null());
                check(unsafe {
                    sys::xsq_registry_loaded(
                        self.raw,
                        i,
                        &mut name,
                        &mut description,
                        &mut version,
                        &mut path,
                    )
                })?;
                Ok(unsafe {
                    PluginInfo {
                        name: text_of(name),
                        description: text_of(description),
                        version: text_of(version),
                        path: text_of(path),
                    }
                })
            })
            .collect()
    }

    pub fn refused(&self) -> Result<Vec<Refusal>> {
        let mut n = 0;
        check(unsafe { sys::xsq_registry_num_refused(self.raw, &mut n) })?;
        (0..n)
            .map(|i| {
                let (mut path, mut status, mut message) = (ptr::null(), sys::XSQ_OK, ptr::null());
                check(unsafe {
                    sys::xsq_registry_refused(self.raw, i, &mut path, &mut status, &mut message)
                })?;
                Ok(unsafe {
                    Refusal {
                        path: text_of(path),
                        error: Error { status: Status(status.0), message: text_of(message) },
                    }
                })
            })
            .collect()
    }

    /// A similarity instance of the function `name` with parameter text `params` ("" for the
    /// defaults).
    pub fn similarity(&self, name: &str, params: &str) -> Result<Similarity> {
        let (n, p) = (c_string("name", name)?, c_string("params", params)?);
        let mut raw = ptr::null_mut();
        check(unsafe { sys::xsq_similarity_create(self.raw, n.as_ptr(), p.as_ptr(), &mut raw) })?;
        Ok(Similarity { raw })
    }
}

impl Drop for Registry {
    fn drop(&mut self) {
        if self.owned {
            unsafe { sys::xsq_registry_destroy(self.raw) }
        }
    }
}

/// One state-action pair: the state's features and the action's, borrowed. The same layout as
/// `xsq_pair`, so a slice of pairs crosses the ABI as it is.
#[repr(transparent)]
#[derive(Clone, Copy, Debug)]
pub struct Pair<'a> {
    raw: sys::xsq_pair,
    _features: PhantomData<&'a [f64]>,
}

// The pair only borrows f64 slices.
unsafe impl Send for Pair<'_> {}
unsafe impl Sync for Pair<'_> {}

/// A slice from a pointer and length of the C ABI: a length of 0 ignores the pointer (it may be
/// NULL or anything), which `slice::from_raw_parts` does not allow.
unsafe fn borrowed<'a>(p: *const f64, len: usize) -> &'a [f64] {
    if len == 0 {
        &[]
    } else {
        std::slice::from_raw_parts(p, len)
    }
}

impl<'a> Pair<'a> {
    pub fn new(state: &'a [f64], action: &'a [f64]) -> Pair<'a> {
        let raw = sys::xsq_pair {
            state: state.as_ptr(),
            state_len: state.len(),
            action: action.as_ptr(),
            action_len: action.len(),
        };
        Pair { raw, _features: PhantomData }
    }

    pub fn state(&self) -> &'a [f64] {
        unsafe { borrowed(self.raw.state, self.raw.state_len) }
    }

    pub fn action(&self) -> &'a [f64] {
        unsafe { borrowed(self.raw.action, self.raw.action_len) }
    }
}

type EvaluateFn =
    dyn Fn(&Pair, &[Pair], &mut [f64]) -> std::result::Result<(), String> + Send + Sync;
type RadiusFn = dyn Fn(f64) -> std::result::Result<Option<f64>, String> + Send + Sync;

struct Callbacks {
    evaluate: Box<EvaluateFn>,
    radius: Option<Box<RadiusFn>>,
}

/// Records a callback's failure for xsq_last_error() with `set` (xsq_similarity_ or
/// xsq_env_set_callback_error; NUL bytes become spaces).
fn callback_failed(message: &str, set: unsafe extern "C" fn(*const c_char)) {
    let m = CString::new(message.replace('\0', " ")).unwrap_or_default();
    unsafe { set(m.as_ptr()) }
}

fn panic_text(payload: &(dyn Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        format!("panicked: {}", s)
    } else if let Some(s) = payload.downcast_ref::<String>() {
        format!("panicked: {}", s)
    } else {
        "panicked".to_string()
    }
}

unsafe extern "C" fn similarity_evaluate(
    user: *mut c_void,
    p: *const sys::xsq_pair,
    batch: *const sys::xsq_pair,
    n: usize,
    out: *mut f64,
) -> c_int {
    let callbacks = &*(user as *const Callbacks);
    let p = &*(p as *const Pair);
    let batch: &[Pair] =
        if n == 0 { &[] } else { std::slice::from_raw_parts(batch as *const Pair, n) };
    let out: &mut [f64] = if n == 0 { &mut [] } else { std::slice::from_raw_parts_mut(out, n) };
    match panic::catch_unwind(AssertUnwindSafe(|| (callbacks.evaluate)(p, batch, out))) {
        Ok(Ok(())) => 0,
        Ok(Err(message)) => {
            callback_failed(&message, sys::xsq_similarity_set_callback_error);
            1
        }
        Err(payload) => {
            callback_failed(&panic_text(payload.as_ref()), sys::xsq_similarity_set_callback_error);
            1
        }
    }
}

unsafe extern "C" fn similarity_radius(
    user: *mut c_void,
    delta: f64,
    out_radius: *mut f64,
) -> c_int {
    let callbacks = &*(user as *const Callbacks);
    let radius = match &callbacks.radius {
        Some(radius) => radius,
        None => return 0,
    };
    match panic::catch_unwind(AssertUnwindSafe(|| radius(delta))) {
        Ok(Ok(Some(r))) => {
            *out_radius = r;
            1
        }
        Ok(Ok(None)) => 0,
        Ok(Err(message)) => {
            callback_failed(&message, sys::xsq_similarity_set_callback_error);
            -1
        }
        Err(payload) => {
            callback_failed(&panic_text(payload.as_ref()), sys::xsq_similarity_set_callback_error);
            -1
        }
    }
}

unsafe extern "C" fn similarity_destroy(user: *mut c_void) {
    drop(Box::from_raw(user as *mut Callbacks));
}

/// A similarity instance (`xsq_similarity`), from a plugin ([`Registry::similarity`]) or from
/// Rust closures ([`Similarity::from_fn`]).
pub struct Similarity {
    raw: *mut sys::xsq_similarity,
}

// One instance may be evaluated from several threads at once (plugins must allow it; closures
// are Send + Sync).
unsafe impl Send for Similarity {}
unsafe impl Sync for Similarity {}

impl Similarity {
    /// A similarity whose values come from `evaluate(p, batch, out)`: out[i] = f(p, batch[i]),
    /// each finite and in [0, 1] (checked by libxsq). An Err or a panic fails the call with
    /// CALLBACK and its message. `name` ("" for "callback") appears in messages.
    pub fn from_fn<F>(name: &str, evaluate: F) -> Result<Similarity>
    where
        F: Fn(&Pair, &[Pair], &mut [f64]) -> std::result::Result<(), String>
            + Send
            + Sync
            + 'static,
    {
        Similarity::create_callback(name, Callbacks { evaluate: Box::new(evaluate), radius: None })
    }

    /// The same with a radius bound: `radius(delta)` is Some(R) with f(p, q) >= delta implying
    /// ||x(s) - x(u)|| <= R, or None when there is no bound (for every delta).
    pub fn from_fn_with_radius<F, R>(name: &str, evaluate: F, radius: R) -> Result<Similarity>
    where
        F: Fn(&Pair, &[Pair], &mut [f64]) -> std::result::Result<(), String>
            + Send
            + Sync
            + 'static,
        R: Fn(f64) -> std::result::Result<Option<f64>, String> + Send + Sync + 'static,
    {
        Similarity::create_callback(
            name,
            Callbacks { evaluate: Box::new(evaluate), radius: Some(Box::new(radius)) },
        )
    }

    fn create_callback(name: &str, callbacks: Callbacks) -> Result<Similarity> {
        let n = c_string("name", name)?;
        let user = Box::into_raw(Box::new(callbacks)) as *mut c_void;
        let mut raw = ptr::null_mut();
        // Ownership of `user` passes with the call: libxsq calls similarity_destroy exactly once,
        // also when creation fails.
        check(unsafe {
            sys::xsq_similarity_create_callback(
                n.as_ptr(),
                Some(similarity_evaluate),
                Some(similarity_radius),
                user,
                Some(similarity_destroy),
                &mut raw,
            )
        })?;
        Ok(Similarity { raw })
    }

    pub fn name(&self) -> Result<String> {
        let mut out = ptr::null();
        check(unsafe { sys::xsq_similarity_name(self.raw, &mut out) })?;
        Ok(unsafe { text_of(out) })
    }

    /// out[i] = f(p, batch[i]); `out` must be as long as `batch`.
    pub fn evaluate(&self, p: &Pair, batch: &[Pair], out: &mut [f64]) -> Result<()> {
        if out.len() != batch.len() {
            return Err(invalid(format!(
                "xsq: out has {} values for a batch of {} pairs",
                out.len(),
                batch.len()
            )));
        }
        check(unsafe {
            sys::xsq_similarity_evaluate(
                self.raw,
                &p.raw,
                batch.as_ptr() as *const sys::xsq_pair,
                batch.len(),
                out.as_mut_ptr(),
            )
        })
    }

    /// The radius bound R(delta), None when the function has none.
    pub fn radius(&self, delta: f64) -> Result<Option<f64>> {
        let (mut has, mut r) = (0, 0.0);
        check(unsafe { sys::xsq_similarity_radius(self.raw, delta, &mut has, &mut r) })?;
        Ok(if has != 0 { Some(r) } else { None })
    }

    /// The Jaccard bound J(delta) (f(p, q) >= delta implies a Jaccard index of the states'
    /// non-zero sets of at least J(delta), lowered by 1e-9), None when the function has none.
    pub fn jaccard_bound(&self, delta: f64) -> Result<Option<f64>> {
        let (mut has, mut j) = (0, 0.0);
        check(unsafe { sys::xsq_similarity_jaccard_bound(self.raw, delta, &mut has, &mut j) })?;
        Ok(if has != 0 { Some(j) } else { None })
    }

    /// The contract check on `samples` random pairs drawn from num_states x state_dim state
    /// features and num_actions x action_dim action features (row-major; a dim may be 0 with an
    /// empty slice).
    #[allow(clippy::too_many_arguments)]
    pub fn check(
        &self,
        state_features: &[f64],
        num_states: i32,
        state_dim: i32,
        action_features: &[f64],
        num_actions: i32,
        action_dim: i32,
        samples: i32,
        seed: u64,
    ) -> Result<()> {
        let fits = |what: &str, features: &[f64], rows: i32, dim: i32| -> Result<*const f64> {
            if rows < 0 || dim < 0 || features.len() != rows as usize * dim as usize {
                return Err(invalid(format!(
                    "xsq: {} {} features are not {} rows of {}",
                    features.len(),
                    what,
                    rows,
                    dim
                )));
            }
            Ok(if features.is_empty() { ptr::null() } else { features.as_ptr() })
        };
        let s = fits("state", state_features, num_states, state_dim)?;
        let a = fits("action", action_features, num_actions, action_dim)?;
        check(unsafe {
            sys::xsq_similarity_check(
                self.raw,
                s,
                num_states,
                state_dim,
                a,
                num_actions,
                action_dim,
                samples,
                seed,
            )
        })
    }

    /// The contract check on an environment's features.
    pub fn check_env(&self, env: &Env, samples: i32, seed: u64) -> Result<()> {
        check(unsafe { sys::xsq_similarity_check_env(self.raw, env.raw, samples, seed) })
    }

    pub fn as_ptr(&self) -> *const sys::xsq_similarity {
        self.raw
    }
}

impl Drop for Similarity {
    fn drop(&mut self) {
        unsafe { sys::xsq_similarity_destroy(self.raw) }
    }
}
