// Griffith displacement of honeycomb strips (docs/model.md, Griffith displacement): min-cut bond density, the
// relaxed strip stiffness against the continuum, Delta_G (total grip displacement) at 82 and
// 162 levels.
#include <gtest/gtest.h>

#include <cmath>

#include "crnfrac/error.hpp"
#include "crnfrac/griffith.hpp"
#include "crnfrac/lattice.hpp"

using namespace crnfrac;

TEST(CutDensity, HoneycombStrips) {
  const double a = 4.0;
  const Network zigzag = make_honeycomb({.width = 82, .length = 8});
  EXPECT_NEAR(cut_density(zigzag), 1.0 / (std::sqrt(3.0) * a), 1e-12);
  EXPECT_NEAR(cut_density(zigzag), honeycomb_cut_density(Orientation::zigzag, a), 1e-12);
  const Network armchair = make_honeycomb({.width = 40, .length = 8, .orientation = Orientation::armchair});
  EXPECT_NEAR(cut_density(armchair), 2.0 / (3.0 * a), 1e-12);
}

// Removing one bond of a weakest layer makes the min cut one bond cheaper; removing one bond
// elsewhere (inside a zigzag row, where two paths remain) changes nothing.
TEST(CutDensity, FindsTheWeakestLayer) {
  Network strip = make_honeycomb({.width = 42, .length = 8});
  const double full = cut_density(strip) * strip.box.length.x;
  ASSERT_NEAR(full, 8.0, 1e-12);
  auto vertical_near_midline = [&](std::size_t b) {
    const Bond& bond = strip.bonds[b];
    const double y = 0.5 * (strip.position[bond[0]].y + strip.position[bond[1]].y);
    return std::abs(strip.bond_vector(b).x) < 1e-9 && std::abs(y - 0.5 * strip.box.length.y) < 10.0;
  };
  std::size_t b = 0;
  while (!vertical_near_midline(b)) ++b;
  strip.bonds.erase(strip.bonds.begin() + static_cast<std::ptrdiff_t>(b));
  EXPECT_NEAR(cut_density(strip) * strip.box.length.x, 7.0, 1e-12);
}

TEST(Griffith, HoneycombZigzag82Levels) {
  const Model model;
  const Network strip = make_honeycomb({.width = 82, .length = 8});
  const Griffith g = compute_griffith(strip, model, honeycomb_elastic(model));
  EXPECT_NEAR(g.W, 244.0, 1e-9);
  EXPECT_NEAR(g.n_b, 1.0 / (std::sqrt(3.0) * 4.0), 1e-12);
  EXPECT_NEAR(g.C_continuum, 8.513e-4, 5e-8);
  EXPECT_NEAR(g.C_discrete, 8.552e-4, 5e-8);
  EXPECT_NEAR(g.delta_G_discrete, 9.186, 0.005 * 9.186);
  EXPECT_NEAR(g.delta_G_continuum, g.delta_G_discrete, 0.01 * g.delta_G_discrete);
  EXPECT_EQ(g.delta_G, g.delta_G_discrete);
  std::cout << "Delta_G(82): discrete " << g.delta_G_discrete << " continuum " << g.delta_G_continuum << "\n";
}

TEST(Griffith, HoneycombZigzag162Levels) {
  const Model model;
  const Network strip = make_honeycomb({.width = 162, .length = 8});
  const Griffith g = compute_griffith(strip, model, honeycomb_elastic(model));
  EXPECT_NEAR(g.W, 484.0, 1e-9);
  EXPECT_NEAR(g.delta_G_discrete, 12.953, 0.005 * 12.953);
  EXPECT_NEAR(g.delta_G_continuum, g.delta_G_discrete, 0.01 * g.delta_G_discrete);
  std::cout << "Delta_G(162): discrete " << g.delta_G_discrete << " continuum " << g.delta_G_continuum << "\n";
}

TEST(Griffith, NeedsAGrippedStrip) {
  const Network torus = make_honeycomb({.width = 8, .length = 6, .periodic_y = true});
  EXPECT_THROW(cut_density(torus), InputError);
  EXPECT_THROW(compute_griffith(torus, Model{}, honeycomb_elastic(Model{})), InputError);
}
