#include "crnfrac/elastic.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "crnfrac/error.hpp"
#include "crnfrac/strip.hpp"
#include "crnfrac/relax.hpp"

namespace crnfrac {

double rayleigh_ratio(double q) {
  if (!(q > 0.0 && q < 1.0))
    throw InputError(fmt::format("Rayleigh equation: q = c_t^2/c_l^2 = {} must lie in (0, 1)", q));
  // f(s) = s^3 - 8 s^2 + 8 (3 - 2q) s - 16 (1 - q) has f(0) < 0 < f(1) = 1 and exactly one
  // root in (0, 1) (f rises up to its local maximum and stays positive past it), so bisection
  // to machine precision finds the physical root.
  auto f = [q](double s) { return ((s - 8.0) * s + 8.0 * (3.0 - 2.0 * q)) * s - 16.0 * (1.0 - q); };
  double lo = 0.0, hi = 1.0;
  for (int i = 0; i < 200 && hi - lo > 1e-17; ++i) {
    const double mid = 0.5 * (lo + hi);
    (f(mid) < 0.0 ? lo : hi) = mid;
  }
  return std::sqrt(0.5 * (lo + hi));
}

void complete_wave_speeds(ElasticConstants& c) {
  c.lambda = c.B - c.mu;
  c.c_l = std::sqrt((c.B + c.mu) / c.density);  // 2D: lambda + 2 mu = B + mu
  c.c_t = std::sqrt(c.mu / c.density);
  c.c_R = c.c_t * rayleigh_ratio(c.mu / (c.B + c.mu));
}

ElasticConstants honeycomb_elastic(const Model& m) {
  const double sqrt3 = std::sqrt(3.0);
  ElasticConstants c;
  c.B = m.k_r / (2.0 * sqrt3);
  c.mu = 1.5 * sqrt3 * m.k_r * m.k_theta / (m.k_r * m.a * m.a + 4.5 * m.k_theta);
  c.mu_simple = c.mu;
  c.density = m.mass / (0.75 * sqrt3 * m.a * m.a);
  c.C11 = c.C22 = c.B + c.mu;
  c.C12 = c.B - c.mu;
  complete_wave_speeds(c);
  return c;
}

namespace {

struct Stress {
  double xx = 0.0, yy = 0.0, xy = 0.0;
};

struct RelaxedState {
  Network net;
  Stress stress;  // Cauchy, tension positive
};

// Deforms the reference by F at fixed box and relaxes the atoms.
RelaxedState relax_deformed(const Network& reference, const std::vector<Angle>& angles, const Model& model,
                            const Deformation& F, const RelaxOptions& options = {}, Minimiser minimiser = Minimiser::fire) {
  RelaxedState out{reference, {}};
  deform(out.net, F);
  const RelaxResult r = minimise(out.net, angles, model, options, minimiser);
  if (!r.converged)
    throw std::runtime_error(fmt::format("elastic: relaxation at fixed strain did not converge (max force {:g})", r.max_force));
  const double area = out.net.box.area();
  out.stress = {-r.virial.xx / area, -r.virial.yy / area, -0.5 * (r.virial.xy + r.virial.yx) / area};
  return out;
}

}  // namespace

ElasticConstants measure_elastic(const Network& sample, const Model& model, double strain, MPI_Comm comm,
                                 const std::function<void(const std::string&)>& progress, Minimiser minimiser) {
  if (!(sample.box.periodic[0] && sample.box.periodic[1]))
    throw InputError("elastic constants need a sample periodic in x and y (a torus)");
  if (!(strain > 0.0 && strain < 0.1))
    throw InputError(fmt::format("--strain {} must lie in (0, 0.1)", strain));
  const std::vector<Angle> angles = derive_angles(sample);
  Network reference = sample;
  RelaxOptions zero_stress;
  zero_stress.relax_box = zero_stress.relax_shear = true;
  const RelaxResult r0 = minimise(reference, angles, model, zero_stress, minimiser);
  if (!r0.converged)
    throw std::runtime_error(fmt::format("elastic: zero-stress relaxation did not converge (max force {:g})", r0.max_force));

  // Strain directions: isotropic (e_xx = e_yy = e: mean stress = 2 B e), pure shear
  // (e_xx = -e_yy = e: sigma_xx - sigma_yy = 4 mu e), simple shear (x += gamma y: sigma_xy =
  // mu gamma), uniaxial x and y; each at +strain and -strain. Relaxation j runs on rank j % size;
  // the sum over ranks adds zeros to each value, so it is exact.
  constexpr int kDirections = 5;
  constexpr double kDirection[kDirections][3] = {{1, 0, 1}, {1, 0, -1}, {0, 1, 0}, {1, 0, 0}, {0, 0, 1}};
  int rank = 0, ranks = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &ranks);
  std::array<double, 3 * 2 * kDirections> stresses{};
  for (int j = rank; j < 2 * kDirections; j += ranks) {
    const double* d = kDirection[j / 2];
    const double sign = j % 2 == 0 ? 1.0 : -1.0;
    const Stress s = relax_deformed(reference, angles, model, {1.0 + sign * strain * d[0], sign * strain * d[1], 1.0 + sign * strain * d[2]},
                                    {}, minimiser).stress;
    stresses[3 * j] = s.xx;
    stresses[3 * j + 1] = s.yy;
    stresses[3 * j + 2] = s.xy;
    if (rank == 0 && progress) progress(fmt::format("elastic: strained relaxation {} of {} done ({} ranks)", j + 1, 2 * kDirections, ranks));
  }
  MPI_Allreduce(MPI_IN_PLACE, stresses.data(), static_cast<int>(stresses.size()), MPI_DOUBLE, MPI_SUM, comm);
  // Central difference of the relaxed stress in each direction, divided by 2 * strain.
  auto slope = [&](int direction) {
    const double* p = &stresses[6 * direction];
    const double* m = p + 3;
    const double h = 2.0 * strain;
    return Stress{(p[0] - m[0]) / h, (p[1] - m[1]) / h, (p[2] - m[2]) / h};
  };
  ElasticConstants c;
  const Stress iso = slope(0), pure = slope(1), simple = slope(2), uni_x = slope(3), uni_y = slope(4);
  c.B = 0.25 * (iso.xx + iso.yy);
  c.mu = 0.25 * (pure.xx - pure.yy);
  c.mu_simple = simple.xy;
  c.C11 = uni_x.xx;
  c.C22 = uni_y.yy;
  c.C12 = 0.5 * (uni_x.yy + uni_y.xx);
  c.density = static_cast<double>(sample.atom_count()) * model.mass / reference.box.area();
  complete_wave_speeds(c);
  return c;
}

IncrementalModuli measure_incremental_moduli(const Network& torus, const Model& model, const Deformation& F0,
                                             const IncrementalOptions& options) {
  if (!(torus.box.periodic[0] && torus.box.periodic[1]))
    throw InputError("incremental moduli need a sample periodic in x and y (a torus)");
  const double h = options.probe;
  if (!(h > 0.0 && h < 0.01)) throw InputError(fmt::format("incremental moduli: probe {} must lie in (0, 0.01)", h));
  const std::vector<Angle> angles = derive_angles(torus);
  RelaxOptions fixed_box;
  fixed_box.force_tolerance = options.force_tolerance;
  const RelaxedState current = relax_deformed(torus, angles, model, F0, fixed_box);
  // Past eps a bond carries no force: the moduli would be those of a partly broken network.
  if (const double stretch = max_stretch(current.net, model); stretch >= 1.0)
    throw InputError(fmt::format("incremental moduli: the deformed, relaxed torus has a bond at {:.4g} eps: it would break",
                                 stretch));

  IncrementalModuli out;
  out.sigma[0][0] = current.stress.xx;
  out.sigma[1][1] = current.stress.yy;
  out.sigma[0][1] = out.sigma[1][0] = current.stress.xy;
  out.density = static_cast<double>(torus.atom_count()) * model.mass / current.net.box.area();

  using Matrix = std::array<std::array<double, 2>, 2>;
  // Nominal stress P = J sigma G^-T (per area of the current state) after the probe G.
  auto nominal = [&](const Matrix& G) {
    // G = Q T: Q rotates the first column of T = (r, 0) onto that of G.
    const double r = std::hypot(G[0][0], G[1][0]), c = G[0][0] / r, s = G[1][0] / r;
    const Matrix T{{{r, c * G[0][1] + s * G[1][1]}, {0.0, -s * G[0][1] + c * G[1][1]}}};
    const Stress t = relax_deformed(current.net, angles, model, {T[0][0], T[0][1], T[1][1]}, fixed_box).stress;
    const double J = T[0][0] * T[1][1];
    const Matrix inverse_transpose{{{1.0 / T[0][0], 0.0}, {-T[0][1] / J, 1.0 / T[1][1]}}};
    const Matrix sigma{{{t.xx, t.xy}, {t.xy, t.yy}}};
    Matrix P_T{}, P{};
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j)
        for (int k = 0; k < 2; ++k) P_T[i][j] += J * sigma[i][k] * inverse_transpose[k][j];
    const Matrix Q{{{c, -s}, {s, c}}};
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j)
        for (int k = 0; k < 2; ++k) P[i][j] += Q[i][k] * P_T[k][j];
    return P;
  };
  for (int k = 0; k < 2; ++k)
    for (int l = 0; l < 2; ++l) {
      Matrix plus{{{1.0, 0.0}, {0.0, 1.0}}}, minus = plus;
      plus[k][l] += h;
      minus[k][l] -= h;
      const Matrix P_plus = nominal(plus), P_minus = nominal(minus);
      for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2; ++j) out.A[i][j][k][l] = (P_plus[i][j] - P_minus[i][j]) / (2.0 * h);
    }
  return out;
}

SurfaceWave surface_wave(const IncrementalModuli& m) {
  const auto& A = m.A;
  SurfaceWave out;
  double largest = 0.0, odd = 0.0;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      for (int k = 0; k < 2; ++k)
        for (int l = 0; l < 2; ++l) {
          const double v = std::abs(A[i][j][k][l]);
          largest = std::max(largest, v);
          if ((i + j + k + l) % 2 == 1) odd = std::max(odd, v);  // an odd number of x (0) indices
        }
  if (!(largest > 0.0) || !(m.density > 0.0)) throw InputError("surface wave: moduli or density are zero");
  out.off_axis = odd / largest;

  // Orthotropic moduli (x y mirror symmetry); pairs equal by the major symmetry are averaged.
  const double a = A[0][0][0][0], b = A[1][1][1][1];
  const double c12 = 0.5 * (A[0][0][1][1] + A[1][1][0][0]);
  const double g1 = A[0][1][0][1];  // A_1212 = c_1212 + sigma_22
  const double g2 = A[1][0][1][0];  // A_2121 = c_1212 + sigma_11
  const double g = 0.5 * (A[0][1][1][0] + A[1][0][0][1]);  // A_1221 = c_1212
  const double hc = c12 + g;
  // Acoustic tensor Gamma_ik = A_ijkl n_j n_l for n = (cos t, sin t): its smaller eigenvalue.
  auto lowest = [&](double t) {
    const double cs = std::cos(t), sn = std::sin(t);
    const double q11 = a * cs * cs + g1 * sn * sn, q22 = g2 * cs * cs + b * sn * sn, q12 = hc * cs * sn;
    return 0.5 * (q11 + q22) - std::hypot(0.5 * (q11 - q22), q12);
  };
  // A plane wave exp(ik(x + p y - v t)), p = tan t, has rho v^2 = Gamma(t) / cos^2 t: the
  // limiting X = rho v^2 is the least of lowest(t) / cos^2 t over t in [0, pi/2).
  constexpr int kScan = 2000;
  const double step = 0.5 * std::numbers::pi / kScan;
  auto trace = [&](double t) { return lowest(t) / (std::cos(t) * std::cos(t)); };
  double X_lim = trace(0.0), t_best = 0.0;
  for (int n = 0; n < 2 * kScan; ++n) {
    const double t = n * step;  // strong ellipticity over the half circle [0, pi)
    if (!(lowest(t) > 1e-12 * largest))
      throw InputError(fmt::format("surface wave: the moduli are not strongly elliptic (acoustic tensor eigenvalue {:g} "
                                   "at {:.1f} deg)", lowest(t), t * 180.0 / std::numbers::pi));
    if (n < kScan && trace(t) < X_lim) X_lim = trace(t), t_best = t;
  }
  {  // golden-section refinement of the minimum around the best scan point
    double lo = std::max(0.0, t_best - step), hi = std::min(t_best + step, (kScan - 0.5) * step);
    const double ratio = 0.5 * (std::sqrt(5.0) - 1.0);
    for (int it = 0; it < 100; ++it) {
      const double t1 = hi - ratio * (hi - lo), t2 = lo + ratio * (hi - lo);
      if (trace(t1) < trace(t2)) hi = t2;
      else lo = t1;
    }
    X_lim = std::min(X_lim, trace(0.5 * (lo + hi)));
  }

  // Secular function for X = rho v^2 in (0, X_lim). det(Q(p) - X) = 0 is quadratic in s = p^2:
  // g1 b s^2 + [g1 (g2 - X) + b (a - X) - hc^2] s + (a - X)(g2 - X) = 0; both roots p1, p2 with
  // Im p > 0 (decay into y > 0) give p1 p2 = -sqrt(s1 s2) and p1^2 + p2^2 = s1 + s2, both real.
  // With U = (hc p, X - a - g1 s) and tractions t1 = g1 p U1 + g U2 = gamma s + alpha,
  // t2 = c12 U1 + b p U2 = p (beta - delta s), det[t(p1), t(p2)] / (p1 - p2) is the real f below.
  const double gamma = g1 * c12, delta = b * g1;
  auto secular = [&](double X) {
    const double P = (a - X) * (g2 - X) / (g1 * b);
    const double S = -(g1 * (g2 - X) + b * (a - X) - hc * hc) / (g1 * b);
    const double p1p2 = -std::sqrt(P);
    const double alpha = g * (X - a), beta = c12 * hc + b * (X - a);
    return gamma * beta * p1p2 + alpha * delta * (S + p1p2) - alpha * beta + gamma * delta * p1p2 * p1p2;
  };
  // The first sign change on a fine grid, then bisection (the subsonic root is unique:
  // Barnett and Lothe 1985; Chadwick 1997 for prestressed media).
  constexpr int kGrid = 400;
  double lo = 0.0, hi = 0.0;
  double previous = secular(0.0);
  for (int n = 1; n <= kGrid; ++n) {
    const double X = n < kGrid ? X_lim * n / kGrid : X_lim * (1.0 - 1e-12);
    const double now = secular(X);
    if ((now < 0.0) != (previous < 0.0)) {
      lo = X_lim * (n - 1) / kGrid;
      hi = X;
      break;
    }
    previous = now;
  }
  if (!(hi > 0.0)) throw InputError("surface wave: no surface wave below the limiting speed");
  const bool lo_negative = secular(lo) < 0.0;
  for (int it = 0; it < 200 && hi - lo > 1e-15 * X_lim; ++it) {
    const double mid = 0.5 * (lo + hi);
    ((secular(mid) < 0.0) == lo_negative ? lo : hi) = mid;
  }
  out.c_R = std::sqrt(0.5 * (lo + hi) / m.density);
  out.c_limit = std::sqrt(X_lim / m.density);
  return out;
}

}  // namespace crnfrac
