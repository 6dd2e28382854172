#include "crnfrac/md_kernel.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace crnfrac {
namespace {

// Index of the slot pair (k, l), k < l, among the pairs (0,1), (0,2), ..., (1,2), ... of `slots`.
constexpr std::size_t pair_index(std::size_t k, std::size_t l, std::size_t slots) {
  return k * slots - k * (k + 1) / 2 + (l - k - 1);
}

}  // namespace

BondKernel::BondKernel(const Network& reference, const std::vector<Angle>& angles, const LocalDomain& domain,
                       const KernelParams& params, std::span<const std::uint8_t> broken)
    : domain_(domain), p_(params), box_(reference.box) {
  const auto& net = reference;
  std::vector<std::int32_t> local_atom(net.atom_count(), -1), local_bond(net.bond_count(), -1);
  for (std::size_t k = 0; k < domain.global_atom.size(); ++k) local_atom[domain.global_atom[k]] = static_cast<std::int32_t>(k);
  const std::int32_t owned = domain.owned;

  const std::size_t nb = domain.global_bond.size();
  i0_.resize(nb); i1_.resize(nb); image_x_.resize(nb); image_y_.resize(nb);
  live_.resize(nb); broken_.resize(nb); bond_counted_.resize(nb);
  for (std::size_t b = 0; b < nb; ++b) {
    const auto g = domain.global_bond[b];
    local_bond[g] = static_cast<std::int32_t>(b);
    i0_[b] = local_atom[net.bonds[g][0]];
    i1_[b] = local_atom[net.bonds[g][1]];
    const Vec2 d = net.position[net.bonds[g][1]] - net.position[net.bonds[g][0]];
    const Vec2 shift = net.box.minimum_image(d) - d;  // (nx Lx + ny tilt, ny Ly)
    image_y_[b] = net.box.periodic[1] ? static_cast<std::int8_t>(std::lround(shift.y / net.box.length.y)) : 0;
    image_x_[b] = static_cast<std::int8_t>(std::lround((shift.x - image_y_[b] * net.box.tilt) / net.box.length.x));
    broken_[b] = !broken.empty() && broken[g] != 0;
    live_[b] = broken_[b] ? 0.0 : 1.0;
    bond_counted_[b] = i0_[b] < owned;
  }
  // per-bond arrays of a call, with the dummy bond at [nb]: broken, unit length, at rest
  dx_.assign(nb + 1, 0.0); dy_.assign(nb + 1, 0.0); inv_r_.assign(nb + 1, 1.0);
  dx_[nb] = 1.0;
  live_.push_back(0.0);
  bond_f_.assign(nb + 1, 0.0);
  bond_work_.assign(nb, 0.0);
  if (p_.damp_angles) { dvx_.assign(nb + 1, 0.0); dvy_.assign(nb + 1, 0.0); }

  const std::size_t na = domain.global_angle.size();
  bond1_.resize(na); bond2_.resize(na); sign1_.resize(na); sign2_.resize(na); angle_counted_.resize(na);
  for (std::size_t a = 0; a < na; ++a) {
    const Angle& g = angles[domain.global_angle[a]];
    bond1_[a] = local_bond[g.bond1];
    bond2_[a] = local_bond[g.bond2];
    sign1_[a] = net.bonds[g.bond1][0] == g.vertex ? 1 : -1;
    sign2_[a] = net.bonds[g.bond2][0] == g.vertex ? 1 : -1;
    angle_counted_[a] = local_atom[g.vertex] < owned;
  }

  // Vertex slots: the bonds of each atom in global adjacency order, padded to the global maximum
  // degree (every rank pads every atom alike, so even the sign of a zero force is rank-independent).
  const Adjacency adj = build_adjacency(net);
  int max_degree = 0;
  for (std::size_t g = 0; g < net.atom_count(); ++g) max_degree = std::max(max_degree, adj.degree(static_cast<std::int32_t>(g)));
  if (max_degree > 4) throw std::invalid_argument("BondKernel: atoms with more than 4 bonds are not supported");
  slots_ = max_degree <= 3 ? 3 : 4;
  const std::size_t nl = domain.global_atom.size(), slots = static_cast<std::size_t>(slots_);
  const std::size_t pairs = slots * (slots - 1) / 2;
  vertex_bond_.assign(slots * nl, static_cast<std::int32_t>(nb));
  vertex_sign_.assign(slots * nl, 1);
  for (std::size_t v = 0; v < nl; ++v) {
    const std::int32_t g = domain.global_atom[v];
    for (std::int32_t k = 0; k < adj.degree(g); ++k) {
      const std::int32_t b = local_bond[adj.bond[adj.offset[g] + k]];
      if (b < 0) continue;  // a ghost's bond beyond the halo: no owned atom needs its angles
      vertex_bond_[k * nl + v] = b;
      vertex_sign_[k * nl + v] = net.bonds[adj.bond[adj.offset[g] + k]][0] == g ? 1 : -1;
    }
  }
  auto slot_of = [&](std::int32_t atom, std::int32_t bond) {
    for (std::int32_t k = 0; k < adj.degree(atom); ++k)
      if (adj.bond[adj.offset[atom] + k] == bond) return static_cast<std::size_t>(k);
    throw std::invalid_argument("BondKernel: an angle's bond does not meet its vertex");
  };
  pair_present_.assign(pairs * nl, 0);
  for (const Angle& g : angles) {
    const std::int32_t v = local_atom[g.vertex];
    if (v < 0) continue;
    const std::size_t k = slot_of(g.vertex, g.bond1), l = slot_of(g.vertex, g.bond2);
    pair_present_[pair_index(std::min(k, l), std::max(k, l), slots) * nl + v] = 1;
  }
  self_x_.assign(nl, 0.0); self_y_.assign(nl, 0.0);
  push_x_.assign(slots * nl + 1, 0.0); push_y_.assign(slots * nl + 1, 0.0);
  if (p_.damp_angles) angle_work_.assign(pairs * nl, 0.0);

  // Owned atom i takes from the neighbour n across its bond slot k the push of n's angles at
  // n's slot of that bond. Those angles all have i as an end, so the domain holds their bonds.
  gather_entry_.assign(slots * owned, static_cast<std::int32_t>(slots * nl));
  for (std::int32_t i = 0; i < owned; ++i) {
    const std::int32_t g = domain.global_atom[i];
    for (std::int32_t k = 0; k < adj.degree(g); ++k) {
      const std::int32_t bond = adj.bond[adj.offset[g] + k], n = local_atom[adj.neighbour[adj.offset[g] + k]];
      const std::size_t s = slot_of(adj.neighbour[adj.offset[g] + k], bond);
      for (std::size_t o = 0; o < slots; ++o)
        if (o != s && pair_present_[pair_index(std::min(o, s), std::max(o, s), slots) * nl + n] &&
            vertex_bond_[o * nl + n] == static_cast<std::int32_t>(nb))
          throw std::logic_error("BondKernel: the domain lacks a bond of an angle at an owned atom");
      gather_entry_[k * owned + i] = static_cast<std::int32_t>(s * nl + n);
    }
  }
}

namespace {

// The hot loops are free functions so that __restrict on their parameters lets GCC vectorise
// them (gathers through the index arrays, sqrt and divide in vector registers).

// Break check, spring + dashpot force coefficient of each bond, separations for the angles,
// dashpot work accumulated per bond. Returns the number of bonds that broke.
int bond_pass(std::size_t nb, const double* __restrict x, const double* __restrict y, const double* __restrict vx,
              const double* __restrict vy, const std::int32_t* __restrict i0, const std::int32_t* __restrict i1,
              const std::int8_t* __restrict image_x, const std::int8_t* __restrict image_y, double lx, double ly,
              double tilt, double* __restrict live, double* __restrict dxo, double* __restrict dyo,
              double* __restrict inv_ro, double* __restrict fo, double* __restrict work, double k_r, double a0,
              double eta_k, double eps2) {
  int broke = 0;
  for (std::size_t b = 0; b < nb; ++b) {
    const double dx = x[i1[b]] - x[i0[b]] + (image_x[b] * lx + image_y[b] * tilt);
    const double dy = y[i1[b]] - y[i0[b]] + image_y[b] * ly;
    const double r2 = dx * dx + dy * dy;
    const double was = live[b];
    const double now = r2 > eps2 ? 0.0 : was;
    live[b] = now;
    broke += was != now;
    const double inv_r = 1.0 / std::sqrt(r2);
    const double r = r2 * inv_r;
    const double rdot = (dx * (vx[i1[b]] - vx[i0[b]]) + dy * (vy[i1[b]] - vy[i0[b]])) * inv_r;
    fo[b] = (k_r * (r - a0) + eta_k * rdot) * inv_r * now;
    dxo[b] = dx;
    dyo[b] = dy;
    inv_ro[b] = inv_r;
    work[b] += now * eta_k * rdot * rdot;
  }
  return broke;
}

// Relative velocities along the bonds, for the damped 3-body term.
void bond_velocities(std::size_t nb, const double* __restrict vx, const double* __restrict vy,
                     const std::int32_t* __restrict i0, const std::int32_t* __restrict i1, double* __restrict dvx,
                     double* __restrict dvy) {
  for (std::size_t b = 0; b < nb; ++b) {
    dvx[b] = vx[i1[b]] - vx[i0[b]];
    dvy[b] = vy[i1[b]] - vy[i0[b]];
  }
}

// At every local atom v: its bond forces plus minus the end forces of its angles (self), and the
// angle forces k_theta (c - c0 [+ eta dc/dt]) dc/dr on each of its S neighbours (push), summed
// over the slot pairs in order. Bond and pair data are slot-major ([k * nl + v]).
template <int S, bool Damped>
void vertex_pass(std::size_t nl, const std::int32_t* __restrict vb, const std::int8_t* __restrict vs,
                 const std::uint8_t* __restrict present, const double* __restrict dx, const double* __restrict dy,
                 const double* __restrict inv_r, const double* __restrict live, const double* __restrict bf,
                 const double* __restrict dvx, const double* __restrict dvy, double* __restrict self_x,
                 double* __restrict self_y, double* __restrict push_x, double* __restrict push_y,
                 double* __restrict work, double k_t, double c0, double eta) {
  for (std::size_t v = 0; v < nl; ++v) {
    double ux[S], uy[S], iu[S], lu[S], wx[S], wy[S], px[S], py[S];
    double sx = 0.0, sy = 0.0;
#pragma GCC unroll 4
    for (int k = 0; k < S; ++k) {
      const std::int32_t b = vb[k * nl + v];
      const double sg = vs[k * nl + v];
      ux[k] = sg * dx[b];
      uy[k] = sg * dy[b];
      iu[k] = inv_r[b];
      lu[k] = live[b];
      if constexpr (Damped) { wx[k] = sg * dvx[b]; wy[k] = sg * dvy[b]; }
      sx += bf[b] * ux[k];
      sy += bf[b] * uy[k];
      px[k] = 0.0;
      py[k] = 0.0;
    }
    int p = 0;
#pragma GCC unroll 4
    for (int k = 0; k < S; ++k)
#pragma GCC unroll 4
      for (int l = k + 1; l < S; ++l, ++p) {
        // 1/|u| and 1/|w| come from the bond pass: no divide or sqrt here
        const double inv_uw = iu[k] * iu[l];
        const double c = (ux[k] * ux[l] + uy[k] * uy[l]) * inv_uw;
        const double cu = c * iu[k] * iu[k], cw = c * iu[l] * iu[l];
        const double g1x = inv_uw * ux[l] - cu * ux[k], g1y = inv_uw * uy[l] - cu * uy[k];
        const double g2x = inv_uw * ux[k] - cw * ux[l], g2y = inv_uw * uy[k] - cw * uy[l];
        const double alive = present[p * nl + v] * lu[k] * lu[l];
        double strain = c - c0;
        if constexpr (Damped) {
          const double cdot = g1x * wx[k] + g1y * wy[k] + (g2x * wx[l] + g2y * wy[l]);
          strain += eta * cdot;
          work[p * nl + v] += alive * k_t * eta * cdot * cdot;
        }
        const double coef = alive != 0.0 ? -k_t * strain : 0.0;
        const double f1x = coef * g1x, f1y = coef * g1y, f2x = coef * g2x, f2y = coef * g2y;
        px[k] += f1x;
        py[k] += f1y;
        px[l] += f2x;
        py[l] += f2y;
        sx -= f1x + f2x;
        sy -= f1y + f2y;
      }
    self_x[v] = sx;
    self_y[v] = sy;
#pragma GCC unroll 4
    for (int k = 0; k < S; ++k) {
      push_x[k * nl + v] = px[k];
      push_y[k * nl + v] = py[k];
    }
  }
}

// Every owned atom: its self force, then the pushes of its neighbours in its bond-slot order.
template <int S>
void gather(std::size_t owned, const std::int32_t* __restrict entry, const double* __restrict self_x,
            const double* __restrict self_y, const double* __restrict push_x, const double* __restrict push_y,
            double* __restrict fx, double* __restrict fy) {
  for (std::size_t i = 0; i < owned; ++i) {
    double sx = self_x[i], sy = self_y[i];
#pragma GCC unroll 4
    for (int k = 0; k < S; ++k) {
      sx += push_x[entry[k * owned + i]];
      sy += push_y[entry[k * owned + i]];
    }
    fx[i] = sx;
    fy[i] = sy;
  }
}

template <int S>
void vertex_pass_and_gather(bool damped, std::size_t nl, std::size_t owned, const std::int32_t* vb, const std::int8_t* vs,
                            const std::uint8_t* present, const double* dx, const double* dy, const double* inv_r,
                            const double* live, const double* bf, const double* dvx, const double* dvy, double* self_x,
                            double* self_y, double* push_x, double* push_y, double* work, const std::int32_t* entry,
                            double k_t, double c0, double eta, double* fx, double* fy) {
  if (damped)
    vertex_pass<S, true>(nl, vb, vs, present, dx, dy, inv_r, live, bf, dvx, dvy, self_x, self_y, push_x, push_y, work,
                         k_t, c0, eta);
  else
    vertex_pass<S, false>(nl, vb, vs, present, dx, dy, inv_r, live, bf, dvx, dvy, self_x, self_y, push_x, push_y,
                          work, k_t, c0, eta);
  gather<S>(owned, entry, self_x, self_y, push_x, push_y, fx, fy);
}

}  // namespace

int BondKernel::compute(const AtomState& s, std::span<double> fx, std::span<double> fy) {
  const std::size_t nb = i0_.size();
  const Model& m = p_.model;
  const double eps2 = p_.breaking ? m.eps() * m.eps() : INFINITY;
  const int broke = bond_pass(nb, s.x.data(), s.y.data(), s.vx.data(), s.vy.data(), i0_.data(), i1_.data(),
                              image_x_.data(), image_y_.data(), box_.length.x, box_.length.y, box_.tilt, live_.data(),
                              dx_.data(), dy_.data(), inv_r_.data(), bond_f_.data(), bond_work_.data(), m.k_r, m.a,
                              p_.eta * m.k_r, eps2);
  last_breaks_.clear();
  if (broke) record_breaks();
  if (p_.damp_angles) bond_velocities(nb, s.vx.data(), s.vy.data(), i0_.data(), i1_.data(), dvx_.data(), dvy_.data());

  const std::size_t nl = self_x_.size(), owned = static_cast<std::size_t>(domain_.owned);
  auto run = [&]<int S>() {
    vertex_pass_and_gather<S>(p_.damp_angles, nl, owned, vertex_bond_.data(), vertex_sign_.data(), pair_present_.data(),
                              dx_.data(), dy_.data(), inv_r_.data(), live_.data(), bond_f_.data(), dvx_.data(),
                              dvy_.data(), self_x_.data(), self_y_.data(), push_x_.data(), push_y_.data(),
                              angle_work_.data(), gather_entry_.data(), m.k_theta, m.cos_theta0, p_.eta, fx.data(),
                              fy.data());
  };
  if (slots_ == 3)
    run.template operator()<3>();
  else
    run.template operator()<4>();
  return broke;
}

void BondKernel::record_breaks() {
  for (std::size_t b = 0; b < broken_.size(); ++b)
    if (live_[b] == 0.0 && broken_[b] == 0) {
      broken_[b] = 2;  // broken in this call, until the angle energies are booked
      last_breaks_.push_back(static_cast<std::int32_t>(b));
    }
  // The angles that die now held energy that leaves the potential: book it (counted angles).
  const double k_t = p_.model.k_theta, c0 = p_.model.cos_theta0;
  for (std::size_t a = 0; a < bond1_.size(); ++a) {
    const auto f1 = broken_[bond1_[a]], f2 = broken_[bond2_[a]];
    if (!angle_counted_[a] || f1 == 1 || f2 == 1 || (f1 == 0 && f2 == 0)) continue;
    const Vec2 u{dx_[bond1_[a]], dy_[bond1_[a]]}, w{dx_[bond2_[a]], dy_[bond2_[a]]};
    const double c = static_cast<double>(sign1_[a] * sign2_[a]) * dot(u, w) / std::sqrt(dot(u, u) * dot(w, w));
    removed_ += 0.5 * k_t * (c - c0) * (c - c0);
  }
  for (auto b : last_breaks_) broken_[b] = 1;
}

LocalEnergy BondKernel::energy(const AtomState& s) const {
  LocalEnergy e;
  const Model& m = p_.model;
  std::vector<Vec2> d(i0_.size());
  for (std::size_t b = 0; b < i0_.size(); ++b)
    d[b] = {s.x[i1_[b]] - s.x[i0_[b]] + (image_x_[b] * box_.length.x + image_y_[b] * box_.tilt),
            s.y[i1_[b]] - s.y[i0_[b]] + image_y_[b] * box_.length.y};
  for (std::size_t b = 0; b < i0_.size(); ++b) {
    if (!bond_counted_[b]) continue;
    const double r = norm(d[b]);
    e.bond += broken_[b] || r > m.eps() ? m.broken_bond_energy() : 0.5 * m.k_r * (r - m.a) * (r - m.a);
  }
  for (std::size_t a = 0; a < bond1_.size(); ++a) {
    if (!angle_counted_[a] || broken_[bond1_[a]] || broken_[bond2_[a]]) continue;
    const Vec2 u = static_cast<double>(sign1_[a]) * d[bond1_[a]], w = static_cast<double>(sign2_[a]) * d[bond2_[a]];
    const double c = dot(u, w) / std::sqrt(dot(u, u) * dot(w, w));
    e.angle += 0.5 * m.k_theta * (c - m.cos_theta0) * (c - m.cos_theta0);
  }
  return e;
}

void BondKernel::set_broken(std::span<const std::uint8_t> local_broken) {
  for (std::size_t b = 0; b < broken_.size(); ++b) {
    broken_[b] = local_broken[b] != 0;
    live_[b] = broken_[b] ? 0.0 : 1.0;
  }
}

std::int64_t BondKernel::broken_counted() const {
  std::int64_t n = 0;
  for (std::size_t b = 0; b < broken_.size(); ++b) n += bond_counted_[b] && broken_[b];
  return n;
}

double BondKernel::dissipation_sum() const {
  double sum = dissipation_offset_;
  for (std::size_t b = 0; b < bond_work_.size(); ++b) sum += bond_counted_[b] ? bond_work_[b] : 0.0;
  // damped angles: counted at their vertex, the owned atoms
  const std::size_t nl = self_x_.size(), owned = static_cast<std::size_t>(domain_.owned);
  for (std::size_t v = 0; v < owned && !angle_work_.empty(); ++v)
    for (std::size_t p = 0; p < angle_work_.size() / nl; ++p) sum += angle_work_[p * nl + v];
  return sum;
}

void BondKernel::set_accumulators(double dissipation_sum, double removed) {
  std::fill(bond_work_.begin(), bond_work_.end(), 0.0);
  std::fill(angle_work_.begin(), angle_work_.end(), 0.0);
  dissipation_offset_ = dissipation_sum;
  removed_ = removed;
}

std::size_t BondKernel::memory_bytes() const {
  auto bytes = [](const auto& v) { return v.capacity() * sizeof(v[0]); };
  return bytes(i0_) + bytes(i1_) + bytes(image_x_) + bytes(image_y_) + bytes(live_) + bytes(broken_) +
         bytes(bond_counted_) + bytes(dx_) + bytes(dy_) + bytes(inv_r_) + bytes(dvx_) + bytes(dvy_) + bytes(bond_f_) +
         bytes(bond_work_) + bytes(bond1_) + bytes(bond2_) + bytes(sign1_) + bytes(sign2_) +
         bytes(angle_counted_) + bytes(vertex_bond_) + bytes(vertex_sign_) + bytes(pair_present_) + bytes(self_x_) +
         bytes(self_y_) + bytes(push_x_) + bytes(push_y_) + bytes(angle_work_) + bytes(gather_entry_) + bytes(last_breaks_);
}

}  // namespace crnfrac
