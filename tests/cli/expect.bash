# Shared by the CLI scripts on faults and hostile input (sourced, not a test itself).
# expect_bad NAME NEEDLE OUTPUT -- COMMAND...: COMMAND must end within 120 s (a hang fails) with
# exit status 2 and exactly one "crnfrac: error:" line on stderr containing NEEDLE (under mpirun,
# mpirun's own notes may follow; alone, the error line is all of stderr); OUTPUT (or "-") must
# not exist afterwards, nor any *.tmp* file in the working directory or in $EXPECT_DIR.
set -uo pipefail
: "${CRNFRAC:?set CRNFRAC to the crnfrac binary}"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
mpirun2=(mpirun -n 2 --oversubscribe)
failures=0

expect_bad() {
  local name=$1 needle=$2 output=$3
  shift 4
  local status=0 problem=""
  timeout 120 "$@" >stdout.txt 2>stderr.txt || status=$?
  local errors lines
  errors=$(grep -c '^crnfrac: error:' stderr.txt)
  lines=$(wc -l <stderr.txt)
  [[ $status != 124 ]] || problem+=" hung (killed after 120 s);"
  [[ $status == 2 ]] || problem+=" exit status $status (want 2);"
  [[ $errors == 1 ]] || problem+=" $errors error lines (want 1);"
  [[ $1 == mpirun || $lines == 1 ]] || problem+=" $lines stderr lines (want 1);"
  grep -qF -- "$needle" stderr.txt || problem+=" stderr does not name '$needle';"
  [[ $output == - || ! -e $output ]] || problem+=" output $output left behind;"
  if compgen -G "*.tmp*" >/dev/null || compgen -G "${EXPECT_DIR:-.}/*.tmp*" >/dev/null; then
    problem+=" temporary file left;"
    rm -f ./*.tmp* "${EXPECT_DIR:-.}"/*.tmp*
  fi
  report "$name" "$problem" "$(grep '^crnfrac: error:' stderr.txt)"
}

# report NAME PROBLEMS DETAIL: one ok/FAIL line; PROBLEMS empty means ok.
report() {
  if [[ -n $2 ]]; then
    echo "FAIL $1:$2"
    sed 's/^/    stderr: /' stderr.txt 2>/dev/null | head -20
    failures=$((failures + 1))
  else
    echo "ok   $1: $3"
  fi
}

# check NAME CONDITION...: a plain assertion.
check() {
  local name=$1
  shift
  if "$@"; then echo "ok   $name"; else echo "FAIL $name"; failures=$((failures + 1)); fi
}

finish() {
  if ((failures)); then
    echo "$failures case(s) failed"
    exit 1
  fi
  echo "all cases pass"
  exit 0
}
