// The protocol's sweeps (xsq::experiment): the output folder a run replaces as a whole, the
// experiment a shard part describes, resuming a shard, the status of a folder of parts and their
// merge. The runner (apps/xsq-experiment) parses its options and prints what these return.
//
// Errors: xsq::Error for bad input (a part, a folder, an option value: the runner's exit status
// 2), naming the file, the line and the field; std::runtime_error for a failure to write (exit 1).
#pragma once

#include <cstddef>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "xsq/experiment/experiment.hpp"
#include "xsq/experiment/outputs.hpp"
#include "xsq/experiment/spec.hpp"

namespace xsq {

// Where the sweep functions say what they did (a stale folder removed, a damaged part run again):
// one line without the trailing newline.
using NoteFn = std::function<void(const std::string& line)>;

// ---------------------------------------------------------------------------------------------
// The output folder

// `out` without a trailing separator; "." and ".." as the folder's own name.
std::string normalized_out(const std::string& out);
// Checks that `out` is a folder this tool may replace as a whole: absent, empty, or holding a
// summary.json of this tool's schema (summary/1, /2 or /3; its other regular files are then carried
// over), never a filesystem root, a mount point or a symbolic link. Error(InvalidArgument)
// "--out OUT: ..." otherwise.
void check_out(const std::string& out);
// Removes what interrupted runs left in `dir` under `prefix` + pid (staging folders
// "<out>.partial-<pid>" and "-old", temporary part files) when that process is gone or is not an
// xsq-experiment; a "-old" folder is put back at `out` when `out` is missing. Says each on `note`.
void remove_stale(const std::string& dir, const std::string& prefix, const NoteFn& note,
                  const std::string& out = "");
// check_out, then a new staging folder "<out>.partial-<pid>" beside `out` (after remove_stale).
std::string make_staging(const std::string& out, const NoteFn& note);
// Makes the staged outputs `out`, so that `out` is at every instant either wholly the old folder
// or wholly the new one (renameat2 RENAME_EXCHANGE, else two renames); regular files of the old
// folder that are not outputs are carried over. std::runtime_error naming the path on failure.
void commit(const std::string& staging, const std::string& out, const NoteFn& note);
// The shard folder of a --shard run: created when missing; Error(InvalidArgument) "--out OUT: ..."
// for a file or a filesystem root.
void prepare_shard_folder(const std::string& out);

// ---------------------------------------------------------------------------------------------
// The experiment of a part

// What the description of a part makes: the specification (which must read back exactly as it
// was written), its plan and full job list (as many runs as the part announces), and the return
// bounds of its worlds (configuration-major).
struct PartExperiment {
  RunSpec spec;
  ExperimentPlan plan;
  std::vector<Job> jobs;
  std::vector<std::optional<ReturnBounds>> bounds;
};

// The return bounds of every world of `plan` (configuration-major), for check_part_curve; an
// error names `where`, the part whose description made the plan.
std::vector<std::optional<ReturnBounds>> world_bounds(const ExperimentPlan& plan,
                                                      const std::string& where);
// Error "<prefix>part 'FILE', field 'spec': ..." for a description that is bad or edited.
PartExperiment experiment_of(const Part& part, const std::string& prefix);
// Checks every run of part `p` against the plan its description makes (`jobs` its full job list):
// each run is one of its shard's, not already in `filled` (which it then marks), and its curve is
// one a run could give. Error(Parse) naming the file, the line and the field.
void check_part_runs(const ExperimentPlan& plan, const std::vector<Job>& jobs,
                     const std::vector<std::optional<ReturnBounds>>& bounds, const Part& p,
                     std::vector<bool>& filled);

// --resume: true when `path` already holds shard `shard`/`count` of the experiment `spec` (its
// plan and full job list `all`), intact, so that the shard need not run. False when there is no
// such file, or when it is damaged (said on `note`: the shard runs again and replaces it). A part
// of another experiment at that name is refused (Error(InvalidArgument)), not replaced.
bool intact_part_exists(const RunSpec& spec, size_t shard, size_t count, const ExperimentPlan& plan,
                        const std::vector<Job>& all, const std::string& path, const NoteFn& note);

// ---------------------------------------------------------------------------------------------
// Status and merge

// The shard I and count N of a file named part-I-of-N.xsqpart (as part_file_name writes it, so no
// leading zeros); false for any other name.
bool parse_part_name(const std::string& name, size_t& shard, size_t& count);
// "1-3,5,7-8": the numbers (ascending) with runs of consecutive ones as ranges (Slurm's --array
// syntax).
std::string ranges_text(const std::vector<size_t>& v);

// `text` as one word of a POSIX shell command line: as it is when it is made of characters no
// shell reads specially, else in single quotes; shell_words joins such words with spaces.
std::string shell_word(const std::string& text);
std::string shell_words(const std::vector<std::string>& words);

// The shards of the parts in a folder.
struct ShardStatus {
  size_t count = 0;  // N of the parts' names
  std::vector<size_t> done, missing, corrupt;
  std::map<size_t, std::string> why;  // shard -> why it is corrupt
  // The experiment the parts describe (the description most parts give, the lowest shard's among
  // equals), when an intact part gives it.
  std::optional<PartExperiment> experiment;
  std::vector<std::string> spec_lines;  // that description
  // check_file_digests' message when a file the experiment reads changed since (merge then
  // refuses the parts); empty when none did.
  std::string changed_files;
};
// Reads every part-I-of-N.xsqpart of `dir`: Error(InvalidArgument) "status: ..." for a folder
// that is not one, holds no part, or the parts of sweeps split differently.
ShardStatus shard_status(const std::string& dir);

// Every part of `inputs` (part files, or folders whose part-*.xsqpart files are taken in name
// order) read and checked as one experiment, every run present once: the experiment and the
// curves of its full job list. Error(InvalidArgument/Parse) "merge: ..." naming the file, the
// missing shards or runs.
struct MergedParts {
  PartExperiment experiment;
  std::vector<std::vector<EvalPoint>> curves;
};
MergedParts merge_parts(const std::vector<std::string>& inputs);

}  // namespace xsq
