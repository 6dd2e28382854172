#pragma once
// How far a gripped strip can be driven before its uniformly strained state (no crack) breaks a
// bond: the affine state y <- y + Delta (y - y_mid)/W and the relaxed one (grips held, interior
// relaxed with breaking off). The fracture driver refuses drivings past either limit.
#include <optional>
#include <string>
#include <vector>

#include "crnfrac/model.hpp"
#include "crnfrac/network.hpp"

namespace crnfrac {

struct HoldingCheck {
  double delta = 0.0;            // the driving checked (total grip displacement)
  double affine_stretch = 0.0;   // max r/eps of the affine state at delta
  double relaxed_stretch = 0.0;  // max r/eps of the relaxed uniform state at delta
  double affine_limit = 0.0;     // exact: the largest delta whose affine state keeps every bond below eps
  // Estimate: each bond's length taken linear in delta between the unstrained strip and the
  // relaxed state at `delta` (exact for a harmonic response; bisected checks agree to ~1%).
  double relaxed_limit = 0.0;
  int relax_steps = 0;
  bool relax_converged = false;
  // A run from the affine state (no static relaxation) breaks a bond past eps at its first step,
  // and then oscillates about the relaxed state: it needs both. A relaxed start needs only the
  // relaxed state (its relaxation keeps affine-state bonds past eps intact).
  bool affine_start = true;
  bool holds() const { return relaxed_stretch < 1.0 && (!affine_start || affine_stretch < 1.0); }
  double limit() const { return affine_start && affine_limit < relaxed_limit ? affine_limit : relaxed_limit; }
};

// The largest total grip displacement whose affine state keeps every bond of `strip` shorter
// than eps (infinite if no bond lengthens under y strain).
double affine_holding_limit(const Network& strip, const Model& model);

// Both uniform states of `strip` (the unstrained sample with its grips) at `delta`, judged for a
// run that starts from the affine state or from a relaxed one. The relaxed state is minimised to
// max force `force_tolerance` (at most `max_steps` steps). Serial.
HoldingCheck check_holding(const Network& strip, const std::vector<Angle>& angles, const Model& model, double delta,
                           double force_tolerance, int max_steps, bool affine_start = true);

// The fracture driver's refusal: empty if `check` holds, else one line naming the driving, the
// state (affine or relaxed) that breaks a bond and the sample's holding limit (also in
// Delta_G units when delta_G is finite).
std::optional<std::string> holding_refusal(const HoldingCheck& check, double delta_G);

}  // namespace crnfrac
