// The experiment's pool (xsq::experiment): runs jobs on a pool of threads. Each result is stored at
// its job's position, so the outputs do not depend on the number of threads or on which thread ran
// what.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include "xsq/experiment/experiment.hpp"

namespace xsq {

// A run that threw; the message names the configuration, environment, algorithm and seed.
class RunError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Runs `jobs` of `plan` on `threads` threads (at least 1) and returns their curves in the order of
// `jobs`. Progress goes to stderr: a bar redrawn in place when stderr is a terminal, plain lines
// at every tenth (and at least once a minute) otherwise (none when `quiet`). The first failing job
// (lowest position) stops the pool and is thrown as RunError. A job whose run repeats an earlier
// one's (first_equivalent_jobs) is not run again: it gets that run's curve.
std::vector<std::vector<EvalPoint>> run_jobs(const ExperimentPlan& plan,
                                             const std::vector<Job>& jobs, size_t threads,
                                             const SimilarityFactory& similarities,
                                             bool quiet = false);

// "configuration 'x', environment 'e', algorithm 'a', seed s" (the configuration only when the plan
// has several).
std::string describe_job(const ExperimentPlan& plan, const Job& job);

}  // namespace xsq
