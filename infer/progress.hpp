#pragma once
// Progress of a run on stdout: a bar redrawn in place on a terminal, one plain line per frame
// otherwise (logs, pipes, CI).
#include <chrono>
#include <cstddef>
#include <cstdio>
#include <string>

namespace epc::infer {

class Progress {
 public:
  // enabled = false prints nothing; interactive = the bar (default: stdout is a terminal).
  Progress(size_t total, bool enabled, FILE* out = stdout);
  Progress(size_t total, bool enabled, bool interactive, FILE* out);
  void frame_done(const std::string& key, double ms);
  void finish();

 private:
  size_t total_, done_ = 0;
  bool enabled_, interactive_;
  FILE* out_;
  std::chrono::steady_clock::time_point start_;
};

bool stdout_is_terminal();

}  // namespace epc::infer
