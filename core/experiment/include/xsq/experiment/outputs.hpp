// The outputs of xsq-experiment: runs.csv, summary.json (schema: SUMMARY_SCHEMA.md), tables.md,
// and the shard part files that `merge` combines. Every number is printed with a fixed format, so
// the same results give the same bytes.
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "xsq/experiment/experiment.hpp"
#include "xsq/experiment/paper.hpp"
#include "xsq/experiment/spec.hpp"

namespace xsq {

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
};

// "part-I-of-N.xsqpart".
std::string part_file_name(size_t shard, size_t count);
// Writes a part (to a temporary name in the same folder, then renamed). Curves are stored with
// hexadecimal floats, so merging gives back the exact doubles. Throws std::runtime_error.
void write_part(const std::string& path, const Part& part);
// Reads a part; throws Error(Io) naming the file, Error(Parse) naming the file and the line at
// fault.
Part read_part(const std::string& path);

// Writes `text` to `path` or throws std::runtime_error naming the path.
void write_text_file(const std::string& path, const std::string& text);

}  // namespace xsq
