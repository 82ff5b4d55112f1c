// Must not compile: a noise pattern that is not symmetric (block (0, 1) non-zero, block (1, 0) zero).
#include "identity_model.hpp"
struct AsymmetricNoise : IdentityModel {
  static constexpr mars::BlockPattern<4> kJacobianBlocks = mars::blockPattern("IS00", "0I00", "00I0", "000I");
  static constexpr mars::BlockPattern<4> kNoiseBlocks = mars::blockPattern("GG00", "0G00", "00G0", "000G");
};
int main() { return predictOnce<AsymmetricNoise>(); }
