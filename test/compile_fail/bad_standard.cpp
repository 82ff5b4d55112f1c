// Must not compile: a standard estimator without health().
#include <mars/mars.hpp>
struct NoHealth : mars::StandardEstimator<double> {
  using mars::StandardEstimator<double>::StandardEstimator;
  void health() const {}
};
struct Config : mars::MarsConfig<double, 4> {
  using Standard = NoHealth;
};
int main() {
  mars::MarsPipeline<double, 4, Config> m;
  (void)m;
}
