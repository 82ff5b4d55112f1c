#pragma once
/// @file
/// Storage of a delayed fusion horizon (ResilientEstimator with a Delay capacity): a ring of K
/// input samples, oldest first, and a queue of Q stamped aiding measurements waiting for the
/// horizon. Fixed capacity, no heap; an empty specialisation for K = 0.

#include <cstdint>

namespace mars::detail {

template <typename Entry, typename Aiding, int K, int Q = 16> class DelayLine {
  static_assert(K > 0 && Q > 0, "a delay line holds at least one sample and one measurement");

 public:
  static constexpr int kCapacity = K;
  static constexpr int kQueueCapacity = Q;

  int size() const { return count_; }
  bool empty() const { return count_ == 0; }
  bool full() const { return count_ == K; }
  /// The oldest sample; only while !empty().
  const Entry& front() const { return ring_[head_]; }
  /// The i-th sample from the oldest, i < size().
  Entry& at(int i) { return ring_[(head_ + i) % K]; }
  void pop() {
    head_ = (head_ + 1) % K;
    --count_;
  }
  /// Appends a slot and returns it; only while !full().
  Entry& push() {
    Entry& e = ring_[(head_ + count_) % K];
    ++count_;
    return e;
  }

  int queued() const { return queued_; }
  bool queueFull() const { return queued_ == Q; }
  const Aiding& queuedAt(int i) const { return queue_[i]; }
  /// Appends a measurement; only while !queueFull().
  Aiding& enqueue() { return queue_[queued_++]; }
  /// Removes the i-th queued measurement, keeping the others in arrival order.
  void dequeue(int i) {
    for (int j = i + 1; j < queued_; ++j) queue_[j - 1] = queue_[j];
    --queued_;
  }
  /// Index of the earliest-stamped queued measurement stamped at or before tUs, -1 if none.
  int dueBy(std::int64_t tUs) const {
    int best = -1;
    for (int i = 0; i < queued_; ++i)
      if (queue_[i].tUs <= tUs && (best < 0 || queue_[i].tUs < queue_[best].tUs)) best = i;
    return best;
  }
  /// Index of the earliest-stamped queued measurement, -1 if none.
  int earliest() const { return dueBy(INT64_MAX); }

  void clear() { head_ = count_ = queued_ = 0; }

 private:
  Entry ring_[K]{};
  Aiding queue_[Q]{};
  int head_{0}, count_{0}, queued_{0};
};

/// No delay line (K = 0): nothing stored.
template <typename Entry, typename Aiding, int Q> class DelayLine<Entry, Aiding, 0, Q> {};

}  // namespace mars::detail
