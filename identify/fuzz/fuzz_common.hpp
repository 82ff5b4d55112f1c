#pragma once
// Shared by the fuzz targets: the entry point libFuzzer calls, and seed inputs for the replay
// driver (a small deterministic mutation fuzzer that runs under CTest with any compiler).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

/// Valid example inputs of the target (mutated by the replay driver).
std::vector<std::string> marsFuzzSeeds();
