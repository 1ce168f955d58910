// A progress bar on stderr for long jobs: shown only on a terminal, and only
// once the job has run for a second, so quick runs and pipelines stay quiet.
#pragma once

#include <chrono>
#include <string>

namespace bulge {

class ProgressBar {
 public:
  explicit ProgressBar(std::string label);
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  // fraction in [0, 1].
  void update(double fraction);
  // Clears the bar's line, if one was drawn.
  void finish();

 private:
  std::string label_;
  std::chrono::steady_clock::time_point start_;
  bool enabled_ = false;
  bool drawn_ = false;
  int last_percent_ = -1;
};

}  // namespace bulge
