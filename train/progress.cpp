#include "train/progress.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace epc::train {

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--";
  const long s = long(seconds + 0.5);
  char buf[32];
  if (s >= 3600) std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  else std::snprintf(buf, sizeof buf, "%02ld:%02ld", s / 60, s % 60);
  return buf;
}

Progress::Progress(bool quiet) : quiet_(quiet), tty_(isatty(STDOUT_FILENO) != 0) {}

void Progress::update(const StageSpec& stage, int64_t step, int64_t steps, double rate, const StepLosses& losses,
                      bool window) {
  if (quiet_ || (!tty_ && !window)) return;
  char buf[160];
  const int width = 24, filled = int(double(width) * double(step) / double(std::max<int64_t>(steps, 1)));
  std::snprintf(buf, sizeof buf, "[%-12s] %6lld/%-6lld |%s%s| %5.2f steps/s ETA %s loss %.4g", stage.name,
                static_cast<long long>(step), static_cast<long long>(steps), std::string(size_t(filled), '#').c_str(),
                std::string(size_t(width - filled), ' ').c_str(), rate,
                format_duration(rate > 0 ? double(steps - step) / rate : -1).c_str(), double(losses.total));
  std::string line = buf;
  for (const auto& [name, v] : losses.terms) {
    std::snprintf(buf, sizeof buf, " %s %.4g", name.c_str(), double(v));
    line += buf;
  }
  if (tty_) std::printf("\r\033[K%s", line.c_str());
  else std::printf("%s\n", line.c_str());
  std::fflush(stdout);
}

void Progress::message(const std::string& m) {
  if (quiet_) return;
  std::printf(tty_ ? "\r\033[K%s\n" : "%s\n", m.c_str());
  std::fflush(stdout);
}

void Progress::end_stage() {
  if (!quiet_ && tty_) std::printf("\n");
}

}  // namespace epc::train
