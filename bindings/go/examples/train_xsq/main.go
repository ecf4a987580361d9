// Command train_xsq trains XSQ-Learning on built-in scenario 3 and prints every number exactly, as
// examples/train_xsq.c does: the learning curve, the final greedy return and a checksum of the
// Q-table, each double as its IEEE-754 bits in hex with a readable decimal beside it. ctest checks
// that the lines equal the C program's bit for bit.
//
//	train_xsq [seed] [steps]
package main

import (
	"fmt"
	"math"
	"os"
	"strconv"

	xsq "github.com/libxsq/libxsq/bindings/go"
)

func fnv1a64(values []float64) uint64 {
	h := uint64(0xcbf29ce484222325)
	for _, v := range values {
		bits := math.Float64bits(v)
		for b := 0; b < 8; b++ {
			h ^= (bits >> (8 * b)) & 0xff
			h *= 0x100000001b3
		}
	}
	return h
}

func run(seed uint64, steps int64) error {
	env, err := xsq.Scenario(3, nil)
	if err != nil {
		return err
	}
	defer env.Close()
	agent, err := xsq.NewAgent("xsq", env, nil) // defaults: the paper's XSQ settings
	if err != nil {
		return err
	}
	defer agent.Close()
	options, err := xsq.NewConfig()
	if err != nil {
		return err
	}
	defer options.Close()
	if err := options.Set("train.steps", steps); err != nil {
		return err
	}
	if err := options.Set("train.seed", int64(seed)); err != nil {
		return err
	}
	states, err := env.NumStates()
	if err != nil {
		return err
	}
	actions, err := env.NumActions()
	if err != nil {
		return err
	}
	fmt.Printf("xsq on scenario 3: %d states, %d actions, seed %d, %d steps\n", states, actions, seed, steps)
	err = agent.Train(env, options, func(step int64, meanReturn float64) bool {
		fmt.Printf("eval %d %016x (%v)\n", step, math.Float64bits(meanReturn), meanReturn)
		return true // go on
	})
	if err != nil {
		return err
	}
	greedy, err := agent.Evaluate(env, 21, seed)
	if err != nil {
		return err
	}
	fmt.Printf("greedy %016x (%v)\n", math.Float64bits(greedy), greedy)
	q, err := agent.QTable()
	if err != nil {
		return err
	}
	fmt.Printf("q %d values, fnv1a64 %016x\n", len(q), fnv1a64(q))
	return nil
}

func main() {
	seed, steps := uint64(0), int64(80000)
	var err error
	if len(os.Args) > 1 {
		if seed, err = strconv.ParseUint(os.Args[1], 10, 64); err != nil {
			fmt.Fprintln(os.Stderr, "train_xsq: seed:", err)
			os.Exit(2)
		}
	}
	if len(os.Args) > 2 {
		if steps, err = strconv.ParseInt(os.Args[2], 10, 64); err != nil {
			fmt.Fprintln(os.Stderr, "train_xsq: steps:", err)
			os.Exit(2)
		}
	}
	if xsq.LoadedABIVersion() != xsq.ABIVersion {
		fmt.Fprintf(os.Stderr, "libxsq ABI %d loaded, the binding is for ABI %d\n", xsq.LoadedABIVersion(), xsq.ABIVersion)
		os.Exit(1)
	}
	if err := run(seed, steps); err != nil {
		fmt.Fprintln(os.Stderr, "train_xsq:", err)
		os.Exit(1)
	}
}
