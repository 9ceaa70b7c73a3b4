// A progress bar with rate and ETA on stderr, redrawn at most every 100 ms; silent when disabled.
#pragma once
#include <chrono>
#include <cstdint>
#include <string>

namespace td::engine {

class ProgressBar {
 public:
  ProgressBar(int64_t total, std::string label, bool enabled = true);
  ~ProgressBar();
  void update(int64_t done, const std::string& suffix = "");
  void advance(int64_t n = 1, const std::string& suffix = "") { update(m_done + n, suffix); }
  void finish(const std::string& suffix = "");
  double elapsedSeconds() const;

 private:
  void draw(const std::string& suffix, bool force);
  int64_t m_total;
  int64_t m_done = 0;
  std::string m_label;
  bool m_enabled;
  bool m_finished = false;
  std::chrono::steady_clock::time_point m_start, m_lastDraw;
};

}  // namespace td::engine
