#pragma once
// A gripped strip and its loading (docs/model.md, Loading and starts): the grip rows and the
// midline between them (the one definition every module uses), and the helpers that build a
// fracture run's initial state on the global network before the run starts.
#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "crnfrac/model.hpp"
#include "crnfrac/network.hpp"

namespace crnfrac {

// Mean y of the bottom and the top grip row's atoms, and how many atoms each row has.
struct GripRows {
  double bottom = 0.0, top = 0.0;  // meaningful only for a row with atoms
  std::int64_t bottom_atoms = 0, top_atoms = 0;
  bool complete() const { return bottom_atoms > 0 && top_atoms > 0; }
  double mid() const { return 0.5 * (bottom + top); }  // y_mid, the midline
  double width() const { return top - bottom; }       // W, the grip separation
};
GripRows grip_rows(const Network& net);

// The grip rows' mean y: {bottom, top}; InputError naming `source` if a row is missing.
std::pair<double, double> grip_levels(const Network& net, const std::string& source);

// y <- y + delta (y - y_mid) / W with y_mid, W from the grip rows.
void apply_affine_strain(Network& net, double delta);
// Bonds crossing y_mid whose reference midpoint x (wrapped) is below crack_length.
std::vector<std::uint8_t> seed_crack(const Network& net, double crack_length);
// One flag per atom: 1 for a grip atom.
std::vector<std::uint8_t> grip_mask(const Network& net);
// The periodic sample with every x wrapped into [0, Lx); bonds and box unchanged.
Network wrapped_into_box(const Network& periodic);
// For x wrapped into [0, Lx): the periodic image of bond b's second atom relative to its first,
// -1 (+1) when the bond closes the x boundary with its second atom at the right (left) end, else 0.
int x_image(const Network& wrapped, std::size_t b);
// The strip with free left and right ends: drops the bonds that close the periodic x boundary
// and makes x non-periodic (positions are wrapped into [0, Lx) first).
Network open_ends(const Network& periodic);
// Largest bond length / eps over intact bonds (1 or more: something would break).
double max_stretch(const Network& net, const Model& model, std::span<const std::uint8_t> broken = {});

}  // namespace crnfrac
