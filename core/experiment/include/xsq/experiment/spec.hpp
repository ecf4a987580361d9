// A run specification: everything that determines an experiment's job list and outputs (not where
// they go, nor how many threads compute them), the plan built from it, and its text form (stored
// in shard parts, so that merging rebuilds exactly the plan of the run). The option names in the
// messages are the runner's (--set, --grid, ...). Every error is an xsq::Error naming the option or
// key at fault.
#pragma once

#include <cstddef>
#include <cstdint>
#include <set>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "xsq/core/error.hpp"
#include "xsq/experiment/experiment.hpp"

namespace xsq {

struct RunSpec {
  // The environments, "name" or "name:param=value,..." as given to --env (the paper's scenarios:
  // "grid:scenario=1", ...), in order.
  std::vector<std::string> environments;
  std::vector<std::string> algorithms;
  std::vector<uint64_t> seeds;
  int64_t steps = 80000;
  int64_t eval_every = 500;
  int64_t eval_episodes = 21;
  std::vector<std::string> sets;   // --set KEY=VALUE, in order
  std::vector<std::string> grids;  // --grid KEY=V1,V2,..., in order
  size_t stable_window = 0;
  std::string failed_step = "formula";  // or "budget" (FailedStep)
  std::string reference;                // Table 5's reference algorithm; empty: none
  std::string level = "default";        // --level (parse_level_spec), in canonical form
  // Every file an environment reads (EnvironmentType::file_keys of the --env values and of --set)
  // with the FNV-1a 64 of its content in 16 hex digits, in order (file_digests): parts of a sweep
  // whose map or MDP file changed then describe different experiments.
  std::vector<std::pair<std::string, std::string>> files;
};

// The files of `spec`'s environments and --set values that name one, each read once (a regular
// file of at most 256 MiB), with its digest. Error(Io) naming the option and the path.
std::vector<std::pair<std::string, std::string>> file_digests(const RunSpec& spec);
// Error(InvalidArgument) naming the file when one of spec.files no longer has its digest (or
// cannot be read): "file 'F' changed since the experiment was described".
void check_file_digests(const RunSpec& spec);

// The paper's environments: its scenarios 1, 2 and 3 ("grid:scenario=k").
std::vector<std::string> paper_environments();

// The plan of a specification; Error(InvalidArgument) naming the option or key at fault.
ExperimentPlan build_plan(const RunSpec& spec);

// The specification as "KEY VALUE" lines (values escaped: no spaces or line breaks) and back.
std::vector<std::string> serialize_spec(const RunSpec& spec);
RunSpec deserialize_spec(const std::vector<std::string>& lines);

// Percent-escaping of bytes <= ' ', '%' and >= 0x7f.
std::string escape(const std::string& text);
std::string unescape(const std::string& text);  // Error(InvalidArgument) on a bad escape

// Command-line list helpers shared by the runner: "a,b,c" with the items trimmed (an empty item is
// an error naming `option`); an unsigned integer in [min, max]; every algorithm known to
// make_agent() and none twice.
std::vector<std::string> split_list(const std::string& text, const std::string& option);
uint64_t parse_uint(const std::string& text, const std::string& option, uint64_t min, uint64_t max);
void check_algorithms(const std::vector<std::string>& algorithms);
std::string join(const std::vector<std::string>& v, const char* sep);

// Error(InvalidArgument) "<option>: 'x' is given twice" for a repeated item.
template <typename T>
void reject_duplicates(const std::vector<T>& items, const std::string& option) {
  std::set<T> seen;
  for (const auto& i : items) {
    if (!seen.insert(i).second) {
      if constexpr (std::is_same_v<T, std::string>) {
        fail(ErrorCode::InvalidArgument, option + ": '" + i + "' is given twice");
      } else {
        fail(ErrorCode::InvalidArgument, option + ": " + std::to_string(i) + " is given twice");
      }
    }
  }
}

}  // namespace xsq
