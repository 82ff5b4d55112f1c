// Must not compile: a block pattern with a character that names no block kind ("X").
#include "identity_model.hpp"
struct WrongKind : IdentityModel {
  static constexpr mars::BlockPattern<4> kJacobianBlocks = mars::blockPattern("IX00", "0I00", "00I0", "000I");
};
int main() { return predictOnce<WrongKind>(); }
