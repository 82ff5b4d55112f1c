#pragma once
/// @file
/// The bookkeeping of a delayed fusion horizon (AidingParams::fixDelayS), shared by both
/// estimators: the output predictor's state and clock, a ring of K input samples waiting for the
/// horizon (each with the output's state after it), a queue of Q stamped fixes and headings, and
/// the correction of the output by what the filter learned at the horizon. Fixed capacity, no
/// heap. The estimator owns the filter and drives it.
///
/// The correction: after the filter predicted to sample i's time, dx = x_h [-] (x_i [+] (C -
/// c_i)), with C the sum of the corrections so far and c_i its value when sample i was pushed;
/// the estimate moves by dx and C grows by it. A fix fused at the horizon reaches the estimate
/// one sample later; what it implies further (a velocity correction's position) over the next
/// fixDelayS. One [-] and two [+] per step, whatever the line's length.
///
/// Measurements of any model (a magnetometer, a barometer) are held as well: the model, z, R
/// and the caller's channel are copied into one of Q fixed payload slots, with the estimator's
/// function that fuses them (type erasure without the heap: a function pointer per model type).

#include <cstddef>
#include <cstdint>
#include <new>
#include <type_traits>

#include "mars/core/math.hpp"
#include "mars/core/status.hpp"

namespace mars::detail {

/// A fix (p, v), a heading (psi) or a measurement of any model (fuse set) waiting for the horizon.
template <typename Scalar> struct HeldAiding {
  std::int64_t tUs{0};
  Vector3<Scalar> p{Vector3<Scalar>::Zero()}, v{Vector3<Scalar>::Zero()};
  Scalar psi{0};
  bool heading{false};
  /// A measurement of any model: fuse(owner, payload) fuses the copy in payload slot `slot`;
  /// channel identifies its sensor (the order of its stamps). Null for a fix or a heading.
  Status (*fuse)(void* owner, const void* payload){nullptr};
  const void* channel{nullptr};
  int slot{-1};
};

/// What a delayed horizon holds of a measurement of any model (mars/concepts.hpp) until it
/// reaches tUs: the model, z, R and the caller's channel (which must outlive it).
template <typename Channel, typename Meas, int M> struct HeldMeasurement {
  using Scalar = typename Meas::Measurement::Scalar;
  std::int64_t tUs;
  Meas model;
  typename Meas::Measurement z;
  Eigen::Matrix<Scalar, M, M> R;
  Channel* channel;
};

template <typename State, typename Sample, int K, int Q = 16> class DelayedHorizon {
  static_assert(K > 0 && Q > 0, "a delay line holds at least one sample and one measurement");
  static_assert(Q <= 32, "the payload slots are tracked in one 32-bit mask");

 public:
  using Scalar = typename State::Scalar;
  using Tangent = typename State::Tangent;
  using Aiding = HeldAiding<Scalar>;
  struct Entry {
    std::int64_t tUs{0};
    Sample sample{};
    State x{};  ///< the output's state after the sample
    Tangent c{Tangent::Zero()};
  };

  /// Bytes of one payload slot: a measurement of any model with z, R and the model in up to 30
  /// scalars (a 3-axis magnetometer takes 15) is held; a larger one is fused on arrival (counted).
  static constexpr std::size_t kPayloadBytes = 30 * sizeof(Scalar) + 2 * sizeof(std::int64_t);
  static constexpr std::size_t kPayloadAlign = alignof(std::max_align_t) > 16 ? alignof(std::max_align_t) : 16;
  /// Whether a HeldMeasurement of this type fits a payload slot.
  template <typename Held> static constexpr bool fits() {
    return sizeof(Held) <= kPayloadBytes && alignof(Held) <= kPayloadAlign &&
           std::is_trivially_destructible<Held>::value;
  }

  State x{};                        ///< the estimate at tUs
  std::int64_t tUs{0};              ///< its time: the newest sample's
  bool active{false};               ///< the horizon is delayed (fixDelayS > 0)
  Status lastDeferred{Status::Ok};  ///< the outcome of the last held measurement the horizon fused
  /// Samples the horizon took early because the line was full: it lagged less than fixDelayS
  /// (the line is too short for the delay at this sample rate) and late fixes were fused stale.
  std::uint32_t shortfalls{0};
  /// Measurements of any model fused on arrival, at the horizon's earlier time, because they
  /// do not fit a payload slot (kPayloadBytes).
  std::uint32_t unheld{0};

  /// Starts the output at the filter's state and time, nothing held.
  void reset(const State& x0, std::int64_t t0) {
    x = x0;
    tUs = t0;
    pendingUs_ = lastFixUs_ = lastHeadingUs_ = -1;
    C_.setZero();
    head_ = count_ = queued_ = 0;
    used_ = 0;
    lastDeferred = Status::Ok;
  }

  /// The output's clock, with the rules of AidedFilter::predict: a sample at or before tUs is
  /// refused; a jump beyond maxDt waits for the next sample to confirm it (BadTimeStep); steps is
  /// 1, the sub-steps of a bridge (up to maxBridgeS), or 0 beyond it (the state held).
  Status admit(std::int64_t t, Scalar maxDt, Scalar maxBridgeS, int& steps) {
    if (t < tUs) return Status::OutOfOrder;
    if (t == tUs) return Status::BadTimeStep;
    const Scalar dt = Scalar(double(t - tUs) * 1e-6);
    steps = 1;
    if (dt > maxDt) {
      const bool confirmed = pendingUs_ >= 0 && t > pendingUs_ && Scalar(double(t - pendingUs_) * 1e-6) <= maxDt;
      if (!confirmed) {
        pendingUs_ = t;
        return Status::BadTimeStep;
      }
      steps = dt <= maxBridgeS ? int(dt / maxDt) + 1 : 0;
    }
    return Status::Ok;
  }
  /// The output predicted to t (after admit()), and the sample appended; only while !full().
  void push(const State& x1, std::int64_t t, const Sample& s) {
    pendingUs_ = -1;
    x = x1;
    tUs = t;
    Entry& e = ring_[(head_ + count_) % K];
    ++count_;
    e.tUs = t;
    e.sample = s;
    e.x = x;
    e.c = C_;
  }
  bool empty() const { return count_ == 0; }
  bool full() const { return count_ == K; }
  int size() const { return count_; }
  const Entry& front() const { return ring_[head_]; }
  void pop() {
    head_ = (head_ + 1) % K;
    --count_;
  }
  /// The oldest sample is due for the horizon fixDelayS (delayUs) behind the estimate.
  bool due(std::int64_t delayUs) const { return count_ > 0 && ring_[head_].tUs <= tUs - delayUs; }

  /// After the filter predicted to e's time: moves the estimate by what the filter learned
  /// (horizon: the filter's state). False (nothing changed) if the difference is not finite.
  bool correct(const State& horizon, const Entry& e) {
    const Tangent dx = horizon.minus(e.x.plus(Tangent(C_ - e.c)));
    const State y = x.plus(dx);
    if (!dx.allFinite() || !y.allFinite()) return false;
    C_ += dx;
    x = y;
    using std::abs;
    if (C_.cwiseAbs().maxCoeff() > Scalar(1)) {  // keep the sums small (float)
      for (int i = 0; i < count_; ++i) ring_[(head_ + i) % K].c -= C_;
      C_.setZero();
    }
    return true;
  }

  /// Whether a fix or a heading stamped t may be held: BadTimestamp beyond maxLeadUs ahead of
  /// the estimate, OutOfOrder at or before the last held one of its kind.
  Status admitHold(std::int64_t t, bool heading, std::int64_t maxLeadUs) const {
    if (t - tUs > maxLeadUs) return Status::BadTimestamp;
    if (t <= (heading ? lastHeadingUs_ : lastFixUs_)) return Status::OutOfOrder;
    return Status::Ok;
  }
  /// Holds a fix (p, v) or a heading (p null) stamped t for the horizon (after admitHold(); only
  /// while !queueFull()).
  Status hold(std::int64_t t, const Vector3<Scalar>* p, const Vector3<Scalar>* v, Scalar psi) {
    const bool heading = p == nullptr;
    (heading ? lastHeadingUs_ : lastFixUs_) = t;
    Aiding& m = queue_[queued_++];
    m.tUs = t;
    m.heading = heading;
    m.fuse = nullptr;
    m.channel = nullptr;
    m.slot = -1;
    if (p) m.p = *p;
    if (v) m.v = *v;
    m.psi = psi;
    return Status::Deferred;
  }
  bool queueFull() const { return queued_ == Q; }
  /// Index of the earliest-stamped held measurement stamped at or before t (-1: none); of two
  /// with one stamp, the one held first.
  int dueBy(std::int64_t t) const {
    int best = -1;
    for (int i = 0; i < queued_; ++i)
      if (queue_[i].tUs <= t && (best < 0 || queue_[i].tUs < queue_[best].tUs)) best = i;
    return best;
  }
  int earliest() const { return dueBy(INT64_MAX); }
  /// Removes the i-th held measurement and returns it (a payload stays readable until the next
  /// hold).
  Aiding take(int i) {
    const Aiding m = queue_[i];
    if (m.slot >= 0) used_ &= ~(std::uint32_t(1) << m.slot);
    for (int j = i + 1; j < queued_; ++j) queue_[j - 1] = queue_[j];
    --queued_;
    return m;
  }

  // ---- driving the horizon: step(entry) is the estimator's filter step to an entry (with
  // fuseDue before it), fuse(aiding) its fusion of one held measurement (returns its Status)

  /// Fuses the held measurements stamped at or before t, earliest first.
  template <typename Fuse> void fuseDue(std::int64_t t, Fuse&& fuse) {
    for (int i = dueBy(t); i >= 0; i = dueBy(t)) lastDeferred = fuse(take(i));
  }
  /// Holds a fix (p, v) or a heading (p null) stamped t; a full queue fuses its earliest first.
  template <typename Fuse>
  Status defer(std::int64_t t, const Vector3<Scalar>* p, const Vector3<Scalar>* v, Scalar psi, std::int64_t maxLeadUs,
               Fuse&& fuse) {
    const Status a = admitHold(t, p == nullptr, maxLeadUs);
    if (a != Status::Ok) return a;
    if (queueFull()) lastDeferred = fuse(take(earliest()));
    return hold(t, p, v, psi);
  }
  /// Holds a measurement of any model stamped h.tUs (a HeldMeasurement that fits()), to be fused
  /// by fn(owner, payload(slot)): BadTimestamp beyond maxLeadUs ahead of the estimate, OutOfOrder
  /// at or before one held from the same channel; a full queue fuses its earliest first.
  template <typename Held, typename Fuse>
  Status deferMeasurement(const Held& h, Status (*fn)(void*, const void*), std::int64_t maxLeadUs, Fuse&& fuse) {
    static_assert(fits<Held>(), "the measurement does not fit a payload slot (check fits() before)");
    if (h.tUs - tUs > maxLeadUs) return Status::BadTimestamp;
    for (int i = 0; i < queued_; ++i)
      if (queue_[i].fuse && queue_[i].channel == h.channel && queue_[i].tUs >= h.tUs) return Status::OutOfOrder;
    if (queueFull()) lastDeferred = fuse(take(earliest()));
    int slot = 0;
    while (used_ & (std::uint32_t(1) << slot)) ++slot;  // a free one: fewer than Q are queued
    ::new (static_cast<void*>(slots_[slot].bytes)) Held(h);
    used_ |= std::uint32_t(1) << slot;
    Aiding& m = queue_[queued_++];
    m.tUs = h.tUs;
    m.heading = false;
    m.fuse = fn;
    m.channel = h.channel;
    m.slot = slot;
    return Status::Deferred;
  }
  /// A measurement of any model stamped t for the horizon: held (true; *s Deferred or why it was
  /// refused), or, too large for a slot, counted and false: the caller fuses it now.
  template <typename Channel, typename Meas, int M, typename Fuse>
  bool holdMeasurement(std::int64_t t, const Meas& model, const typename Meas::Measurement& z,
                       const Eigen::Matrix<Scalar, M, M>& R, Channel& ch, Status (*fn)(void*, const void*), Fuse&& fuse,
                       Status& s) {
    using Held = HeldMeasurement<Channel, Meas, M>;
    if constexpr (fits<Held>()) {
      s = !model.finite(z) || !R.allFinite() ? Status::NonFinite
                                             : deferMeasurement(Held{t, model, z, R, &ch}, fn, ch.maxLeadUs, fuse);
      return true;
    } else {
      ++unheld;
      return false;
    }
  }
  /// The payload of a held measurement of any model.
  const void* payload(int slot) const { return slots_[slot].bytes; }

  /// Makes room for a sample: a full line passes its oldest to the horizon early (counted).
  template <typename Step> void makeRoom(Step&& step) {
    if (!full()) return;
    ++shortfalls;
    step(front());
    pop();
  }
  /// Passes the samples due (delayUs behind the estimate) to the horizon.
  template <typename Step> void advance(std::int64_t delayUs, Step&& step) {
    while (due(delayUs)) {
      step(front());
      pop();
    }
  }
  /// The horizon catches up with everything held (the delay switched off).
  template <typename Step, typename Fuse> void flush(Step&& step, Fuse&& fuse) {
    while (!empty()) {
      step(front());
      pop();
    }
    fuseDue(INT64_MAX, fuse);
  }

  // ---- what the estimators report
  Status deferred() const { return lastDeferred; }
  std::uint32_t shortfallCount() const { return shortfalls; }
  std::uint32_t unheldCount() const { return unheld; }
  std::int64_t lagUs(std::int64_t filterUs) const { return active ? tUs - filterUs : 0; }

 private:
  struct alignas(kPayloadAlign) Slot {
    unsigned char bytes[kPayloadBytes];
  };
  Entry ring_[K]{};
  Aiding queue_[Q]{};
  Slot slots_[Q];
  std::uint32_t used_{0};
  Tangent C_{Tangent::Zero()};
  std::int64_t pendingUs_{-1}, lastFixUs_{-1}, lastHeadingUs_{-1};
  int head_{0}, count_{0}, queued_{0};
};

/// No delay line: nothing held, nothing to report.
struct NoDelayedHorizon {
  Status deferred() const { return Status::Ok; }
  std::uint32_t shortfallCount() const { return 0; }
  std::uint32_t unheldCount() const { return 0; }
  std::int64_t lagUs(std::int64_t) const { return 0; }
  int size() const { return 0; }
};

/// DelayedHorizon for K > 0, else nothing stored.
template <typename State, typename Sample, int K>
using DelayedHorizonOf = std::conditional_t<(K > 0), DelayedHorizon<State, Sample, (K > 0 ? K : 1)>, NoDelayedHorizon>;

}  // namespace mars::detail
