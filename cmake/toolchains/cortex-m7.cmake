# Cortex-M7 bare metal (arm-none-eabi, Debian's gcc-arm-none-eabi + libnewlib-arm-none-eabi +
# libstdc++-arm-none-eabi-newlib). Builds bench/firmware only; its executables run under
# qemu-system-arm's mps2-an500 machine (CTest uses the emulator below).
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR cortex-m7)
set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)
set(MARS_M7_ARCH "-mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -mthumb")
set(CMAKE_C_FLAGS_INIT "${MARS_M7_ARCH}")
set(CMAKE_CXX_FLAGS_INIT "${MARS_M7_ARCH} -fno-exceptions -fno-rtti -fno-threadsafe-statics -ffunction-sections -fdata-sections")
set(CMAKE_EXE_LINKER_FLAGS_INIT "${MARS_M7_ARCH} -nostartfiles -specs=nano.specs -specs=nosys.specs -Wl,--gc-sections")
# -icount shift=0: the virtual clock advances 1 ns per instruction (the firmware counts with it)
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-system-arm;-M;mps2-an500;-nographic;-monitor;none;-semihosting;-icount;shift=0;-kernel)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)  # Eigen's header-only package config from the host
