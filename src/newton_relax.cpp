// Newton-Krylov relaxation (newton_relax.hpp). The atoms: Newton steps H dx = F with H the
// exact Hessian, solved by CG + GAMG (block size 2, translations as the near-null space) with
// atom 0 pinned so H is non-singular (a torus at fixed box is translation invariant), then a
// backtracking step. The box: the strain step K^-1 W with K the relaxed box stiffness (measured
// once by finite differences of the relaxed virial, then Broyden-updated), each followed by
// the atoms' Newton relaxation at the new fixed box.
#include "crnfrac/newton_relax.hpp"

#include <fmt/format.h>
#include <petscksp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

#include "crnfrac/error.hpp"
#include "crnfrac/petsc_call.hpp"

namespace crnfrac {

Minimiser parse_minimiser(const std::string& name, const std::string& what) {
  if (name == "auto") return Minimiser::automatic;
  if (name == "fire") return Minimiser::fire;
  if (name == "newton") return Minimiser::newton;
  throw InputError(fmt::format("{} \"{}\": allowed are auto, fire, newton", what, name));
}

bool uses_newton(Minimiser minimiser, std::size_t atoms) {
  return minimiser == Minimiser::newton || (minimiser == Minimiser::automatic && atoms > kNewtonAboveAtoms);
}

namespace {

using Block2 = std::array<std::array<double, 2>, 2>;

Block2 outer(Vec2 a, Vec2 b, double s = 1.0) { return {{{s * a.x * b.x, s * a.x * b.y}, {s * a.y * b.x, s * a.y * b.y}}}; }
Block2 operator+(Block2 a, const Block2& b) {
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) a[i][j] += b[i][j];
  return a;
}
Block2 scaled(Block2 a, double s) {
  for (auto& row : a)
    for (double& v : row) v *= s;
  return a;
}
Block2 transposed(const Block2& a) { return {{{a[0][0], a[1][0]}, {a[0][1], a[1][1]}}}; }
Block2 projector(Vec2 n) { return Block2{{{1.0, 0.0}, {0.0, 1.0}}} + outer(n, n, -1.0); }

// Calls add(atoms, blocks) for every term: `atoms` its K atoms, `blocks` the K x K 2x2 blocks of
// its Hessian (row-major). A bond: k_r e e^T + k_r (r - a)/r (1 - e e^T) between its atoms. An
// angle: k_theta (grad c grad c^T + (c - c0) grad^2 c) in u = x_end1 - x_vertex,
// w = x_end2 - x_vertex, mapped onto (vertex, end1, end2).
template <typename Add>
void for_each_hessian_term(const Network& net, const std::vector<Angle>& angles, const Model& model, Add&& add) {
  const double eps = model.eps();
  for (std::size_t b = 0; b < net.bond_count(); ++b) {
    const Vec2 d = net.bond_vector(b);
    const double r = norm(d);
    if (r > eps) continue;  // past eps the bond carries no force (forces.cpp)
    const Vec2 e = (1.0 / r) * d;
    const Block2 k = outer(e, e, model.k_r) + scaled(projector(e), model.k_r * (r - model.a) / r);
    const Block2 m = scaled(k, -1.0);
    add(std::array<std::int32_t, 2>{net.bonds[b][0], net.bonds[b][1]}, std::array<Block2, 4>{k, m, m, k});
  }
  for (const Angle& ang : angles) {
    const Vec2 u = net.box.minimum_image(net.position[ang.end1] - net.position[ang.vertex]);
    const Vec2 w = net.box.minimum_image(net.position[ang.end2] - net.position[ang.vertex]);
    const double lu = norm(u), lw = norm(w);
    const Vec2 uh = (1.0 / lu) * u, wh = (1.0 / lw) * w;
    const double c = dot(uh, wh), dc = c - model.cos_theta0;
    const Vec2 gu = (1.0 / lu) * (wh - c * uh), gw = (1.0 / lw) * (uh - c * wh);
    const Block2 cuu = outer(uh, gu, -1.0 / lu) + outer(gu, uh, -1.0 / lu) + scaled(projector(uh), -c / (lu * lu));
    const Block2 cww = outer(wh, gw, -1.0 / lw) + outer(gw, wh, -1.0 / lw) + scaled(projector(wh), -c / (lw * lw));
    const Block2 cuw = scaled(Block2{{{1.0, 0.0}, {0.0, 1.0}}} + outer(uh, uh, -1.0) + outer(wh, wh, -1.0) + outer(uh, wh, c),
                              1.0 / (lu * lw));
    const double k = model.k_theta;
    const Block2 huu = outer(gu, gu, k) + scaled(cuu, k * dc), hww = outer(gw, gw, k) + scaled(cww, k * dc);
    const Block2 huw = outer(gu, gw, k) + scaled(cuw, k * dc), hwu = transposed(huw);
    const Block2 h1v = scaled(huu + huw, -1.0), h2v = scaled(hwu + hww, -1.0);
    const Block2 hvv = huu + huw + hwu + hww;
    add(std::array<std::int32_t, 3>{ang.vertex, ang.end1, ang.end2},
        std::array<Block2, 9>{hvv, transposed(h1v), transposed(h2v), h1v, huu, huw, h2v, hwu, hww});
  }
}

double max_norm(const std::vector<Vec2>& force) {
  double m = 0.0;
  for (const Vec2& f : force) m = std::max(m, norm(f));
  return m;
}

// The box's generalised forces as relax() defines them: virial components / sqrt(area), zero
// for the fixed ones.
std::array<double, 3> box_forces(const Virial& w, const Box& box, const std::array<bool, 3>& free) {
  const double scale = 1.0 / std::sqrt(box.area());
  const std::array<double, 3> g{w.xx, w.yy, 0.5 * (w.xy + w.yx)};
  std::array<double, 3> out{};
  for (int k = 0; k < 3; ++k) out[k] = free[k] ? g[k] * scale : 0.0;
  return out;
}

Deformation strain(const std::array<double, 3>& e) { return {1.0 + e[0], e[2], 1.0 + e[1]}; }

// The serial PETSc objects of one minimisation: the Hessian (pattern fixed by the bonds), the
// right-hand side, the step and the CG + GAMG solver.
class NewtonSolver {
public:
  NewtonSolver(const Network& net, const std::vector<Angle>& angles, const Model& model) : angles_(angles), model_(model) {
    PetscBool running = PETSC_FALSE;
    CRNFRAC_PETSC(PetscInitialized(&running));
    if (!running) throw std::logic_error("newton_relax: PETSc is not running (call petsc_initialize())");
    const PetscInt n = 2 * static_cast<PetscInt>(net.atom_count());
    CRNFRAC_PETSC(MatCreate(PETSC_COMM_SELF, &H_));
    CRNFRAC_PETSC(MatSetSizes(H_, n, n, n, n));
    CRNFRAC_PETSC(MatSetType(H_, MATSEQAIJ));
    CRNFRAC_PETSC(MatSetBlockSize(H_, 2));
    CRNFRAC_PETSC(MatSeqAIJSetPreallocation(H_, 0, row_lengths(net).data()));
    CRNFRAC_PETSC(MatCreateVecs(H_, &x_, &b_));
    CRNFRAC_PETSC(KSPCreate(PETSC_COMM_SELF, &ksp_));
    CRNFRAC_PETSC(KSPSetType(ksp_, KSPCG));
    CRNFRAC_PETSC(KSPSetNormType(ksp_, KSP_NORM_UNPRECONDITIONED));
    PC pc = nullptr;
    CRNFRAC_PETSC(KSPGetPC(ksp_, &pc));
    CRNFRAC_PETSC(PCSetType(pc, PCGAMG));
    CRNFRAC_PETSC(KSPSetOptionsPrefix(ksp_, "crnfrac_newton_"));
    CRNFRAC_PETSC(KSPSetFromOptions(ksp_));
  }
  NewtonSolver(const NewtonSolver&) = delete;
  NewtonSolver& operator=(const NewtonSolver&) = delete;
  ~NewtonSolver() {
    KSPDestroy(&ksp_);
    VecDestroy(&x_);
    VecDestroy(&b_);
    MatDestroy(&H_);
  }

  // Newton steps on the atoms at fixed box until max |F| < tolerance (true) or a step cannot
  // lower the energy or the solver fails (false).
  bool relax_atoms(Network& net, double tolerance, NewtonReport& report) {
    std::vector<Vec2> force(net.atom_count()), start;
    ForceResult now = evaluate(net, angles_, model_, force);
    for (;;) {
      const double fmax = max_norm(force);
      if (fmax < tolerance) return true;
      if (report.newton_steps >= kMaxSteps) return false;
      std::vector<Vec2> step;
      if (!solve(net, force, tolerance, step, report)) return false;
      start = net.position;
      bool lowered = false;
      for (double alpha = 1.0; alpha > 1e-3 && !lowered; alpha *= 0.5) {
        for (std::size_t i = 0; i < start.size(); ++i) net.position[i] = start[i] + alpha * step[i];
        const ForceResult trial = evaluate(net, angles_, model_, force);
        lowered = trial.energy.total() < now.energy.total() || max_norm(force) < fmax;
        if (lowered) now = trial;
      }
      if (!lowered) {
        net.position = start;
        return false;
      }
      ++report.newton_steps;
    }
  }

private:
  static constexpr int kMaxSteps = 200;

  // Scalar nonzeros per row: 2 x the atoms within two bonds (an angle couples its two ends).
  static std::vector<PetscInt> row_lengths(const Network& net) {
    const Adjacency adj = build_adjacency(net);
    std::vector<PetscInt> lengths(2 * net.atom_count());
    std::vector<std::int32_t> near;
    for (std::int32_t i = 0; i < static_cast<std::int32_t>(net.atom_count()); ++i) {
      near.assign(1, i);
      for (std::int32_t k = adj.offset[i]; k < adj.offset[i + 1]; ++k) {
        const std::int32_t j = adj.neighbour[k];
        near.push_back(j);
        for (std::int32_t l = adj.offset[j]; l < adj.offset[j + 1]; ++l) near.push_back(adj.neighbour[l]);
      }
      std::sort(near.begin(), near.end());
      const auto count = static_cast<PetscInt>(std::unique(near.begin(), near.end()) - near.begin());
      lengths[2 * i] = lengths[2 * i + 1] = 2 * count;
    }
    return lengths;
  }

  // Assembles H with atom 0 pinned (its rows and columns dropped, unit diagonal).
  void assemble(const Network& net) {
    CRNFRAC_PETSC(MatZeroEntries(H_));
    auto add = [&](const auto& atoms, const auto& blocks) {
      constexpr std::size_t K = std::tuple_size_v<std::decay_t<decltype(atoms)>>;
      std::array<PetscInt, 2 * K> dof{};
      std::array<PetscScalar, 4 * K * K> values{};
      for (std::size_t a = 0; a < K; ++a)
        for (int c = 0; c < 2; ++c) dof[2 * a + c] = atoms[a] == 0 ? -1 : 2 * atoms[a] + c;  // negative: ignored
      for (std::size_t a = 0; a < K; ++a)
        for (std::size_t b = 0; b < K; ++b)
          for (int i = 0; i < 2; ++i)
            for (int j = 0; j < 2; ++j) values[(2 * a + i) * 2 * K + 2 * b + j] = blocks[a * K + b][i][j];
      CRNFRAC_PETSC(MatSetValues(H_, 2 * K, dof.data(), 2 * K, dof.data(), values.data(), ADD_VALUES));
    };
    for_each_hessian_term(net, angles_, model_, add);
    for (PetscInt d : {0, 1}) CRNFRAC_PETSC(MatSetValue(H_, d, d, 1.0, ADD_VALUES));
    CRNFRAC_PETSC(MatAssemblyBegin(H_, MAT_FINAL_ASSEMBLY));
    CRNFRAC_PETSC(MatAssemblyEnd(H_, MAT_FINAL_ASSEMBLY));
  }

  // H step = F; false if CG does not converge (e.g. H is not positive definite).
  bool solve(const Network& net, const std::vector<Vec2>& force, double tolerance, std::vector<Vec2>& step,
             NewtonReport& report) {
    assemble(net);
    PetscScalar* b = nullptr;
    CRNFRAC_PETSC(VecGetArray(b_, &b));
    for (std::size_t i = 0; i < force.size(); ++i) {
      b[2 * i] = i == 0 ? 0.0 : force[i].x;
      b[2 * i + 1] = i == 0 ? 0.0 : force[i].y;
    }
    CRNFRAC_PETSC(VecRestoreArray(b_, &b));
    // Inexact Newton: the residual down by the factor that would bring the largest force to a
    // tenth of the tolerance if the energy were quadratic, within [1e-10, 1e-3].
    const double fmax = max_norm(force);
    CRNFRAC_PETSC(KSPSetTolerances(ksp_, std::clamp(0.1 * tolerance / fmax, 1e-10, 1e-3), 0.1 * tolerance, PETSC_DEFAULT, 5000));
    // The multigrid hierarchy is built once and kept while CG converges with it (the Hessian
    // changes little from step to step); it is rebuilt once if CG fails.
    for (bool rebuilt = !has_preconditioner_;; rebuilt = true) {
      CRNFRAC_PETSC(KSPSetOperators(ksp_, H_, H_));
      CRNFRAC_PETSC(KSPSetReusePreconditioner(ksp_, rebuilt ? PETSC_FALSE : PETSC_TRUE));
      CRNFRAC_PETSC(KSPSolve(ksp_, b_, x_));
      has_preconditioner_ = true;
      KSPConvergedReason reason;
      PetscInt iterations = 0;
      CRNFRAC_PETSC(KSPGetConvergedReason(ksp_, &reason));
      CRNFRAC_PETSC(KSPGetIterationNumber(ksp_, &iterations));
      report.linear_iterations += static_cast<int>(iterations);
      ++report.linear_solves;
      if (reason > 0) break;
      if (rebuilt) return false;
    }
    const PetscScalar* x = nullptr;
    CRNFRAC_PETSC(VecGetArrayRead(x_, &x));
    step.resize(force.size());
    for (std::size_t i = 0; i < force.size(); ++i) step[i] = {x[2 * i], x[2 * i + 1]};
    CRNFRAC_PETSC(VecRestoreArrayRead(x_, &x));
    return true;
  }

  const std::vector<Angle>& angles_;
  const Model& model_;
  bool has_preconditioner_ = false;
  Mat H_ = nullptr;
  Vec x_ = nullptr, b_ = nullptr;
  KSP ksp_ = nullptr;
};

// Solves the free rows of K e = g (fixed components: e = 0).
std::array<double, 3> solve3(std::array<std::array<double, 3>, 3> K, std::array<double, 3> g, const std::array<bool, 3>& free) {
  for (int k = 0; k < 3; ++k)
    if (!free[k]) {
      for (int l = 0; l < 3; ++l) K[k][l] = K[l][k] = 0.0;
      K[k][k] = 1.0;
      g[k] = 0.0;
    }
  for (int p = 0; p < 3; ++p) {  // Gaussian elimination with partial pivoting
    int best = p;
    for (int r = p + 1; r < 3; ++r)
      if (std::abs(K[r][p]) > std::abs(K[best][p])) best = r;
    std::swap(K[p], K[best]);
    std::swap(g[p], g[best]);
    if (K[p][p] == 0.0) throw std::runtime_error("newton_relax: the box stiffness is singular");
    for (int r = p + 1; r < 3; ++r) {
      const double f = K[r][p] / K[p][p];
      for (int c = p; c < 3; ++c) K[r][c] -= f * K[p][c];
      g[r] -= f * g[p];
    }
  }
  std::array<double, 3> e{};
  for (int p = 2; p >= 0; --p) {
    double s = g[p];
    for (int c = p + 1; c < 3; ++c) s -= K[p][c] * e[c];
    e[p] = s / K[p][p];
  }
  return e;
}

}  // namespace

std::vector<HessianEntry> hessian_entries(const Network& net, const std::vector<Angle>& angles, const Model& model) {
  std::vector<HessianEntry> out;
  for_each_hessian_term(net, angles, model, [&](const auto& atoms, const auto& blocks) {
    const std::size_t K = atoms.size();
    for (std::size_t a = 0; a < K; ++a)
      for (std::size_t b = 0; b < K; ++b)
        for (int i = 0; i < 2; ++i)
          for (int j = 0; j < 2; ++j) out.push_back({2 * atoms[a] + i, 2 * atoms[b] + j, blocks[a * K + b][i][j]});
  });
  return out;
}

NewtonReport newton_relax(Network& net, const std::vector<Angle>& angles, const Model& model, const RelaxOptions& options) {
  if (!(net.box.periodic[0] && net.box.periodic[1]) || !options.frozen.empty() || !options.broken.empty())
    throw std::invalid_argument("newton_relax: needs a torus with nothing frozen or broken");
  const std::array<bool, 3> free{options.relax_box, options.relax_box, options.relax_shear};
  const double tol = options.force_tolerance;
  NewtonSolver solver(net, angles, model);
  NewtonReport report;
  if (!solver.relax_atoms(net, tol, report)) return report;
  auto virial = [&](const Network& n) { return box_forces(evaluate(n, angles, model, {}).virial, n.box, free); };
  std::array<double, 3> g = virial(net);
  auto box_converged = [&] { return std::all_of(g.begin(), g.end(), [&](double v) { return std::abs(v) < tol; }); };
  if (box_converged()) return report.converged = true, report;

  // Relaxed stiffness of the box strains, K_kl = -dW_k/de_l (W = g sqrt(area)), by a small
  // strain of each free component and a Newton relaxation of the atoms.
  constexpr double kProbe = 1e-6;
  std::array<std::array<double, 3>, 3> K{};
  for (int l = 0; l < 3; ++l) {
    if (!free[l]) continue;
    Network probe = net;
    std::array<double, 3> e{};
    e[l] = kProbe;
    deform(probe, strain(e));
    NewtonReport ignored;
    if (!solver.relax_atoms(probe, tol, ignored)) return report;
    report.newton_steps += ignored.newton_steps;
    report.linear_iterations += ignored.linear_iterations;
    report.linear_solves += ignored.linear_solves;
    const std::array<double, 3> gp = virial(probe);
    for (int k = 0; k < 3; ++k) K[k][l] = -(gp[k] * std::sqrt(probe.box.area()) - g[k] * std::sqrt(net.box.area())) / kProbe;
  }
  constexpr int kMaxBoxSteps = 30;
  while (!box_converged() && report.box_steps < kMaxBoxSteps) {
    const double root_area = std::sqrt(net.box.area());
    std::array<double, 3> W{};
    for (int k = 0; k < 3; ++k) W[k] = g[k] * root_area;
    const std::array<double, 3> e = solve3(K, W, free);
    deform(net, strain(e));
    ++report.box_steps;
    if (!solver.relax_atoms(net, tol, report)) return report;
    g = virial(net);
    // Broyden update from the observed change of W: K e should equal -(W_new - W).
    double ee = 0.0;
    std::array<double, 3> mismatch{};
    for (int k = 0; k < 3; ++k) {
      ee += e[k] * e[k];
      mismatch[k] = -(g[k] * std::sqrt(net.box.area()) - W[k]);
      for (int l = 0; l < 3; ++l) mismatch[k] -= K[k][l] * e[l];
    }
    if (ee > 0.0)
      for (int k = 0; k < 3; ++k)
        for (int l = 0; l < 3; ++l)
          if (free[k] && free[l]) K[k][l] += mismatch[k] * e[l] / ee;
  }
  report.converged = box_converged();
  return report;
}

RelaxResult minimise(Network& net, const std::vector<Angle>& angles, const Model& model, const RelaxOptions& options,
                     Minimiser minimiser, NewtonReport* report) {
  NewtonReport newton;
  if (uses_newton(minimiser, net.atom_count())) newton = newton_relax(net, angles, model, options);
  if (report) *report = newton;
  return relax(net, angles, model, options);
}

}  // namespace crnfrac
