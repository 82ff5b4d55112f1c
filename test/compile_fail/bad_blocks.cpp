// Must not compile: a block pattern of the wrong shape (3 x 3 blocks for a 12-dof state).
#include <mars/mars.hpp>
struct WrongBlocks {
  using Input = mars::RseInput<double>;
  static constexpr unsigned char kJacobianBlocks[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  bool inputFinite(const Input&) const { return true; }
  mars::NavState<double> propagate(const mars::NavState<double>& x, const Input&, double,
                                   Eigen::Matrix<double, 12, 12>* F, Eigen::Matrix<double, 12, 12>* Q) const {
    if (F) F->setIdentity();
    if (Q) Q->setZero();
    return x;
  }
};
int main() {
  mars::Ekf<mars::NavState<double>> ekf;
  return int(ekf.predict(WrongBlocks{}, mars::RseInput<double>{}, 0.01));
}
