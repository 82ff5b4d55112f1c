#!/usr/bin/env bash
# The main job: installs missing Debian packages, builds the evaluation campaign and runs its quick
# protocol (attack detection, hovering and tracking under attack, baselines), writing report/
# with report.md, summary.json, CSVs and PNG plots; then flies a simulated identification mission
# and fits its rotor coefficients with mars-identify (report/identify/). Pass --full for the
# complete campaign protocol.
set -euo pipefail
cd "$(dirname "$0")/.."

source cmake/ensure_packages.sh
mars_ensure_packages cmake make g++ libeigen3-dev libceres-dev nlohmann-json3-dev libcli11-dev python3-matplotlib

size=--quick
[ "${1:-}" = "--full" ] && size=
cmake -S . -B build/examples -DCMAKE_BUILD_TYPE=Release -DMARS_BUILD_TESTS=OFF \
  -DMARS_BUILD_BENCHMARKS=OFF -DMARS_BUILD_IDENTIFY=ON >/dev/null
cmake --build build/examples -j"$(nproc)" --target mars_attack_demo mars_campaign mars_sim_trial mars-identify mars-replay
./build/examples/examples/mars_attack_demo
echo
MARS_PLOTS_SCRIPT=examples/campaign/plots.py ./build/examples/examples/mars_campaign $size --out report
echo
echo "== mars-identify on a simulated x500 identification flight (90 s, SITL sensor noise) =="
mkdir -p report/identify
./build/examples/examples/mars_sim_trial --mission ident --seconds 90 --log report/identify/ident_flight.csv
MARS_IDENTIFY_PLOT=identify/plot_fit.py ./build/examples/identify/mars-identify report/identify/ident_flight.csv \
  --vehicle x500 --out report/identify/x500_coefficients.json
echo
echo "== mars-replay: MARS offline over that flight with its coefficients, and with an injected AR-DoS =="
./build/examples/identify/mars-replay report/identify/ident_flight.csv --coefficients report/identify/x500_coefficients.json \
  --out report/replay
./build/examples/identify/mars-replay report/identify/ident_flight.csv --coefficients report/identify/x500_coefficients.json \
  --out report/replay_ar_dos --inject ar-dos --inject-at 20
echo "open report/report.md (plots in report/figures/), report/identify/x500_coefficients_report/report.md"
echo "and report/replay/report.md"
