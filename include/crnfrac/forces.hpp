#pragma once
// Reference (serial) energy, forces and virial of the paper's eq. (1) with the piecewise-linear
// breaking law. The parallel fracture engine has its own fast kernel; this one is the oracle
// it is tested against and what statics (relaxation, elastic constants) use.
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "crnfrac/model.hpp"
#include "crnfrac/network.hpp"

namespace crnfrac {

struct Energy {
  double bond = 0.0;   // 1/2 k_r (r - a)^2 per bond, the plateau 1/2 k_r (eps - a)^2 past eps
  double angle = 0.0;  // 1/2 k_theta (cos t - cos t0)^2 per angle
  double total() const { return bond + angle; }
};

// Virial W_ab = sum over terms of r_a F_b with r relative to the term's first atom, so the
// T = 0 stress (tension positive) is sigma = -W / area.
struct Virial {
  double xx = 0.0, yy = 0.0, xy = 0.0, yx = 0.0;
};

struct ForceResult {
  Energy energy;
  Virial virial;
};

// `broken` (empty, or one flag per bond) marks bonds that carry no force and whose angles are
// gone; they still count the plateau energy. Forces are overwritten (size N), or skipped if
// `forces` is empty.
ForceResult evaluate(const Network& net, const std::vector<Angle>& angles, const Model& model,
                     std::span<Vec2> forces, std::span<const std::uint8_t> broken = {});

// The virial of `evaluate` split over the atoms (one per atom; they sum to evaluate's virial), as
// LAMMPS's compute stress/atom splits it: half of a bond's term to each of its two atoms, a third
// of an angle's term to each of its three atoms. Every term's virial is symmetric (the energy does
// not change under rotation), so each atom's is too.
std::vector<Virial> atom_virials(const Network& net, const std::vector<Angle>& angles, const Model& model,
                                 std::span<const std::uint8_t> broken = {});

// The per-atom virial stress {sigma_xx, sigma_yy, sigma_xy}, tension positive: sigma_i = -W_i / A,
// W_i from atom_virials (no kinetic part), A = atomic_area(net). Its mean over the atoms is the
// network's T = 0 stress -W / (N A).
std::vector<std::array<double, 3>> atom_stresses(const Network& net, const std::vector<Angle>& angles,
                                                 const Model& model, std::span<const std::uint8_t> broken = {});
double atomic_area(const Network& net);  // box area / atom count

}  // namespace crnfrac
