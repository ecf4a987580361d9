package xsq

// The Go functions libxsq calls back, through the C shims in xsq.go. cgo gives C no pointer to a
// Go function, and a Go pointer cannot be kept by C, so every callback receives a cgo.Handle (as
// the ABI's void* user, converted in C) that leads back to the Go state. A Go panic must not
// unwind through C frames: each callback recovers it, fails the C call, and the panic is raised
// again in Go once libxsq has returned (training, environments) or reported as the callback's
// error (similarities).

/*
#include <stdlib.h>
#include "xsq/xsq.h"
*/
import "C"

import (
	"fmt"
	"math"
	"runtime/cgo"
	"unsafe"
)

//export xsqGoEval
func xsqGoEval(handle C.uintptr_t, step C.int64_t, meanReturn C.double) (stop C.int) {
	t := cgo.Handle(handle).Value().(*training)
	defer func() {
		if p := recover(); p != nil {
			t.panicked, t.panic, stop = true, p, 1
		}
	}()
	if t.onEval(int64(step), float64(meanReturn)) {
		return 0
	}
	return 1
}

//export xsqGoProgress
func xsqGoProgress(handle C.uintptr_t, step C.int64_t) (stop C.int) {
	t := cgo.Handle(handle).Value().(*training)
	defer func() {
		if p := recover(); p != nil {
			t.panicked, t.panic, stop = true, p, 1
		}
	}()
	if t.onProgress(int64(step)) {
		return 0
	}
	return 1
}

func callbackFailed(message string) {
	cs := C.CString(message)
	defer C.free(unsafe.Pointer(cs))
	C.xsq_similarity_set_callback_error(cs)
}

// pairOf views a C pair as Go slices (valid for the duration of the callback); a length of 0
// ignores the pointer, as the ABI says.
func pairOf(p *C.xsq_pair) Pair {
	view := func(data *C.double, n C.size_t) []float64 {
		if n == 0 {
			return []float64{}
		}
		return unsafe.Slice((*float64)(unsafe.Pointer(data)), int(n))
	}
	return Pair{State: view(p.state, p.state_len), Action: view(p.action, p.action_len)}
}

//export xsqGoSimilarityEvaluate
func xsqGoSimilarityEvaluate(handle C.uintptr_t, p *C.xsq_pair, batch *C.xsq_pair, n C.size_t,
	out *C.double) (failed C.int) {
	s := cgo.Handle(handle).Value().(*callbackSimilarity)
	defer func() {
		if r := recover(); r != nil {
			callbackFailed(fmt.Sprint("panicked: ", r))
			failed = 1
		}
	}()
	pairs := make([]Pair, int(n))
	for i, cp := range unsafe.Slice(batch, int(n)) {
		cp := cp
		pairs[i] = pairOf(&cp)
	}
	values := unsafe.Slice((*float64)(unsafe.Pointer(out)), int(n))
	if err := s.evaluate(pairOf(p), pairs, values); err != nil {
		callbackFailed(err.Error())
		return 1
	}
	return 0
}

//export xsqGoSimilarityRadius
func xsqGoSimilarityRadius(handle C.uintptr_t, delta C.double, out *C.double) (result C.int) {
	s := cgo.Handle(handle).Value().(*callbackSimilarity)
	if s.radius == nil {
		return 0
	}
	defer func() {
		if r := recover(); r != nil {
			callbackFailed(fmt.Sprint("panicked: ", r))
			result = -1
		}
	}()
	r, ok, err := s.radius(float64(delta))
	switch {
	case err != nil:
		callbackFailed(err.Error())
		return -1
	case !ok:
		return 0
	}
	*out = C.double(r)
	return 1
}

//export xsqGoSimilarityDestroy
func xsqGoSimilarityDestroy(handle C.uintptr_t) {
	cgo.Handle(handle).Delete()
}

func envCallbackFailed(message string) {
	cs := C.CString(message)
	defer C.free(unsafe.Pointer(cs))
	C.xsq_env_set_callback_error(cs)
}

// state32 is a state the functions returned, as the ABI's int32 (false: it does not fit).
func state32(what string, s int, out *C.int32_t) bool {
	if s < math.MinInt32 || s > math.MaxInt32 {
		envCallbackFailed(fmt.Sprintf("%s %d does not fit an int32", what, s))
		return false
	}
	*out = C.int32_t(s)
	return true
}

// recoverPanic, deferred by an environment callback, turns a panic of the Go functions into a
// failed call: the message for libxsq's error, the panic kept for Env.rethrow.
func (f *envFuncs) recoverPanic(failed *C.int) {
	if r := recover(); r != nil {
		envCallbackFailed(fmt.Sprint("panicked: ", r))
		f.panicked, f.panic, *failed = true, r, 1
	}
}

//export xsqGoEnvReset
func xsqGoEnvReset(handle C.uintptr_t, random C.uint64_t, out *C.int32_t) (failed C.int) {
	f := cgo.Handle(handle).Value().(*envFuncs)
	defer f.recoverPanic(&failed)
	s, err := f.reset(uint64(random))
	if err != nil {
		envCallbackFailed(err.Error())
		return 1
	}
	if !state32("the state", s, out) {
		return 1
	}
	return 0
}

//export xsqGoEnvStep
func xsqGoEnvStep(handle C.uintptr_t, state, action C.int32_t, random C.uint64_t, outNext *C.int32_t,
	outReward *C.double, outTerminated *C.int32_t) (failed C.int) {
	f := cgo.Handle(handle).Value().(*envFuncs)
	defer f.recoverPanic(&failed)
	next, reward, terminated, err := f.step(int(state), int(action), uint64(random))
	if err != nil {
		envCallbackFailed(err.Error())
		return 1
	}
	if !state32("the next state", next, outNext) {
		return 1
	}
	*outReward = C.double(reward)
	*outTerminated = 0
	if terminated {
		*outTerminated = 1
	}
	return 0
}
