// The command line of xsq-experiment: options, the run specification they define, the experiment
// plan built from it, and the specification's text form (stored in shard parts, so that `merge`
// rebuilds exactly the plan of the run).
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "xsq/core/experiment.hpp"

namespace xsq_experiment {

// A bad command line, option value, key, algorithm or map: the runner prints it and exits 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Everything that determines the job list and the outputs (not where they go, nor how many
// threads compute them).
struct RunSpec {
  std::vector<int32_t> scenarios;  // cell sizes of the base map
  std::vector<std::string> algorithms;
  std::vector<uint64_t> seeds;
  int64_t steps = 80000;
  int64_t eval_every = 500;
  int64_t eval_episodes = 21;
  std::vector<std::string> sets;   // --set KEY=VALUE, in order
  std::vector<std::string> grids;  // --grid KEY=V1,V2,..., in order
  bool builtin_map = true;
  std::string map_path;  // --map FILE as given
  std::string map_text;  // the base map's text
  size_t stable_window = 0;
  std::string failed_step = "formula";  // or "budget" (xsq::FailedStep)
  std::string reference;                // Table 5's reference algorithm; empty: none
};

struct Command {
  enum class Mode { Run, Merge, Help, ListAlgorithms, ListKeys };
  Mode mode = Mode::Run;
  RunSpec spec;
  std::string out = "results";
  size_t threads = 0;  // 0: every core
  size_t shard = 0;    // 1-based; 0: no sharding
  size_t shard_count = 0;
  bool plot = true;
  std::vector<std::string> inputs;  // merge: part folders or files
};

const char* usage_text();

// Parses argv; reads the --map file. Throws UsageError with a message naming the option.
Command parse_command_line(int argc, char** argv);

// The plan of a specification; throws UsageError naming the option or key at fault.
xsq::ExperimentPlan build_plan(const RunSpec& spec);

// The specification as "KEY VALUE" lines (values escaped: no spaces or line breaks) and back.
std::vector<std::string> serialize_spec(const RunSpec& spec);
RunSpec deserialize_spec(const std::vector<std::string>& lines);

// Percent-escaping of bytes <= ' ', '%' and >= 0x7f.
std::string escape(const std::string& text);
std::string unescape(const std::string& text);  // throws UsageError on a bad escape

}  // namespace xsq_experiment
