#pragma once
// What the firmware needs from its platform: text output, a tick counter, exit.
#include <cstdint>

namespace mars::firmware {
void platformInit();
void platformPuts(const char* s);
/// A free-running counter (M7 under qemu -icount: SysTick; host: 0).
std::uint32_t platformTicks();
/// Elapsed ticks between two readings (the counter may count down and wrap).
std::uint32_t platformElapsed(std::uint32_t start, std::uint32_t end);
[[noreturn]] void platformExit(int code);
/// Whether platformTicks() counts (false on the host build).
bool platformCounts();
}  // namespace mars::firmware
