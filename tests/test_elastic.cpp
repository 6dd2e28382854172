// Elastic constants and wave speeds: the Rayleigh solver, the honeycomb closed forms against
// docs/model.md (Elastic constants and the Rayleigh speed), and relaxed-strain measurements on honeycomb tori against both.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "crnfrac/elastic.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/lattice.hpp"

using namespace crnfrac;

namespace {

Model with_k_theta(double k_theta) {
  Model m;
  m.k_theta = k_theta;
  return m;
}

void expect_relative(double measured, double expected, double tolerance, const char* what) {
  EXPECT_NEAR(measured, expected, tolerance * std::abs(expected)) << what;
}

}  // namespace

TEST(Rayleigh, KnownRootAndUnsquaredEquation) {
  EXPECT_NEAR(rayleigh_ratio(1.0 / 3.0), 0.919402, 5e-7);
  for (double q : {0.01, 0.1, 0.3, 0.5, 0.7, 0.9, 0.99}) {
    const double xi = rayleigh_ratio(q), s = xi * xi;
    ASSERT_GT(xi, 0.0);
    ASSERT_LT(xi, 1.0);
    // The physical root satisfies the equation before squaring, not only the cubic.
    EXPECT_NEAR((2 - s) * (2 - s), 4 * std::sqrt(1 - s) * std::sqrt(1 - q * s), 1e-12) << "q = " << q;
  }
  EXPECT_THROW(rayleigh_ratio(0.0), InputError);
  EXPECT_THROW(rayleigh_ratio(1.0), InputError);
}

// docs/model.md "Elastic constants" closed forms (m = k_r = 1, a = 4), to the printed digits.
TEST(Honeycomb, ClosedFormsMatchTable) {
  struct Row { double k_theta, mu, c_l, c_t, c_R, ratio, nu; };
  for (const Row& row : {Row{0.25, 0.03793, 2.6054, 0.8879, 0.8407, 0.9469, 0.768},
                         Row{1.0, 0.12674, 2.9384, 1.6230, 1.5002, 0.9243, 0.390},
                         Row{4.0, 0.30566, 3.5147, 2.5205, 2.1884, 0.8683, -0.029}}) {
    const ElasticConstants c = honeycomb_elastic(with_k_theta(row.k_theta));
    SCOPED_TRACE(row.k_theta);
    EXPECT_NEAR(c.B, 0.28868, 5e-6);
    EXPECT_NEAR(c.mu, row.mu, 5e-6);
    EXPECT_NEAR(c.c_l, row.c_l, 5e-5);
    EXPECT_NEAR(c.c_t, row.c_t, 5e-5);
    EXPECT_NEAR(c.c_R, row.c_R, 5e-5);
    EXPECT_NEAR(c.c_R / c.c_t, row.ratio, 5e-5);
    EXPECT_NEAR((c.B - c.mu) / (c.B + c.mu), row.nu, 5e-4);
    EXPECT_DOUBLE_EQ(c.C11, c.B + c.mu);
    EXPECT_DOUBLE_EQ(c.C12, c.lambda);
  }
  const ElasticConstants c = honeycomb_elastic(Model{});
  EXPECT_NEAR(c.B, 0.288675, 5e-7);
  EXPECT_NEAR(c.mu, 0.126735, 5e-7);
}

// Relaxed +-1e-4 strains on a torus that starts perturbed (so the zero-stress relaxation has
// work to do), in both orientations, at two k_theta.
TEST(MeasureElastic, HoneycombTorusMatchesClosedForms) {
  for (double k_theta : {1.0, 0.25}) {
    for (Orientation orientation : {Orientation::zigzag, Orientation::armchair}) {
      Network torus = make_honeycomb({.width = 8, .length = 6, .orientation = orientation, .periodic_y = true});
      std::mt19937_64 rng(5);
      std::uniform_real_distribution<double> u(-0.2, 0.2);
      for (Vec2& p : torus.position) p += Vec2{u(rng), u(rng)};
      const Model model = with_k_theta(k_theta);
      const ElasticConstants m = measure_elastic(torus, model);
      const ElasticConstants e = honeycomb_elastic(model);
      SCOPED_TRACE(::testing::Message() << "k_theta " << k_theta << " armchair " << (orientation == Orientation::armchair));
      expect_relative(m.B, e.B, 1e-4, "B");
      expect_relative(m.mu, e.mu, 1e-4, "mu");
      expect_relative(m.mu_simple, e.mu, 1e-4, "mu_simple");
      expect_relative(m.C11, e.C11, 1e-4, "C11");
      expect_relative(m.C22, e.C22, 1e-4, "C22");
      expect_relative(m.C12, e.C12, 1e-4, "C12");
      expect_relative(m.density, e.density, 1e-9, "density");
      expect_relative(m.c_l, e.c_l, 1e-4, "c_l");
      expect_relative(m.c_t, e.c_t, 1e-4, "c_t");
      expect_relative(m.c_R, e.c_R, 1e-4, "c_R");
      expect_relative(m.mu_simple, m.mu, 1e-5, "isotropy: simple vs pure shear");
      expect_relative(m.C22, m.C11, 1e-5, "isotropy: C22 vs C11");
    }
  }
}

// Highest phonon of the honeycomb (the Gamma-point optical mode) by power iteration on the
// Hessian, applied as central differences of the forces: omega^2 = 3 k_r/m + 13.5 k_theta/(m a^2).
TEST(Phonons, MaxHessianEigenvalue) {
  Network net = make_honeycomb({.width = 8, .length = 6, .periodic_y = true});
  const std::vector<Angle> angles = derive_angles(net);
  const Model model;
  const std::size_t n = net.atom_count();
  std::vector<Vec2> v(n), plus(n), minus(n);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g;
  for (Vec2& x : v) x = {g(rng), g(rng)};
  const std::vector<Vec2> rest = net.position;
  // v is normalised before each product, so |H v| / m converges to the largest eigenvalue.
  double eigenvalue = 0.0;
  const double h = 1e-5;
  for (int iteration = 0; iteration < 300; ++iteration) {
    double length = 0.0;
    for (const Vec2& x : v) length += dot(x, x);
    for (Vec2& x : v) x *= 1.0 / std::sqrt(length);
    for (std::size_t i = 0; i < n; ++i) net.position[i] = rest[i] + h * v[i];
    evaluate(net, angles, model, plus);
    for (std::size_t i = 0; i < n; ++i) net.position[i] = rest[i] - h * v[i];
    evaluate(net, angles, model, minus);
    double product = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      v[i] = (-1.0 / (2 * h * model.mass)) * (plus[i] - minus[i]);
      product += dot(v[i], v[i]);
    }
    eigenvalue = std::sqrt(product);
  }
  EXPECT_NEAR(eigenvalue, 3.0 + 13.5 / 16.0, 1e-6);
}

TEST(MeasureElastic, RejectsNonPeriodicSample) {
  const Network strip = make_honeycomb({.width = 8, .length = 6});
  EXPECT_THROW(measure_elastic(strip, Model{}), InputError);
}
