"""The paper's claims measured from tools/reproduce-paper's ensemble folders, and the validation
report written from them (DIR/validation.md, DIR/report.json and, on request, docs/validation.md).

Each claim is a function of the ensembles returning one row: the claim and where the paper makes
it, the paper's value, crnfrac's value with its uncertainty (mean +- standard error over the
dt-perturbed repeats), the verdict (reproduced, differs, not testable) by a criterion the row
states, and for `differs` a note on what is known about why. Rows of the other studies come from
docs/dev/studies/*.json (schema in docs/dev/studies/README.md)."""
import datetime
import glob
import json
import math
import os
import subprocess

import study_sections
from crnfrac_tools import ROOT, mean_sem, summary_files

STRAIGHT_ZIGZAG_RATE = 1.25 / math.sqrt(3)  # (dL/dt)/v = eps n_b = eps / (sqrt(3) a) for a straight zigzag crack
COLUMNS = ["claim", "where", "paper", "crnfrac", "verdict", "note", "command", "cpu", "date", "evidence"]


def summaries(folder):
    """The summary records of an ensemble folder (none for a missing one), with the run file beside each."""
    records = []
    for path in summary_files(folder) if folder else []:
        with open(path) as f:
            record = json.load(f)
        record["run_file"] = path[:-len(".json")] + ".h5"
        records.append(record)
    return records


def run_at(folder, ratio, repeat=0):
    """The summary of repeat `repeat` at the driving nearest `ratio` (None without runs)."""
    records = summaries(folder)
    if not records:
        return None
    nearest = min({r["delta_ratio"] for r in records}, key=lambda x: abs(x - ratio))
    chosen = [r for r in records if abs(r["delta_ratio"] - nearest) < 1e-6]
    return chosen[min(repeat, len(chosen) - 1)]


def running(records):
    return [r for r in records if r["outcome"] != "arrested" and r.get("v_over_cR") is not None]


def critical_velocity(folders):
    """The honeycomb's critical velocity as crnfrac measures it: the slowest running crack that
    breaks a bond off the midline, or, if none does, the fastest clean one (a lower bound).
    Returns dict(v, dLdt, onset, ratio) or None."""
    moving = running([r for folder in folders for r in summaries(folder)])
    if not moving:
        return None
    off = [r for r in moving if r["off_midline_bonds"] > 0]
    pick = min(off, key=lambda r: r["v_over_cR"]) if off else max(moving, key=lambda r: r["v_over_cR"])
    return dict(v=pick["v_over_cR"], dLdt=pick.get("dLdt_over_cR"), onset=bool(off), ratio=pick["delta_ratio"])


def honeycomb_floor(folder):
    """RMS of the resistance rate of straight honeycomb cracks (no bond off the midline): the
    grid's sampling floor, (mean, sem, runs), or None."""
    values = [r["resistance_rate_rms_over_cR"] for r in running(summaries(folder))
              if r["off_midline_bonds"] == 0 and r.get("resistance_rate_rms_over_cR") is not None]
    return (*mean_sem(values), len(values)) if values else None


def rows_of(folder):
    if not folder or not os.path.exists(os.path.join(folder, "ensemble.json")):
        return []
    with open(os.path.join(folder, "ensemble.json")) as f:
        return json.load(f)["rows"]


def pm(mean, sem, digits=3):
    """'mean +- sem' (sem omitted for a single value)."""
    if mean is None:
        return "n/a"
    return f"{mean:.{digits}f}" + (f" +- {sem:.{digits}f}" if sem is not None else " (one run)")


def row(claim, where, paper, crnfrac, verdict, note="", evidence=""):
    return dict(claim=claim, where=where, paper=paper, crnfrac=crnfrac, verdict=verdict, note=note, evidence=evidence)


def growth(rows, key):
    """(lowest, highest) driving's rows having `key`, or None for fewer than two."""
    have = [r for r in rows if r.get(key) is not None]
    return (have[0], have[-1]) if len(have) >= 2 else None


def grew(pair, key):
    """The quantity grew from the lowest to the highest driving by more than two standard errors."""
    lo, hi = pair
    err = math.hypot(lo.get(key + "_sem") or 0.0, hi.get(key + "_sem") or 0.0)
    return hi[key] - lo[key] > 2 * err


def change(pair, key, digits=3):
    """'a +- e -> b +- e' of a quantity from the lowest to the highest driving."""
    lo, hi = pair
    return f"{pm(lo[key], lo.get(key + '_sem'), digits)} -> {pm(hi[key], hi.get(key + '_sem'), digits)}"


def spread(records, key):
    values = sorted({round(r[key], 6) for r in records if r.get(key) is not None})
    return ", ".join(f"{v:.4g}" for v in values) or "n/a"


def claim_normalisations(hc, crn):
    return [row("v is measured in units of the Rayleigh speed c_R of the unstrained material", "Fig. 3 (v(Delta))",
                "not stated", f"honeycomb {spread(hc, 'c_R')}; CRN samples {spread(crn, 'c_R')} (model units)",
                "not testable", "", "statics.md"),
            row("the driving is measured in units of the Griffith displacement Delta_G", "Fig. 3", "not stated",
                f"honeycomb {spread(hc, 'delta_G')}; CRN samples {spread(crn, 'delta_G')}", "not testable", "",
                "statics.md")]


def claim_straight_crack(hc):
    clean = [r["dLdt_over_v"] for r in running(hc) if r["off_midline_bonds"] == 0 and r.get("dLdt_over_v") is not None]
    m, sem = mean_sem(clean)
    ok = m is not None and abs(m - STRAIGHT_ZIGZAG_RATE) <= max(2 * (sem or 0.0), 0.01)
    return row("a straight crack breaks one bond per sqrt(3) a: dL/dt = eps v / (sqrt(3) a)",
               "definition of L(t) (Sec. on the resistance)", f"{STRAIGHT_ZIGZAG_RATE:.3f} (derived)",
               f"(dL/dt)/v = {pm(m, sem)} over {len(clean)} straight honeycomb cracks; criterion: within 0.01",
               ("reproduced" if ok else "differs") if clean else "not testable",
               "" if ok or not clean else "the clean cracks' surface rate is off the zigzag value; see the evidence",
               "dev/2026-12-measured-physics.md")


def claim_time_step(half_folder, crn_folder):
    claim = ("v(Delta) does not depend on the time step (repeats with dt changed by 3% are averaged)", "Sec. on v(Delta)",
             "the average over 3% dt changes")
    half = running(summaries(half_folder))
    base = [r for r in running(summaries(crn_folder)) if half and abs(r["delta_ratio"] - half[0]["delta_ratio"]) < 1e-6]
    if not half or len(base) < 2:
        return row(*claim, "too few running cracks at the driving", "not testable", "", "dev/ensembles-2026-12.md")
    mh, sh = mean_sem([r["v_over_cR"] for r in half])
    mb, sb = mean_sem([r["v_over_cR"] for r in base])
    repeats_spread = (sb or 0.0) * math.sqrt(len(base))
    ok = abs(mh - mb) <= 2 * repeats_spread
    return row(*claim, f"v/c_R at {half[0]['delta_ratio']:.3g} Delta_G: dt/2 {pm(mh, sh)} against "
               f"{pm(mb, sb)} ({len(base)} repeats at dt, spread {repeats_spread:.3f}); criterion: within 2 spreads",
               "reproduced" if ok else "differs",
               "" if ok else "halving dt moves v by more than the repeats' spread: the time step matters here",
               "dev/ensembles-2026-12.md")


def claim_widths(narrow, wide):
    claim = ("the v(Delta) curves of the two CRN widths (82 and 162) are close", "Fig. 3", "close (no number)")
    pairs = [(a, b) for a in narrow for b in wide if abs(a["delta_ratio"] - b["delta_ratio"]) < 1e-6
             and a.get("v_over_cR") is not None and b.get("v_over_cR") is not None]
    if not pairs:
        return row(*claim, "no driving with running cracks at both widths", "not testable")
    diffs = [(a["delta_ratio"], b["v_over_cR"] - a["v_over_cR"],
              math.hypot(a.get("v_over_cR_sem") or 0.0, b.get("v_over_cR_sem") or 0.0)) for a, b in pairs]
    worst = max(abs(d) for _, d, _ in diffs)
    ok = worst <= 0.05 or all(abs(d) <= 2 * e for _, d, e in diffs)
    return row(*claim, "wide - narrow v/c_R: " + ", ".join(f"{x:.3g}: {d:+.3f} +- {e:.3f}" for x, d, e in diffs)
               + "; criterion: within 0.05 c_R or 2 standard errors", "reproduced" if ok else "differs",
               "" if ok else f"the widths differ by up to {worst:.3f} c_R (same deck and start at both); the cause is "
               "not established by this set", "dev/ensembles-2026-12.md")


def claim_critical_velocity(hc_folders):
    claim = ("honeycomb: above a critical velocity the crack leaves the midline", "Fig. 3 (dashed line)", "about 0.67 c_R")
    critical = critical_velocity(hc_folders)
    if not critical:
        return row(*claim, "no running honeycomb crack", "not testable")
    what = "onset (slowest crack leaving the midline)" if critical["onset"] else "no onset: fastest clean crack"
    ok = critical["onset"] and abs(critical["v"] - 0.67) <= 0.05
    return row(*claim, f"{what} at {critical['ratio']:.3g} Delta_G: tip v/c_R {critical['v']:.3f}, "
               f"dL/dt / c_R {fmt(critical['dLdt'])}; criterion: tip v within 0.05 of 0.67",
               "reproduced" if ok else "differs",
               "" if ok else "the model's honeycomb cracks stay on the midline to 0.9 c_R and more in every setting "
               "tried (eta, k_theta, width); read as a surface rate, 0.722 x 0.93 = 0.67 (the paper's velocities may be "
               "dL/dt: compare the dL/dt value)", "dev/2026-12-measured-physics.md")


def claim_steady_crn(crn):
    claim = ("CRN: the crack propagates through except for the smallest drivings", "Sec. on the model, Fig. 1a",
             "always, except close to Delta_G")
    if not crn:
        return row(*claim, "no CRN runs", "not testable")
    moving = running(crn)
    ok = len(moving) >= 0.9 * len(crn)
    return row(*claim, f"{len(moving)} of {len(crn)} CRN runs run through at {min(r['delta_ratio'] for r in crn):.3g}-"
               f"{max(r['delta_ratio'] for r in crn):.3g} Delta_G; criterion: 90%", "reproduced" if ok else "differs",
               "" if ok else "CRN cracks trap: from the decks' short driven start some arrest well above Delta_G",
               "dev/2026-12-19-crn-defaults-and-starts.md")


def claim_branching(label, rows):
    micro = (f"CRN ({label}): micro-branching grows continuously with the driving", "Fig. 1, Fig. 4d",
             "grows, no sharp threshold")
    macro = (f"CRN ({label}): macro-branching at Delta/Delta_G = 4, both branches reaching the end", "Fig. 4e", "at 4")
    off, branches = growth(rows, "off_midline_fraction"), growth(rows, "branch_count")
    if not (off and branches):
        return [row(*micro, "fewer than two drivings", "not testable"), row(*macro, "no runs", "not testable")]
    ok = grew(off, "off_midline_fraction") and grew(branches, "branch_count")
    out = [row(*micro, f"off-midline fraction {change(off, 'off_midline_fraction')}, branches "
               f"{change(branches, 'branch_count', 1)} from {off[0]['delta_ratio']:.3g} to {off[1]['delta_ratio']:.3g} "
               "Delta_G; criterion: both grow by 2 standard errors", "reproduced" if ok else "differs",
               "" if ok else "no growth beyond two standard errors in this set", "dev/ensembles-2026-12.md")]
    low, top = rows[0], rows[-1]
    testable = top["delta_ratio"] >= 3.9
    ok = testable and top["outcomes"]["branched"] > low["outcomes"]["branched"]
    out.append(row(*macro, f"{top['outcomes']['branched']} of {top['runs']} runs macro-branch at {top['delta_ratio']:.3g}, "
                   f"{low['outcomes']['branched']} of {low['runs']} at {low['delta_ratio']:.3g}",
                   "reproduced" if ok else ("differs" if testable else "not testable"),
                   "" if ok or not testable else "no more macro-branches at the top driving than at the lowest in this set",
                   "dev/ensembles-2026-12.md"))
    return out


def claim_resistance_follows(wide_rows):
    claim = ("the resistance follows dL/dt, not the main crack's velocity", "Fig. 5b", "R behaves like dL/dt")
    target = min(wide_rows, key=lambda r: abs(r["delta_ratio"] - 3.5)) if wide_rows else None
    if not target or target.get("corr_dRdt_dLdt") is None or target.get("corr_dRdt_v_tip") is None:
        return row(*claim, "no running wide CRN crack with R(t)", "not testable", "", "resistance.md")
    cl, cv = target["corr_dRdt_dLdt"], target["corr_dRdt_v_tip"]
    err = math.hypot(target.get("corr_dRdt_dLdt_sem") or 0.0, target.get("corr_dRdt_v_tip_sem") or 0.0)
    ok = cl - cv > 2 * err
    return row(*claim, f"wide CRN at {target['delta_ratio']:.3g} Delta_G: corr(dR/dt, dL/dt) = "
               f"{pm(cl, target.get('corr_dRdt_dLdt_sem'))}, corr(dR/dt, v_tip) = {pm(cv, target.get('corr_dRdt_v_tip_sem'))}"
               f" ({target['corr_dRdt_dLdt_n']} runs; dR/dt: the rate of the conductance crack length); criterion: the "
               "first larger by 2 standard errors", "reproduced" if ok else "differs",
               "" if ok else f"corr with dL/dt minus corr with v_tip = {cl - cv:+.3f} +- {err:.3f}: here R does not follow "
               "dL/dt more closely than the tip velocity", "resistance.md")


def claim_resistance_rms(label, rows, floor):
    claim = (f"the RMS of the resistance fluctuations grows with the driving ({label} strip)", "Fig. 6",
             "grows at both widths")
    pair = growth(rows, "resistance_rate_rms_over_cR")
    if not pair:
        return row(*claim, "fewer than two drivings with running cracks", "not testable")
    ok = grew(pair, "resistance_rate_rms_over_cR")
    return row(*claim, f"RMS dl_R/dt / c_R {change(pair, 'resistance_rate_rms_over_cR')} from {pair[0]['delta_ratio']:.3g} "
               f"to {pair[1]['delta_ratio']:.3g} Delta_G; sampling floor (straight honeycomb cracks) "
               + (pm(floor[0], floor[1]) if floor else "n/a") + "; R sampled at the same interval at both widths",
               "reproduced" if ok else "differs",
               "" if ok else "no growth beyond two standard errors over the drivings with running cracks in this set "
               "(few repeats)", "dev/ensembles-2026-12.md")


def claims(folders):
    """The rows of the paper's claims and derived numbers measured by this set."""
    f = folders.get
    hc = summaries(f("hc_narrow")) + summaries(f("hc_wide"))
    crn = summaries(f("crn_narrow")) + summaries(f("crn_wide"))
    narrow, wide = rows_of(f("crn_narrow")), rows_of(f("crn_wide"))
    return (claim_normalisations(hc, crn)
            + [claim_straight_crack(hc), claim_time_step(f("dt_half"), f("crn_narrow")), claim_widths(narrow, wide),
               claim_critical_velocity([f("hc_narrow"), f("hc_wide")]), claim_steady_crn(crn)]
            + claim_branching("narrow", narrow) + claim_branching("wide", wide)
            + [claim_resistance_follows(wide),
               claim_resistance_rms("narrow", narrow, honeycomb_floor(f("hc_narrow"))),
               claim_resistance_rms("wide", wide, honeycomb_floor(f("hc_wide")))])


def fmt(x, digits=3):
    return "n/a" if x is None else f"{x:.{digits}g}"


def cpu_model():
    done = subprocess.run(["lscpu"], capture_output=True, text=True)
    for line in done.stdout.splitlines():
        if line.startswith("Model name:"):
            return line.split(":", 1)[1].strip()
    return "unknown"


def studies():
    """Every docs/dev/studies/*.json as a dict (study, evidence, rows, and for a study with a
    section of its own, section and figure: tools/study_sections.py); a malformed file is
    reported as a row, not fatal."""
    found = []
    for path in sorted(glob.glob(os.path.join(ROOT, "docs", "dev", "studies", "*.json"))):
        try:
            with open(path) as f:
                data = json.load(f)
            found.append(dict(data, study=data["study"], evidence=data.get("evidence", ""), rows=list(data["rows"])))
        except (OSError, ValueError, KeyError, TypeError) as e:
            found.append(dict(study=os.path.basename(path), evidence="",
                              rows=[row("(unreadable study file)", "", "", str(e), "not testable")]))
    return found


def cell(text):
    return str(text or "").replace("|", "\\|").replace("\n", " ")


def link(evidence):
    return f"[{os.path.basename(evidence)}]({evidence})" if evidence else ""


def table(rows):
    head = "| claim | where | paper | crnfrac | verdict | note | command | CPU, date | evidence |\n" + "|---" * 9 + "|\n"
    return head + "".join(
        f"| {cell(r['claim'])} | {cell(r['where'])} | {cell(r['paper'])} | {cell(r['crnfrac'])} | **{cell(r['verdict'])}** | "
        f"{cell(r.get('note'))} | `{cell(r['command'])}` | {cell(r['cpu'])}, {cell(r['date'])} | {link(r.get('evidence'))} |\n"
        for r in rows)


MODEL_CHECKS = """## Model checks (tests)

These are properties of the model rather than claims of the paper; the test suite asserts them.

| check | expected | test |
|---|---|---|
| forces are minus the energy gradient | finite differences, zero net force and torque | tests/test_forces.cpp |
| the fast kernel equals the reference forces | round-off | tests/test_md_kernel.cpp |
| energy balance | E_kin + E_pot + dissipated + removed conserved to O(dt); O(dt^2) at eta = 0 | tests/test_md_kernel.cpp |
| honeycomb elastic constants and wave speeds | closed forms of [model](model.md#elastic-constants-and-the-rayleigh-speed) | tests/test_elastic.cpp |
| strained Rayleigh speed | traction determinant zero; isotropic limit | tests/test_strained_rayleigh.cpp |
| Griffith displacement | discrete within 0.3% of continuum; 9.186 at 82 levels | tests/test_griffith.cpp, tests/cli/statics.sh |
| rank-count independence | bitwise positions, velocities and break times at 1-4 ranks | tests/test_parallel_engine.cpp |
| resistor grid | R0 = (ny - 1)/nx; open circuit when cut through; rank-independent | tests/test_resistance.cpp, tests/test_parallel_resistance.cpp |
| rate correlation of the run summary | Pearson coefficient of known series | tests/test_run_summary.cpp |
| the reproduction pipeline | every figure and row, a report number equal to the aggregate | tests/cli/reproduce_paper.sh |
| CRN invariants | 3-coordination, <n> = 6 on the torus, Weaire's sum rule | tests/test_crn.cpp, tests/test_rings.cpp |
"""


def describe(plan, out):
    """The set's strips, drivings, repeats and finished runs, one line per ensemble, and a total line."""
    lines, done, planned = [], 0, 0
    for name, e in sorted(plan["ensembles"].items()):
        words = plan["samples"][e["sample"]]
        folder = os.path.join(out, "ensembles", name)
        refused, held = {}, e["ratios"]
        if os.path.exists(os.path.join(folder, "holding.json")):
            with open(os.path.join(folder, "holding.json")) as f:
                holding = json.load(f)
            refused, held = holding["refused"], holding["held"]
        finished = len(summary_files(folder))
        done, planned = done + finished, planned + len(held) * e["repeats"]
        lines.append(f"- `{name}`: {words[0]} {words[2]} x {words[4]}, Delta/Delta_G {' '.join(map(str, e['ratios']))}"
                     + (f" (refused by the sample: {', '.join(refused)})" if refused else "")
                     + f", {e['repeats']} repeat(s), dt {e['dt0']}, {os.path.basename(e['deck'])} with "
                     f"{', '.join(e['settings'])}; {finished} of {len(held) * e['repeats']} runs finished")
    return "\n".join(lines) + f"\n\n{done} of the {planned} planned runs had finished when this report was written."


def write(args, plan, folders):
    """Writes DIR/report.json and DIR/validation.md (and docs/validation.md with --write-docs)."""
    stamp = dict(cpu=cpu_model(), date=datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d"))
    command = f"tools/reproduce-paper --{args.set}"
    own = [dict(r, command=command, **stamp) for r in claims(folders)]
    found = [dict(s, rows=[dict(r, evidence=r.get("evidence") or s["evidence"]) for r in s["rows"]]) for s in studies()]
    other = [s for s in found if "section" not in s]
    with open(os.path.join(args.out, "report.json"), "w") as f:
        json.dump({"set": args.set, "rows": own, "studies": found}, f, indent=1)
    text = f"""# Validation: the paper's claims against crnfrac's numbers

This page is written by `tools/reproduce-paper` from its results (`{command} --write-docs`); do
not edit it by hand. Each row states a claim or derived number of Heizler, Kessler and Levine
(arXiv:1101.1432), the paper's value, crnfrac's (mean +- standard error over the dt-perturbed
repeats), the verdict by the criterion the row states and, for "differs", what is known about
why. The model is the one of [model](model.md); nothing was tuned toward a published number.
The figures are in the tool's output folder (results/paper by default): fig1_crack_images.png,
fig3_velocity.png, fig4_branching.png, fig5a_length_rate.png, fig5b_resistance.png,
fig6_resistance_rms.png. Velocities are over the unstrained c_R, eta = 1.5 unless stated.

Set: the **{plan['label']}**{' (reduced repeats and strip lengths: indicative, not the paper-size numbers)' if args.set != 'full' else ''}.

{describe(plan, args.out)}

## The paper's claims, measured by tools/reproduce-paper

{table(own)}
## Other studies (docs/dev/studies)

"""
    for s in other:
        text += f"### {s['study']}\n\n" + (f"Evidence: {link(s['evidence'])}\n\n" if s["evidence"] else "") + table(s["rows"]) + "\n"
    if not other:
        text += "None yet.\n\n"
    text += study_sections.sections([s for s in found if "section" in s], args.out, args.write_docs, table, link)
    text += MODEL_CHECKS
    path = os.path.join(args.out, "validation.md")
    with open(path + ".tmp", "w") as f:
        f.write(text)
    os.replace(path + ".tmp", path)
    print(f"reproduce-paper: {path}")
    if args.write_docs:
        docs = os.path.join(ROOT, "docs", "validation.md")
        with open(docs, "w") as f:
            f.write(text)
        print(f"reproduce-paper: {docs}")
