"""The validation report's sections of their own (a study JSON with a "section" key), such as the
width study beyond the paper, and their figures, drawn from a small committed table so that
`tools/reproduce-paper --no-run --write-docs` redraws them without the runs.

A sectioned study carries, beside the schema of docs/dev/studies/README.md:
  "section": the heading of its section;
  "figure": {"data": CSV beside the JSON, "image": path under docs/ (e.g. images/width-study.png),
             "caption": text}.
The CSV has one row per (kind, width, driving): kind, width, delta_ratio, runs, and the
aggregate's quantities with their standard errors (v_over_cR, v_over_cR_sem, dLdt_over_cR, ...,
as tools/aggregate names them; empty where not measured)."""
import csv
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from crnfrac_tools import ROOT, draw_curve  # noqa: E402

STUDIES = os.path.join(ROOT, "docs", "dev", "studies")
PANELS = [("v_over_cR", "main-crack tip velocity v / c_R"), ("dLdt_over_cR", "fracture-surface rate (dL/dt) / c_R")]
LINES = {"honeycomb": "--", "CRN": "-"}


def read_table(name):
    """The rows of a study's CSV, numbers as floats and empty cells as None."""
    def value(text):
        try:
            return float(text)
        except ValueError:
            return text or None
    with open(os.path.join(STUDIES, name), newline="") as f:
        return [{k: value(v) for k, v in row.items()} for row in csv.DictReader(f)]


def draw(study, path):
    """Velocity against Delta/Delta_G, one line per (kind, width), in both definitions (PNG, 150 dpi)."""
    rows = read_table(study["figure"]["data"])
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), sharey=True)
    curves = sorted({(r["kind"], int(r["width"])) for r in rows})
    for index, (kind, width) in enumerate(curves):
        mine = sorted((r for r in rows if r["kind"] == kind and int(r["width"]) == width), key=lambda r: r["delta_ratio"])
        for ax, (key, _) in zip(axes, PANELS):
            draw_curve(ax, mine, key, color=f"C{index}", linestyle=LINES.get(kind, "-"), label=f"{kind} W {width} levels")
    for ax, (_, title) in zip(axes, PANELS):
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("Delta / Delta_G (total grip displacement over the Griffith displacement)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_ylabel("velocity / c_R (c_R of the unstrained material)")
    fig.suptitle(study["figure"].get("caption", study["section"]), fontsize=10)
    fig.tight_layout()
    os.makedirs(os.path.dirname(path), exist_ok=True)
    fig.savefig(path + ".tmp.png", dpi=150)
    os.replace(path + ".tmp.png", path)
    plt.close(fig)
    print(f"reproduce-paper: {path}", flush=True)


def sections(studies, out, write_docs, table, link):
    """Markdown of the sectioned studies; draws each figure into OUT (and docs/ with write_docs)
    at the image's path, so the report's link works in both places."""
    text = ""
    for study in studies:
        text += f"## {study['section']}\n\n"
        if study.get("evidence"):
            text += f"Evidence: {link(study['evidence'])}\n\n"
        figure = study.get("figure")
        if figure:
            draw(study, os.path.join(out, figure["image"]))
            if write_docs:
                draw(study, os.path.join(ROOT, "docs", figure["image"]))
            text += f"![{figure.get('caption', study['section'])}]({figure['image']})\n\n"
        text += table(study["rows"]) + "\n"
    return text
