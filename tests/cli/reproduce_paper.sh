#!/usr/bin/env bash
# tools/reproduce-paper end to end on its tiny set (small strips, few steps): every figure and
# every report row is produced, the sectioned studies (docs/dev/studies) with their figures, a
# number of the report is the aggregate's, and a rerun skips the finished runs.
set -euo pipefail
: "${CRNFRAC:?}" "${CRNFRAC_SOURCE_DIR:?}"
fail() { echo "FAIL: $*"; exit 1; }
rm -rf paper  # the scratch directory outlives a test run: start clean
tool=$CRNFRAC_SOURCE_DIR/tools/reproduce-paper

"$tool" --tiny --out paper --crnfrac "$CRNFRAC" > first.log 2>&1 || { cat first.log; fail "the tiny set did not run"; }
for figure in fig1_crack_images fig3_velocity fig4_branching fig5a_length_rate fig5b_resistance fig6_resistance_rms; do
  [ -s "paper/$figure.png" ] || { cat first.log; fail "no $figure.png"; }
done
/usr/bin/python3 - paper <<'PY' || fail "the report"
import json, sys
d = sys.argv[1]
report = json.load(open(f"{d}/report.json"))
claims = [r["claim"] for r in report["rows"]]
# one row per claim and derived number of the paper (the two widths give two rows where they differ)
for needle in ("Rayleigh speed", "Griffith displacement", "one bond per sqrt(3) a", "time step", "two CRN widths",
               "critical velocity", "propagates through", "micro-branching grows", "macro-branching",
               "follows dL/dt", "RMS of the resistance"):
    assert any(needle in c for c in claims), f"no row for '{needle}': {claims}"
for r in report["rows"]:
    assert r["verdict"] in ("reproduced", "differs", "not testable"), r
    assert r["verdict"] != "differs" or r["note"], f"a differs row without a note: {r}"
    assert r["command"] and r["cpu"] and r["date"], r
# the R-follows-dL/dt row quotes the wide CRN's aggregated correlation at the driving nearest 3.5
rows = json.load(open(f"{d}/ensembles/crn_wide/ensemble.json"))["rows"]
target = min(rows, key=lambda r: abs(r["delta_ratio"] - 3.5))
row, = [r for r in report["rows"] if "follows dL/dt" in r["claim"]]
assert target["corr_dRdt_dLdt"] is not None, target
quoted = f"corr(dR/dt, dL/dt) = {target['corr_dRdt_dLdt']:.3f}"
assert quoted in row["crnfrac"], (quoted, row["crnfrac"])
assert -1 <= target["corr_dRdt_dLdt"] <= 1 and -1 <= target["corr_dRdt_v_tip"] <= 1, target
text = open(f"{d}/validation.md").read()
assert quoted in text and "tiny test set" in text and "## Model checks (tests)" in text
assert all(f"| {c} |" in text for c in claims)
# a study with a section of its own (docs/dev/studies) gets its heading and its figure, drawn from its table
sectioned = [s for s in report["studies"] if "section" in s]
assert any("width study" in s["section"] for s in sectioned), [s["study"] for s in report["studies"]]
for s in sectioned:
    assert f"## {s['section']}" in text and f"]({s['figure']['image']})" in text, s["section"]
    with open(f"{d}/{s['figure']['image']}", "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n", s["figure"]
PY
# resumable: a rerun runs nothing new (every ensemble is aggregated from its summaries)
before=$(ls paper/ensembles/*/ratio*_rep[0-9][0-9].json | wc -l)
"$tool" --tiny --out paper --crnfrac "$CRNFRAC" > second.log 2>&1 || { cat second.log; fail "the rerun failed"; }
grep -q "finished: ensemble" second.log && fail "the rerun ran an ensemble again: $(cat second.log)"
[ "$(ls paper/ensembles/*/ratio*_rep[0-9][0-9].json | wc -l)" = "$before" ] || fail "the rerun changed the runs"
echo "reproduce-paper: tiny set, $before runs, every figure and row"
