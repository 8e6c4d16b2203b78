#include "infer/progress.hpp"

#include <algorithm>
#include <unistd.h>

namespace epc::infer {

bool stdout_is_terminal() { return isatty(fileno(stdout)) != 0; }

Progress::Progress(size_t total, bool enabled, FILE* out) : Progress(total, enabled, stdout_is_terminal(), out) {}

Progress::Progress(size_t total, bool enabled, bool interactive, FILE* out)
    : total_(total), enabled_(enabled), interactive_(interactive), out_(out), start_(std::chrono::steady_clock::now()) {}

void Progress::frame_done(const std::string& key, double ms) {
  ++done_;
  if (!enabled_) return;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double per_frame = elapsed / double(done_);
  if (!interactive_) {
    std::fprintf(out_, "frame %zu/%zu %s %.1f ms\n", done_, total_, key.c_str(), ms);
    std::fflush(out_);
    return;
  }
  constexpr int kWidth = 30;
  const int filled = total_ ? int(double(kWidth) * double(done_) / double(total_)) : kWidth;
  std::string bar(size_t(std::clamp(filled, 0, kWidth)), '#');
  bar.resize(kWidth, '.');
  const double eta = per_frame * double(total_ > done_ ? total_ - done_ : 0);
  std::fprintf(out_, "\r[%s] %zu/%zu  %.0f ms/frame  ETA %.0f s  %-40.40s", bar.c_str(), done_, total_,
               per_frame * 1000.0, eta, key.c_str());
  std::fflush(out_);
}

void Progress::finish() {
  if (enabled_ && interactive_ && done_ > 0) std::fprintf(out_, "\n");
}

}  // namespace epc::infer
