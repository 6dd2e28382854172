// Incremental moduli of a pre-strained network and its surface-wave speed (docs/statics.md
// "Strained Rayleigh speed"): the secular solver against the isotropic Rayleigh equation and a
// direct complex evaluation of the traction determinant, the measured moduli against the closed
// forms at zero strain, their symmetries and an independent difference of the nominal stress.
#include <gtest/gtest.h>

#include <complex>
#include <iostream>

#include "crnfrac/elastic.hpp"
#include "crnfrac/error.hpp"
#include "crnfrac/lattice.hpp"

using namespace crnfrac;

namespace {

using Complex = std::complex<double>;

int delta(int i, int j) { return i == j ? 1 : 0; }

// A_ijkl = c_ijkl + delta_ik sigma_jl for an orthotropic c (c11, c22, c12, c66) and a diagonal
// prestress; lambda, mu isotropic when c11 = c22 = lambda + 2 mu, c12 = lambda, c66 = mu.
IncrementalModuli orthotropic(double c11, double c22, double c12, double c66, double s11, double s22, double density) {
  IncrementalModuli m;
  m.density = density;
  m.sigma[0][0] = s11;
  m.sigma[1][1] = s22;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      for (int k = 0; k < 2; ++k)
        for (int l = 0; l < 2; ++l) {
          double c = 0.0;
          if (i == j && k == l) c = i == k ? (i == 0 ? c11 : c22) : c12;
          else if (i != j && k != l) c = c66;
          m.A[i][j][k][l] = c + delta(i, k) * m.sigma[j][l];
        }
  return m;
}

// |det[t(p1), t(p2)]| / (|t(p1)| |t(p2)|) at X = rho v^2 for an orthotropic A, in complex
// arithmetic from the general index forms rather than the solver's real reduction: the roots
// of det(Q(p) - X) = 0 with Im p > 0, Q_ik = A_i1k1 + (A_i1k2 + A_i2k1) p + A_i2k2 p^2, the null
// vector U of Q - X, and the traction t_i = (A_i2k1 + A_i2k2 p) U_k on the surface y = 0.
double traction_determinant(const IncrementalModuli& m, double X) {
  const auto& A = m.A;
  auto Q = [&](Complex p, int i, int k) {
    return A[i][0][k][0] + (A[i][0][k][1] + A[i][1][k][0]) * p + A[i][1][k][1] * p * p - (i == k ? X : 0.0);
  };
  // det(Q - X) for orthotropic A is quadratic in s = p^2: read its coefficients off three values.
  auto det_at = [&](double p) { return (Q(p, 0, 0) * Q(p, 1, 1) - Q(p, 0, 1) * Q(p, 1, 0)).real(); };
  const double f1 = det_at(1.0), f2 = det_at(std::sqrt(2.0));  // values at s = 1 and s = 2
  const double c0 = det_at(0.0), c2 = 0.5 * (f2 - 2.0 * f1 + c0), c1 = f1 - c0 - c2;
  const Complex root = std::sqrt(Complex(c1 * c1 - 4.0 * c2 * c0));
  std::array<Complex, 2> s{(-c1 + root) / (2.0 * c2), (-c1 - root) / (2.0 * c2)};
  std::array<std::array<Complex, 2>, 2> t{};
  double norm = 1.0;
  for (int n = 0; n < 2; ++n) {
    Complex p = std::sqrt(s[n]);
    if (p.imag() < 0.0) p = -p;
    const std::array<Complex, 2> U{-Q(p, 0, 1), Q(p, 0, 0)};  // null vector of the first row
    for (int i = 0; i < 2; ++i)
      for (int k = 0; k < 2; ++k) t[n][i] += (A[i][1][k][0] + A[i][1][k][1] * p) * U[k];
    norm *= std::sqrt(std::norm(t[n][0]) + std::norm(t[n][1]));
  }
  return std::abs(t[0][0] * t[1][1] - t[0][1] * t[1][0]) / norm;
}

Network honeycomb_torus(Orientation orientation) {
  return make_honeycomb({.width = orientation == Orientation::zigzag ? 8 : 4, .length = 4, .orientation = orientation,
                         .periodic_y = true});
}

}  // namespace

TEST(SurfaceWave, IsotropicReducesToRayleighEquation) {
  for (double nu : {-0.5, 0.0, 0.39, 0.8}) {  // 2D Poisson ratio (B - mu)/(B + mu)
    const double mu = 0.3, B = mu * (1 + nu) / (1 - nu), lambda = B - mu, density = 0.7;
    const SurfaceWave w = surface_wave(orthotropic(lambda + 2 * mu, lambda + 2 * mu, lambda, mu, 0, 0, density));
    const double c_t = std::sqrt(mu / density), q = mu / (lambda + 2 * mu);
    SCOPED_TRACE(nu);
    EXPECT_NEAR(w.c_R, c_t * rayleigh_ratio(q), 1e-10 * c_t);
    EXPECT_NEAR(w.c_limit, c_t, 1e-10 * c_t);
    EXPECT_EQ(w.off_axis, 0.0);
  }
}

// An anisotropic, prestressed A: the speed found makes the traction determinant vanish (computed
// with complex roots and every component, not the solver's real reduction), and nearby speeds do not.
TEST(SurfaceWave, PrestressedOrthotropicRootIsTractionFree) {
  for (const auto& [s11, s22] : {std::pair{0.0, 0.0}, std::pair{0.05, 0.2}, std::pair{-0.03, 0.1}}) {
    const IncrementalModuli m = orthotropic(1.3, 0.9, 0.35, 0.28, s11, s22, 1.1);
    const SurfaceWave w = surface_wave(m);
    const double X = m.density * w.c_R * w.c_R;
    SCOPED_TRACE(::testing::Message() << "sigma " << s11 << " " << s22);
    EXPECT_LT(traction_determinant(m, X), 1e-9);
    EXPECT_GT(traction_determinant(m, 0.98 * X), 1e-4);
    EXPECT_GT(traction_determinant(m, 0.5 * X), 1e-3);
    EXPECT_LT(w.c_R, w.c_limit);
    // Along x the bulk waves have rho v^2 = A_1111 and A_2121 = c66 + sigma_11: the limit is at most their least.
    EXPECT_LE(m.density * w.c_limit * w.c_limit, std::min(1.3 + s11, 0.28 + s11) * (1 + 1e-12));
  }
}

TEST(SurfaceWave, RejectsLossOfEllipticity) {
  EXPECT_THROW(surface_wave(orthotropic(1.0, 1.0, 0.3, 0.2, 0.0, -0.3, 1.0)), InputError);  // A_1212 < 0
}

// At zero strain the measured moduli give back the closed-form honeycomb c_R and c_t.
TEST(IncrementalModuli, UnstrainedHoneycombMatchesClosedForm) {
  for (double k_theta : {1.0, 0.25}) {
    for (Orientation orientation : {Orientation::zigzag, Orientation::armchair}) {
      Model model;
      model.k_theta = k_theta;
      const IncrementalModuli m = measure_incremental_moduli(honeycomb_torus(orientation), model, {});
      const SurfaceWave w = surface_wave(m);
      const ElasticConstants e = honeycomb_elastic(model);
      SCOPED_TRACE(::testing::Message() << "k_theta " << k_theta << " armchair " << (orientation == Orientation::armchair));
      EXPECT_NEAR(w.c_R / e.c_R, 1.0, 1e-6);
      EXPECT_NEAR(w.c_limit / e.c_t, 1.0, 1e-6);
      EXPECT_NEAR(m.density / e.density, 1.0, 1e-12);
      EXPECT_NEAR(m.A[0][0][0][0], e.C11, 1e-6 * e.C11);
      EXPECT_NEAR(m.A[0][0][1][1], e.C12, 1e-6 * e.C11);
      EXPECT_LT(w.off_axis, 1e-6);
    }
  }
}

// Under a general upper-triangular deformation (shear and unequal stretches, so sigma is full)
// c = A - delta_ik sigma_jl has the major and both minor symmetries; A has the major symmetry.
TEST(IncrementalModuli, SymmetriesWithPrestress) {
  const Model model;
  const IncrementalModuli m = measure_incremental_moduli(honeycomb_torus(Orientation::zigzag), model, {1.02, 0.03, 1.07});
  const auto& A = m.A;
  double scale = 0.0;
  for (int i = 0; i < 16; ++i) scale = std::max(scale, std::abs(A[i >> 3][(i >> 2) & 1][(i >> 1) & 1][i & 1]));
  EXPECT_GT(std::abs(m.sigma[1][1]), 0.01 * scale);  // the relations below test the stress terms
  EXPECT_GT(std::abs(m.sigma[0][1]), 1e-3 * scale);
  auto c = [&](int i, int j, int k, int l) { return A[i][j][k][l] - delta(i, k) * m.sigma[j][l]; };
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      for (int k = 0; k < 2; ++k)
        for (int l = 0; l < 2; ++l) {
          SCOPED_TRACE(::testing::Message() << "ijkl " << i << j << k << l);
          EXPECT_NEAR(A[i][j][k][l], A[k][l][i][j], 1e-6 * scale);
          EXPECT_NEAR(c(i, j, k, l), c(j, i, k, l), 1e-6 * scale);
          EXPECT_NEAR(c(i, j, k, l), c(i, j, l, k), 1e-6 * scale);
        }
  // e.g. A_1212 - A_1221 = sigma_22 and A_2121 - A_1221 = sigma_11
  EXPECT_NEAR(A[0][1][0][1] - A[0][1][1][0], m.sigma[1][1], 1e-6 * scale);
  EXPECT_NEAR(A[1][0][1][0] - A[0][1][1][0], m.sigma[0][0], 1e-6 * scale);
}

// Independent check: the nominal stress P0 = J sigma F^-T of the unstrained torus deformed by
// F = F0 + h e_K e_L (upper triangular, so applied directly), relaxed; its central difference
// dP0_iJ/dF_kL equals J0 A_iJkL / (F0_JJ F0_LL) for a diagonal F0.
TEST(IncrementalModuli, MatchNominalStressDifference) {
  const Model model;
  const Network torus = honeycomb_torus(Orientation::zigzag);
  const std::vector<Angle> angles = derive_angles(torus);
  const double F0[2] = {1.0, 1.06}, J0 = F0[0] * F0[1], h = 1e-4;
  const IncrementalModuli m = measure_incremental_moduli(torus, model, {F0[0], 0.0, F0[1]});
  auto nominal = [&](const Deformation& F) {
    Network net = torus;
    deform(net, F);
    RelaxOptions options;
    options.force_tolerance = 1e-11;
    const RelaxResult r = relax(net, angles, model, options);
    EXPECT_TRUE(r.converged);
    const double area = net.box.area(), J = F.xx * F.yy;
    const double s[2][2] = {{-r.virial.xx / area, -0.5 * (r.virial.xy + r.virial.yx) / area},
                            {-0.5 * (r.virial.xy + r.virial.yx) / area, -r.virial.yy / area}};
    const double inverse_transpose[2][2] = {{1.0 / F.xx, 0.0}, {-F.xy / J, 1.0 / F.yy}};
    std::array<std::array<double, 2>, 2> P{};
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j)
        for (int k = 0; k < 2; ++k) P[i][j] += J * s[i][k] * inverse_transpose[k][j];
    return P;
  };
  for (const auto& [K, L] : {std::pair{0, 0}, std::pair{0, 1}, std::pair{1, 1}}) {
    auto probe = [&](double e) {
      double F[2][2] = {{F0[0], 0.0}, {0.0, F0[1]}};
      F[K][L] += e;
      return nominal({F[0][0], F[0][1], F[1][1]});
    };
    const auto plus = probe(h), minus = probe(-h);
    for (int i = 0; i < 2; ++i)
      for (int J = 0; J < 2; ++J) {
        const double reference = (plus[i][J] - minus[i][J]) / (2 * h);
        const double pushed = J0 * m.A[i][J][K][L] / (F0[J] * F0[L]);
        EXPECT_NEAR(pushed, reference, 1e-6) << "iJkL " << i << J << K << L;
      }
  }
}

// Stretching along y stiffens the honeycomb: c_R of the strained strip exceeds the unstrained one.
TEST(IncrementalModuli, StretchedHoneycombStiffens) {
  const Model model;
  const double c_R = honeycomb_elastic(model).c_R;
  for (Orientation orientation : {Orientation::zigzag, Orientation::armchair}) {
    const double strain = 0.1;  // about 2.7 Delta_G across 82 zigzag levels (W = 244, Delta_G = 9.19)
    const IncrementalModuli m = measure_incremental_moduli(honeycomb_torus(orientation), model, {1.0, 0.0, 1.0 + strain});
    const SurfaceWave w = surface_wave(m);
    std::cout << (orientation == Orientation::zigzag ? "zigzag" : "armchair") << " strain_yy " << strain
              << ": c_R_strained / c_R = " << w.c_R / c_R << ", c_limit = " << w.c_limit << ", sigma_yy "
              << m.sigma[1][1] << ", off-axis " << w.off_axis << "\n";
    EXPECT_GT(w.c_R, 1.01 * c_R);
    EXPECT_LT(w.c_R, w.c_limit);
    EXPECT_GT(m.sigma[1][1], 0.0);
    EXPECT_LT(w.off_axis, 1e-6);
  }
}

TEST(IncrementalModuli, RejectsNonTorusBadProbeAndBrokenBonds) {
  const Model model;
  EXPECT_THROW(measure_incremental_moduli(make_honeycomb({.width = 8, .length = 4}), model, {}), InputError);
  EXPECT_THROW(measure_incremental_moduli(honeycomb_torus(Orientation::zigzag), model, {}, {.probe = 0.5}), InputError);
  EXPECT_THROW(measure_incremental_moduli(honeycomb_torus(Orientation::zigzag), model, {1.0, 0.0, 1.3}), InputError);
}
