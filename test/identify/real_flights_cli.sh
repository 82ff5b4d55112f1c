#!/bin/bash
# The real-flight commands of docs/identify.md, as written, on the two shared 5-inch flights
# (../shared/data, not part of this repository): each exits 0 and writes its files. Exit 77
# (skipped) when the flights are absent.
#   real_flights_cli.sh MARS_IDENTIFY SOURCE_DIR SHARED_DIR WORK_DIR
set -u
tool=$1 src=$2 shared=$3 work=$4
a=$shared/data/indiflight-okt24/flight.csv b=$shared/data/indiflight-okt25/flight.csv
[ -r "$a" ] && [ -r "$b" ] || { echo "skipped: $shared/data/indiflight-okt2{4,5} absent"; exit 77; }
map=$src/identify/mappings/indiflight.json
rm -rf "$work" && mkdir -p "$work" || exit 1
fail() { echo "FAIL: $*"; exit 1; }
# one flight, the documented options
"$tool" "$a" --mapping "$map" --fit-inertia --t0 6 --rotor-delay 0.02 --out "$work/okt24.json" --no-plot \
  > "$work/one.txt" 2> "$work/one.err" || { cat "$work/one.err"; fail "one flight"; }
test -s "$work/okt24.json" && test -s "$work/okt24_report/report.md" || fail "one flight: files"
# each flight on its defaults
for f in "$a" "$b"; do
  "$tool" "$f" --mapping "$map" --out "$work/default.json" --no-plot > /dev/null 2> "$work/default.err" ||
    { cat "$work/default.err"; fail "defaults on $f"; }
done
# both flights: shared coefficients, leave-one-flight-out validation in the report and the file
"$tool" "$a" "$b" --mapping "$map" --fit-inertia --rotor-delay 0.015 --out "$work/both.json" --no-plot \
  > "$work/both.txt" 2> "$work/both.err" || { cat "$work/both.err"; fail "two flights"; }
grep -q "Cross-flight validation" "$work/both.txt" || fail "two flights: no cross-flight table"
grep -q '"r2_leave_one_flight_out"' "$work/both.json" || fail "two flights: no cross-flight R^2 in the file"
[ "$(grep -c '^| `' "$work/both.txt")" -eq 2 ] || fail "two flights: expected 2 rows in the cross-flight table"
echo "ok"
