#!/usr/bin/env bash
# docs/commands.md is generated from the commands' own --help by tools/dev/commands-reference, so
# it must equal what this binary gives: an option, default or allowed range changed without
# regenerating the reference fails here.
set -euo pipefail
: "${CRNFRAC:?}" "${CRNFRAC_SOURCE_DIR:?}"
/usr/bin/python3 "$CRNFRAC_SOURCE_DIR/tools/dev/commands-reference" --crnfrac "$CRNFRAC" -o commands.md >/dev/null
if ! diff -u "$CRNFRAC_SOURCE_DIR/docs/commands.md" commands.md >commands.diff; then
  echo "FAIL: docs/commands.md differs from the commands' --help ($(grep -c '^[-+][^-+]' commands.diff) lines);" \
       "regenerate it with tools/dev/commands-reference"
  head -20 commands.diff
  exit 1
fi
echo "docs/commands.md matches the commands' --help"
