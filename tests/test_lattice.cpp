// Honeycomb construction: coordination, bond lengths, angles, box closure, grip rows.
#include <gtest/gtest.h>

#include <cmath>

#include "crnfrac/error.hpp"
#include "crnfrac/forces.hpp"
#include "crnfrac/lattice.hpp"

using namespace crnfrac;

namespace {

void expect_perfect(const Network& net, double a, bool torus) {
  const Adjacency adj = build_adjacency(net);
  for (std::size_t i = 0; i < net.atom_count(); ++i) {
    const int deg = adj.degree(static_cast<std::int32_t>(i));
    if (torus || net.grip[i] == Grip::none) EXPECT_EQ(deg, 3) << "atom " << i;
    else EXPECT_GE(deg, 1);
  }
  for (std::size_t b = 0; b < net.bond_count(); ++b) EXPECT_NEAR(norm(net.bond_vector(b)), a, 1e-12 * a) << "bond " << b;
  // Every angle in a perfect honeycomb is 120 degrees, so the energy is exactly zero.
  const ForceResult r = evaluate(net, derive_angles(net), Model{.a = a}, {});
  EXPECT_NEAR(r.energy.total(), 0.0, 1e-20 * net.atom_count());
}

}  // namespace

TEST(Honeycomb, ZigzagTorusIsPerfect) {
  const Network net = make_honeycomb({.width = 16, .length = 12, .periodic_y = true});
  EXPECT_EQ(net.atom_count(), 16u * 12u);
  EXPECT_EQ(net.bond_count(), 3 * net.atom_count() / 2);
  expect_perfect(net, 4.0, true);
  EXPECT_NEAR(net.box.length.x, 12 * std::sqrt(3.0) * 4.0, 1e-12);
  EXPECT_NEAR(net.box.length.y, 8 * 1.5 * 4.0, 1e-12);
}

TEST(Honeycomb, ArmchairTorusIsPerfect) {
  const Network net = make_honeycomb({.width = 10, .length = 8, .orientation = Orientation::armchair, .periodic_y = true});
  EXPECT_EQ(net.bond_count(), 3 * net.atom_count() / 2);
  expect_perfect(net, 4.0, true);
}

TEST(Honeycomb, PaperStripSpansGripToGrip) {
  // 82 levels: 41 vertical gaps of a and 40 zigzag gaps of a/2, i.e. 244 for a = 4.
  const Network net = make_honeycomb({.width = 82, .length = 20});
  EXPECT_NEAR(net.box.length.y, 244.0, 1e-9);
  expect_perfect(net, 4.0, false);
  int top = 0, bottom = 0;
  for (std::size_t i = 0; i < net.atom_count(); ++i) {
    if (net.grip[i] == Grip::top) { ++top; EXPECT_NEAR(net.position[i].y, 244.0, 1e-9); }
    if (net.grip[i] == Grip::bottom) { ++bottom; EXPECT_NEAR(net.position[i].y, 0.0, 1e-9); }
  }
  EXPECT_EQ(top, 20);
  EXPECT_EQ(bottom, 20);
  EXPECT_EQ(make_honeycomb({.width = 162, .length = 272}).atom_count(), 44064u);
}

TEST(Honeycomb, RejectsSizesThatCannotCloseUp) {
  EXPECT_THROW(make_honeycomb({.width = 10, .length = 8, .periodic_y = true}), InputError);
  EXPECT_THROW(make_honeycomb({.width = 8, .length = 7, .orientation = Orientation::armchair}), InputError);
  EXPECT_THROW(make_honeycomb({.width = 1, .length = 8}), InputError);
  EXPECT_THROW(make_honeycomb({.width = 8, .length = 0}), InputError);
}
