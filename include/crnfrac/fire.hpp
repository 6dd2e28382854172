#pragma once
// FIRE's time-step and mixing control (Bitzek et al., PRL 97, 170201 (2006); the FIRE 2.0
// constants of Guenole et al., Comput. Mater. Sci. 175, 109584 (2020), Table 1), shared by the
// static relaxation (relax.hpp: all atoms and the box) and the CRN generator's local relaxation
// (local_relax.hpp). The caller owns the positions and velocities; this decides dt and alpha.
#include <algorithm>
#include <cmath>

namespace crnfrac {

struct FireControl {
  static constexpr double kAlphaStart = 0.1, kAlphaShrink = 0.99, kGrow = 1.1, kShrink = 0.5;
  static constexpr int kMinSteps = 5;  // N_min: steps with P > 0 before dt may grow

  double dt, dt_max;
  double dt_min = 0.0;   // dt never shrinks below this
  int delay_steps = 0;   // no dt decrease in the first steps (FIRE 2.0)
  double alpha = kAlphaStart;
  int positive_steps = 0;

  // After the power P = F.v of step `step`: downhill (P > 0), grow dt and shrink alpha once
  // kMinSteps downhill steps have passed; uphill, shrink dt (after the delay) and reset alpha.
  // Returns whether the step went downhill; uphill, the caller stops its atoms.
  bool update(double power, int step) {
    if (power > 0.0) {
      if (++positive_steps > kMinSteps) {
        dt = std::min(dt * kGrow, dt_max);
        alpha *= kAlphaShrink;
      }
      return true;
    }
    positive_steps = 0;
    if (step >= delay_steps) {
      dt = std::max(dt * kShrink, dt_min);
      alpha = kAlphaStart;
    }
    return false;
  }

  // The weight of F in FIRE's mixing v <- (1 - alpha) v + weight F, which turns v toward F
  // without changing |v|: alpha |v| / |F|.
  double mix_weight(double v2, double f2) const { return alpha * std::sqrt(v2 / f2); }
};

}  // namespace crnfrac
