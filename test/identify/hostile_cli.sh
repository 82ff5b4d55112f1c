#!/usr/bin/env bash
# mars-identify under hostile input (issue 21): every case exits 1 with a message naming the
# problem, leaves no output file behind, runs no command and stays within its memory budget.
#   hostile_cli.sh MARS_IDENTIFY GOOD_LOG.csv WORK_DIR [--no-memory-limit]
# GOOD_LOG.csv: a simulator identification log that fits (identify_cli_sim writes one).
set -u
tool=$1 good=$2 d=$3
limit=1
[ "${4:-}" = "--no-memory-limit" ] && limit=0  # sanitizer builds reserve terabytes of address space
rm -rf "$d" && mkdir -p "$d" || exit 2
# The first 20 s of the good log: the cases below are about refusals, not about the fit, and the
# reference fits they need run seven times (under the sanitizers a fit of the whole 90 s log takes
# about 45 s; 20 s of the identification manoeuvres still give a usable fit).
head -n 5001 "$2" > "$d/good.csv" && good=$d/good.csv
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

# expect_error NAME PATTERN ARGS...: exit 1, stderr matching PATTERN, nothing written in $d/out
expect_error() {
  local name=$1 pattern=$2
  shift 2
  rm -rf "$d/out" && mkdir -p "$d/out"
  local rc=0
  if [ $limit = 1 ]; then
    (ulimit -v 1048576; exec "$tool" "$@" --out "$d/out/c.json" --no-plot) > "$d/$name.out" 2> "$d/$name.err" || rc=$?
  else
    "$tool" "$@" --out "$d/out/c.json" --no-plot > "$d/$name.out" 2> "$d/$name.err" || rc=$?
  fi
  [ $rc -eq 1 ] || fail "$name: exit status $rc, expected 1 ($(head -c 300 "$d/$name.err"))"
  grep -Eq "$pattern" "$d/$name.err" || fail "$name: message does not match /$pattern/: $(head -c 300 "$d/$name.err")"
  [ -z "$(ls -A "$d/out")" ] || fail "$name: left files behind: $(ls -A "$d/out" | tr '\n' ' ')"
}

header=$(head -n 1 "$good")
# 1. a simulator-schema CSV with 100 tachometer columns (no mapping): 96 more appended to every row
extra=$(seq 5 100 | sed 's/^/tach/' | paste -sd, -)
ones=$(seq 5 100 | sed 's/.*/1/' | paste -sd, -)
awk -v h="$extra" -v o="$ones" 'NR == 1 { print $0 "," h ",pad"; next } NR < 400 { print $0 "," o ",0" }' "$good" > "$d/tach100.csv"
expect_error many_rotors 'rotor' "$d/tach100.csv"

# 2. a last time stamp far in the future: the resampling grid would not fit in memory
for t in 1e6 1e9 1e308; do
  { cat "$good"; tail -n 1 "$good" | sed "s/^[^,]*,/$t,/"; } > "$d/t$t.csv"
  expect_error "late_stamp_$t" 'limit|gap|span' "$d/t$t.csv"
done

# 5. one physically implausible cell: an accelerometer reading of 1e30 m/s^2
col=$(echo "$header" | tr ',' '\n' | grep -n '^acc_x$' | cut -d: -f1)
awk -F, -v OFS=, -v c="$col" 'NR == 200 { $c = "1e30" } { print }' "$good" > "$d/acc1e30.csv"
expect_error accel_1e30 'line 200.*acc_x|acc_x.*line 200' "$d/acc1e30.csv"
# ... and a rotor normal of [1e300, 1e300, 0] in a vehicle file
cat > "$d/vehicle.json" <<'EOF'
{ "name": "bad", "mass_kg": 2.0, "inertia_kg_m2": [0.02, 0.02, 0.04],
  "rotors": [ { "position": [0.2, 0.2, 0], "spin": "ccw", "normal": [1e300, 1e300, 0] },
              { "position": [-0.2, -0.2, 0], "spin": "ccw" }, { "position": [0.2, -0.2, 0], "spin": "cw" },
              { "position": [-0.2, 0.2, 0], "spin": "cw" } ] }
EOF
expect_error huge_normal 'normal' "$good" --vehicle "$d/vehicle.json"

# 4. outputs are atomic as a set: the coefficient file cannot be written
: > "$d/a_file"
mkdir -p "$d/is_a_dir"
for target in "$d/a_file/c.json" "$d/is_a_dir"; do
  rc=0
  "$tool" "$good" --out "$target" --report "$d/rep_atomic" --no-plot > /dev/null 2> "$d/atomic.err" || rc=$?
  [ $rc -eq 1 ] || fail "unwritable --out $target: exit status $rc, expected 1"
  grep -Eq 'c.json|is_a_dir|write|create' "$d/atomic.err" || fail "unwritable --out $target: $(cat "$d/atomic.err")"
  [ ! -e "$d/rep_atomic" ] || fail "unwritable --out $target: the report directory was left behind"
done
[ -d "$d/is_a_dir" ] && [ -z "$(ls -A "$d/is_a_dir")" ] || fail "the directory given as --out was changed"
# a re-run that fails on the JSON keeps the earlier report and coefficient file as they were
"$tool" "$good" --out "$d/keep/c.json" --no-plot > /dev/null 2>&1 || fail "the reference fit failed"
cp "$d/keep/c_report/report.md" "$d/report.before"
chmod 000 "$d/keep" 2>/dev/null
rc=0
"$tool" "$good" --out "$d/keep/c.json/x.json" --report "$d/keep/c_report" --no-plot --holdout 0.3 > /dev/null 2>&1 || rc=$?
chmod 755 "$d/keep"
[ $rc -eq 1 ] || fail "re-run with an unwritable JSON: exit status $rc, expected 1"
cmp -s "$d/keep/c_report/report.md" "$d/report.before" || fail "re-run with an unwritable JSON replaced report.md"
[ -z "$(ls -A "$d/keep" | grep -v '^c.json$' | grep -v '^c_report$')" ] || fail "re-run left files: $(ls -A "$d/keep")"

# 3. a --report path with a single quote runs no command (the plot gets an argument vector)
mkdir -p "$d/q"
weird="$d/it's'; touch $d/pwned; echo '"
rc=0
MARS_IDENTIFY_PLOT=/bin/true "$tool" "$good" --out "$d/q/c.json" --report "$weird" > /dev/null 2>&1 || rc=$?
[ $rc -eq 0 ] || fail "quoted --report: exit status $rc, expected 0"
[ ! -e "$d/pwned" ] || fail "quoted --report ran a shell command"
[ -s "$weird/report.md" ] || fail "quoted --report: no report.md in the quoted directory"

# 6. --holdout 0: no held-out score, reported as none (not 0)
rc=0
"$tool" "$good" --out "$d/h0/c.json" --holdout 0 --no-plot > /dev/null 2>&1 || rc=$?
[ $rc -eq 0 ] || fail "--holdout 0: exit status $rc"
grep -q '"r2_test": *{ *}' "$d/h0/c.json" 2>/dev/null || grep -q '"r2_test": *null' "$d/h0/c.json" 2>/dev/null ||
  fail "--holdout 0: r2_test should be empty: $(grep -A3 r2_test "$d/h0/c.json" | tr '\n' ' ')"
grep -q '| *none *|' "$d/h0/c_report/report.md" 2>/dev/null || grep -q 'none' "$d/h0/c_report/report.md" 2>/dev/null ||
  fail "--holdout 0: the report does not say the held-out score is none"

# usage errors exit 2
rc=0; "$tool" "$good" --holdout abc > /dev/null 2>&1 || rc=$?
[ $rc -eq 2 ] || fail "--holdout abc: exit status $rc, expected 2"
rc=0; "$tool" "$good" --no-such-option > /dev/null 2>&1 || rc=$?
[ $rc -eq 2 ] || fail "unknown option: exit status $rc, expected 2"

echo "$failures failure(s)"
[ $failures -eq 0 ]
