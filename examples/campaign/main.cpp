// mars-campaign: the paper's evaluation protocol on mars::sim.
//   mars_campaign [--quick] [--out DIR] [--jobs N] [--shard K/N]    run (a shard of) the protocol
//   mars_campaign --merge DIR1,DIR2,... [--quick] [--out DIR]         merge shard outputs, report
// Writes DIR/trials.csv (one line per number), and unless sharding DIR/report.md,
// DIR/summary.json and DIR/figures/*.csv (+ PNGs via /usr/bin/python3 and matplotlib).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <thread>

#include <CLI/CLI.hpp>

#include "report.hpp"

namespace {
using namespace campaign;

void writeRows(const std::string& path, const std::vector<Row>& rows) {
  std::ofstream f(path);
  f.precision(12);
  f << "experiment,label,key,value\n";
  for (const Row& r : rows)
    for (const auto& [k, v] : r.v) f << r.experiment << "," << r.label << "," << k << "," << v << "\n";
}

bool readRows(const std::string& path, std::vector<Row>* rows) {
  std::ifstream f(path);
  if (!f) return false;
  std::string line;
  std::getline(f, line);
  Row cur;
  std::string lastKey;
  while (std::getline(f, line)) {
    std::stringstream ss(line);
    std::string e, l, k, v;
    std::getline(ss, e, ',');
    std::getline(ss, l, ',');
    std::getline(ss, k, ',');
    std::getline(ss, v, ',');
    // a row ends when its keys wrap around (keys are written sorted within a row)
    if (!cur.experiment.empty() && (e != cur.experiment || l != cur.label || k <= lastKey)) {
      rows->push_back(cur);
      cur = Row{};
    }
    cur.experiment = e;
    cur.label = l;
    cur.v[k] = std::atof(v.c_str());
    lastKey = k;
  }
  if (!cur.experiment.empty()) rows->push_back(cur);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  Size size;
  size.quick = false;
  int jobsN = int(std::max(1u, std::thread::hardware_concurrency()));
  int shardK = 1, shardN = 1;
  std::string merge, shard, only;
  CLI::App app{"mars-campaign: the paper's evaluation protocol on mars::sim", "mars-campaign"};
  app.add_flag("--quick", size.quick, "the quick protocol (CI)");
  app.add_option("--out", size.outDir, "output directory")->capture_default_str();
  app.add_option("--jobs", jobsN, "worker threads")->check(CLI::Range(1, 1024))->capture_default_str();
  app.add_option("--shard", shard, "run shard K of N (K/N); merge the shards' outputs with --merge");
  app.add_option("--only", only,
                 "run only these experiments (EXP1,EXP2,...: estimation, detection, hover, tracking, "
                 "realcase, falsealarm, stealth, wind, faults, shapes); the report then covers only them");
  app.add_option("--wind-prior", gWindPrior,
                 "the resilient estimator's initial horizontal wind sigma, m/s (0: the default, "
                 "RseDisturbanceNoise::withDefaults); the trade-off of docs/disturbance.md")
      ->check(CLI::Range(0.0, 50.0));
  app.add_option("--wind-density", gWindDensity,
                 "the resilient estimator's horizontal wind density, m/s/sqrt(s) (0: the default)")
      ->check(CLI::Range(0.0, 10.0));
  app.add_option("--merge", merge, "merge the trials.csv of these shard directories (DIR1,DIR2,...)");
  try {
    app.parse(argc, argv);
    if (!shard.empty() && (std::sscanf(shard.c_str(), "%d/%d", &shardK, &shardN) != 2 || shardK < 1 || shardK > shardN))
      throw CLI::ValidationError("--shard", "expected K/N with 1 <= K <= N, got " + shard);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "mars-campaign: %s\nrun mars-campaign --help for the options\n", e.what());
    return 2;
  }
  if (size.quick) {
    size.detectionSets = 3;
    size.hoverMissions = 2;
    size.trackingMissions = 1;
    size.estimationSeconds = 100;
    size.falseAlarmSeeds = 1;
    size.falseAlarmSeconds = 60;
    size.stealthSeeds = 1;
    size.windSeeds = 2;
    size.shapeSeeds = 1;
  }
  std::filesystem::create_directories(size.outDir + "/figures");
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<Row> rows;
  if (!merge.empty()) {
    std::stringstream ss(merge);
    std::string dir;
    while (std::getline(ss, dir, ','))
      if (!readRows(dir + "/trials.csv", &rows)) {
        std::fprintf(stderr, "cannot read %s/trials.csv\n", dir.c_str());
        return 1;
      }
    // the figure series the shards wrote (the ROC is recomputed from the rows)
    std::stringstream dirs(merge);
    while (std::getline(dirs, dir, ','))
      for (const auto& f : std::filesystem::directory_iterator(dir + "/figures"))
        if (f.path().extension() == ".csv" && f.path().filename() != "roc.csv")
          std::filesystem::copy_file(f.path(), size.outDir + "/figures/" + f.path().filename().string(),
                                     std::filesystem::copy_options::overwrite_existing);
  } else {
    std::vector<Job> all = allJobs(size);
    if (!only.empty()) {
      const std::string list = "," + only + ",";
      all.erase(std::remove_if(all.begin(), all.end(),
                               [&](const Job& j) { return list.find("," + j.experiment + ",") == std::string::npos; }),
                all.end());
    }
    std::vector<const Job*> mine;
    for (std::size_t i = 0; i < all.size(); ++i)
      if (int(i % std::size_t(shardN)) == shardK - 1) mine.push_back(&all[i]);
    rows.resize(mine.size());
    std::atomic<std::size_t> next{0}, done{0};
    std::mutex io;
    auto worker = [&] {
      for (std::size_t i; (i = next++) < mine.size();) {
        rows[i] = mine[i]->run();
        const std::size_t d = ++done;
        std::lock_guard<std::mutex> lock(io);
        const int w = 40, filled = int(w * d / mine.size());
        std::fprintf(stderr, "\r[%s%s] %zu/%zu %-10s", std::string(std::size_t(filled), '#').c_str(),
                     std::string(std::size_t(w - filled), ' ').c_str(), d, mine.size(), mine[i]->experiment.c_str());
      }
    };
    std::vector<std::thread> pool;
    for (int t = 0; t < jobsN; ++t) pool.emplace_back(worker);
    for (auto& t : pool) t.join();
    std::fprintf(stderr, "\n");
  }
  writeRows(size.outDir + "/trials.csv", rows);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (shardN > 1 && merge.empty()) {
    std::printf("shard %d/%d: %zu trials in %.1f s -> %s/trials.csv\n", shardK, shardN, rows.size(), wall,
                size.outDir.c_str());
    return 0;
  }
  Report(rows, size, wall).write();
  std::printf("%zu trials in %.1f s: %s/report.md, %s/summary.json\n", rows.size(), wall, size.outDir.c_str(),
              size.outDir.c_str());
  const char* plots = std::getenv("MARS_PLOTS_SCRIPT");
  if (plots && *plots) {
    const std::string cmd = std::string("/usr/bin/python3 ") + plots + " " + size.outDir;
    if (std::system(cmd.c_str()) != 0) std::fprintf(stderr, "plots failed (is python3-matplotlib installed?)\n");
  }
  return 0;
}
