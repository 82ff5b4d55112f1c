// Must not compile: a block pattern of the wrong shape (3 x 3 blocks for a 12-dof state).
#include "identity_model.hpp"
struct WrongBlocks : IdentityModel {
  static constexpr mars::BlockPattern<3> kJacobianBlocks = mars::blockPattern("I00", "0I0", "00I");
};
int main() { return predictOnce<WrongBlocks>(); }
