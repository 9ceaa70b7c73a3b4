// Progress bar drawing: "label [#####.....] 12/40 30% 2.1/s ETA 0:13 suffix".
#include "engine/core/progress.hpp"

#include <cstdio>
#include <iostream>

namespace td::engine {

ProgressBar::ProgressBar(int64_t total, std::string label, bool enabled)
    : m_total(total), m_label(std::move(label)), m_enabled(enabled) {
  m_start = m_lastDraw = std::chrono::steady_clock::now();
}

ProgressBar::~ProgressBar() {
  if (!m_finished && m_enabled && m_done > 0) std::cerr << std::endl;
}

double ProgressBar::elapsedSeconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - m_start).count();
}

void ProgressBar::update(int64_t done, const std::string& suffix) {
  m_done = done;
  draw(suffix, false);
}

void ProgressBar::finish(const std::string& suffix) {
  if (m_finished) return;
  draw(suffix, true);
  if (m_enabled) std::cerr << std::endl;
  m_finished = true;
}

static std::string fmtTime(double s) {
  if (s < 0 || s > 1e7) return "?";
  const int t = static_cast<int>(s + 0.5);
  char buf[32];
  if (t >= 3600)
    std::snprintf(buf, sizeof buf, "%d:%02d:%02d", t / 3600, (t / 60) % 60, t % 60);
  else
    std::snprintf(buf, sizeof buf, "%d:%02d", t / 60, t % 60);
  return buf;
}

void ProgressBar::draw(const std::string& suffix, bool force) {
  if (!m_enabled) return;
  const auto now = std::chrono::steady_clock::now();
  if (!force && now - m_lastDraw < std::chrono::milliseconds(100) && m_done < m_total) return;
  m_lastDraw = now;
  const double el = elapsedSeconds();
  const double frac = m_total > 0 ? static_cast<double>(m_done) / m_total : 0.0;
  const double rate = el > 0 ? m_done / el : 0.0;
  const double eta = rate > 0 ? (m_total - m_done) / rate : -1.0;
  const int width = 30;
  const int filled = static_cast<int>(frac * width);
  std::string bar(filled, '#');
  bar += std::string(width - filled, '.');
  char buf[256];
  std::snprintf(buf, sizeof buf, "\r%s [%s] %lld/%lld %3.0f%% %.2f/s ETA %s ", m_label.c_str(),
                bar.c_str(), static_cast<long long>(m_done), static_cast<long long>(m_total),
                frac * 100.0, rate, fmtTime(eta).c_str());
  std::cerr << buf << suffix << "\033[K" << std::flush;
}

}  // namespace td::engine
