// The command line of xsq-experiment: its options and the run specification they define (the plan,
// the outputs and the shard parts are the experiment library's, xsq/experiment/).
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "xsq/core/error.hpp"
#include "xsq/experiment/spec.hpp"

namespace xsq_experiment {

// A bad command line, option value, key, algorithm or map: the runner prints it and exits 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Everything that determines the job list and the outputs (the experiment library's run
// specification).
using RunSpec = xsq::RunSpec;

struct Command {
  enum class Mode {
    Run,
    Merge,
    Status,
    Help,
    Version,
    ListAlgorithms,
    ListKeys,
    ListEnvs,
    KeysReference,
    Characterise
  };
  Mode mode = Mode::Run;
  RunSpec spec;
  std::string out = "results";
  size_t threads = 0;  // 0: every core
  size_t shard = 0;    // 1-based; 0: no sharding
  size_t shard_count = 0;
  bool plot = true;
  bool resume = false;              // --resume: keep the shard's part when it is intact
  std::vector<std::string> inputs;  // merge: part folders or files; status: the folder
};

const char* usage_text();

// Parses argv; reads the --map file. Throws UsageError with a message naming the option.
Command parse_command_line(int argc, char** argv);

// Options that give `spec` back when parsed (--env or --map/--cell-size/--scenario, --algorithms,
// the seeds, the budgets and every --set and --grid; defaults left out): the command line that
// runs more shards of the experiment a part describes. A --map is read again from its path.
std::vector<std::string> command_line_of(const RunSpec& spec);

// Runs f(); an xsq::Error it throws becomes a UsageError with the same message.
template <typename F>
auto as_usage_error(F f) -> decltype(f()) {
  try {
    return f();
  } catch (const xsq::Error& e) {
    throw UsageError(e.what());
  }
}

}  // namespace xsq_experiment
