"""Pieces every crnfrac Python tool shares, so each has one home: reading samples and run files
(the only code that knows the run file's frame layout: docs/file-format.md), the minimum image,
the grip midline (as the C++ grip_rows in include/crnfrac/strip.hpp), running crnfrac with the
environment Open MPI needs as root, reading tools/aggregate's curves and drawing them and a run's
bonds.

Scripts in tools/ import it directly; scripts in tools/dev/ put tools/ on sys.path first."""
import json
import math
import glob
import os
import re
import subprocess
import sys
from collections import namedtuple

import numpy as np

TOOLS = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(TOOLS)
# Open MPI refuses to run as root without these (harmless otherwise).
MPI_ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")


def default_binary():
    """$CRNFRAC, else build/crnfrac of this checkout ($CRNFRAC_BUILD/crnfrac if set)."""
    return os.environ.get("CRNFRAC", os.path.join(os.environ.get("CRNFRAC_BUILD", os.path.join(ROOT, "build")), "crnfrac"))


def run_crnfrac(binary, *words, ranks=1, cwd=None, nice=False):
    """Runs `binary words...` (under mpirun -n ranks if ranks > 1, under nice if asked) with the MPI
    root environment; returns the CompletedProcess with its stdout and stderr as text."""
    cmd = (["nice"] if nice else []) + ([] if ranks == 1 else ["mpirun", "-n", str(ranks), "--oversubscribe"])
    return subprocess.run(cmd + [binary, *map(str, words)], cwd=cwd, env=MPI_ENV, capture_output=True, text=True)


def minimum_image(d, edges, periodic):
    """Separations d [n][2] (modified in place and returned) folded into the box along its periodic axes."""
    for k in range(2):
        if periodic[k] and edges[k] > 0:
            d[:, k] -= edges[k] * np.round(d[:, k] / edges[k])
    return d


def grip_midline(position, grip):
    """(y_mid, W) of a strip: W = mean y of the top-grip atoms (grip +1) - mean y of the bottom-grip
    atoms (grip -1), y_mid halfway; ValueError if a grip row is missing."""
    bottom, top = position[grip == -1, 1], position[grip == 1, 1]
    if len(bottom) == 0 or len(top) == 0:
        raise ValueError("the sample has no bottom or no top grip row")
    y_bottom, y_top = bottom.mean(), top.mean()
    return 0.5 * (y_bottom + y_top), y_top - y_bottom


def _boundary(group):
    return [(b.decode() if isinstance(b, bytes) else str(b)) == "periodic" for b in group.attrs["boundary"]]


Sample = namedtuple("Sample", "position bonds grip edges periodic")


def read_sample(f):
    """The network of an open sample file (or the reference strip of a run file)."""
    group = "/particles/reference" if "/particles/reference" in f else "/particles/network"
    position = f[f"{group}/position"][...]
    grip_path = f"{group}/grip"
    grip = f[grip_path][...] if grip_path in f else np.zeros(len(position), np.int8)
    return Sample(position, f["/connectivity/bonds"][...].astype(np.int64), grip, f[f"{group}/box/edges"][...],
                  _boundary(f[f"{group}/box"]))


Frame = namedtuple("Frame", "step time position broken")


def frame_count(f):
    """Number of frames of an open run file."""
    return f["/particles/network/position/value"].shape[0]


def read_frame(f, index):
    """Frame `index` (negative: from the end) of an open run file: its step, time, positions
    [N][2] (float64; frames may store float32) and broken flags [M] (bool). The one place that
    knows how frames are stored."""
    position = f["/particles/network/position"]
    return Frame(int(position["step"][index]), float(position["time"][index]),
                 position["value"][index].astype(np.float64), f["/connectivity/broken/value"][index].astype(bool))


def run_box(f):
    """(edges, periodic) of the strip the run's frames live in."""
    return f["/particles/network/box/edges"][...], _boundary(f["/particles/network/box"])


def bond_segments(position, bonds, edges, periodic):
    """Bond segments [M][2][2] from the first atom along the minimum image, so bonds that close
    the periodic boundary are drawn short, not across the whole strip."""
    start = position[bonds[:, 0]]
    d = minimum_image(position[bonds[:, 1]] - start, edges, periodic)
    return np.stack([start, start + d], axis=1)


def load_ensemble(spec, tool):
    """(label, rows) of a tools/aggregate result: spec is DIR or DIR/ensemble.json, optionally
    followed by :LABEL (default: the directory's name); exits naming `tool` if it is not one."""
    path, _, label = spec.partition(":")
    if os.path.isdir(path):
        path = os.path.join(path, "ensemble.json")
    try:
        with open(path) as f:
            rows = json.load(f)["rows"]
    except (OSError, json.JSONDecodeError, KeyError) as e:
        sys.exit(f"{tool}: {path}: not an aggregate file (run tools/aggregate first): {e}")
    return label or os.path.basename(os.path.dirname(os.path.abspath(path))), rows


def draw_curve(ax, rows, key, **style):
    """One aggregated quantity against Delta/Delta_G with its standard error as error bars (rows
    without the quantity are left out); returns whether anything was drawn."""
    points = [(r["delta_ratio"], r[key], r.get(key + "_sem") or 0.0) for r in rows if r.get(key) is not None]
    if not points:
        return False
    x, y, e = zip(*points)
    ax.errorbar(x, y, yerr=e, marker="o", capsize=3, **style)
    return True


def mean_sem(values):
    """Mean and standard error of the mean (None for no values; sem None for one)."""
    if not values:
        return None, None
    n = len(values)
    m = sum(values) / n
    if n == 1:
        return m, None
    var = sum((x - m) ** 2 for x in values) / (n - 1)
    return m, math.sqrt(var / n)


# An ensemble task's summary record (jobs/fracture-array.sbatch): OUT/ratio<R>_rep<KK>.json
SUMMARY_NAME = re.compile(r"ratio(?P<ratio>[0-9.]+)_rep(?P<rep>[0-9]+)\.json$")


def summary_files(directory):
    """The finished tasks' summary records of an ensemble folder, sorted."""
    return [p for p in sorted(glob.glob(os.path.join(directory, "*.json"))) if SUMMARY_NAME.search(os.path.basename(p))]
