// Must not compile: a process model whose propagate() takes no Jacobian pointers.
#include <mars/mars.hpp>
struct WrongPropagate {
  using Input = mars::RseInput<double>;
  bool inputFinite(const Input&) const { return true; }
  mars::NavState<double> propagate(const mars::NavState<double>& x, const Input&, double) const { return x; }
};
int main() {
  mars::Ekf<mars::NavState<double>> ekf;
  return int(ekf.predict(WrongPropagate{}, mars::RseInput<double>{}, 0.01));
}
