// Must not compile: a measurement model without finite().
#include <mars/mars.hpp>
struct NoFinite {
  static constexpr int Dim = 1;
  using Measurement = Eigen::Matrix<double, 1, 1>;
  template <typename State> Measurement predict(const State& x, Eigen::Matrix<double, 1, State::DoF>*) const {
    return Measurement(-x.p.z());
  }
  Measurement residual(const Measurement& z, const Measurement& h) const { return z - h; }
};
int main() {
  mars::Mars<double, 4> m;
  mars::SensorChannels<double> ch;
  const Eigen::Matrix<double, 1, 1> z(1.0), R(0.01);
  return int(mars::Status(m.onMeasurement(0, NoFinite{}, z, R, ch)));
}
