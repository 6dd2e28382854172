#pragma once
// Reference (serial) energy, forces and virial of the paper's eq. (1) with the piecewise-linear
// breaking law. The parallel fracture engine has its own fast kernel; this one is the oracle
// it is tested against and what statics (relaxation, elastic constants) use.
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

}  // namespace crnfrac
