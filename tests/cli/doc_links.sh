#!/usr/bin/env bash
# Every document reference in the repository resolves (Markdown links and their headings, docs/
# names in code, tests, tools and decks), and no doc holds a machine path.
set -euo pipefail
/usr/bin/python3 "$CRNFRAC_SOURCE_DIR/tools/dev/check-links" "$CRNFRAC_SOURCE_DIR"
