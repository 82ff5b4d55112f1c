# Google Benchmark microbenchmarks land here (issue: benchmarks and target CPUs).
