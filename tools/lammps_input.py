"""LAMMPS side of crnfrac's cross-checks: input scripts for the paper's model, data-file
perturbation and the readers for LAMMPS output. Used by tools/dev/lammps-compare; the MD script
(md_commands) is the starting point of a LAMMPS speed benchmark on the same network.

Conventions (docs/lammps.md): crnfrac's energy 1/2 k_r (r - a)^2 per bond and
1/2 k_theta (cos t - cos 120)^2 per angle are LAMMPS's bond_style harmonic and
angle_style cosine/squared with K = k_r/2 and K = k_theta/2 (LAMMPS has no factor 1/2).
LAMMPS's harmonic bond never breaks: compare only while every bond is shorter than eps.

Run as a script for the pieces tools/dev/lammps-compare needs:
  lammps_input.py perturb IN.data OUT.data --sigma S --seed N --max-length L
  lammps_input.py energy-script DATA --k-r X --k-theta X --a X --dump FILE [--write-data F] > in.lmp
  lammps_input.py md-script DATA --dt DT --steps N [--grip-speed V] [--temperature T] > in.md
  lammps_input.py compare LAMMPS.log LAMMPS.dump CRNFRAC.json CRNFRAC.forces --tolerance T
"""
import argparse
import json
import sys

import numpy as np

from crnfrac_tools import minimum_image


def read_boundary(data_path):
    """Periodicity of x and y named in the title of a crnfrac-written data file (else both)."""
    with open(data_path) as f:
        words = f.readline().split()
    periodic = [True, True]
    if "boundary" in words:
        at = words.index("boundary")
        for axis, name in enumerate("xy"):
            if name in words[at:]:
                k = words.index(name, at)
                periodic[axis] = words[k + 1] == "periodic"
    return periodic


def model_commands(data_path, k_r=1.0, k_theta=1.0, a=4.0, ghost_cutoff=10.0, periodic=None):
    """Setup lines: 2D lj units, atom style angle, the data file, and the paper's potential.

    pair_style zero only provides a neighbour/ghost cutoff (no pair term): without it LAMMPS
    keeps no ghosts for bonds across subdomain or periodic boundaries. ghost_cutoff must exceed
    the longest bond (two bonds for angles are covered since angles sit on their vertex).
    Non-periodic axes are shrink-wrapped ('s') so strips may move outside their initial box.
    """
    if periodic is None:
        periodic = read_boundary(data_path)
    boundary = " ".join("p" if p else "s" for p in periodic)
    return [
        "units lj",
        "dimension 2",
        f"boundary {boundary} p",
        "atom_style angle",
        f"read_data {data_path}",
        "bond_style harmonic",
        f"bond_coeff 1 {k_r / 2:.17g} {a:.17g}",
        "angle_style cosine/squared",
        f"angle_coeff 1 {k_theta / 2:.17g} 120",
        f"pair_style zero {ghost_cutoff:.17g}",
        "pair_coeff * *",
        "thermo_style custom step pe ebond eangle ke etotal",
        # lj units normalise thermo energies per atom by default; crnfrac reports totals.
        "thermo_modify norm no format float %.17g",
    ]


def energy_force_commands(dump_path, write_data=None):
    """Evaluate once (run 0): total energies printed in full precision, forces dumped by id;
    optionally LAMMPS's own write_data of the system, to test reading LAMMPS-written files."""
    lines = [
        f"dump forces all custom 1 {dump_path} id fx fy",
        "dump_modify forces sort id format float %.17g",
        "run 0",
        'print "CRNFRAC_ENERGY $(pe:%.17g) $(ebond:%.17g) $(eangle:%.17g)"',
    ]
    if write_data:
        lines.append(f"write_data {write_data}")
    return lines


def md_commands(dt, steps, thermo_every=100, grip_speed=0.0, velocity_seed=12345, temperature=0.0):
    """Plain NVE on the free atoms (type 1) with the grips (types 2, 3) held or pulled apart at
    +-grip_speed/2 along y, the crnfrac strip convention. No Kelvin dashpot and no breaking:
    a speed benchmark on the same network, not a fracture run."""
    lines = [
        "group free type 1",
        "group bottom type 2",
        "group top type 3",
        f"timestep {dt:.17g}",
        f"thermo {thermo_every}",
        "fix integrate free nve",
        f"fix pull_bottom bottom move linear 0 {-grip_speed / 2:.17g} 0",
        f"fix pull_top top move linear 0 {grip_speed / 2:.17g} 0",
    ]
    if temperature > 0.0:
        lines.insert(4, f"velocity free create {temperature:.17g} {velocity_seed} dist gaussian")
    lines.append(f"run {steps}")
    return lines


def read_energy(log_path):
    """(pe, ebond, eangle) from the CRNFRAC_ENERGY line that energy_force_commands prints."""
    with open(log_path) as f:
        for line in f:
            if line.startswith("CRNFRAC_ENERGY"):
                return tuple(float(v) for v in line.split()[1:4])
    raise RuntimeError(f"{log_path}: no CRNFRAC_ENERGY line (did LAMMPS fail?)")


def read_dump_forces(dump_path):
    """N x 2 forces from a custom dump 'id fx fy' sorted by id."""
    with open(dump_path) as f:
        lines = f.read().splitlines()
    start = next(k for k, l in enumerate(lines) if l.startswith("ITEM: ATOMS")) + 1
    rows = np.array([[float(v) for v in l.split()] for l in lines[start:] if l.strip()])
    return rows[np.argsort(rows[:, 0]), 1:3]


def read_crnfrac_forces(path):
    """N x 2 forces from `crnfrac energy --forces FILE` ('index fx fy')."""
    rows = np.loadtxt(path, comments="#", ndmin=2)
    return rows[np.argsort(rows[:, 0]), 1:3]


class DataFile:
    """A crnfrac-written data file (tools only): box, atom coordinates and bonds."""

    def __init__(self, path):
        with open(path) as f:
            self.lines = f.read().splitlines()
        self.periodic = read_boundary(path)
        self.length = np.zeros(2)
        for line in self.lines:
            words = line.split()
            for axis, name in enumerate("xy"):
                if words[2:4] == [f"{name}lo", f"{name}hi"]:
                    self.length[axis] = float(words[1]) - float(words[0])
        self.atom_rows = self._section("Atoms")
        self.bond_rows = self._section("Bonds")
        self.position = np.array([[float(self.lines[k].split()[3]), float(self.lines[k].split()[4])]
                                  for k in self.atom_rows])
        self.bonds = np.array([[int(self.lines[k].split()[2]) - 1, int(self.lines[k].split()[3]) - 1]
                               for k in self.bond_rows])

    def _section(self, name):
        start = next(k for k, l in enumerate(self.lines) if l.split("#")[0].strip() == name) + 1
        rows = []
        for k in range(start, len(self.lines)):
            body = self.lines[k].split("#")[0].strip()
            if not body:
                continue
            if body[0].isalpha():
                break
            rows.append(k)
        return rows

    def bond_lengths(self, position=None):
        p = self.position if position is None else position
        d = minimum_image(p[self.bonds[:, 1]] - p[self.bonds[:, 0]], self.length, self.periodic)
        return np.hypot(d[:, 0], d[:, 1])

    def write_positions(self, path, position):
        lines = list(self.lines)
        for k, (x, y) in zip(self.atom_rows, position):
            w = lines[k].split()
            lines[k] = " ".join(w[:3] + [repr(float(x)), repr(float(y))] + w[5:])
        with open(path, "w") as f:
            f.write("\n".join(lines) + "\n")


def perturb(data_in, data_out, sigma, seed, max_length):
    """Gaussian displacements of standard deviation sigma on every atom; fails rather than let a
    bond reach max_length (LAMMPS's harmonic bond does not break)."""
    data = DataFile(data_in)
    rng = np.random.default_rng(seed)
    position = data.position + rng.normal(0.0, sigma, data.position.shape)
    lengths = data.bond_lengths(position)
    if lengths.max() >= max_length:
        raise SystemExit(f"perturb: a bond reaches {lengths.max():.4g} >= {max_length}: lower --sigma")
    data.write_positions(data_out, position)
    return lengths.min(), lengths.max()


def compare(log_path, dump_path, json_path, forces_path):
    """Relative differences between LAMMPS and crnfrac: energies and max force difference
    over max |F|."""
    pe, ebond, eangle = read_energy(log_path)
    with open(json_path) as f:
        ours = json.load(f)
    f_lmp = read_dump_forces(dump_path)
    f_ours = read_crnfrac_forces(forces_path)
    if f_lmp.shape != f_ours.shape:
        raise SystemExit(f"compare: LAMMPS has {len(f_lmp)} atoms, crnfrac {len(f_ours)}")
    rel = lambda x, y: abs(x - y) / max(abs(x), abs(y), 1e-300)
    return {
        "E_total": ours["E_total"], "pe_lammps": pe,
        "energy_rel": rel(pe, ours["E_total"]),
        "bond_rel": rel(ebond, ours["E_bond"]),
        "angle_rel": rel(eangle, ours["E_angle"]),
        "max_abs_force": float(np.abs(f_lmp).max()),
        "force_rel": float(np.abs(f_lmp - f_ours).max() / np.abs(f_lmp).max()),
    }


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("perturb")
    p.add_argument("input")
    p.add_argument("output")
    p.add_argument("--sigma", type=float, required=True)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--max-length", type=float, required=True)
    s = sub.add_parser("energy-script")
    s.add_argument("data")
    s.add_argument("--k-r", type=float, default=1.0)
    s.add_argument("--k-theta", type=float, default=1.0)
    s.add_argument("--a", type=float, default=4.0)
    s.add_argument("--dump", required=True)
    s.add_argument("--write-data", help="also write the system with LAMMPS's write_data")
    m = sub.add_parser("md-script")
    m.add_argument("data")
    m.add_argument("--k-r", type=float, default=1.0)
    m.add_argument("--k-theta", type=float, default=1.0)
    m.add_argument("--a", type=float, default=4.0)
    m.add_argument("--dt", type=float, required=True)
    m.add_argument("--steps", type=int, required=True)
    m.add_argument("--thermo", type=int, default=100)
    m.add_argument("--grip-speed", type=float, default=0.0)
    m.add_argument("--temperature", type=float, default=0.0)
    m.add_argument("--seed", type=int, default=12345)
    c = sub.add_parser("compare")
    c.add_argument("log")
    c.add_argument("dump")
    c.add_argument("json")
    c.add_argument("forces")
    c.add_argument("--tolerance", type=float, default=1e-10)
    args = parser.parse_args(argv)

    if args.command == "perturb":
        lo, hi = perturb(args.input, args.output, args.sigma, args.seed, args.max_length)
        print(f"perturbed {args.output}: sigma {args.sigma}, seed {args.seed}, bond lengths {lo:.4f} .. {hi:.4f}")
    elif args.command == "energy-script":
        lines = model_commands(args.data, args.k_r, args.k_theta, args.a) + energy_force_commands(args.dump, args.write_data)
        print("\n".join(lines))
    elif args.command == "md-script":
        lines = model_commands(args.data, args.k_r, args.k_theta, args.a) + md_commands(
            args.dt, args.steps, args.thermo, args.grip_speed, args.seed, args.temperature)
        print("\n".join(lines))
    else:
        r = compare(args.log, args.dump, args.json, args.forces)
        print(f"E_total crnfrac {r['E_total']:.17g}  LAMMPS {r['pe_lammps']:.17g}")
        print(f"energy rel. diff {r['energy_rel']:.3e} (bond {r['bond_rel']:.3e}, angle {r['angle_rel']:.3e})")
        print(f"max |F| {r['max_abs_force']:.6g}, max force diff / max |F| {r['force_rel']:.3e}")
        worst = max(r["energy_rel"], r["bond_rel"], r["angle_rel"], r["force_rel"])
        if not worst < args.tolerance:
            print(f"FAIL: worst relative difference {worst:.3e} is not below {args.tolerance:g}")
            return 1
        print(f"OK: all below {args.tolerance:g}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
