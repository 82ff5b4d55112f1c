// Cortex-M7 (qemu mps2-an500) platform of the firmware benchmark: vector table and reset handler,
// FPU enable, ARM semihosting for output and exit, SysTick as the tick counter (under
// qemu -icount shift=0 the virtual clock advances one nanosecond per instruction).
#include <cstdint>

#include "platform.hpp"

extern "C" {
extern std::uint32_t __data_load, __data_start, __data_end, __bss_start, __bss_end, __stack_top;
extern void (*__init_array_start[])();
extern void (*__init_array_end[])();
int main();
void Reset_Handler();
void Default_Handler() {
  for (;;) mars::firmware::platformExit(3);
}
}

namespace {
volatile std::uint32_t& reg(std::uintptr_t a) { return *reinterpret_cast<volatile std::uint32_t*>(a); }
constexpr std::uintptr_t kSystCsr = 0xE000E010, kSystRvr = 0xE000E014, kSystCvr = 0xE000E018, kCpacr = 0xE000ED88;

int semihost(int op, const void* arg) {
  register int r0 __asm__("r0") = op;
  register const void* r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}
}  // namespace

__attribute__((section(".isr_vector"), used)) void (*const kVectors[16])() = {
    reinterpret_cast<void (*)()>(&__stack_top),
    Reset_Handler,
    Default_Handler,
    Default_Handler,
    Default_Handler,
    Default_Handler,
    Default_Handler,
    nullptr,
    nullptr,
    nullptr,
    nullptr,
    Default_Handler,
    Default_Handler,
    nullptr,
    Default_Handler,
    Default_Handler};

extern "C" void Reset_Handler() {
  std::uint32_t* src = &__data_load;
  for (std::uint32_t* dst = &__data_start; dst < &__data_end;) *dst++ = *src++;
  for (std::uint32_t* dst = &__bss_start; dst < &__bss_end;) *dst++ = 0;
  reg(kCpacr) |= 0xFu << 20;  // CP10, CP11: full access to the FPU
  __asm__ volatile("dsb\n isb" ::: "memory");
  for (auto f = __init_array_start; f < __init_array_end; ++f) (*f)();
  mars::firmware::platformExit(main());
}

namespace mars::firmware {
void platformInit() {
  reg(kSystRvr) = 0x00FFFFFF;
  reg(kSystCvr) = 0;
  reg(kSystCsr) = 0x5;  // enable, processor clock, no interrupt
}
void platformPuts(const char* s) { semihost(0x04, s); }  // SYS_WRITE0
std::uint32_t platformTicks() { return reg(kSystCvr); }
std::uint32_t platformElapsed(std::uint32_t start, std::uint32_t end) { return (start - end) & 0x00FFFFFFu; }
bool platformCounts() { return true; }
void platformExit(int code) {
  // SYS_EXIT: ADP_Stopped_ApplicationExit (qemu exits 0) or RunTimeErrorUnknown (qemu exits 1)
  semihost(0x18, reinterpret_cast<const void*>(std::uintptr_t(code == 0 ? 0x20026 : 0x20023)));
  for (;;) {}
}
}  // namespace mars::firmware
