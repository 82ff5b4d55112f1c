#pragma once
/// @file
/// Sliding-window detection rate (paper eq. 5-6): DR_k = (1/l) sum of the last l point
/// anomalies; system alarm alpha_s,k when DR_k > p (the paper uses p = 0.005). Fixed-size ring
/// buffer, no heap. WindowedDetector composes any point detector with a window.

#include <cstdint>

namespace mars {

template <typename Scalar, int L> class SlidingWindow {
  static_assert(L > 0, "window length must be positive");

 public:
  explicit SlidingWindow(Scalar p = Scalar(0.005)) : p_(p) {}

  /// Pushes alpha_k; returns the system alarm.
  bool push(bool anomaly) {
    const int word = head_ / 32, bit = head_ % 32;
    const bool old = (bits_[word] >> bit) & 1u;
    count_ += int(anomaly) - int(old);
    if (anomaly)
      bits_[word] |= (1u << bit);
    else
      bits_[word] &= ~(1u << bit);
    head_ = (head_ + 1) % L;
    return alarm();
  }
  Scalar rate() const { return Scalar(count_) / Scalar(L); }
  bool alarm() const { return rate() > p_; }
  int count() const { return count_; }
  void reset() {
    for (auto& w : bits_) w = 0;
    count_ = head_ = 0;
  }
  static constexpr int length() { return L; }

 private:
  std::uint32_t bits_[(L + 31) / 32]{};
  int head_{0};
  int count_{0};
  Scalar p_;
};

/// A point detector followed by a sliding window: update() returns the system alarm.
template <typename Point, typename Scalar, int L> class WindowedDetector {
 public:
  WindowedDetector() = default;
  WindowedDetector(const Point& point, Scalar p) : point_(point), window_(p) {}

  /// Feeds the point detector (its update's arguments: a value, or chi-square and dof).
  template <typename... Args> bool update(Args... args) {
    lastPoint_ = point_.update(args...);
    return window_.push(lastPoint_);
  }
  bool alarm() const { return window_.alarm(); }
  bool lastPointAnomaly() const { return lastPoint_; }
  Scalar rate() const { return window_.rate(); }
  Scalar statistic() const { return point_.statistic(); }
  void reset() {
    point_.reset();
    window_.reset();
    lastPoint_ = false;
  }
  Point& point() { return point_; }

 private:
  Point point_{};
  SlidingWindow<Scalar, L> window_{};
  bool lastPoint_{false};
};

}  // namespace mars
