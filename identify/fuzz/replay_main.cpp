// Replay driver for a fuzz target without libFuzzer: runs the files named on the command line,
// writes the seeds as a libFuzzer corpus (--write-seeds DIR), or (--mutations N, 3000 without
// arguments) runs the target's seeds and a fixed number of deterministic mutations of them
// (bit flips, byte changes, truncation, insertion, duplication of a chunk). Any crash or
// sanitizer report fails the test.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "fuzz_common.hpp"

namespace {
std::uint64_t next(std::uint64_t& s) {
  s ^= s << 13;
  s ^= s >> 7;
  s ^= s << 17;
  return s;
}
void run(const std::string& in) { LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(in.data()), in.size()); }
}  // namespace

int main(int argc, char** argv) {
  std::string seedsDir;
  long mutations = -1;
  std::vector<std::string> files;
  CLI::App app{"replays a fuzz target: files, its seeds as a corpus, or deterministic mutations of them",
               "mars_fuzz_replay"};
  app.add_option("--write-seeds", seedsDir, "write the target's seeds into this directory (a libFuzzer corpus)");
  app.add_option("--mutations", mutations, "run the seeds and this many deterministic mutations of them")
      ->check(CLI::NonNegativeNumber);
  app.add_option("FILES", files, "inputs to run");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
  if (!seedsDir.empty()) {  // corpus for libFuzzer
    int i = 0;
    for (const auto& s : marsFuzzSeeds()) {
      const std::string path = seedsDir + "/seed_" + std::to_string(i++);
      std::FILE* f = std::fopen(path.c_str(), "wb");
      if (!f || std::fwrite(s.data(), 1, s.size(), f) != s.size())
        return std::fprintf(stderr, "cannot write %s\n", path.c_str()), 1;
      std::fclose(f);
    }
    return 0;
  }
  if (mutations < 0 && files.empty()) mutations = 3000;  // no arguments: the default mutation run
  if (mutations < 0) {
    for (const auto& file : files) {
      std::FILE* f = std::fopen(file.c_str(), "rb");
      if (!f) return std::fprintf(stderr, "cannot open %s\n", file.c_str()), 1;
      std::string s;
      char buf[4096];
      std::size_t n;
      while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) s.append(buf, n);
      std::fclose(f);
      run(s);
    }
    return 0;
  }
  const std::vector<std::string> seeds = marsFuzzSeeds();
  std::uint64_t rng = 0x9e3779b97f4a7c15ull;
  long runs = 0;
  for (const auto& s : seeds) {
    run(s);
    ++runs;
    for (std::size_t cut = 0; cut < s.size(); cut += 1 + s.size() / 64) run(s.substr(0, cut)), ++runs;
  }
  for (long m = 0; m < mutations; ++m) {
    std::string s = seeds[std::size_t(next(rng) % seeds.size())];
    const int edits = 1 + int(next(rng) % 4);
    for (int e = 0; e < edits && !s.empty(); ++e) {
      const std::size_t pos = std::size_t(next(rng) % s.size());
      switch (next(rng) % 5) {
        case 0:
          s[pos] = char(s[pos] ^ char(1u << (next(rng) % 8)));
          break;
        case 1:
          s[pos] = char(next(rng));
          break;
        case 2:
          s.resize(pos);
          break;
        case 3:
          s.insert(pos, 1 + next(rng) % 8, char(next(rng)));
          break;
        default: {
          const std::size_t len = std::min<std::size_t>(s.size() - pos, 1 + next(rng) % 32);
          s.insert(pos, s.substr(pos, len));
        }
      }
    }
    run(s);
    ++runs;
  }
  std::printf("%ld inputs ran without a crash\n", runs);
  return 0;
}
