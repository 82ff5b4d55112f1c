// Host platform of the firmware benchmark: stdout, no tick counter.
#include <cstdio>
#include <cstdlib>

#include "platform.hpp"

namespace mars::firmware {
void platformInit() {}
void platformPuts(const char* s) { std::fputs(s, stdout); }
std::uint32_t platformTicks() { return 0; }
std::uint32_t platformElapsed(std::uint32_t, std::uint32_t) { return 0; }
bool platformCounts() { return false; }
void platformExit(int code) { std::exit(code); }
}  // namespace mars::firmware
