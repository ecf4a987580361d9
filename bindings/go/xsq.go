// Package xsq is a Go binding of libxsq, similarity-based tabular reinforcement learning, over its
// C ABI (xsq/xsq.h) with cgo.
//
// Each handle type (Config, Env, Agent, Registry, Similarity) owns its C handle: Close frees it
// (and may be called more than once); a finalizer frees a handle that was never closed. A closed
// handle is NULL to libxsq, so using it is an error (NullArgument), not a crash. Every fallible
// call returns an error of type *Error carrying the status and xsq_last_error()'s message.
//
// Threads: the last error is per OS thread and goroutines move between threads, so each call
// runs with its goroutine locked to its thread until the message is read. As the header says,
// one Config, Env or Agent is used by one goroutine at a time; a Registry and a Similarity may be
// used by several at once.
//
// Build: cgo asks pkg-config for libxsq's xsq.pc (headers, library, and an rpath to the library,
// so programs and tests run with no LD_LIBRARY_PATH): `cmake --install` writes it to
// <prefix>/lib/pkgconfig, found with no configuration for /usr and /usr/local, else with
// PKG_CONFIG_PATH=<prefix>/lib/pkgconfig; a build folder has its own in <build>/lib/pkgconfig,
// which CMake uses for the build tree (bindings/go/CMakeLists.txt, docs/go.md).
package xsq

/*
#cgo pkg-config: xsq
// Scenario, EnvFromMapFile and EnvFromMDPFile bind constructors xsq/env.h marks deprecated.
#define XSQ_NO_DEPRECATION_WARNINGS
#include <stdint.h>
#include <stdlib.h>
#include "xsq/xsq.h"

// The exported Go callbacks (callbacks.go) take the cgo.Handle as an integer; these shims are the
// C functions libxsq calls, turning the void* user back into it.
extern int xsqGoEval(uintptr_t handle, int64_t step, double mean_return);
extern int xsqGoProgress(uintptr_t handle, int64_t step);
extern int xsqGoSimilarityEvaluate(uintptr_t handle, xsq_pair* p, xsq_pair* batch, size_t n,
                                   double* out);
extern int xsqGoSimilarityRadius(uintptr_t handle, double delta, double* out);
extern void xsqGoSimilarityDestroy(uintptr_t handle);
extern int xsqGoEnvReset(uintptr_t handle, uint64_t random, int32_t* out_state);
extern int xsqGoEnvStep(uintptr_t handle, int32_t state, int32_t action, uint64_t random,
                        int32_t* out_next_state, double* out_reward, int32_t* out_terminated);

static int xsq_go_eval(void* user, int64_t step, double mean_return) {
  return xsqGoEval((uintptr_t)user, step, mean_return);
}
static int xsq_go_progress(void* user, int64_t step) {
  return xsqGoProgress((uintptr_t)user, step);
}
static xsq_status xsq_go_train(xsq_agent* agent, xsq_env* env, const xsq_config* options,
                               int with_eval, int with_progress, int64_t every, uintptr_t handle) {
  return xsq_agent_train_progress(agent, env, options, with_eval ? xsq_go_eval : NULL,
                                  with_progress ? xsq_go_progress : NULL, every, (void*)handle);
}
static xsq_status xsq_go_train_resume(xsq_agent* agent, xsq_env* env, int64_t steps,
                                      int with_eval, int with_progress, int64_t every,
                                      uintptr_t handle) {
  return xsq_agent_train_resume(agent, env, steps, with_eval ? xsq_go_eval : NULL,
                                with_progress ? xsq_go_progress : NULL, every, (void*)handle);
}

static int xsq_go_similarity_evaluate(void* user, const xsq_pair* p, const xsq_pair* batch,
                                      size_t n, double* out) {
  return xsqGoSimilarityEvaluate((uintptr_t)user, (xsq_pair*)p, (xsq_pair*)batch, n, out);
}
static int xsq_go_similarity_radius(void* user, double delta, double* out) {
  return xsqGoSimilarityRadius((uintptr_t)user, delta, out);
}
static void xsq_go_similarity_destroy(void* user) { xsqGoSimilarityDestroy((uintptr_t)user); }

static int xsq_go_env_reset(void* user, uint64_t random, int32_t* out_state) {
  return xsqGoEnvReset((uintptr_t)user, random, out_state);
}
static int xsq_go_env_step(void* user, int32_t state, int32_t action, uint64_t random,
                           int32_t* out_next_state, double* out_reward, int32_t* out_terminated) {
  return xsqGoEnvStep((uintptr_t)user, state, action, random, out_next_state, out_reward,
                      out_terminated);
}
static xsq_status xsq_go_env_create(int32_t num_states, int32_t num_actions,
                                    const double* state_features, int32_t state_dim,
                                    const double* action_features, int32_t action_dim,
                                    int32_t max_steps, uintptr_t handle, xsq_env** out) {
  return xsq_env_create_callbacks(num_states, num_actions, state_features, state_dim,
                                  action_features, action_dim, max_steps, xsq_go_env_reset,
                                  xsq_go_env_step, (void*)handle, out);
}
static xsq_status xsq_go_similarity_create(const char* name, uintptr_t handle,
                                           xsq_similarity** out) {
  return xsq_similarity_create_callback(name, xsq_go_similarity_evaluate,
                                        xsq_go_similarity_radius, (void*)handle,
                                        xsq_go_similarity_destroy, out);
}
*/
import "C"

import (
	"fmt"
	"math"
	"runtime"
	"runtime/cgo"
	"strings"
	"unsafe"
)

// ABIVersion is the ABI major this binding is written for (XSQ_ABI_VERSION of the headers).
const ABIVersion = int32(C.XSQ_ABI_VERSION)

// Status is a status code of the C ABI (xsq_status); codes are append-only.
type Status int32

const (
	OK                    Status = C.XSQ_OK
	NullArgument          Status = C.XSQ_ERR_NULL_ARGUMENT
	InvalidArgument       Status = C.XSQ_ERR_INVALID_ARGUMENT
	OutOfRange            Status = C.XSQ_ERR_OUT_OF_RANGE
	UnknownKey            Status = C.XSQ_ERR_UNKNOWN_KEY
	WrongType             Status = C.XSQ_ERR_WRONG_TYPE
	Parse                 Status = C.XSQ_ERR_PARSE
	IO                    Status = C.XSQ_ERR_IO
	BufferTooSmall        Status = C.XSQ_ERR_BUFFER_TOO_SMALL
	Callback              Status = C.XSQ_ERR_CALLBACK
	Numeric               Status = C.XSQ_ERR_NUMERIC
	UnknownName           Status = C.XSQ_ERR_UNKNOWN_NAME
	OutOfMemory           Status = C.XSQ_ERR_OUT_OF_MEMORY
	Internal              Status = C.XSQ_ERR_INTERNAL
	PluginNotLoadable     Status = C.XSQ_ERR_PLUGIN_NOT_LOADABLE
	PluginNoEntry         Status = C.XSQ_ERR_PLUGIN_NO_ENTRY
	PluginABIMismatch     Status = C.XSQ_ERR_PLUGIN_ABI_MISMATCH
	PluginStructSize      Status = C.XSQ_ERR_PLUGIN_STRUCT_SIZE
	PluginMissingFunction Status = C.XSQ_ERR_PLUGIN_MISSING_FUNCTION
	PluginInvalidName     Status = C.XSQ_ERR_PLUGIN_INVALID_NAME
	PluginDuplicate       Status = C.XSQ_ERR_PLUGIN_DUPLICATE
	PluginCreate          Status = C.XSQ_ERR_PLUGIN_CREATE
	PluginContract        Status = C.XSQ_ERR_PLUGIN_CONTRACT
	State                 Status = C.XSQ_ERR_STATE
	Cancelled             Status = C.XSQ_ERR_CANCELLED
)

// String is the library's fixed text for the code (xsq_status_string).
func (s Status) String() string {
	return C.GoString(C.xsq_status_string(C.xsq_status(s)))
}

// Error is a failed call: the status and the message that names what was wrong.
type Error struct {
	Status  Status
	Message string
}

func (e *Error) Error() string { return fmt.Sprintf("%s (%s)", e.Message, e.Status) }

// call runs one libxsq call and reads its error on the same OS thread.
func call(f func() C.xsq_status) error {
	runtime.LockOSThread()
	defer runtime.UnlockOSThread()
	if st := f(); st != C.XSQ_OK {
		return &Error{Status(st), C.GoString(C.xsq_last_error())}
	}
	return nil
}

// cString copies s for C; a NUL inside cannot cross the ABI and is an error naming what.
func cString(what, s string) (*C.char, error) {
	if i := strings.IndexByte(s, 0); i >= 0 {
		return nil, &Error{InvalidArgument, fmt.Sprintf("xsq: %s contains a NUL byte at %d: %q", what, i, s)}
	}
	return C.CString(s), nil
}

func free(p *C.char) { C.free(unsafe.Pointer(p)) }

// withStrings calls f with C copies of the strings, freed afterwards.
func withStrings(f func(cs []*C.char) C.xsq_status, names []string, values ...string) error {
	cs := make([]*C.char, len(values))
	for i, v := range values {
		c, err := cString(names[i], v)
		if err != nil {
			return err
		}
		defer free(c)
		cs[i] = c
	}
	return call(func() C.xsq_status { return f(cs) })
}

// get runs a getter of the C ABI and returns what it wrote into its out-parameter.
func get[T any](getter func(out *T) C.xsq_status) (T, error) {
	var out T
	err := call(func() C.xsq_status { return getter(&out) })
	return out, err
}

// names lists the static names of a list of the C ABI (environments, algorithms).
func names(count C.int32_t, name func(C.int32_t) *C.char) []string {
	out := make([]string, int(count))
	for i := range out {
		out[i] = C.GoString(name(C.int32_t(i)))
	}
	return out
}

func bool32(b bool) C.int32_t {
	if b {
		return 1
	}
	return 0
}

// readText gets text from a call writing into a caller-allocated buffer: a length query, then
// the text.
func readText(f func(buf *C.char, n C.size_t, length *C.size_t) C.xsq_status) (string, error) {
	var n C.size_t
	if err := call(func() C.xsq_status { return f(nil, 0, &n) }); err != nil {
		return "", err
	}
	buf := (*C.char)(C.malloc(n + 1))
	defer C.free(unsafe.Pointer(buf))
	if err := call(func() C.xsq_status { return f(buf, n+1, &n) }); err != nil {
		return "", err
	}
	return C.GoStringN(buf, C.int(n)), nil
}

// doublesPtr is the address of a Go []float64 for C (no Go pointers inside, so cgo allows it).
func doublesPtr(s []float64) *C.double {
	if len(s) == 0 {
		return nil
	}
	return (*C.double)(unsafe.Pointer(&s[0]))
}

// readDoubles gets doubles from a call writing into a caller-allocated buffer.
func readDoubles(f func(buf *C.double, n C.size_t, length *C.size_t) C.xsq_status) ([]float64, error) {
	var n C.size_t
	if err := call(func() C.xsq_status { return f(nil, 0, &n) }); err != nil {
		return nil, err
	}
	out := make([]float64, int(n))
	if err := call(func() C.xsq_status { return f(doublesPtr(out), n, &n) }); err != nil {
		return nil, err
	}
	return out, nil
}

// Version is the version of the library loaded ("1.0.0").
func Version() string { return C.GoString(C.xsq_version_string()) }

// VersionNumber is the loaded library's major * 10000 + minor * 100 + patch.
func VersionNumber() int { return int(C.xsq_version_number()) }

// LoadedABIVersion is the ABI major of the library loaded.
func LoadedABIVersion() int32 { return int32(C.xsq_abi_version()) }

// Config is a typed key/value configuration (xsq_config); unset keys have their defaults.
type Config struct{ raw *C.xsq_config }

// NewConfig creates an empty configuration.
func NewConfig() (*Config, error) {
	var raw *C.xsq_config
	if err := call(func() C.xsq_status { return C.xsq_config_create(&raw) }); err != nil {
		return nil, err
	}
	c := &Config{raw}
	runtime.SetFinalizer(c, (*Config).Close)
	return c, nil
}

// Close frees the configuration.
func (c *Config) Close() {
	if c != nil && c.raw != nil {
		C.xsq_config_destroy(c.raw)
		c.raw = nil
		runtime.SetFinalizer(c, nil)
	}
}

func (c *Config) ptr() *C.xsq_config {
	if c == nil {
		return nil
	}
	return c.raw
}

// Set sets key to a float64, an int, an int64, a bool or a string.
func (c *Config) Set(key string, value interface{}) error {
	defer runtime.KeepAlive(c)
	switch v := value.(type) {
	case float64:
		return withStrings(func(cs []*C.char) C.xsq_status {
			return C.xsq_config_set_f64(c.raw, cs[0], C.double(v))
		}, []string{"key"}, key)
	case int:
		return c.Set(key, int64(v))
	case int64:
		return withStrings(func(cs []*C.char) C.xsq_status {
			return C.xsq_config_set_i64(c.raw, cs[0], C.int64_t(v))
		}, []string{"key"}, key)
	case bool:
		return withStrings(func(cs []*C.char) C.xsq_status {
			return C.xsq_config_set_bool(c.raw, cs[0], bool32(v))
		}, []string{"key"}, key)
	case string:
		return withStrings(func(cs []*C.char) C.xsq_status {
			return C.xsq_config_set_str(c.raw, cs[0], cs[1])
		}, []string{"key", "value"}, key, v)
	}
	return &Error{InvalidArgument, fmt.Sprintf("xsq: %s: a value of type %T (use float64, int, int64, bool or string)", key, value)}
}

// SetFromString sets key from text parsed by the key's type.
func (c *Config) SetFromString(key, text string) error {
	defer runtime.KeepAlive(c)
	return withStrings(func(cs []*C.char) C.xsq_status {
		return C.xsq_config_set_from_string(c.raw, cs[0], cs[1])
	}, []string{"key", "text"}, key, text)
}

// Float64 is the value of a number key.
func (c *Config) Float64(key string) (float64, error) {
	defer runtime.KeepAlive(c)
	var out C.double
	err := withStrings(func(cs []*C.char) C.xsq_status { return C.xsq_config_get_f64(c.raw, cs[0], &out) }, []string{"key"}, key)
	return float64(out), err
}

// Int64 is the value of an integer key.
func (c *Config) Int64(key string) (int64, error) {
	defer runtime.KeepAlive(c)
	var out C.int64_t
	err := withStrings(func(cs []*C.char) C.xsq_status { return C.xsq_config_get_i64(c.raw, cs[0], &out) }, []string{"key"}, key)
	return int64(out), err
}

// Bool is the value of a bool key.
func (c *Config) Bool(key string) (bool, error) {
	defer runtime.KeepAlive(c)
	var out C.int32_t
	err := withStrings(func(cs []*C.char) C.xsq_status { return C.xsq_config_get_bool(c.raw, cs[0], &out) }, []string{"key"}, key)
	return out != 0, err
}

// String is any key's value as text.
func (c *Config) String(key string) (string, error) {
	defer runtime.KeepAlive(c)
	k, err := cString("key", key)
	if err != nil {
		return "", err
	}
	defer free(k)
	return readText(func(b *C.char, n C.size_t, l *C.size_t) C.xsq_status { return C.xsq_config_get_str(c.raw, k, b, n, l) })
}

// KeyInfo is one configuration key of the schema.
type KeyInfo struct{ Name, Type, Doc string }

// Keys lists every key the library knows.
func Keys() ([]KeyInfo, error) {
	n := int(C.xsq_config_key_count())
	keys := make([]KeyInfo, 0, n)
	for i := 0; i < n; i++ {
		var name, ty, doc *C.char
		if err := call(func() C.xsq_status { return C.xsq_config_key_info(C.int32_t(i), &name, &ty, &doc) }); err != nil {
			return nil, err
		}
		keys = append(keys, KeyInfo{C.GoString(name), C.GoString(ty), C.GoString(doc)})
	}
	return keys, nil
}

// Env is a finite MDP (xsq_env) with one running episode of its own.
type Env struct {
	raw   *C.xsq_env
	funcs cgo.Handle // EnvFromFuncs: the Go dynamics libxsq calls (0 otherwise)
}

func newEnv(create func(out **C.xsq_env) C.xsq_status) (*Env, error) {
	var raw *C.xsq_env
	if err := call(func() C.xsq_status { return create(&raw) }); err != nil {
		return nil, err
	}
	e := &Env{raw: raw}
	runtime.SetFinalizer(e, (*Env).Close)
	return e, nil
}

// Scenario is built-in scenario 1, 2 or 3; keys of config (may be nil) override its options.
func Scenario(scenario int, config *Config) (*Env, error) {
	defer runtime.KeepAlive(config)
	return newEnv(func(out **C.xsq_env) C.xsq_status {
		return C.xsq_env_create_scenario(C.int32_t(scenario), config.ptr(), out)
	})
}

func envFromText(create func(*C.char, *C.xsq_config, **C.xsq_env) C.xsq_status, what, text string, config *Config) (*Env, error) {
	defer runtime.KeepAlive(config)
	t, err := cString(what, text)
	if err != nil {
		return nil, err
	}
	defer free(t)
	return newEnv(func(out **C.xsq_env) C.xsq_status { return create(t, config.ptr(), out) })
}

// NewEnv is a registered environment by name (EnvTypes lists them).
func NewEnv(name string, config *Config) (*Env, error) {
	return envFromText(func(t *C.char, c *C.xsq_config, out **C.xsq_env) C.xsq_status {
		return C.xsq_env_create(t, c, out)
	}, "name", name, config)
}

// EnvFromMap is a grid world from map text (docs/reference/map-format.md).
func EnvFromMap(text string, config *Config) (*Env, error) {
	return envFromText(func(t *C.char, c *C.xsq_config, out **C.xsq_env) C.xsq_status {
		return C.xsq_env_create_map_string(t, c, out)
	}, "map", text, config)
}

// EnvFromMapFile is a grid world from a map file.
func EnvFromMapFile(path string, config *Config) (*Env, error) {
	return envFromText(func(t *C.char, c *C.xsq_config, out **C.xsq_env) C.xsq_status {
		return C.xsq_env_create_map_file(t, c, out)
	}, "path", path, config)
}

// EnvFromMDP is any finite MDP in the "xsq-mdp 1" text format.
func EnvFromMDP(text string, config *Config) (*Env, error) {
	return envFromText(func(t *C.char, c *C.xsq_config, out **C.xsq_env) C.xsq_status {
		return C.xsq_env_create_mdp_string(t, c, out)
	}, "text", text, config)
}

// EnvFromMDPFile is an MDP from an "xsq-mdp 1" file.
func EnvFromMDPFile(path string, config *Config) (*Env, error) {
	return envFromText(func(t *C.char, c *C.xsq_config, out **C.xsq_env) C.xsq_status {
		return C.xsq_env_create_mdp_file(t, c, out)
	}, "path", path, config)
}

// ResetFunc starts an episode of an EnvFromFuncs environment: its first state. random is a
// 64-bit draw from libxsq's stream (the same for the same seed), for a stochastic start.
type ResetFunc func(random uint64) (state int, err error)

// StepFunc is one step of an EnvFromFuncs environment from state with action: the next state,
// the reward and whether the episode terminated there. random is a 64-bit draw from libxsq's
// stream, for stochastic dynamics.
type StepFunc func(state, action int, random uint64) (next int, reward float64, terminated bool, err error)

type envFuncs struct {
	reset    ResetFunc
	step     StepFunc
	panicked bool
	panic    interface{}
}

// rethrow raises again, once libxsq has returned, a panic of the environment's functions (it
// stopped the call into libxsq that ran them).
func (e *Env) rethrow() {
	if e == nil || e.funcs == 0 {
		return
	}
	if f := e.funcs.Value().(*envFuncs); f.panicked {
		p := f.panic
		f.panicked, f.panic = false, nil
		panic(p)
	}
}

// EnvFromFuncs is a user MDP whose dynamics are Go functions: one row of stateFeatures per
// state and of actionFeatures per action (rows of one length each, possibly 0); maxSteps
// truncates episodes (0: never; greedy evaluation then needs it > 0). libxsq checks what the
// functions return (a state out of range, a reward that is not finite); an error returned by
// them fails the call into libxsq that ran them (Reset, Step, Agent.Train, Agent.Evaluate) with
// Callback and its message, and a panic in them stops that call and is raised again once libxsq
// has returned. The functions run on the goroutine of that call; the Env keeps them
// until Close. Like any Env, it is used by one goroutine at a time.
func EnvFromFuncs(stateFeatures, actionFeatures [][]float64, maxSteps int, reset ResetFunc, step StepFunc) (*Env, error) {
	if reset == nil || step == nil {
		return nil, &Error{NullArgument, "xsq: EnvFromFuncs: reset and step must not be nil"}
	}
	flatten := func(what string, rows [][]float64) ([]float64, int, error) {
		if len(rows) > math.MaxInt32 {
			return nil, 0, &Error{OutOfRange, fmt.Sprintf("xsq: EnvFromFuncs: %d %s rows, more than an int32", len(rows), what)}
		}
		dim := 0
		if len(rows) > 0 {
			dim = len(rows[0])
		}
		flat := make([]float64, 0, len(rows)*dim)
		for i, r := range rows {
			if len(r) != dim {
				return nil, 0, &Error{InvalidArgument, fmt.Sprintf("xsq: EnvFromFuncs: %s row %d has %d values, row 0 has %d", what, i, len(r), dim)}
			}
			flat = append(flat, r...)
		}
		return flat, dim, nil
	}
	xs, ds, err := flatten("stateFeatures", stateFeatures)
	if err != nil {
		return nil, err
	}
	ms, da, err := flatten("actionFeatures", actionFeatures)
	if err != nil {
		return nil, err
	}
	if maxSteps < 0 || maxSteps > math.MaxInt32 {
		return nil, &Error{OutOfRange, fmt.Sprintf("xsq: EnvFromFuncs: maxSteps %d outside [0, %d]", maxSteps, math.MaxInt32)}
	}
	h := cgo.NewHandle(&envFuncs{reset: reset, step: step})
	var raw *C.xsq_env
	err = call(func() C.xsq_status {
		return C.xsq_go_env_create(C.int32_t(len(stateFeatures)), C.int32_t(len(actionFeatures)), doublesPtr(xs), C.int32_t(ds),
			doublesPtr(ms), C.int32_t(da), C.int32_t(maxSteps), C.uintptr_t(h), &raw)
	})
	if err != nil {
		h.Delete()
		return nil, err
	}
	e := &Env{raw: raw, funcs: h}
	runtime.SetFinalizer(e, (*Env).Close)
	return e, nil
}

// EnvTypes are the names of the registered environments.
func EnvTypes() []string {
	return names(C.xsq_env_type_count(), func(i C.int32_t) *C.char { return C.xsq_env_type_name(i) })
}

// Close frees the environment.
func (e *Env) Close() {
	if e != nil && e.raw != nil {
		C.xsq_env_destroy(e.raw)
		e.raw = nil
		if e.funcs != 0 {
			e.funcs.Delete()
			e.funcs = 0
		}
		runtime.SetFinalizer(e, nil)
	}
}

func (e *Env) int(getter func(*C.xsq_env, *C.int32_t) C.xsq_status) (int, error) {
	defer runtime.KeepAlive(e)
	out, err := get(func(o *C.int32_t) C.xsq_status { return getter(e.raw, o) })
	return int(out), err
}

// NumStates is the number of states.
func (e *Env) NumStates() (int, error) {
	return e.int(func(r *C.xsq_env, o *C.int32_t) C.xsq_status { return C.xsq_env_num_states(r, o) })
}

// NumActions is the number of actions.
func (e *Env) NumActions() (int, error) {
	return e.int(func(r *C.xsq_env, o *C.int32_t) C.xsq_status { return C.xsq_env_num_actions(r, o) })
}

// StateDim is the length of a state's feature vector.
func (e *Env) StateDim() (int, error) {
	return e.int(func(r *C.xsq_env, o *C.int32_t) C.xsq_status { return C.xsq_env_state_dim(r, o) })
}

// MaxSteps is the step limit of an episode (0: none).
func (e *Env) MaxSteps() (int, error) {
	return e.int(func(r *C.xsq_env, o *C.int32_t) C.xsq_status { return C.xsq_env_max_steps(r, o) })
}

// ActionDim is the length of an action's feature vector.
func (e *Env) ActionDim() (int, error) {
	return e.int(func(r *C.xsq_env, o *C.int32_t) C.xsq_status { return C.xsq_env_action_dim(r, o) })
}

// ActionFeatures are the num_actions x action_dim features, row-major.
func (e *Env) ActionFeatures() ([]float64, error) {
	defer runtime.KeepAlive(e)
	return readDoubles(func(b *C.double, n C.size_t, l *C.size_t) C.xsq_status {
		return C.xsq_env_action_features(e.raw, b, n, l)
	})
}

// GridSize is a grid world's fine-grid size (rows, cols).
func (e *Env) GridSize() (int, int, error) {
	defer runtime.KeepAlive(e)
	var rows, cols C.int32_t
	err := call(func() C.xsq_status { return C.xsq_env_grid_size(e.raw, &rows, &cols) })
	return int(rows), int(cols), err
}

// StateID is the state of a grid world's fine cell (row, col), -1 when the cell is not a state.
func (e *Env) StateID(row, col int) (int, error) {
	defer runtime.KeepAlive(e)
	var out C.int32_t
	err := call(func() C.xsq_status { return C.xsq_env_state_id(e.raw, C.int32_t(row), C.int32_t(col), &out) })
	return int(out), err
}

// StateCoords is the fine cell (row, col) of a grid world's state.
func (e *Env) StateCoords(state int) (int, int, error) {
	defer runtime.KeepAlive(e)
	var row, col C.int32_t
	err := call(func() C.xsq_status { return C.xsq_env_state_coords(e.raw, C.int32_t(state), &row, &col) })
	return int(row), int(col), err
}

// StartState is a grid world's start state.
func (e *Env) StartState() (int, error) {
	return e.int(func(r *C.xsq_env, o *C.int32_t) C.xsq_status { return C.xsq_env_start_state(r, o) })
}

// StateFeatures are the num_states x state_dim features, row-major.
func (e *Env) StateFeatures() ([]float64, error) {
	defer runtime.KeepAlive(e)
	return readDoubles(func(b *C.double, n C.size_t, l *C.size_t) C.xsq_status {
		return C.xsq_env_state_features(e.raw, b, n, l)
	})
}

// StateFeaturesInto copies the state features into out and returns the count; a short out is
// BufferTooSmall.
func (e *Env) StateFeaturesInto(out []float64) (int, error) {
	defer runtime.KeepAlive(e)
	var n C.size_t
	err := call(func() C.xsq_status { return C.xsq_env_state_features(e.raw, doublesPtr(out), C.size_t(len(out)), &n) })
	return int(n), err
}

// Solve runs value iteration: Q* (num_states x num_actions, row-major) and the optimal return.
func (e *Env) Solve(gamma float64) ([]float64, float64, error) {
	defer runtime.KeepAlive(e)
	s, err := e.NumStates()
	if err != nil {
		return nil, 0, err
	}
	a, err := e.NumActions()
	if err != nil {
		return nil, 0, err
	}
	q := make([]float64, s*a)
	var optimum C.double
	err = call(func() C.xsq_status {
		return C.xsq_env_solve(e.raw, C.double(gamma), doublesPtr(q), C.size_t(len(q)), &optimum)
	})
	return q, float64(optimum), err
}

// Layout is the 2-D layout as text with state's cell shown as '@' (state -1: none).
func (e *Env) Layout(state int) (string, error) {
	defer runtime.KeepAlive(e)
	return readText(func(b *C.char, n C.size_t, l *C.size_t) C.xsq_status {
		return C.xsq_env_layout(e.raw, C.int32_t(state), b, n, l)
	})
}

// WriteMDP is the environment in the "xsq-mdp 1" format.
func (e *Env) WriteMDP() (string, error) {
	defer runtime.KeepAlive(e)
	return readText(func(b *C.char, n C.size_t, l *C.size_t) C.xsq_status { return C.xsq_env_write_mdp(e.raw, b, n, l) })
}

// FailureReturn is the return of an episode that never succeeds, by which the experiment
// protocol counts a run as failed (-200 in the grid world), and true; false when the environment
// has none (no exact model, or no truncation).
func (e *Env) FailureReturn() (float64, bool, error) {
	defer runtime.KeepAlive(e)
	var has C.int32_t
	var v C.double
	err := call(func() C.xsq_status { return C.xsq_env_failure_return(e.raw, &has, &v) })
	return float64(v), has != 0, err
}

// Seed seeds the episode stream.
func (e *Env) Seed(seed uint64) error {
	defer runtime.KeepAlive(e)
	return call(func() C.xsq_status { return C.xsq_env_seed(e.raw, C.uint64_t(seed)) })
}

// Reset starts an episode and returns its first state.
func (e *Env) Reset() (int, error) {
	defer e.rethrow()
	return e.int(func(r *C.xsq_env, o *C.int32_t) C.xsq_status { return C.xsq_env_reset(r, o) })
}

// Step is what one step of an episode gave.
type Step struct {
	State                 int
	Reward                float64
	Terminated, Truncated bool
}

// Step takes one step of the running episode (State before Reset or after the episode ended).
func (e *Env) Step(action int) (Step, error) {
	defer runtime.KeepAlive(e)
	defer e.rethrow()
	var s, term, trunc C.int32_t
	var r C.double
	err := call(func() C.xsq_status { return C.xsq_env_step(e.raw, C.int32_t(action), &s, &r, &term, &trunc) })
	return Step{int(s), float64(r), term != 0, trunc != 0}, err
}

// StepCatastrophe is Step that also reports whether the step was a catastrophe of the
// environment (docs/algorithms.md, "Catastrophes": CliffWalking's cliff, a flagged MDP transition).
func (e *Env) StepCatastrophe(action int) (Step, bool, error) {
	defer runtime.KeepAlive(e)
	defer e.rethrow()
	var s, term, trunc, cat C.int32_t
	var r C.double
	err := call(func() C.xsq_status {
		return C.xsq_env_step_catastrophe(e.raw, C.int32_t(action), &s, &r, &term, &trunc, &cat)
	})
	return Step{int(s), float64(r), term != 0, trunc != 0}, cat != 0, err
}

// HasModel is whether the environment has an exact model (not callbacks, not classic control).
func (e *Env) HasModel() (bool, error) {
	defer runtime.KeepAlive(e)
	out, err := get(func(o *C.int32_t) C.xsq_status { return C.xsq_env_has_model(e.raw, o) })
	return out != 0, err
}

// IsTerminal is whether state is terminal in the exact model (an error without a model).
func (e *Env) IsTerminal(state int) (bool, error) {
	defer runtime.KeepAlive(e)
	if state < math.MinInt32 || state > math.MaxInt32 {
		return false, &Error{OutOfRange, fmt.Sprintf("xsq: state %d is outside int32", state)}
	}
	out, err := get(func(o *C.int32_t) C.xsq_status { return C.xsq_env_is_terminal(e.raw, C.int32_t(state), o) })
	return out != 0, err
}

// FiniteHorizonValue is the optimal expected undiscounted return within horizon steps from the
// start distribution (finite-horizon value iteration on the exact model).
func (e *Env) FiniteHorizonValue(horizon int) (float64, error) {
	defer runtime.KeepAlive(e)
	if horizon < 0 || horizon > math.MaxInt32 {
		return 0, &Error{OutOfRange, fmt.Sprintf("xsq: horizon %d is outside [0, 2^31)", horizon)}
	}
	out, err := get(func(o *C.double) C.xsq_status {
		return C.xsq_env_finite_horizon_value(e.raw, C.int32_t(horizon), o)
	})
	return float64(out), err
}

// Agent is a learning agent (xsq_agent).
type Agent struct{ raw *C.xsq_agent }

// agentFrom makes an agent with create, given a C copy of text (an algorithm name, a path).
func agentFrom(what, text string, create func(*C.char, **C.xsq_agent) C.xsq_status) (*Agent, error) {
	t, err := cString(what, text)
	if err != nil {
		return nil, err
	}
	defer free(t)
	var raw *C.xsq_agent
	if err := call(func() C.xsq_status { return create(t, &raw) }); err != nil {
		return nil, err
	}
	agent := &Agent{raw}
	runtime.SetFinalizer(agent, (*Agent).Close)
	return agent, nil
}

// NewAgent is an agent for env's states and actions (env is read, not kept), with the
// hyperparameters of config (may be nil).
func NewAgent(algorithm string, env *Env, config *Config) (*Agent, error) {
	defer runtime.KeepAlive(env)
	defer runtime.KeepAlive(config)
	return agentFrom("algorithm", algorithm, func(a *C.char, out **C.xsq_agent) C.xsq_status {
		return C.xsq_agent_create(a, env.raw, config.ptr(), out)
	})
}

// NewAgentWithRegistry resolves the similarity key through registry.
func NewAgentWithRegistry(algorithm string, env *Env, config *Config, registry *Registry) (*Agent, error) {
	defer runtime.KeepAlive(env)
	defer runtime.KeepAlive(config)
	defer runtime.KeepAlive(registry)
	return agentFrom("algorithm", algorithm, func(a *C.char, out **C.xsq_agent) C.xsq_status {
		return C.xsq_agent_create_with_registry(a, env.raw, config.ptr(), registry.raw, out)
	})
}

// NewAgentWithSimilarity uses the similarity instance, which the agent shares.
func NewAgentWithSimilarity(algorithm string, env *Env, config *Config, similarity *Similarity) (*Agent, error) {
	defer runtime.KeepAlive(env)
	defer runtime.KeepAlive(config)
	defer runtime.KeepAlive(similarity)
	return agentFrom("algorithm", algorithm, func(a *C.char, out **C.xsq_agent) C.xsq_status {
		return C.xsq_agent_create_with_similarity(a, env.raw, config.ptr(), similarity.raw, out)
	})
}

// Algorithms are the algorithm names built in.
func Algorithms() []string {
	return names(C.xsq_agent_algorithm_count(), func(i C.int32_t) *C.char { return C.xsq_agent_algorithm_name(i) })
}

// Close frees the agent.
func (a *Agent) Close() {
	if a != nil && a.raw != nil {
		C.xsq_agent_destroy(a.raw)
		a.raw = nil
		runtime.SetFinalizer(a, nil)
	}
}

// Steps is the number of learning steps taken.
func (a *Agent) Steps() (int64, error) {
	defer runtime.KeepAlive(a)
	out, err := get(func(o *C.int64_t) C.xsq_status { return C.xsq_agent_steps(a.raw, o) })
	return int64(out), err
}

// TrainCatastrophes is the number of catastrophes among the learning steps of the last training
// run (Train and the TrainResume calls since; 0 before any).
func (a *Agent) TrainCatastrophes() (int64, error) {
	defer runtime.KeepAlive(a)
	out, err := get(func(o *C.int64_t) C.xsq_status { return C.xsq_agent_train_catastrophes(a.raw, o) })
	return int64(out), err
}

// Epsilon is epsilon at the current step count.
func (a *Agent) Epsilon() (float64, error) {
	defer runtime.KeepAlive(a)
	out, err := get(func(o *C.double) C.xsq_status { return C.xsq_agent_epsilon(a.raw, o) })
	return float64(out), err
}

// NumStates is the number of states of the agent's table.
func (a *Agent) NumStates() (int, error) {
	defer runtime.KeepAlive(a)
	out, err := get(func(o *C.int32_t) C.xsq_status { return C.xsq_agent_num_states(a.raw, o) })
	return int(out), err
}

// NumActions is the number of actions of the agent's table.
func (a *Agent) NumActions() (int, error) {
	defer runtime.KeepAlive(a)
	out, err := get(func(o *C.int32_t) C.xsq_status { return C.xsq_agent_num_actions(a.raw, o) })
	return int(out), err
}

// NeedsNextAction says whether updates need the next action (UpdateNext).
func (a *Agent) NeedsNextAction() (bool, error) {
	defer runtime.KeepAlive(a)
	out, err := get(func(o *C.int32_t) C.xsq_status { return C.xsq_agent_needs_next_action(a.raw, o) })
	return out != 0, err
}

// Seed seeds the stream of Act and ActGreedy.
func (a *Agent) Seed(seed uint64) error {
	defer runtime.KeepAlive(a)
	return call(func() C.xsq_status { return C.xsq_agent_seed(a.raw, C.uint64_t(seed)) })
}

// Act is an epsilon-greedy action in state.
func (a *Agent) Act(state int) (int, error) {
	defer runtime.KeepAlive(a)
	var out C.int32_t
	err := call(func() C.xsq_status { return C.xsq_agent_act(a.raw, C.int32_t(state), &out) })
	return int(out), err
}

// ActGreedy is a greedy action in state (ties broken at random).
func (a *Agent) ActGreedy(state int) (int, error) {
	defer runtime.KeepAlive(a)
	var out C.int32_t
	err := call(func() C.xsq_status { return C.xsq_agent_act_greedy(a.raw, C.int32_t(state), &out) })
	return int(out), err
}

// Update is one learning step on (state, action, reward, nextState, terminated).
func (a *Agent) Update(state, action int, reward float64, nextState int, terminated bool) error {
	defer runtime.KeepAlive(a)
	return call(func() C.xsq_status {
		return C.xsq_agent_update(a.raw, C.int32_t(state), C.int32_t(action), C.double(reward), C.int32_t(nextState), bool32(terminated))
	})
}

// UpdateNext is Update with the action chosen in nextState (-1: not given) and whether it was a
// greedy action.
func (a *Agent) UpdateNext(state, action int, reward float64, nextState int, terminated bool, nextAction int, nextGreedy bool) error {
	defer runtime.KeepAlive(a)
	return call(func() C.xsq_status {
		return C.xsq_agent_update_next(a.raw, C.int32_t(state), C.int32_t(action), C.double(reward), C.int32_t(nextState),
			bool32(terminated), C.int32_t(nextAction), bool32(nextGreedy))
	})
}

// QValue is one entry of the Q-table.
func (a *Agent) QValue(state, action int) (float64, error) {
	defer runtime.KeepAlive(a)
	var out C.double
	err := call(func() C.xsq_status { return C.xsq_agent_get_q_value(a.raw, C.int32_t(state), C.int32_t(action), &out) })
	return float64(out), err
}

// QTable is the Q-table, num_states x num_actions, row-major.
func (a *Agent) QTable() ([]float64, error) {
	defer runtime.KeepAlive(a)
	return readDoubles(func(b *C.double, n C.size_t, l *C.size_t) C.xsq_status { return C.xsq_agent_get_q(a.raw, b, n, l) })
}

// QTableInto copies the Q-table into out and returns the count; a short out is BufferTooSmall.
func (a *Agent) QTableInto(out []float64) (int, error) {
	defer runtime.KeepAlive(a)
	var n C.size_t
	err := call(func() C.xsq_status { return C.xsq_agent_get_q(a.raw, doublesPtr(out), C.size_t(len(out)), &n) })
	return int(n), err
}

// SetQTable replaces the Q-table.
func (a *Agent) SetQTable(values []float64) error {
	defer runtime.KeepAlive(a)
	return call(func() C.xsq_status { return C.xsq_agent_set_q(a.raw, doublesPtr(values), C.size_t(len(values))) })
}

// training is the Go state of a training run's callbacks.
type training struct {
	onEval     func(step int64, meanReturn float64) bool
	onProgress func(step int64) bool
	panicked   bool
	panic      interface{}
}

// Train runs the in-library training loop (docs/protocol.md) with options (may be nil).
// onEval (may be nil) is called after each evaluation; returning false stops training early
// (no error). A panic in it, or in an EnvFromFuncs environment's functions, stops training and
// is raised again when libxsq has returned.
func (a *Agent) Train(env *Env, options *Config, onEval func(step int64, meanReturn float64) bool) error {
	return a.TrainProgress(env, options, onEval, 1, nil)
}

// TrainProgress is Train with onProgress (may be nil) called every `every` learning steps;
// returning false cancels training with a Cancelled error, the agent keeping what it learned.
func (a *Agent) TrainProgress(env *Env, options *Config, onEval func(int64, float64) bool, every int64,
	onProgress func(int64) bool) error {
	defer runtime.KeepAlive(options)
	return a.runTraining(env, onEval, onProgress, func(evals, progress C.int, h C.uintptr_t) C.xsq_status {
		return C.xsq_go_train(a.raw, env.raw, options.ptr(), evals, progress, C.int64_t(every), h)
	})
}

// Resume goes on with the training run of the agent's last Train, TrainProgress or Resume call
// (or the run its checkpoint holds, LoadAgent) for `steps` more learning steps: the same episode,
// random streams and evaluation schedule, so that Train(n) then Resume(m) gives the table of
// Train(n + m) bit for bit and the rest of its curve (no evaluation at the start). env must be
// the run's environment (InvalidArgument naming the difference); no run to resume is State.
func (a *Agent) Resume(env *Env, steps int64, onEval func(step int64, meanReturn float64) bool) error {
	return a.ResumeProgress(env, steps, onEval, 1, nil)
}

// ResumeProgress is Resume with onProgress, as in TrainProgress (steps count the whole run).
func (a *Agent) ResumeProgress(env *Env, steps int64, onEval func(int64, float64) bool, every int64,
	onProgress func(int64) bool) error {
	return a.runTraining(env, onEval, onProgress, func(evals, progress C.int, h C.uintptr_t) C.xsq_status {
		return C.xsq_go_train_resume(a.raw, env.raw, C.int64_t(steps), evals, progress, C.int64_t(every), h)
	})
}

// runTraining runs a training call with the Go callbacks behind a handle, and raises again a
// panic of theirs or of env's functions once libxsq has returned.
func (a *Agent) runTraining(env *Env, onEval func(int64, float64) bool, onProgress func(int64) bool,
	run func(evals, progress C.int, h C.uintptr_t) C.xsq_status) error {
	defer runtime.KeepAlive(a)
	defer runtime.KeepAlive(env)
	t := &training{onEval: onEval, onProgress: onProgress}
	h := cgo.NewHandle(t)
	defer h.Delete()
	err := call(func() C.xsq_status {
		return run(C.int(bool32(onEval != nil)), C.int(bool32(onProgress != nil)), C.uintptr_t(h))
	})
	env.rethrow()
	if t.panicked {
		panic(t.panic)
	}
	return err
}

// Save writes a checkpoint of the agent to path (docs/howto/checkpoints.md): everything that decides
// its future numbers, with the training run of its last train call, replaced crash-safely (the
// old checkpoint or the new one, never a mix). IO names the path and the reason.
func (a *Agent) Save(path string) error {
	defer runtime.KeepAlive(a)
	p, err := cString("path", path)
	if err != nil {
		return err
	}
	defer free(p)
	return call(func() C.xsq_status { return C.xsq_agent_save(a.raw, p) })
}

// LoadAgent recreates the agent of the checkpoint at path for env, which must be the
// environment it was saved for (InvalidArgument naming the difference); its similarity is
// resolved by name through the process-wide registry. A damaged, foreign or newer file is Parse
// naming the path and what is wrong.
func LoadAgent(path string, env *Env) (*Agent, error) {
	defer runtime.KeepAlive(env)
	return agentFrom("path", path, func(p *C.char, out **C.xsq_agent) C.xsq_status { return C.xsq_agent_load(p, env.raw, out) })
}

// LoadAgentWithRegistry is LoadAgent resolving the similarity through registry.
func LoadAgentWithRegistry(path string, env *Env, registry *Registry) (*Agent, error) {
	defer runtime.KeepAlive(env)
	defer runtime.KeepAlive(registry)
	return agentFrom("path", path, func(p *C.char, out **C.xsq_agent) C.xsq_status {
		return C.xsq_agent_load_with_registry(p, env.raw, registry.raw, out)
	})
}

// LoadAgentWithSimilarity is LoadAgent for an agent created with a similarity instance
// (NewAgentWithSimilarity): similarity must have the saved one's name.
func LoadAgentWithSimilarity(path string, env *Env, similarity *Similarity) (*Agent, error) {
	defer runtime.KeepAlive(env)
	defer runtime.KeepAlive(similarity)
	return agentFrom("path", path, func(p *C.char, out **C.xsq_agent) C.xsq_status {
		return C.xsq_agent_load_with_similarity(p, env.raw, similarity.raw, out)
	})
}

// Algorithm is the agent's algorithm name ("q", "xsq", ...).
func (a *Agent) Algorithm() (string, error) {
	defer runtime.KeepAlive(a)
	var out *C.char
	err := call(func() C.xsq_status { return C.xsq_agent_algorithm(a.raw, &out) })
	return C.GoString(out), err
}

// Evaluate is the mean undiscounted return of `episodes` greedy episodes on env from seed.
func (a *Agent) Evaluate(env *Env, episodes int, seed uint64) (float64, error) {
	defer runtime.KeepAlive(a)
	defer runtime.KeepAlive(env)
	var out C.double
	err := call(func() C.xsq_status {
		return C.xsq_agent_evaluate(a.raw, env.raw, C.int32_t(episodes), C.uint64_t(seed), &out)
	})
	env.rethrow()
	return float64(out), err
}

// Registry is a similarity plugin registry (xsq_registry); safe for concurrent use.
type Registry struct {
	raw   *C.xsq_registry
	owned bool
}

// NewRegistry is an empty registry.
func NewRegistry() (*Registry, error) {
	var raw *C.xsq_registry
	if err := call(func() C.xsq_status { return C.xsq_registry_create(&raw) }); err != nil {
		return nil, err
	}
	r := &Registry{raw, true}
	runtime.SetFinalizer(r, (*Registry).Close)
	return r, nil
}

// DefaultRegistry is the process-wide registry, scanned on first use; Close does nothing to it.
func DefaultRegistry() (*Registry, error) {
	var raw *C.xsq_registry
	if err := call(func() C.xsq_status { return C.xsq_registry_default(&raw) }); err != nil {
		return nil, err
	}
	return &Registry{raw, false}, nil
}

// Close frees a registry NewRegistry made.
func (r *Registry) Close() {
	if r != nil && r.raw != nil && r.owned {
		C.xsq_registry_destroy(r.raw)
		r.raw = nil
		runtime.SetFinalizer(r, nil)
	}
}

// Load loads the plugin library at path.
func (r *Registry) Load(path string) error {
	defer runtime.KeepAlive(r)
	return withStrings(func(cs []*C.char) C.xsq_status { return C.xsq_registry_load(r.raw, cs[0]) }, []string{"path"}, path)
}

// Scan scans the search path and returns the number of similarity functions added.
func (r *Registry) Scan() (int, error) {
	defer runtime.KeepAlive(r)
	var added C.int32_t
	err := call(func() C.xsq_status { return C.xsq_registry_scan(r.raw, &added) })
	return int(added), err
}

// SearchPath is the folders Scan reads, joined with ':'.
func SearchPath() (string, error) {
	return readText(func(b *C.char, n C.size_t, l *C.size_t) C.xsq_status { return C.xsq_registry_search_path(b, n, l) })
}

// ScanFolder scans one folder and returns the number of similarity functions added.
func (r *Registry) ScanFolder(folder string) (int, error) {
	defer runtime.KeepAlive(r)
	var added C.int32_t
	err := withStrings(func(cs []*C.char) C.xsq_status { return C.xsq_registry_scan_folder(r.raw, cs[0], &added) }, []string{"folder"}, folder)
	return int(added), err
}

// PluginInfo describes a similarity function a registry loaded.
type PluginInfo struct{ Name, Description, Version, Path string }

// Loaded lists the similarity functions loaded, in load order.
func (r *Registry) Loaded() ([]PluginInfo, error) {
	defer runtime.KeepAlive(r)
	var n C.int32_t
	if err := call(func() C.xsq_status { return C.xsq_registry_num_loaded(r.raw, &n) }); err != nil {
		return nil, err
	}
	infos := make([]PluginInfo, 0, int(n))
	for i := C.int32_t(0); i < n; i++ {
		var name, desc, version, path *C.char
		if err := call(func() C.xsq_status { return C.xsq_registry_loaded(r.raw, i, &name, &desc, &version, &path) }); err != nil {
			return nil, err
		}
		infos = append(infos, PluginInfo{C.GoString(name), C.GoString(desc), C.GoString(version), C.GoString(path)})
	}
	return infos, nil
}

// Refusal is a library a registry refused: its path and the error a load returned.
type Refusal struct {
	Path  string
	Error *Error
}

// Refused lists the libraries refused, in the order met.
func (r *Registry) Refused() ([]Refusal, error) {
	defer runtime.KeepAlive(r)
	var n C.int32_t
	if err := call(func() C.xsq_status { return C.xsq_registry_num_refused(r.raw, &n) }); err != nil {
		return nil, err
	}
	out := make([]Refusal, 0, int(n))
	for i := C.int32_t(0); i < n; i++ {
		var path, message *C.char
		var st C.xsq_status
		if err := call(func() C.xsq_status { return C.xsq_registry_refused(r.raw, i, &path, &st, &message) }); err != nil {
			return nil, err
		}
		out = append(out, Refusal{C.GoString(path), &Error{Status(st), C.GoString(message)}})
	}
	return out, nil
}

// Similarity is an instance of the function name with parameter text params ("" for defaults).
func (r *Registry) Similarity(name, params string) (*Similarity, error) {
	defer runtime.KeepAlive(r)
	var raw *C.xsq_similarity
	err := withStrings(func(cs []*C.char) C.xsq_status {
		return C.xsq_similarity_create(r.raw, cs[0], cs[1], &raw)
	}, []string{"name", "params"}, name, params)
	if err != nil {
		return nil, err
	}
	return newSimilarity(raw), nil
}

// Pair is one state-action pair: the state's features and the action's.
type Pair struct{ State, Action []float64 }

// Similarity is a similarity instance (xsq_similarity), from a plugin or from Go functions; safe
// for concurrent use (a function given to SimilarityFromFunc must allow concurrent calls when the
// instance or agents sharing it are used from several goroutines).
type Similarity struct{ raw *C.xsq_similarity }

type callbackSimilarity struct {
	evaluate func(p Pair, batch []Pair, out []float64) error
	radius   func(delta float64) (float64, bool, error)
}

func newSimilarity(raw *C.xsq_similarity) *Similarity {
	s := &Similarity{raw}
	runtime.SetFinalizer(s, (*Similarity).Close)
	return s
}

// SimilarityFromFunc is a similarity whose values come from evaluate: out[i] = f(p, batch[i]),
// each finite and in [0, 1] (libxsq checks). An error or a panic fails the call with Callback and
// its message. radius (may be nil: no bound) returns R(delta) and true, or false for no bound.
// The pairs' slices are valid only during the call. name ("" for "callback") appears in messages.
func SimilarityFromFunc(name string, evaluate func(p Pair, batch []Pair, out []float64) error,
	radius func(delta float64) (float64, bool, error)) (*Similarity, error) {
	n, err := cString("name", name)
	if err != nil {
		return nil, err
	}
	defer free(n)
	// Ownership of the handle passes with the call: libxsq calls xsqGoSimilarityDestroy exactly
	// once, also when creation fails.
	h := cgo.NewHandle(&callbackSimilarity{evaluate, radius})
	var raw *C.xsq_similarity
	if err := call(func() C.xsq_status { return C.xsq_go_similarity_create(n, C.uintptr_t(h), &raw) }); err != nil {
		return nil, err
	}
	return newSimilarity(raw), nil
}

// Close frees the instance (agents sharing it keep it alive).
func (s *Similarity) Close() {
	if s != nil && s.raw != nil {
		C.xsq_similarity_destroy(s.raw)
		s.raw = nil
		runtime.SetFinalizer(s, nil)
	}
}

// Name is the function's name.
func (s *Similarity) Name() (string, error) {
	defer runtime.KeepAlive(s)
	var out *C.char
	err := call(func() C.xsq_status { return C.xsq_similarity_name(s.raw, &out) })
	return C.GoString(out), err
}

// Evaluate computes out[i] = f(p, batch[i]); out must be as long as batch. The features are
// copied to C memory: cgo does not let C see Go memory that holds Go pointers, as an array of
// xsq_pair pointing at Go slices would.
func (s *Similarity) Evaluate(p Pair, batch []Pair, out []float64) error {
	defer runtime.KeepAlive(s)
	if len(out) != len(batch) {
		return &Error{InvalidArgument, fmt.Sprintf("xsq: out has %d values for a batch of %d pairs", len(out), len(batch))}
	}
	total := len(p.State) + len(p.Action)
	for _, q := range batch {
		total += len(q.State) + len(q.Action)
	}
	pairSize := C.size_t(unsafe.Sizeof(C.xsq_pair{}))
	mem := C.malloc(pairSize*C.size_t(len(batch)+1) + C.size_t(total)*8)
	if mem == nil {
		return &Error{OutOfMemory, "xsq: no memory for the pairs"}
	}
	defer C.free(mem)
	pairs := unsafe.Slice((*C.xsq_pair)(mem), len(batch)+1)
	values := unsafe.Slice((*float64)(unsafe.Add(mem, uintptr(pairSize)*uintptr(len(batch)+1))), total)
	next := 0
	put := func(features []float64) (*C.double, C.size_t) {
		if len(features) == 0 {
			return nil, 0
		}
		start := next
		next += copy(values[next:], features)
		return (*C.double)(unsafe.Pointer(&values[start])), C.size_t(len(features))
	}
	for i, q := range append([]Pair{p}, batch...) {
		pairs[i].state, pairs[i].state_len = put(q.State)
		pairs[i].action, pairs[i].action_len = put(q.Action)
	}
	var batchPtr *C.xsq_pair
	if len(batch) > 0 {
		batchPtr = &pairs[1]
	}
	return call(func() C.xsq_status {
		return C.xsq_similarity_evaluate(s.raw, &pairs[0], batchPtr, C.size_t(len(batch)), doublesPtr(out))
	})
}

// Radius is the bound R(delta) and true, or false when the function has none.
func (s *Similarity) Radius(delta float64) (float64, bool, error) {
	defer runtime.KeepAlive(s)
	var has C.int32_t
	var r C.double
	err := call(func() C.xsq_status { return C.xsq_similarity_radius(s.raw, C.double(delta), &has, &r) })
	return float64(r), has != 0, err
}

// JaccardBound is the bound J(delta) (f(p, q) >= delta implies a Jaccard index of the states'
// non-zero sets of at least J(delta), lowered by 1e-9) and true, or false when the function has
// none.
func (s *Similarity) JaccardBound(delta float64) (float64, bool, error) {
	defer runtime.KeepAlive(s)
	var has C.int32_t
	var j C.double
	err := call(func() C.xsq_status { return C.xsq_similarity_jaccard_bound(s.raw, C.double(delta), &has, &j) })
	return float64(j), has != 0, err
}

// Check runs the contract check on samples random pairs drawn from numStates x stateDim state
// features and numActions x actionDim action features (row-major; a dim may be 0).
func (s *Similarity) Check(stateFeatures []float64, numStates, stateDim int, actionFeatures []float64, numActions, actionDim int,
	samples int, seed uint64) error {
	defer runtime.KeepAlive(s)
	if numStates < 0 || stateDim < 0 || len(stateFeatures) != numStates*stateDim {
		return &Error{InvalidArgument, fmt.Sprintf("xsq: %d state features are not %d rows of %d", len(stateFeatures), numStates, stateDim)}
	}
	if numActions < 0 || actionDim < 0 || len(actionFeatures) != numActions*actionDim {
		return &Error{InvalidArgument, fmt.Sprintf("xsq: %d action features are not %d rows of %d", len(actionFeatures), numActions, actionDim)}
	}
	return call(func() C.xsq_status {
		return C.xsq_similarity_check(s.raw, doublesPtr(stateFeatures), C.int32_t(numStates), C.int32_t(stateDim),
			doublesPtr(actionFeatures), C.int32_t(numActions), C.int32_t(actionDim), C.int32_t(samples), C.uint64_t(seed))
	})
}

// CheckEnv runs the contract check on samples random pairs of env's features.
func (s *Similarity) CheckEnv(env *Env, samples int, seed uint64) error {
	defer runtime.KeepAlive(s)
	defer runtime.KeepAlive(env)
	return call(func() C.xsq_status {
		return C.xsq_similarity_check_env(s.raw, env.raw, C.int32_t(samples), C.uint64_t(seed))
	})
}
