// The outputs of xsq-experiment: runs.csv, summary.json (schema: SUMMARY_SCHEMA.md), tables.md,
// and the shard part files that `merge` combines. Every number is printed with a fixed format, so
// the same results give the same bytes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "xsq/core/hash.hpp"  // fnv1a64, the checksum of the part files
#include "xsq/experiment/experiment.hpp"
#include "xsq/experiment/paper.hpp"
#include "xsq/experiment/spec.hpp"

namespace xsq {

// The schema summary.json names (apps/xsq-experiment/SUMMARY_SCHEMA.md); summary/1 was the schema
// before environments were labelled by their specifications ("scenario": k), summary/2 the one
// before the level, robust and paired statistics (statistics.hpp).
inline constexpr const char* kSummarySchema = "xsq-experiment/summary/3";

// The files a complete run leaves in its folder, the figures last.
const std::vector<std::string>& output_files();
// The figures among them (drawn by plot.py).
const std::vector<std::string>& figure_files();

// Writes runs.csv, summary.json and tables.md into `dir` (which exists). `jobs` is the plan's full
// job list (make_jobs) and curves[i] the curve of jobs[i]; `paper` gives the paper's columns and
// algorithm names (empty figures: none). Throws std::runtime_error on I/O failure.
void write_outputs(const std::string& dir, const RunSpec& spec, const ExperimentPlan& plan,
                   const std::vector<Job>& jobs, const std::vector<std::vector<EvalPoint>>& curves,
                   const PaperFigures& paper);

// One shard's results.
struct Part {
  std::string path;
  std::vector<std::string> spec_lines;                          // serialize_spec() of the run
  size_t shard = 0, count = 0;                                  // I and N of --shard I/N
  size_t total_jobs = 0;                                        // of the whole plan
  std::vector<std::pair<size_t, std::vector<EvalPoint>>> runs;  // job index, curve
  std::vector<size_t> run_lines;  // read_part: the line of each run in the file
};

// The part file format (apps/xsq-experiment/README.md, "Part files and their integrity"); a
// part of another version is refused.
inline constexpr int kPartVersion = 4;  // 4 adds catastrophe counts; 3 is still read
// Limits of the part files, the same when writing and when reading (with kMaxRuns and
// kMaxCurvePoints of experiment.hpp): N of --shard I/N, the size of a part file and of one of its
// lines.
inline constexpr size_t kMaxShards = 100000;
inline constexpr size_t kMaxPartBytes = size_t{1} << 30;
inline constexpr size_t kMaxPartLineBytes = size_t{64} << 20;

// "part-I-of-N.xsqpart".
std::string part_file_name(size_t shard, size_t count);
// Writes a part crash-safely (write_file_atomic: a temporary name in the same folder, fsync,
// rename, fsync of the folder; the temporary file is removed on any failure). Curves are stored
// with hexadecimal floats, so merging gives back the exact doubles; the description (spec lines)
// and the whole file carry an FNV-1a 64 checksum. Throws std::runtime_error naming the file and the
// reason, also for a part over the limits.
void write_part(const std::string& path, const Part& part);
// Reads a part (a regular file of at most kMaxPartBytes): checks its version, its checksums, its
// structure and its counts (the shard's run indices and number of runs, the limits above) before
// allocating anything they announce. Throws Error(Io) naming the file, Error(Parse) naming the
// file, the line and the field at fault. Whether the curves fit the experiment (their steps,
// their values within the environment's returns) is merge's check (check_part_curve).
Part read_part(const std::string& path);

// Checks that run `job` of `plan`, read from a part, is a curve run_job could have given:
// exactly evaluation_steps() of its configuration, finite values within `bounds` (return_bounds
// of its world; none: finite values only). Throws Error(Parse) "<where>: field 'run' ..." naming
// the point and the value.
void check_part_curve(const ExperimentPlan& plan, const Job& job,
                      const std::vector<EvalPoint>& curve,
                      const std::optional<ReturnBounds>& bounds, const std::string& where);

// Creates `path` (which must not exist) holding `text`. On any failure the file is removed and
// std::runtime_error is thrown naming the path and the reason ("cannot write '...': No space left
// on device").
void write_text_file(const std::string& path, const std::string& text);

}  // namespace xsq
