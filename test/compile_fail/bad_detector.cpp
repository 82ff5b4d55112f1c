// Must not compile: a point detector without kInput (the statistic it consumes).
#include <mars/mars.hpp>
struct NoInputKind {
  bool update(double) { return false; }
  double statistic() const { return 0; }
  void reset() {}
};
int main() {
  mars::Mars<double, 4, NoInputKind> m;
  (void)m;
}
