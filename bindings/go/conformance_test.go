package xsq

// The Go driver of the conformance suite (tests/conformance/README.md): runs every scenario of
// tests/conformance/scenarios.txt (or $XSQ_CONFORMANCE) through this package and compares each
// result with the expected one. Run by ctest as conformance.go.

import (
	"bufio"
	"errors"
	"fmt"
	"math"
	"os"
	"path/filepath"
	"regexp"
	"strconv"
	"strings"
	"testing"
)

var conformanceStatusNames = []string{"OK", "NULL_ARGUMENT", "INVALID_ARGUMENT", "OUT_OF_RANGE",
	"UNKNOWN_KEY", "WRONG_TYPE", "PARSE", "IO", "BUFFER_TOO_SMALL", "CALLBACK", "NUMERIC",
	"UNKNOWN_NAME", "OUT_OF_MEMORY", "INTERNAL", "PLUGIN_NOT_LOADABLE", "PLUGIN_NO_ENTRY",
	"PLUGIN_ABI_MISMATCH", "PLUGIN_STRUCT_SIZE", "PLUGIN_MISSING_FUNCTION", "PLUGIN_INVALID_NAME",
	"PLUGIN_DUPLICATE", "PLUGIN_CREATE", "PLUGIN_CONTRACT", "STATE", "CANCELLED"}

var conformanceInteger = regexp.MustCompile(`^[+-]?[0-9]+$`)

// conformanceConfig makes a Config of KEY=VALUE tokens, typed by spelling: true/false a bool, an
// integer an int64 (above the int64 range: its two's-complement bits), another number a float64,
// anything else a string.
func conformanceConfig(tokens []string) (*Config, error) {
	c, err := NewConfig()
	if err != nil {
		return nil, err
	}
	for _, t := range tokens {
		kv := strings.SplitN(t, "=", 2)
		if len(kv) != 2 {
			return nil, fmt.Errorf("not KEY=VALUE: %q", t)
		}
		k, v := kv[0], kv[1]
		var value interface{} = v
		if v == "true" || v == "false" {
			value = v == "true"
		} else if conformanceInteger.MatchString(v) {
			if strings.HasPrefix(v, "-") {
				i, _ := strconv.ParseInt(v, 10, 64)
				value = i
			} else {
				u, _ := strconv.ParseUint(v, 10, 64)
				value = int64(u)
			}
		} else if f, err := strconv.ParseFloat(v, 64); err == nil {
			value = f
		}
		if err := c.Set(k, value); err != nil {
			return nil, err
		}
	}
	return c, nil
}

func conformanceNumber(x float64) string { return strconv.FormatFloat(x, 'g', -1, 64) }

func conformanceBool(b bool) string {
	if b {
		return "1"
	}
	return "0"
}

type conformanceWorld struct {
	env   *Env
	agent *Agent
	state int
	ckpt  string
	base  string // the description's folder, for relative paths
}

func (w *conformanceWorld) close() {
	if w.agent != nil {
		w.agent.Close()
	}
	if w.env != nil {
		w.env.Close()
	}
	w.agent, w.env, w.state = nil, nil, 0
}

// corridor is README.md's corridor: a draw that is a multiple of 5 leaves the state as it is.
func conformanceCorridor(n, maxSteps int) (*Env, error) {
	xs := make([][]float64, n)
	for i := range xs {
		xs[i] = []float64{float64(i)}
	}
	return EnvFromFuncs(xs, [][]float64{{-1}, {1}}, maxSteps, func(uint64) (int, error) { return 0, nil },
		func(s, a int, random uint64) (int, float64, bool, error) {
			t := s
			if random%5 != 0 {
				if a == 1 {
					t = s + 1
				} else if s > 0 {
					t = s - 1
				}
			}
			if t == n-1 {
				return t, 10, true, nil
			}
			return t, -1, false, nil
		})
}

func atoi(s string) int {
	i, err := strconv.Atoi(s)
	if err != nil {
		panic(err)
	}
	return i
}

func (w *conformanceWorld) step(a int) (Step, error) {
	st, err := w.env.Step(a)
	if err == nil {
		w.state = st.State
	}
	return st, err
}

// run runs command c with arguments t and returns its result tokens.
func (w *conformanceWorld) run(c string, t []string) ([]string, error) {
	switch c {
	case "env", "corridor":
		w.close()
		var err error
		if c == "corridor" {
			w.env, err = conformanceCorridor(atoi(t[0]), atoi(t[1]))
		} else {
			var cfg *Config
			if cfg, err = conformanceConfig(t[1:]); err == nil {
				defer cfg.Close()
				w.env, err = NewEnv(t[0], cfg)
			}
		}
		return nil, err
	case "reset":
		if len(t) == 1 {
			seed, err := strconv.ParseUint(t[0], 10, 64)
			if err != nil {
				return nil, err
			}
			if err := w.env.Seed(seed); err != nil {
				return nil, err
			}
		}
		s, err := w.env.Reset()
		w.state = s
		return []string{strconv.Itoa(s)}, err
	case "step":
		st, err := w.step(atoi(t[0]))
		return []string{strconv.Itoa(st.State), conformanceNumber(st.Reward), conformanceBool(st.Terminated),
			conformanceBool(st.Truncated)}, err
	case "walk", "episode":
		ret, n := 0.0, 0
		var st Step
		for !st.Terminated && !st.Truncated {
			var a int
			var err error
			if c == "walk" {
				a = atoi(t[0])
			} else if a, err = w.agent.Act(w.state); err != nil {
				return nil, err
			}
			if st, err = w.step(a); err != nil {
				return nil, err
			}
			ret += st.Reward
			n++
		}
		return []string{strconv.Itoa(n), strconv.Itoa(w.state), conformanceNumber(ret),
			conformanceBool(st.Terminated), conformanceBool(st.Truncated)}, nil
	case "agent":
		if w.agent != nil {
			w.agent.Close()
			w.agent = nil
		}
		cfg, err := conformanceConfig(t[1:])
		if err != nil {
			return nil, err
		}
		defer cfg.Close()
		w.agent, err = NewAgent(t[0], w.env, cfg)
		return nil, err
	case "agent_seed":
		seed, err := strconv.ParseUint(t[0], 10, 64)
		if err != nil {
			return nil, err
		}
		return nil, w.agent.Seed(seed)
	case "act":
		var out []string
		for i := 0; i < atoi(t[1]); i++ {
			a, err := w.agent.Act(atoi(t[0]))
			if err != nil {
				return nil, err
			}
			out = append(out, strconv.Itoa(a))
		}
		return out, nil
	case "update", "update_next":
		r, err := strconv.ParseFloat(t[2], 64)
		if err != nil {
			return nil, err
		}
		if c == "update" {
			return nil, w.agent.Update(atoi(t[0]), atoi(t[1]), r, atoi(t[3]), t[4] != "0")
		}
		return nil, w.agent.UpdateNext(atoi(t[0]), atoi(t[1]), r, atoi(t[3]), t[4] != "0", atoi(t[5]), t[6] != "0")
	case "q":
		v, err := w.agent.QValue(atoi(t[0]), atoi(t[1]))
		return []string{conformanceNumber(v)}, err
	case "qsum":
		q, err := w.agent.QTable()
		if err != nil {
			return nil, err
		}
		h := uint64(0xcbf29ce484222325)
		for _, v := range q {
			bits := math.Float64bits(v)
			for b := 0; b < 8; b++ {
				h = (h ^ (bits >> (8 * b) & 0xff)) * 0x100000001b3
			}
		}
		return []string{fmt.Sprintf("%016x", h)}, nil
	case "train":
		cfg, err := conformanceConfig(t)
		if err != nil {
			return nil, err
		}
		defer cfg.Close()
		var out []string
		err = w.agent.Train(w.env, cfg, func(step int64, mean float64) bool {
			out = append(out, fmt.Sprintf("%d:%s", step, conformanceNumber(mean)))
			return true // go on
		})
		return out, err
	case "save_load", "load":
		path := w.ckpt
		if c == "load" {
			path = t[0]
			if !filepath.IsAbs(path) {
				path = filepath.Join(w.base, path)
			}
		} else {
			defer os.Remove(path)
			if err := w.agent.Save(path); err != nil {
				return nil, err
			}
		}
		back, err := LoadAgent(path, w.env)
		if err != nil {
			return nil, err
		}
		if w.agent != nil {
			w.agent.Close()
		}
		w.agent = back
		return nil, nil
	}
	return nil, fmt.Errorf("unknown command %q", c)
}

// conformanceSame: token by token, the same text or the same numbers (step:mean part by part).
func conformanceSame(expected, actual []string) bool {
	if len(expected) != len(actual) {
		return false
	}
	for i := range expected {
		if expected[i] == actual[i] {
			continue
		}
		e, a := strings.Split(expected[i], ":"), strings.Split(actual[i], ":")
		if len(e) != len(a) {
			return false
		}
		for j := range e {
			x, err1 := strconv.ParseFloat(e[j], 64)
			y, err2 := strconv.ParseFloat(a[j], 64)
			if err1 != nil || err2 != nil || x != y {
				return false
			}
		}
	}
	return true
}

func TestConformance(t *testing.T) {
	path := os.Getenv("XSQ_CONFORMANCE")
	if path == "" {
		path = filepath.Join("..", "..", "tests", "conformance", "scenarios.txt")
		if _, err := os.Stat(path); err != nil {
			// A copy of bindings/go outside the source tree: the scenarios are not beside it.
			t.Skipf("%s: %v (set XSQ_CONFORMANCE to the source tree's tests/conformance/scenarios.txt)", path, err)
		}
	}
	f, err := os.Open(path)
	must(t, err)
	defer f.Close()
	w := &conformanceWorld{ckpt: filepath.Join(t.TempDir(), "agent.ckpt"), base: filepath.Dir(path)}
	defer w.close()
	scenario, scenarios, commands, failures := "(none)", 0, 0, 0
	in := bufio.NewScanner(f)
	for lineno := 1; in.Scan(); lineno++ {
		line := strings.TrimSpace(in.Text())
		if line == "" || strings.HasPrefix(line, "#") {
			continue
		}
		if strings.HasPrefix(line, "scenario ") {
			w.close()
			scenario = strings.TrimPrefix(line, "scenario ")
			scenarios++
			continue
		}
		command, expected, ok := strings.Cut(line, "=>")
		if !ok {
			t.Fatalf("%s:%d: no '=>'", path, lineno)
		}
		tokens := strings.Fields(command)
		result, err := w.run(tokens[0], tokens[1:])
		var xe *Error
		if errors.As(err, &xe) {
			result = []string{"!" + conformanceStatusNames[xe.Status]}
		} else if err != nil {
			t.Fatalf("%s:%d: %v", path, lineno, err)
		} else if len(result) == 0 {
			result = []string{"ok"}
		}
		commands++
		if !conformanceSame(strings.Fields(expected), result) {
			failures++
			t.Errorf("%s:%d: scenario %s: %s\n  expected: %s\n  got:      %s", path, lineno, scenario,
				strings.TrimSpace(command), strings.TrimSpace(expected), strings.Join(result, " "))
		}
	}
	must(t, in.Err())
	fmt.Printf("Go driver: %d scenarios, %d commands, %d mismatches\n", scenarios, commands, failures)
}
