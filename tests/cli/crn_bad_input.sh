#!/usr/bin/env bash
# crnfrac generate / rings: impossible input gives one error line, exit status 2 and no file;
# a small deck runs end to end and rings reads the result.
set -u
fail() { echo "FAIL: $*" >&2; exit 1; }
expect_input_error() {  # description, then the generate arguments
  local what=$1; shift
  rm -f out.h5
  "$CRNFRAC" generate "$@" -o out.h5 -q >stdout.txt 2>stderr.txt
  local status=$?
  [ $status -eq 2 ] || fail "$what: exit status $status, expected 2 ($(cat stderr.txt))"
  [ "$(wc -l <stderr.txt)" -eq 1 ] || fail "$what: expected one error line, got: $(cat stderr.txt)"
  grep -q "error" stderr.txt || fail "$what: no error message"
  [ ! -e out.h5 ] || fail "$what: wrote a file"
  ls out.h5.* >/dev/null 2>&1 && fail "$what: left a temporary or checkpoint file"
  return 0
}

expect_input_error "odd width on a torus" --width 42 --length 40
grep -q "width = 42: must be a multiple of 4" stderr.txt && ! grep -q "periodic-y" stderr.txt ||
  fail "width 42 without --periodic-y: the message should not blame --periodic-y: $(cat stderr.txt)"
expect_input_error "width not a multiple of 4" --width 30 --length 40
expect_input_error "torus smaller than the relaxation region" --width 8 --length 6
expect_input_error "3-rings" --width 40 --length 32 --min-ring 3
expect_input_error "max ring below 7" --width 40 --length 32 --max-ring 6
expect_input_error "unknown minimiser" --width 40 --length 32 --minimiser lbfgs
grep -q 'minimiser "lbfgs": allowed are auto, fire, newton' stderr.txt || fail "minimiser: $(cat stderr.txt)"

printf '[schedule]\nkT_finall = 0.01\n' >typo.toml
expect_input_error "unknown deck key" typo.toml
grep -q "allowed keys" stderr.txt || fail "unknown key: allowed keys not listed"
printf '[shedule]\nkT_final = 0.01\n' >section.toml
expect_input_error "unknown deck section" section.toml
printf '[schedule]\nkT_randomise = -0.5\n' >negative.toml
expect_input_error "negative temperature" negative.toml
printf '[schedule]\nkT_final = 2.0\n' >upwards.toml
expect_input_error "cooling that never reaches kT_final" upwards.toml
printf '[schedule]\ncooling_stages = 0\n' >stages.toml
expect_input_error "no cooling stages" stages.toml
printf '[lattice]\nwidth = "wide"\n' >type.toml
expect_input_error "wrongly typed value" type.toml
printf '[lattice\nwidth = 40\n' >syntax.toml
expect_input_error "TOML syntax error" syntax.toml
expect_input_error "resume without a checkpoint" "$CRNFRAC_SOURCE_DIR/input/crn_small.toml" --resume

"$CRNFRAC" rings missing.h5 >/dev/null 2>&1; [ $? -eq 2 ] || fail "rings on a missing file"

# Progress: never past the last stage, and the phases after the Monte Carlo are announced.
"$CRNFRAC" generate "$CRNFRAC_SOURCE_DIR/input/crn_small.toml" --width 24 --length 16 --progress-seconds 0.001 \
  -o progress.h5 2>progress.txt >/dev/null || fail "generate with progress: $(tail -1 progress.txt)"
/usr/bin/python3 - <<'PY' || fail "progress lines: $(grep stage progress.txt | tail -2)"
import re
text = open("progress.txt").read()
stages = [tuple(map(int, m)) for m in re.findall(r"stage (\d+)/(\d+)", text)]
assert stages and all(k <= n for k, n in stages), stages[-3:]
assert "measuring the elastic constants" in text and "relaxing the network and its box" in text
PY

# The small deck end to end: a gripped strip, then rings reads it.
"$CRNFRAC" generate "$CRNFRAC_SOURCE_DIR/input/crn_small.toml" --no-elastic -q -o small.h5 2>gen.txt || fail "small deck: $(cat gen.txt)"
"$CRNFRAC" rings small.h5 --json >rings.json || fail "rings on the generated strip"
/usr/bin/python3 - <<'PY' || fail "rings output"
import json
r = json.load(open("rings.json"))
assert r["atoms"] == 1280, r["atoms"]
assert r["coordination"]["0"] == 0 and r["coordination"][">3"] == 0
assert r["crossing_bonds"] == 0
assert r["rings_excluded_open"] > 0
assert "3" not in r["ring_count"]
assert r["P"]["6"] < 0.95
PY
exit 0
