// Command consumer is a program of another module that requires the Go binding by its module path
// with a local replace (docs/go.md): ctest (packaging.go) builds and runs it from a copy outside
// the source tree, against an installed libxsq found through pkg-config.
package main

import (
	"fmt"
	"log"

	xsq "github.com/libxsq/libxsq/bindings/go"
)

func main() {
	env, err := xsq.Scenario(1, nil)
	if err != nil {
		log.Fatal(err) // every error names what was wrong, as the C ABI's message does
	}
	defer env.Close()
	agent, err := xsq.NewAgent("xsq", env, nil)
	if err != nil {
		log.Fatal(err)
	}
	defer agent.Close()
	options, err := xsq.NewConfig()
	if err != nil {
		log.Fatal(err)
	}
	defer options.Close()
	if err := options.Set("train.steps", 20000); err != nil {
		log.Fatal(err)
	}
	var last float64
	if err := agent.Train(env, options, func(step int64, mean float64) bool { last = mean; return true }); err != nil {
		log.Fatal(err)
	}
	fmt.Println("greedy return", last)
}
