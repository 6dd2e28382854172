# Shared by the CLI test scripts that source it (tests/cli/*.sh; this file is not a test itself).
# expect_bad NAME NEEDLE -- ARGS: `$CRNFRAC ARGS` must exit 2 with exactly one stderr line that
# contains NEEDLE; otherwise it counts a failure in the caller's `failures`.
expect_bad() {  # NAME NEEDLE -- ARGS
  local name=$1 needle=$2 status=0
  shift 3
  "$CRNFRAC" "$@" >stdout.txt 2>stderr.txt || status=$?
  if [[ $status == 2 && $(wc -l <stderr.txt) == 1 ]] && grep -qF -- "$needle" stderr.txt; then
    echo "ok   $name: $(cat stderr.txt)"
  else
    echo "FAIL $name: exit $status"; sed 's/^/    stderr: /' stderr.txt; failures=$((failures + 1))
  fi
}
