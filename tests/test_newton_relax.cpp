// Newton-Krylov relaxation: the Hessian is the derivative of the forces (central differences on a
// perturbed torus), a strained, perturbed honeycomb torus goes back to the perfect lattice and
// its natural box, on a CRN Newton finds FIRE's minimum (same box, positions and energy), and the
// honeycomb's elastic constants measured with it are the closed forms.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "crnfrac/crn.hpp"
#include "crnfrac/elastic.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/lattice.hpp"
#include "crnfrac/newton_relax.hpp"
#include "crnfrac/relax.hpp"
#include "crnfrac/resistance.hpp"
#include "network_test_support.hpp"

using namespace crnfrac;

namespace {

class NewtonRelax : public ::testing::Test {
protected:
  static void SetUpTestSuite() { petsc_initialize(); }
};

// Largest |x - y| over the atoms' minimum-image separations.
double largest_shift(const Network& a, const Network& b) {
  double m = 0.0;
  for (std::size_t i = 0; i < a.atom_count(); ++i) m = std::max(m, norm(a.box.minimum_image(b.position[i] - a.position[i])));
  return m;
}

}  // namespace

TEST_F(NewtonRelax, HessianIsTheDerivativeOfTheForces) {
  Network net = make_honeycomb({.width = 8, .length = 6, .periodic_y = true});
  crnfrac::testing::perturb(net, 0.3, 5);  // bonds stretched and angles bent: every Hessian term non-zero
  const Model model;
  const auto angles = derive_angles(net);
  std::map<std::pair<std::int32_t, std::int32_t>, double> H;
  for (const HessianEntry& e : hessian_entries(net, angles, model)) H[{e.row, e.column}] += e.value;
  const std::size_t n = net.atom_count();
  std::vector<Vec2> plus(n), minus(n);
  const double h = 1e-6;
  double worst = 0.0, largest = 0.0;
  for (std::int32_t col = 0; col < static_cast<std::int32_t>(2 * n); ++col) {
    Network p = net, m = net;
    (col % 2 ? p.position[col / 2].y : p.position[col / 2].x) += h;
    (col % 2 ? m.position[col / 2].y : m.position[col / 2].x) -= h;
    evaluate(p, angles, model, plus);
    evaluate(m, angles, model, minus);
    for (std::int32_t row = 0; row < static_cast<std::int32_t>(2 * n); ++row) {
      const double fd = -((row % 2 ? plus[row / 2].y - minus[row / 2].y : plus[row / 2].x - minus[row / 2].x)) / (2 * h);
      const auto it = H.find({row, col});
      const double exact = it == H.end() ? 0.0 : it->second;
      worst = std::max(worst, std::abs(exact - fd));
      largest = std::max(largest, std::abs(exact));
    }
  }
  EXPECT_GT(largest, 0.1);
  EXPECT_LT(worst, 1e-6 * largest);
}

TEST_F(NewtonRelax, StrainedPerturbedHoneycombReturnsToItsNaturalBox) {
  const Network perfect = make_honeycomb({.width = 16, .length = 12, .periodic_y = true});
  Network net = perfect;
  deform(net, {1.01, 0.004, 0.994});
  crnfrac::testing::perturb(net, 0.05, 9);
  const Model model;
  const RelaxOptions options{.force_tolerance = 1e-10, .relax_box = true, .relax_shear = true};
  const NewtonReport report = newton_relax(net, derive_angles(net), model, options);
  EXPECT_TRUE(report.converged);
  EXPECT_GT(report.box_steps, 0);
  EXPECT_LT(report.newton_steps, 40);
  EXPECT_NEAR(net.box.length.x, perfect.box.length.x, 1e-9 * perfect.box.length.x);
  EXPECT_NEAR(net.box.length.y, perfect.box.length.y, 1e-9 * perfect.box.length.y);
  EXPECT_NEAR(net.box.tilt, 0.0, 1e-9 * perfect.box.length.x);
  for (std::size_t b = 0; b < net.bond_count(); ++b) ASSERT_NEAR(norm(net.bond_vector(b)), model.a, 1e-9);
  // FIRE from there: nothing left to do.
  EXPECT_EQ(relax(net, derive_angles(net), model, options).steps, 0);
}

TEST_F(NewtonRelax, FindsFiresMinimumOfACrn) {
  CrnOptions o;
  o.width = 24;
  o.length = 22;
  o.schedule = {.kT_randomise = 0.8, .randomise_switches = 0.5, .randomise_attempt_limit = 10, .kT_final = 0.3,
                .cooling_stages = 1, .stage_attempts = 0.1, .quench_attempts = 0.1, .long_bond_rounds = 0};
  o.final_force_tolerance = 1e-9;
  o.closing_minimiser = Minimiser::fire;
  const Model model;
  const CrnResult fire = generate_crn(o, model);
  o.closing_minimiser = Minimiser::newton;
  const CrnResult newton = generate_crn(o, model);
  ASSERT_EQ(fire.torus.bonds, newton.torus.bonds);  // the Monte Carlo is the same
  EXPECT_TRUE(newton.final_relax.converged);
  EXPECT_EQ(newton.final_relax.steps, 0) << "Newton stopped short and FIRE finished";
  EXPECT_GT(std::get<std::int64_t>(newton.figures.at("final_relax_newton_steps")), 0);
  EXPECT_EQ(fire.figures.count("final_relax_newton_steps"), 0u);
  EXPECT_NEAR(newton.torus.box.length.x, fire.torus.box.length.x, 1e-9 * fire.torus.box.length.x);
  EXPECT_NEAR(newton.torus.box.length.y, fire.torus.box.length.y, 1e-9 * fire.torus.box.length.y);
  EXPECT_NEAR(newton.final_relax.energy.total(), fire.final_relax.energy.total(), 1e-9 * fire.final_relax.energy.total());
  // Both at the same minimum up to a rigid translation (the torus's zero mode).
  Network shifted = newton.torus;
  const Vec2 offset = fire.torus.box.minimum_image(fire.torus.position[0] - shifted.position[0]);
  for (Vec2& p : shifted.position) p += offset;
  EXPECT_LT(largest_shift(fire.torus, shifted), 1e-6 * model.a);
}

TEST_F(NewtonRelax, ElasticConstantsOfTheHoneycombAreTheClosedForms) {
  const Network torus = make_honeycomb({.width = 16, .length = 12, .periodic_y = true});
  const ElasticConstants newton = measure_elastic(torus, Model{}, 1e-4, MPI_COMM_SELF, {}, Minimiser::newton);
  const ElasticConstants exact = honeycomb_elastic(Model{});
  EXPECT_NEAR(newton.B, exact.B, 1e-7 * exact.B);
  EXPECT_NEAR(newton.mu, exact.mu, 1e-7 * exact.mu);
  EXPECT_NEAR(newton.mu_simple, exact.mu, 1e-7 * exact.mu);
  EXPECT_NEAR(newton.c_R, exact.c_R, 1e-7 * exact.c_R);
}

TEST(Minimiser, NamesAndTheAutomaticThreshold) {
  EXPECT_EQ(parse_minimiser("fire", "--minimiser"), Minimiser::fire);
  EXPECT_EQ(parse_minimiser("newton", "--minimiser"), Minimiser::newton);
  EXPECT_EQ(parse_minimiser("auto", "--minimiser"), Minimiser::automatic);
  EXPECT_THROW(parse_minimiser("lbfgs", "--minimiser"), InputError);
  EXPECT_FALSE(uses_newton(Minimiser::automatic, 43520));
  EXPECT_TRUE(uses_newton(Minimiser::automatic, 999488));
  EXPECT_TRUE(uses_newton(Minimiser::newton, 10));
  EXPECT_FALSE(uses_newton(Minimiser::fire, 999488));
}
