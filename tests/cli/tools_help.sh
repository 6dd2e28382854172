#!/usr/bin/env bash
# Every script in tools/ and tools/dev/ answers --help with a usage line and exit status 0.
set -euo pipefail
failed=0
for tool in "$CRNFRAC_SOURCE_DIR"/tools/* "$CRNFRAC_SOURCE_DIR"/tools/dev/*; do
  [ -f "$tool" ] && [ -x "$tool" ] || continue
  if ! out=$("$tool" --help 2>&1) || ! grep -qi '^usage' <<<"$out"; then
    echo "FAIL: ${tool#"$CRNFRAC_SOURCE_DIR"/} --help (exit status or no usage line):"
    head -3 <<<"$out"
    failed=1
  fi
done
exit $failed
