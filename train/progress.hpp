#pragma once
// Training progress for a person: on a terminal one line redrawn in place (stage, step, bar,
// steps/s, ETA, loss terms); otherwise one plain line per log window.
#include <cstdint>
#include <string>

#include "train/stage_graph.hpp"

namespace epc::train {

// "mm:ss" or "h:mm:ss"; "--:--" for an unknown (negative or non-finite) duration.
std::string format_duration(double seconds);

class Progress {
 public:
  explicit Progress(bool quiet);
  // `window`: a log window ended (always printed); otherwise only a terminal redraws.
  void update(const StageSpec& stage, int64_t step, int64_t steps, double steps_per_s, const StepLosses& losses,
              bool window);
  void message(const std::string& m);
  void end_stage();

 private:
  bool quiet_, tty_;
};

}  // namespace epc::train
