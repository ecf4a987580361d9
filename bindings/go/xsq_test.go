package xsq

// `go test ./...` needs no variable: the shipped plugins are read from XSQ_PLUGIN_DIR, else from
// xsq/plugins beside the libxsq.so this process loaded (where an install and a build folder both
// put them); the exported names from XSQ_EXPORTED_SYMBOLS (ctest gives
// tests/capi/exported_symbols.txt), else from the loaded library's dynamic symbols.

import (
	"debug/elf"
	"errors"
	"fmt"
	"math"
	"os"
	"path/filepath"
	"regexp"
	"runtime"
	"strings"
	"sync"
	"sync/atomic"
	"testing"
)

func must(t *testing.T, err error) {
	t.Helper()
	if err != nil {
		t.Fatal(err)
	}
}

// loadedLibrary is the file of the libxsq.so this process loaded, from /proc/self/maps.
func loadedLibrary(t *testing.T) string {
	t.Helper()
	if LoadedABIVersion() != ABIVersion { // and libxsq is loaded
		t.Fatalf("libxsq's ABI is %d, the binding's %d", LoadedABIVersion(), ABIVersion)
	}
	maps, err := os.ReadFile("/proc/self/maps")
	must(t, err)
	for _, line := range strings.Split(string(maps), "\n") {
		if i := strings.IndexByte(line, '/'); i >= 0 && strings.HasPrefix(filepath.Base(line[i:]), "libxsq.so") {
			return line[i:]
		}
	}
	t.Fatal("no libxsq.so is mapped in this process")
	return ""
}

// pluginDir is the folder of the shipped plugins: XSQ_PLUGIN_DIR, else xsq/plugins beside the
// libxsq.so loaded.
func pluginDir(t *testing.T) string {
	t.Helper()
	if dir := os.Getenv("XSQ_PLUGIN_DIR"); dir != "" {
		return dir
	}
	lib := loadedLibrary(t)
	dir := filepath.Join(filepath.Dir(lib), "xsq", "plugins")
	if info, err := os.Stat(dir); err != nil || !info.IsDir() {
		t.Fatalf("%s (beside the libxsq loaded, %s) is not a folder: set XSQ_PLUGIN_DIR to the folder of the shipped plugins", dir, lib)
	}
	return dir
}

// exportedNames are the functions libxsq exports: XSQ_EXPORTED_SYMBOLS's lines, else the defined
// dynamic symbols of the library loaded.
func exportedNames(t *testing.T) []string {
	t.Helper()
	if path := os.Getenv("XSQ_EXPORTED_SYMBOLS"); path != "" {
		text, err := os.ReadFile(path)
		must(t, err)
		return strings.Fields(string(text))
	}
	lib := loadedLibrary(t)
	f, err := elf.Open(lib)
	if err != nil {
		t.Fatalf("%s: %v (set XSQ_EXPORTED_SYMBOLS to the source tree's tests/capi/exported_symbols.txt)", lib, err)
	}
	defer f.Close()
	symbols, err := f.DynamicSymbols()
	must(t, err)
	var names []string
	for _, s := range symbols {
		if s.Section != elf.SHN_UNDEF && s.Section != elf.SHN_ABS && elf.ST_BIND(s.Info) == elf.STB_GLOBAL {
			names = append(names, s.Name)
		}
	}
	if len(names) == 0 {
		t.Fatalf("%s defines no dynamic symbol", lib)
	}
	return names
}

// wantError checks that err is an *Error with the status and a message containing each part.
func wantError(t *testing.T, err error, status Status, parts ...string) *Error {
	t.Helper()
	var e *Error
	if !errors.As(err, &e) {
		t.Fatalf("want a %v error, got %v", status, err)
	}
	if e.Status != status {
		t.Fatalf("want status %v, got %v: %v", status, e.Status, e)
	}
	for _, p := range parts {
		if !strings.Contains(e.Message, p) {
			t.Fatalf("message %q does not name %q", e.Message, p)
		}
	}
	return e
}

func steps(t *testing.T, n int64) *Config {
	c, err := NewConfig()
	must(t, err)
	must(t, c.Set("train.steps", n))
	return c
}

// cgo checks every call against the real prototypes; this checks that each exported function is
// bound (or deliberately not, with the reason).
var unbound = map[string]string{
	"xsq_env_create_callbacks":       "called from the C shim xsq_go_env_create",
	"xsq_agent_train_resume":         "called from the C shim xsq_go_train_resume",
	"xsq_agent_train":                "TrainProgress covers it (xsq_agent_train_progress)",
	"xsq_agent_train_progress":       "called from the C shim xsq_go_train",
	"xsq_similarity_create_callback": "called from the C shim xsq_go_similarity_create",
	// The model's lists (1.1): not bound in Go yet.
	"xsq_env_start_distribution": "model readers added in 1.1, not bound yet",
	"xsq_env_outcomes":           "model readers added in 1.1, not bound yet",
	// Issue 32's additions, bound in C, Python and Rust's sys layer; not in Go yet.
	"xsq_env_create_callbacks_flags": "not bound in Go yet",
	"xsq_env_similarity_structure":   "not bound in Go yet",
	// The experimental tier (xsq/experimental.h) may change in any minor release: not bound yet.
	"xsq_experimental_first_stable_maximum": "experimental tier, not bound",
	"xsq_experimental_env_spec_parse":       "experimental tier, not bound",
	"xsq_experimental_env_spec_destroy":     "experimental tier, not bound",
	"xsq_experimental_env_spec_name":        "experimental tier, not bound",
	"xsq_experimental_env_spec_count":       "experimental tier, not bound",
	"xsq_experimental_env_spec_value":       "experimental tier, not bound",
	"xsq_experimental_env_create_spec":      "experimental tier, not bound",
}

func TestEveryExportedFunctionIsBoundOrListed(t *testing.T) {
	exported := exportedNames(t)
	var sources strings.Builder
	for _, f := range []string{"xsq.go", "callbacks.go"} {
		b, err := os.ReadFile(f)
		must(t, err)
		sources.Write(b)
	}
	used := map[string]bool{}
	for _, m := range regexp.MustCompile(`C\.(xsq_[a-z0-9_]+)\(`).FindAllStringSubmatch(sources.String(), -1) {
		used[m[1]] = true
	}
	for _, name := range exported {
		_, listed := unbound[name]
		if used[name] == listed {
			t.Errorf("%s: bound %v, listed as unbound %v", name, used[name], listed)
		}
		delete(unbound, name)
	}
	for name := range unbound {
		t.Errorf("%s is listed as unbound but not exported", name)
	}
}

func TestVersions(t *testing.T) {
	if LoadedABIVersion() != ABIVersion || Version() == "" || VersionNumber() <= 0 {
		t.Fatalf("ABI %d (binding %d), version %q", LoadedABIVersion(), ABIVersion, Version())
	}
	if UnknownKey.String() == "" || Status(999).String() != "unknown status" {
		t.Fatal(UnknownKey.String(), Status(999).String())
	}
}

func TestConfig(t *testing.T) {
	c, err := NewConfig()
	must(t, err)
	defer c.Close()
	must(t, c.Set("alpha", 0.25))
	must(t, c.Set("train.steps", 1234))
	must(t, c.Set("epsilon.schedule", "constant"))
	must(t, c.Set("train.eval_at_start", false))
	must(t, c.SetFromString("gamma", "0.5"))
	if v, err := c.Float64("alpha"); err != nil || v != 0.25 {
		t.Fatal(v, err)
	}
	if v, err := c.Int64("train.steps"); err != nil || v != 1234 {
		t.Fatal(v, err)
	}
	if v, err := c.String("epsilon.schedule"); err != nil || v != "constant" {
		t.Fatal(v, err)
	}
	if v, err := c.Bool("train.eval_at_start"); err != nil || v {
		t.Fatal(v, err)
	}
	wantError(t, c.Set("no.such.key", 1.0), UnknownKey, "no.such.key")
	wantError(t, c.Set("alpha", "fast"), WrongType, "alpha")
	wantError(t, c.Set("alpha", []int{1}), InvalidArgument, "alpha", "[]int")
	wantError(t, c.Set("al\x00pha", 1.0), InvalidArgument, "NUL byte at 2")
	keys, err := Keys()
	must(t, err)
	found := false
	for _, k := range keys {
		found = found || (k.Name == "alpha" && k.Type == "f64" && k.Doc != "")
	}
	if !found {
		t.Fatal("alpha is not in the schema")
	}
	c.Close()
	c.Close() // twice is fine
	wantError(t, c.Set("alpha", 0.5), NullArgument, "config")
}

func TestEnv(t *testing.T) {
	env, err := Scenario(1, nil)
	must(t, err)
	defer env.Close()
	states, err := env.NumStates()
	must(t, err)
	dim, err := env.StateDim()
	must(t, err)
	features, err := env.StateFeatures()
	must(t, err)
	if len(features) != states*dim {
		t.Fatal(len(features), states, dim)
	}
	short := make([]float64, len(features)-1)
	_, err = env.StateFeaturesInto(short)
	wantError(t, err, BufferTooSmall)
	exact := make([]float64, len(features))
	if n, err := env.StateFeaturesInto(exact); err != nil || n != len(features) || exact[len(exact)-1] != features[len(features)-1] {
		t.Fatal(n, err)
	}
	_, optimum, err := env.Solve(0.99)
	must(t, err)
	if optimum != 94 { // docs/gridworld.md: scenario 1 (map B) with 8 actions
		t.Fatal(optimum)
	}
	start, err := env.StartState()
	must(t, err)
	layout, err := env.Layout(start)
	must(t, err)
	if !strings.Contains(layout, "@") {
		t.Fatal(layout)
	}
	if rows, cols, err := env.GridSize(); err != nil || rows <= 0 || cols <= 0 {
		t.Fatal(rows, cols, err)
	}
	if r, c, err := env.StateCoords(start); err != nil {
		t.Fatal(err)
	} else if id, err := env.StateID(r, c); err != nil || id != start {
		t.Fatal(id, err)
	}
	_, err = env.StateID(-1, 0)
	wantError(t, err, OutOfRange)
	if m, err := env.MaxSteps(); err != nil || m != 200 {
		t.Fatal(m, err)
	}
	adim, err := env.ActionDim()
	must(t, err)
	if af, err := env.ActionFeatures(); err != nil || len(af) != 8*adim {
		t.Fatal(len(af), err)
	}
	_, err = env.Step(0)
	wantError(t, err, State)
	must(t, env.Seed(5))
	s, err := env.Reset()
	must(t, err)
	if s != start {
		t.Fatal(s, start)
	}
	if st, err := env.Step(0); err != nil || st.State < 0 || st.State >= states {
		t.Fatal(st, err)
	}
	_, err = Scenario(9, nil)
	wantError(t, err, OutOfRange, "scenario", "9")
	_, err = EnvFromMap("S.\n.X\n..G\n", nil)
	wantError(t, err, Parse, "line 2")
	_, err = EnvFromMapFile("/nonexistent/map.txt", nil)
	wantError(t, err, IO, "/nonexistent/map.txt")
	grid, err := NewEnv("grid", nil)
	must(t, err)
	mdp, err := grid.WriteMDP()
	must(t, err)
	again, err := EnvFromMDP(mdp, nil)
	must(t, err)
	n1, _ := grid.NumStates()
	n2, _ := again.NumStates()
	if n1 != n2 || len(EnvTypes()) == 0 {
		t.Fatal(n1, n2, EnvTypes())
	}
}

func TestTrainingCallbacks(t *testing.T) {
	env, err := Scenario(1, nil)
	must(t, err)
	agent, err := NewAgent("q", env, nil)
	must(t, err)
	var points []int64
	must(t, agent.Train(env, steps(t, 5000), func(step int64, _ float64) bool {
		points = append(points, step)
		return len(points) < 3
	}))
	if len(points) != 3 || points[2] != 1000 {
		t.Fatal(points)
	}
	if n, _ := agent.Steps(); n != 1000 {
		t.Fatal(n)
	}

	agent, err = NewAgent("q", env, nil)
	must(t, err)
	err = agent.TrainProgress(env, steps(t, 5000), nil, 100, func(step int64) bool { return step < 700 })
	wantError(t, err, Cancelled)
	if n, _ := agent.Steps(); n != 700 {
		t.Fatal(n)
	}
	wantError(t, agent.TrainProgress(env, nil, nil, 0, func(int64) bool { return true }), OutOfRange, "progress_every")

	agent, err = NewAgent("q", env, nil)
	must(t, err)
	func() {
		defer func() {
			if r := recover(); r != "stop at 500" {
				t.Fatalf("the callback's panic does not reach the caller: %v", r)
			}
		}()
		_ = agent.Train(env, steps(t, 5000), func(step int64, _ float64) bool {
			if step >= 500 {
				panic("stop at 500")
			}
			return true
		})
	}()
	if n, _ := agent.Steps(); n != 500 {
		t.Fatal(n)
	}
	_, err = NewAgent("no_such_algorithm", env, nil)
	wantError(t, err, UnknownName, "no_such_algorithm")
	if !strings.Contains(strings.Join(Algorithms(), ","), "xsq") {
		t.Fatal(Algorithms())
	}
}

func TestQTable(t *testing.T) {
	env, err := Scenario(1, nil)
	must(t, err)
	agent, err := NewAgent("q", env, nil)
	must(t, err)
	q, err := agent.QTable()
	must(t, err)
	for i := range q {
		q[i] = float64(i) * 0.5
	}
	must(t, agent.SetQTable(q))
	out := make([]float64, len(q))
	if n, err := agent.QTableInto(out); err != nil || n != len(q) || out[9] != 4.5 {
		t.Fatal(n, err, out[9])
	}
	_, err = agent.QTableInto(out[:3])
	wantError(t, err, BufferTooSmall)
	wantError(t, agent.SetQTable(q[:len(q)-1]), InvalidArgument, "len")
	if a, err := agent.ActGreedy(1); err != nil || a != 7 {
		t.Fatal(a, err)
	}
	if v, err := agent.QValue(1, 2); err != nil || v != q[10] {
		t.Fatal(v, err)
	}
	must(t, agent.Update(0, 1, 1.0, 2, false))
	must(t, agent.UpdateNext(0, 1, 1.0, 2, true, -1, false))
	wantError(t, agent.UpdateNext(0, 1, 1.0, 2, false, 99, false), OutOfRange, "next_action")
	if needs, err := agent.NeedsNextAction(); err != nil || needs {
		t.Fatal(needs, err)
	}
	if e, err := agent.Epsilon(); err != nil || e <= 0 || e > 1 {
		t.Fatal(e, err)
	}
	if s, err := agent.NumStates(); err != nil || s*8 != len(q) {
		t.Fatal(s, err)
	}
	if n, err := agent.NumActions(); err != nil || n != 8 {
		t.Fatal(n, err)
	}
	must(t, agent.Seed(3))
	if _, err := agent.Act(0); err != nil {
		t.Fatal(err)
	}
}

func TestRegistry(t *testing.T) {
	r, err := NewRegistry()
	must(t, err)
	defer r.Close()
	added, err := r.ScanFolder(pluginDir(t))
	must(t, err)
	loaded, err := r.Loaded()
	must(t, err)
	if added < 1 || !strings.Contains(loaded[0].Path, "libxsq_") {
		t.Fatal(added, loaded)
	}
	wantError(t, r.Load("/nonexistent/libxsq_none.so"), PluginNotLoadable, "/nonexistent/libxsq_none.so: cannot open")
	refused, err := r.Refused()
	must(t, err)
	if len(refused) != 1 || refused[0].Error.Status != PluginNotLoadable || !strings.HasPrefix(refused[0].Error.Message, refused[0].Path) {
		t.Fatal(refused)
	}
	_, err = r.Similarity("no_such_similarity", "")
	wantError(t, err, UnknownName, "inverse_distance")
	_, err = r.Similarity("gaussian", "sigma=1")
	wantError(t, err, PluginCreate, "sigma")
	f, err := r.Similarity("gaussian", "")
	must(t, err)
	r.Close() // the instance keeps its library loaded
	defer f.Close()
	if name, err := f.Name(); err != nil || name != "gaussian" {
		t.Fatal(name, err)
	}
	p := Pair{[]float64{0, 0}, []float64{1}}
	out := make([]float64, 2)
	must(t, f.Evaluate(p, []Pair{p, {[]float64{0.3, 0.4}, []float64{1}}}, out))
	if out[0] != 1 || out[1] <= 0 || out[1] >= 1 {
		t.Fatal(out)
	}
	wantError(t, f.Evaluate(p, []Pair{p}, out), InvalidArgument, "batch of 1")
	must(t, f.Evaluate(p, nil, nil))
	env, err := Scenario(1, nil)
	must(t, err)
	must(t, f.CheckEnv(env, 50, 1))
	_, _, err = f.Radius(0)
	wantError(t, err, OutOfRange)
	if _, ok, err := f.JaccardBound(0.5); err != nil || ok {
		t.Fatal("gaussian declares no Jaccard bound", ok, err)
	}
	_, _, err = f.JaccardBound(0)
	wantError(t, err, OutOfRange)
	feats := []float64{0, 0, 1, 1}
	must(t, f.Check(feats, 2, 2, []float64{1}, 1, 1, 20, 1))
	wantError(t, f.Check(feats, 3, 2, nil, 0, 0, 20, 1), InvalidArgument, "4 state features")
	if path, err := SearchPath(); err != nil || !strings.Contains(path, "/") {
		t.Fatal(path, err)
	}
	r2, err := NewRegistry()
	must(t, err)
	defer r2.Close()
	if _, err := r2.Scan(); err != nil {
		t.Fatal(err)
	}
	js, err := r2.Similarity("jaccard", "parts=state")
	must(t, err)
	defer js.Close()
	if j, ok, err := js.JaccardBound(0.5); err != nil || !ok || j != 0.5-1e-9 {
		t.Fatal(j, ok, err)
	}
	d, err := DefaultRegistry()
	must(t, err)
	d.Close() // borrowed: the process-wide registry stays
	if _, err := d.Loaded(); err != nil {
		t.Fatal(err)
	}
}

func TestSimilarityFromFunc(t *testing.T) {
	var calls int64
	near := func(p Pair, batch []Pair, out []float64) error {
		atomic.AddInt64(&calls, 1)
		for i, q := range batch {
			d := 0.0
			for k := range p.State {
				if x := p.State[k] - q.State[k]; x > 0 {
					d += x
				} else {
					d -= x
				}
			}
			out[i] = 1 / (1 + d)
		}
		return nil
	}
	f, err := SimilarityFromFunc("near", near, func(delta float64) (float64, bool, error) { return (1 - delta) / delta, true, nil })
	must(t, err)
	if r, ok, err := f.Radius(0.5); err != nil || !ok || r != 1+2e-9 {
		t.Fatal(r, ok, err)
	}
	x, y, m := []float64{0}, []float64{1}, []float64{0}
	out := make([]float64, 2)
	must(t, f.Evaluate(Pair{x, m}, []Pair{{x, m}, {y, m}}, out))
	if out[0] != 1 || out[1] != 0.5 {
		t.Fatal(out)
	}
	env, err := Scenario(1, nil)
	must(t, err)
	must(t, f.CheckEnv(env, 100, 2))
	agent, err := NewAgentWithSimilarity("xsq", env, nil, f)
	must(t, err)
	f.Close() // the agent shares the instance
	before := atomic.LoadInt64(&calls)
	must(t, agent.Train(env, steps(t, 1000), nil))
	if n, _ := agent.Steps(); n != 1000 || atomic.LoadInt64(&calls) == before {
		t.Fatal(n, calls, before)
	}
	agent.Close()

	bad, err := SimilarityFromFunc("out_of_range", func(_ Pair, _ []Pair, out []float64) error {
		out[0] = 2
		return nil
	}, nil)
	must(t, err)
	wantError(t, bad.Evaluate(Pair{x, m}, []Pair{{y, m}}, out[:1]), Numeric, "out_of_range")
	failing, err := SimilarityFromFunc("", func(Pair, []Pair, []float64) error { return errors.New("no features here") }, nil)
	must(t, err)
	if name, _ := failing.Name(); name != "callback" {
		t.Fatal(name)
	}
	wantError(t, failing.Evaluate(Pair{x, m}, []Pair{{y, m}}, out[:1]), Callback, "no features here")
	panicking, err := SimilarityFromFunc("p", func(Pair, []Pair, []float64) error { panic("boom") }, nil)
	must(t, err)
	wantError(t, panicking.Evaluate(Pair{x, m}, []Pair{{y, m}}, out[:1]), Callback, "panicked: boom")
	_, err = SimilarityFromFunc(strings.Repeat("x", 65), near, nil)
	wantError(t, err, InvalidArgument)
}

// corridor is EnvFromFuncs' test world: states 0 .. n-1 in a row, action 0 left, 1 right;
// entering n-1 gives +10 and terminates, every other step -1. It records the draws it is given.
type corridor struct {
	n       int
	draws   []uint64
	steps   int
	broken  error // returned by step when set
	panicAt int   // step panics on its call number panicAt (0: never)
}

func (c *corridor) env(t *testing.T) *Env {
	t.Helper()
	xs := make([][]float64, c.n)
	for i := range xs {
		xs[i] = []float64{float64(i)}
	}
	e, err := EnvFromFuncs(xs, [][]float64{{-1}, {1}}, 20, func(random uint64) (int, error) {
		c.draws = append(c.draws, random)
		return 0, nil
	}, func(s, a int, random uint64) (int, float64, bool, error) {
		c.steps++
		if c.steps == c.panicAt {
			panic(fmt.Sprint("flood at step ", c.steps))
		}
		if c.broken != nil {
			return 0, 0, false, c.broken
		}
		next := s - 1
		if a == 1 {
			next = s + 1
		}
		if next < 0 {
			next = 0
		}
		if next == c.n-1 {
			return next, 10, true, nil
		}
		return next, -1, false, nil
	})
	must(t, err)
	return e
}

func TestEnvFromFuncs(t *testing.T) {
	c := &corridor{n: 5}
	env := c.env(t)
	if n, _ := env.NumStates(); n != 5 {
		t.Fatal(n)
	}
	if d, _ := env.StateDim(); d != 1 {
		t.Fatal(d)
	}
	if m, _ := env.MaxSteps(); m != 20 {
		t.Fatal(m)
	}
	if f, _ := env.StateFeatures(); len(f) != 5 || f[3] != 3 {
		t.Fatal(f)
	}
	if f, _ := env.ActionFeatures(); len(f) != 2 || f[0] != -1 || f[1] != 1 {
		t.Fatal(f)
	}
	// Step by step: the Go dynamics, with libxsq's truncation.
	must(t, env.Seed(3))
	if s, err := env.Reset(); err != nil || s != 0 {
		t.Fatal(s, err)
	}
	for i := 0; i < 3; i++ {
		st, err := env.Step(1)
		must(t, err)
		if st.State != i+1 || st.Reward != -1 || st.Terminated || st.Truncated {
			t.Fatal(i, st)
		}
	}
	if st, err := env.Step(1); err != nil || st != (Step{4, 10, true, false}) {
		t.Fatal(st, err)
	}
	// The draws come from the seeded stream: the same seed gives the same ones.
	must(t, env.Seed(3))
	_, err := env.Reset()
	must(t, err)
	if len(c.draws) != 2 || c.draws[0] != c.draws[1] {
		t.Fatal(c.draws)
	}
	// An agent learns the corridor, the same table for the same seed.
	cfg, err := NewConfig()
	must(t, err)
	must(t, cfg.Set("epsilon.schedule", "constant"))
	must(t, cfg.Set("epsilon.start", 0.3))
	var tables [2][]float64
	for rep := range tables {
		agent, err := NewAgent("q", env, cfg)
		must(t, err)
		before := c.steps
		must(t, agent.Train(env, steps(t, 3000), nil))
		if c.steps-before < 3000 {
			t.Fatal("the training ran", c.steps-before, "Go steps")
		}
		for s := 0; s < 4; s++ {
			if a, _ := agent.ActGreedy(s); a != 1 {
				t.Fatal("state", s, "greedy action", a)
			}
		}
		if r, err := agent.Evaluate(env, 3, 0); err != nil || r != 10-3 {
			t.Fatal(r, err)
		}
		tables[rep], err = agent.QTable()
		must(t, err)
		agent.Close()
	}
	if fmt.Sprint(tables[0]) != fmt.Sprint(tables[1]) {
		t.Fatal(tables)
	}

	// Errors and panics of the functions fail the call that ran them, with their message.
	c.broken = errors.New("the corridor is flooded")
	_, err = env.Reset()
	must(t, err)
	_, err = env.Step(1)
	wantError(t, err, Callback, "step callback returned 1 for state 0, action 1", "the corridor is flooded")
	agent, err := NewAgent("q", env, nil)
	must(t, err)
	wantError(t, agent.Train(env, steps(t, 100), nil), Callback, "the corridor is flooded")
	env.Close()
	env.Close()
	_, err = env.Reset()
	wantError(t, err, NullArgument)
	// The agent keeps no pointer to the closed environment: it still acts.
	if _, err := agent.Act(0); err != nil {
		t.Fatal(err)
	}
	agent.Close()

	xs, ms := [][]float64{{0}, {1}}, [][]float64{{0}}
	stay := func(s, a int, r uint64) (int, float64, bool, error) { return s, -1, false, nil }
	// A panic stops the call into libxsq and is raised again once libxsq has returned.
	wantPanic := func(want interface{}, f func()) {
		t.Helper()
		defer func() {
			if r := recover(); r != want {
				t.Fatalf("panic %v, want %v", r, want)
			}
		}()
		f()
	}
	panicking, err := EnvFromFuncs(xs, ms, 5, func(uint64) (int, error) { panic("no start") }, stay)
	must(t, err)
	wantPanic("no start", func() { _, _ = panicking.Reset() })
	wantPanic("no start", func() { _, _ = panicking.Reset() })
	c = &corridor{n: 5}
	flooding := c.env(t)
	defer flooding.Close()
	learner, err := NewAgent("q", flooding, nil)
	must(t, err)
	defer learner.Close()
	must(t, learner.Train(flooding, steps(t, 50), nil))
	noEval := steps(t, 100)
	must(t, noEval.Set("train.eval_every", int64(0)))
	c.panicAt = c.steps + 10
	wantPanic(fmt.Sprint("flood at step ", c.panicAt), func() { _ = learner.Train(flooding, noEval, nil) })
	if n, _ := learner.Steps(); n != 50+9 { // the agent learned from the nine steps before
		t.Fatal(n)
	}
	c.panicAt = c.steps + 1
	wantPanic(fmt.Sprint("flood at step ", c.panicAt), func() { _, _ = learner.Evaluate(flooding, 1, 0) })
	// Nothing stale is left: the environment and the agent go on.
	if r, err := learner.Evaluate(flooding, 1, 0); err != nil || r > 10 {
		t.Fatal(r, err)
	}
	must(t, learner.Train(flooding, noEval, nil))
	if n, _ := learner.Steps(); n != 50+9+100 {
		t.Fatal(n)
	}
	for _, start := range []int{2, -1, 1 << 40} {
		bad, err := EnvFromFuncs(xs, ms, 5, func(uint64) (int, error) { return start, nil }, stay)
		must(t, err)
		_, err = bad.Reset()
		wantError(t, err, Callback, fmt.Sprint(start))
	}
	wrongNext, err := EnvFromFuncs(xs, ms, 5, func(uint64) (int, error) { return 0, nil },
		func(int, int, uint64) (int, float64, bool, error) { return 7, 0, false, nil })
	must(t, err)
	_, err = wrongNext.Reset()
	must(t, err)
	_, err = wrongNext.Step(0)
	wantError(t, err, Callback, "next state 7, outside [0, 2)")

	// What EnvFromFuncs itself refuses, naming it.
	start := func(uint64) (int, error) { return 0, nil }
	_, err = EnvFromFuncs(xs, ms, 5, nil, stay)
	wantError(t, err, NullArgument, "reset and step")
	_, err = EnvFromFuncs(xs, ms, 5, start, nil)
	wantError(t, err, NullArgument, "reset and step")
	_, err = EnvFromFuncs([][]float64{{0, 1}, {2}}, ms, 5, start, stay)
	wantError(t, err, InvalidArgument, "stateFeatures row 1 has 1 values, row 0 has 2")
	_, err = EnvFromFuncs(xs, [][]float64{{0}, {}}, 5, start, stay)
	wantError(t, err, InvalidArgument, "actionFeatures row 1")
	_, err = EnvFromFuncs(xs, ms, -1, start, stay)
	wantError(t, err, OutOfRange, "maxSteps -1")
	_, err = EnvFromFuncs(nil, ms, 5, start, stay)
	wantError(t, err, OutOfRange, "num_states")
	_, err = EnvFromFuncs(xs, nil, 5, start, stay)
	wantError(t, err, OutOfRange, "num_actions")
	_, err = EnvFromFuncs([][]float64{{math.NaN()}, {1}}, ms, 5, start, stay)
	wantError(t, err, Numeric, "state_features")
	// Features of length 0 are allowed.
	bare, err := EnvFromFuncs([][]float64{{}, {}}, [][]float64{{}}, 5, start, stay)
	must(t, err)
	if d, _ := bare.StateDim(); d != 0 {
		t.Fatal(d)
	}
	bare.Close()
}

// point is one evaluation of a training curve.
type point struct {
	step int64
	mean float64
}

func TestCheckpointsAndResume(t *testing.T) {
	env, err := Scenario(1, nil)
	must(t, err)
	defer env.Close()
	if v, ok, err := env.FailureReturn(); err != nil || !ok || v != -200 {
		t.Fatal(v, ok, err)
	}
	record := func(curve *[]point) func(int64, float64) bool {
		return func(step int64, mean float64) bool {
			*curve = append(*curve, point{step, mean})
			return true
		}
	}
	// The reference: one run of 5000 steps.
	whole, err := NewAgent("xsq", env, nil)
	must(t, err)
	defer whole.Close()
	var wholeCurve []point
	must(t, whole.Train(env, steps(t, 5000), record(&wholeCurve)))
	want, err := whole.QTable()
	must(t, err)

	// 3000 steps, a checkpoint, and 2000 more steps of the loaded agent: the same table, and the
	// evaluations after step 3000.
	first, err := NewAgent("xsq", env, nil)
	must(t, err)
	defer first.Close()
	var curve []point
	must(t, first.Train(env, steps(t, 3000), record(&curve)))
	path := t.TempDir() + "/xsq.ckpt"
	must(t, first.Save(path))
	loaded, err := LoadAgent(path, env)
	must(t, err)
	defer loaded.Close()
	if name, err := loaded.Algorithm(); err != nil || name != "xsq" {
		t.Fatal(name, err)
	}
	if n, _ := loaded.Steps(); n != 3000 {
		t.Fatal(n)
	}
	var rest []point
	must(t, loaded.Resume(env, 2000, record(&rest)))
	got, err := loaded.QTable()
	must(t, err)
	if fmt.Sprint(got) != fmt.Sprint(want) {
		t.Fatal("Train(3000), Save, LoadAgent, Resume(2000) differs from Train(5000)")
	}
	if fmt.Sprint(append(curve, rest...)) != fmt.Sprint(wholeCurve) || rest[0].step != 3500 {
		t.Fatal(curve, rest, wholeCurve)
	}
	// Resume on the agent itself, with progress reports counting the whole run.
	var progress []int64
	must(t, first.ResumeProgress(env, 2000, nil, 1000, func(step int64) bool {
		progress = append(progress, step)
		return true
	}))
	if got, _ := first.QTable(); fmt.Sprint(got) != fmt.Sprint(want) || fmt.Sprint(progress) != "[4000 5000]" {
		t.Fatal(progress)
	}

	// What fails, naming what.
	fresh, err := NewAgent("q", env, nil)
	must(t, err)
	defer fresh.Close()
	wantError(t, fresh.Resume(env, 10, nil), State)
	missing := t.TempDir() + "/none.ckpt"
	_, err = LoadAgent(missing, env)
	wantError(t, err, IO, missing)
	junk := t.TempDir() + "/junk.ckpt"
	must(t, os.WriteFile(junk, []byte("not a checkpoint"), 0o600))
	_, err = LoadAgent(junk, env)
	wantError(t, err, Parse, junk)
	other, err := Scenario(2, nil)
	must(t, err)
	defer other.Close()
	_, err = LoadAgent(path, other)
	wantError(t, err, InvalidArgument)
	wantError(t, loaded.Resume(other, 10, nil), InvalidArgument)
	wantError(t, first.Save(missing+"/no/such/folder/x.ckpt"), IO, "no/such/folder")
	wantError(t, first.Save("a\x00b"), InvalidArgument, "path")

	// Through a registry, and with a similarity instance of the saved one's name.
	r, err := NewRegistry()
	must(t, err)
	defer r.Close()
	_, err = r.ScanFolder(pluginDir(t))
	must(t, err)
	viaRegistry, err := LoadAgentWithRegistry(path, env, r)
	must(t, err)
	must(t, viaRegistry.Resume(env, 2000, nil))
	if got, _ := viaRegistry.QTable(); fmt.Sprint(got) != fmt.Sprint(want) {
		t.Fatal("LoadAgentWithRegistry")
	}
	viaRegistry.Close()
	empty, err := NewRegistry()
	must(t, err)
	defer empty.Close()
	_, err = LoadAgentWithRegistry(path, env, empty)
	wantError(t, err, UnknownName)
	f, err := r.Similarity("inverse_distance", "")
	must(t, err)
	defer f.Close()
	own, err := NewAgentWithSimilarity("xsq", env, nil, f)
	must(t, err)
	defer own.Close()
	must(t, own.Train(env, steps(t, 1000), nil))
	ownPath := t.TempDir() + "/own.ckpt"
	must(t, own.Save(ownPath))
	back, err := LoadAgentWithSimilarity(ownPath, env, f)
	must(t, err)
	defer back.Close()
	must(t, back.Resume(env, 500, nil))
	must(t, own.Resume(env, 500, nil))
	a, _ := own.QTable()
	b, _ := back.QTable()
	if fmt.Sprint(a) != fmt.Sprint(b) {
		t.Fatal("LoadAgentWithSimilarity")
	}
	g, err := r.Similarity("gaussian", "")
	must(t, err)
	defer g.Close()
	_, err = LoadAgentWithSimilarity(ownPath, env, g)
	wantError(t, err, InvalidArgument, "gaussian")
}

func TestGoroutinesTrainAsTheyDoAlone(t *testing.T) {
	run := func(seed int64) []float64 {
		env, err := Scenario(2, nil)
		must(t, err)
		defer env.Close()
		agent, err := NewAgent("q", env, nil)
		must(t, err)
		defer agent.Close()
		o := steps(t, 3000)
		defer o.Close()
		must(t, o.Set("train.seed", seed))
		must(t, agent.Train(env, o, nil))
		q, err := agent.QTable()
		must(t, err)
		return q
	}
	alone := [][]float64{run(0), run(1)}
	together := make([][]float64, 2)
	var wg sync.WaitGroup
	for i := range together {
		wg.Add(1)
		go func(i int) {
			defer wg.Done()
			together[i] = run(int64(i))
		}(i)
	}
	wg.Wait()
	for i := range alone {
		for k := range alone[i] {
			if alone[i][k] != together[i][k] {
				t.Fatalf("seed %d, value %d: %v alone, %v on a goroutine", i, k, alone[i][k], together[i][k])
			}
		}
	}
	// Errors read on the thread of their call, with goroutines moving between threads.
	var wrong int64
	var wg2 sync.WaitGroup
	for g := 0; g < 8; g++ {
		wg2.Add(1)
		go func(g int) {
			defer wg2.Done()
			c, err := NewConfig()
			must(t, err)
			defer c.Close()
			key := fmt.Sprintf("no.such.key%d.z", g)
			for i := 0; i < 200; i++ {
				if err := c.Set(key, 1.0); err == nil || !strings.Contains(err.Error(), key) {
					atomic.AddInt64(&wrong, 1)
				}
				runtime.Gosched()
			}
		}(g)
	}
	wg2.Wait()
	if wrong != 0 {
		t.Fatalf("%d errors carried another goroutine's message", wrong)
	}
}

func TestEnvStepReportsTruncation(t *testing.T) {
	// The corridor's limit is 20 steps: walking into the wall 20 times never terminates, and
	// the 20th step is a truncation, reported as truncated and not as terminated.
	env := (&corridor{n: 5}).env(t)
	defer env.Close()
	must(t, env.Seed(0))
	_, err := env.Reset()
	must(t, err)
	for i := 1; i <= 20; i++ {
		st, err := env.Step(0)
		must(t, err)
		if st.State != 0 || st.Reward != -1 || st.Terminated || st.Truncated != (i == 20) {
			t.Fatal(i, st)
		}
	}
}

// Evaluate is refused up front on an environment of another shape, as Train is, naming both.
func TestEvaluateRefusesAnotherShape(t *testing.T) {
	small, err := Scenario(1, nil)
	must(t, err)
	big, err := Scenario(3, nil)
	must(t, err)
	agent, err := NewAgent("q", big, nil)
	must(t, err)
	_, err = agent.Evaluate(small, 3, 0)
	wantError(t, err, InvalidArgument, "xsq_agent_evaluate", "351 x 8", "39 states and 8 actions")
}

func TestModelReadersAndCatastrophes(t *testing.T) {
	cliff, err := NewEnv("cliffwalking", nil)
	must(t, err)
	defer cliff.Close()
	if has, err := cliff.HasModel(); err != nil || !has {
		t.Fatal(has, err)
	}
	if term, err := cliff.IsTerminal(47); err != nil || !term { // the goal
		t.Fatal(term, err)
	}
	if term, err := cliff.IsTerminal(36); err != nil || term { // the start
		t.Fatal(term, err)
	}
	_, err = cliff.IsTerminal(48)
	wantError(t, err, OutOfRange)
	if v, err := cliff.FiniteHorizonValue(200); err != nil || v != -13 {
		t.Fatal(v, err)
	}
	// From the start, right (action 1) is the cliff: -100, back to the start, a catastrophe;
	// up (action 0) is not.
	if s, err := cliff.Reset(); err != nil || s != 36 {
		t.Fatal(s, err)
	}
	if st, cat, err := cliff.StepCatastrophe(1); err != nil || !cat || st != (Step{State: 36, Reward: -100}) {
		t.Fatal(st, cat, err)
	}
	if st, cat, err := cliff.StepCatastrophe(0); err != nil || cat || st.State != 24 || st.Reward != -1 {
		t.Fatal(st, cat, err)
	}
	agent, err := NewAgent("q", cliff, nil)
	must(t, err)
	defer agent.Close()
	if n, err := agent.TrainCatastrophes(); err != nil || n != 0 {
		t.Fatal(n, err)
	}
	opts := steps(t, 2000)
	defer opts.Close()
	must(t, opts.Set("train.eval_every", int64(0)))
	must(t, agent.Train(cliff, opts, nil))
	if n, err := agent.TrainCatastrophes(); err != nil || n <= 0 || n >= 2000 {
		t.Fatal(n, err)
	}
	// Without a model: HasModel is false and the readers say so.
	c := &corridor{n: 5}
	env := c.env(t)
	defer env.Close()
	if has, err := env.HasModel(); err != nil || has {
		t.Fatal(has, err)
	}
	_, err = env.IsTerminal(0)
	wantError(t, err, InvalidArgument)
	_, err = env.FiniteHorizonValue(10)
	wantError(t, err, InvalidArgument)
}
