#pragma once
// A progress line on stderr for anything that runs longer than a few seconds: rate and ETA,
// redrawn at most every half second, silent for short runs (first line after 2 s).
#include <chrono>
#include <cstdio>
#include <string>

namespace pulvis {

class Progress {
 public:
  /// LABEL names the work, UNIT the things counted ("steps", "cases").
  Progress(std::string label, double total, std::string unit, bool enabled = true)
      : label_(std::move(label)), unit_(std::move(unit)), total_(total), enabled_(enabled),
        start_(clock::now()), last_(start_) {}
  ~Progress() { finish(); }

  void update(double done) {
    if (!enabled_) return;
    auto now = clock::now();
    double since_start = seconds(now - start_);
    if (since_start < 2.0 || seconds(now - last_) < 0.5) return;
    last_ = now;
    double rate = done / since_start;
    double eta = rate > 0 ? (total_ - done) / rate : 0.0;
    std::fprintf(stderr, "\r%s: %.0f/%.0f %s, %.3g %s/s, ETA %.0f s   ", label_.c_str(), done,
                 total_, unit_.c_str(), rate, unit_.c_str(), eta);
    std::fflush(stderr);
    shown_ = true;
  }
  void finish() {
    if (shown_) std::fprintf(stderr, "\n");
    shown_ = false;
  }
  double elapsed_s() const { return seconds(clock::now() - start_); }

 private:
  using clock = std::chrono::steady_clock;
  static double seconds(clock::duration d) { return std::chrono::duration<double>(d).count(); }
  std::string label_, unit_;
  double total_;
  bool enabled_, shown_ = false;
  clock::time_point start_, last_;
};

}  // namespace pulvis
