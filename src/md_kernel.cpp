#include "crnfrac/md_kernel.hpp"

#include <algorithm>
#include <cmath>

namespace crnfrac {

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
  dx_.resize(nb); dy_.resize(nb); inv_r_.resize(nb);
  bond_work_.assign(nb, 0.0);
  if (p_.damp_angles) { dvx_.resize(nb); dvy_.resize(nb); }
  bond_fx_.assign(nb + 1, 0.0);
  bond_fy_.assign(nb + 1, 0.0);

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
  angle_f_x_.assign(2 * (na + 1), 0.0);  // end1 at [a], end2 at [na + 1 + a], zeros at [na] and [2 na + 1]
  angle_f_y_.assign(2 * (na + 1), 0.0);
  if (p_.damp_angles) angle_work_.assign(na, 0.0);

  // Slot counts are global maxima (every rank pads every atom alike, so even the sign of a zero
  // force is rank-independent).
  std::vector<int> degree(net.atom_count(), 0), end_roles(net.atom_count(), 0), vertex_roles(net.atom_count(), 0);
  for (const Bond& b : net.bonds) { ++degree[b[0]]; ++degree[b[1]]; }
  for (const Angle& g : angles) { ++end_roles[g.end1]; ++end_roles[g.end2]; ++vertex_roles[g.vertex]; }
  auto max_of = [](const std::vector<int>& v) { return v.empty() ? 0 : *std::max_element(v.begin(), v.end()); };
  bond_slots_ = max_of(degree);
  angle_slots_ = max_of(end_roles);
  vertex_slots_ = max_of(vertex_roles);

  // Entries in ascending global term index: local bonds and angles are already in that order.
  bond_entry_.assign(static_cast<std::size_t>(bond_slots_) * owned, static_cast<std::int32_t>(nb));
  bond_entry_sign_.assign(bond_entry_.size(), 1);
  angle_entry_.assign(static_cast<std::size_t>(angle_slots_) * owned, static_cast<std::int32_t>(na));
  vertex_entry_.assign(static_cast<std::size_t>(vertex_slots_) * owned, static_cast<std::int32_t>(na));
  std::vector<int> fill(owned, 0);
  for (std::size_t b = 0; b < nb; ++b)
    for (int end = 0; end < 2; ++end) {
      const std::int32_t i = end == 0 ? i0_[b] : i1_[b];
      if (i >= owned) continue;
      const std::size_t slot = static_cast<std::size_t>(fill[i]++) * owned + i;
      bond_entry_[slot] = static_cast<std::int32_t>(b);
      bond_entry_sign_[slot] = end == 0 ? 1 : -1;
    }
  std::fill(fill.begin(), fill.end(), 0);
  for (std::size_t a = 0; a < na; ++a) {
    const Angle& g = angles[domain.global_angle[a]];
    const std::int32_t ends[2] = {local_atom[g.end1], local_atom[g.end2]};
    for (int e = 0; e < 2; ++e)
      if (ends[e] < owned)
        angle_entry_[static_cast<std::size_t>(fill[ends[e]]++) * owned + ends[e]] = static_cast<std::int32_t>(a + e * (na + 1));
  }
  std::fill(fill.begin(), fill.end(), 0);
  for (std::size_t a = 0; a < na; ++a) {
    const std::int32_t v = local_atom[angles[domain.global_angle[a]].vertex];
    if (v < owned) vertex_entry_[static_cast<std::size_t>(fill[v]++) * owned + v] = static_cast<std::int32_t>(a);
  }
}

namespace {

// The hot loops are free functions so that __restrict on their parameters lets GCC vectorise
// them (gathers through the index arrays, sqrt and divide in vector registers).

// Break check, spring + dashpot force on each bond's first atom, separations for the angles,
// dashpot work accumulated per bond. Returns the number of bonds that broke.
int bond_pass(std::size_t nb, const double* __restrict x, const double* __restrict y, const double* __restrict vx,
              const double* __restrict vy, const std::int32_t* __restrict i0, const std::int32_t* __restrict i1,
              const std::int8_t* __restrict image_x, const std::int8_t* __restrict image_y, double lx, double ly,
              double tilt, double* __restrict live, double* __restrict dxo, double* __restrict dyo,
              double* __restrict inv_ro, double* __restrict fxo, double* __restrict fyo, double* __restrict work, double k_r, double a0,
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
    const double f = (k_r * (r - a0) + eta_k * rdot) * inv_r * now;
    fxo[b] = f * dx;
    fyo[b] = f * dy;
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

// k_theta (c - c0 [+ eta dc/dt]) dc/dr on both ends of every angle: f1 at [a], f2 at [na + 1 + a].
template <bool Damped>
void angle_pass(std::size_t na, const std::int32_t* __restrict b1, const std::int32_t* __restrict b2,
                const std::int8_t* __restrict s1, const std::int8_t* __restrict s2, const double* __restrict dx,
                const double* __restrict dy, const double* __restrict inv_r, const double* __restrict dvx, const double* __restrict dvy,
                const double* __restrict live, double* __restrict afx, double* __restrict afy,
                double* __restrict work, double k_t, double c0, double eta) {
  for (std::size_t a = 0; a < na; ++a) {
    const double sg1 = s1[a], sg2 = s2[a];
    const double ux = sg1 * dx[b1[a]], uy = sg1 * dy[b1[a]];
    const double wx = sg2 * dx[b2[a]], wy = sg2 * dy[b2[a]];
    // 1/|u| and 1/|w| come from the bond pass: no divide or sqrt here
    const double inv_u = inv_r[b1[a]], inv_w = inv_r[b2[a]];
    const double inv_uw = inv_u * inv_w;
    const double c = (ux * wx + uy * wy) * inv_uw;
    const double cu = c * inv_u * inv_u, cw = c * inv_w * inv_w;
    const double g1x = inv_uw * wx - cu * ux, g1y = inv_uw * wy - cu * uy;
    const double g2x = inv_uw * ux - cw * wx, g2y = inv_uw * uy - cw * wy;
    const double alive = live[b1[a]] * live[b2[a]];
    double strain = c - c0;
    if constexpr (Damped) {
      const double cdot = sg1 * (g1x * dvx[b1[a]] + g1y * dvy[b1[a]]) + sg2 * (g2x * dvx[b2[a]] + g2y * dvy[b2[a]]);
      strain += eta * cdot;
      work[a] += alive * k_t * eta * cdot * cdot;
    }
    const double coef = -k_t * strain * alive;
    afx[a] = coef * g1x;
    afy[a] = coef * g1y;
    afx[na + 1 + a] = coef * g2x;
    afy[na + 1 + a] = coef * g2y;
  }
}

// Every owned atom sums, in this fixed order: minus (f1 + f2) of each angle at it as vertex, its
// bonds' forces (sign: -1 at a bond's second atom), the end forces of the angles it closes.
// Slot-major entry lists (entry k of atom i at [k * owned + i]); padding entries point at zeros.
template <int VS, int BS, int AS>
void gather_fixed(std::size_t owned, std::size_t na, const std::int32_t* __restrict ve,
                  const std::int32_t* __restrict be, const std::int8_t* __restrict bs,
                  const std::int32_t* __restrict ae, const double* __restrict bfx, const double* __restrict bfy,
                  const double* __restrict afx, const double* __restrict afy, double* __restrict fx,
                  double* __restrict fy) {
  const std::size_t end2 = na + 1;
  for (std::size_t i = 0; i < owned; ++i) {
    double sx = -(afx[ve[i]] + afx[end2 + ve[i]]);
    double sy = -(afy[ve[i]] + afy[end2 + ve[i]]);
    for (int k = 1; k < VS; ++k) {
      const std::int32_t a = ve[k * owned + i];
      sx -= afx[a] + afx[end2 + a];
      sy -= afy[a] + afy[end2 + a];
    }
    for (int k = 0; k < BS; ++k) {
      const double s = bs[k * owned + i];
      sx += s * bfx[be[k * owned + i]];
      sy += s * bfy[be[k * owned + i]];
    }
    for (int k = 0; k < AS; ++k) {
      sx += afx[ae[k * owned + i]];
      sy += afy[ae[k * owned + i]];
    }
    fx[i] = sx;
    fy[i] = sy;
  }
}

// The same sums for any slot counts (networks with other coordinations).
void gather_any(std::size_t owned, std::size_t na, int vs, int bsl, int as, const std::int32_t* ve,
                const std::int32_t* be, const std::int8_t* bs, const std::int32_t* ae, const double* bfx,
                const double* bfy, const double* afx, const double* afy, double* fx, double* fy) {
  const std::size_t end2 = na + 1;
  for (std::size_t i = 0; i < owned; ++i) {
    double sx = 0.0, sy = 0.0;
    for (int k = 0; k < vs; ++k) {
      const std::int32_t a = ve[k * owned + i];
      if (k == 0) {
        sx = -(afx[a] + afx[end2 + a]);
        sy = -(afy[a] + afy[end2 + a]);
      } else {
        sx -= afx[a] + afx[end2 + a];
        sy -= afy[a] + afy[end2 + a];
      }
    }
    for (int k = 0; k < bsl; ++k) {
      const double s = bs[k * owned + i];
      sx += s * bfx[be[k * owned + i]];
      sy += s * bfy[be[k * owned + i]];
    }
    for (int k = 0; k < as; ++k) {
      sx += afx[ae[k * owned + i]];
      sy += afy[ae[k * owned + i]];
    }
    fx[i] = sx;
    fy[i] = sy;
  }
}

}  // namespace

int BondKernel::compute(const AtomState& s, std::span<double> fx, std::span<double> fy) {
  const std::size_t nb = i0_.size(), na = bond1_.size();
  const Model& m = p_.model;
  const double eps2 = p_.breaking ? m.eps() * m.eps() : INFINITY;
  const int broke = bond_pass(nb, s.x.data(), s.y.data(), s.vx.data(), s.vy.data(), i0_.data(), i1_.data(),
                              image_x_.data(), image_y_.data(), box_.length.x, box_.length.y, box_.tilt, live_.data(),
                              dx_.data(), dy_.data(), inv_r_.data(), bond_fx_.data(), bond_fy_.data(), bond_work_.data(), m.k_r, m.a,
                              p_.eta * m.k_r, eps2);
  last_breaks_.clear();
  if (broke) record_breaks();

  if (p_.damp_angles) {
    bond_velocities(nb, s.vx.data(), s.vy.data(), i0_.data(), i1_.data(), dvx_.data(), dvy_.data());
    angle_pass<true>(na, bond1_.data(), bond2_.data(), sign1_.data(), sign2_.data(), dx_.data(), dy_.data(), inv_r_.data(), dvx_.data(),
                     dvy_.data(), live_.data(), angle_f_x_.data(), angle_f_y_.data(), angle_work_.data(), m.k_theta,
                     m.cos_theta0, p_.eta);
  } else {
    angle_pass<false>(na, bond1_.data(), bond2_.data(), sign1_.data(), sign2_.data(), dx_.data(), dy_.data(), inv_r_.data(), nullptr,
                      nullptr, live_.data(), angle_f_x_.data(), angle_f_y_.data(), nullptr, m.k_theta, m.cos_theta0,
                      p_.eta);
  }
  const std::size_t owned = static_cast<std::size_t>(domain_.owned);
  if (vertex_slots_ == 3 && bond_slots_ == 3 && angle_slots_ == 6)  // every 3-coordinated network
    gather_fixed<3, 3, 6>(owned, na, vertex_entry_.data(), bond_entry_.data(), bond_entry_sign_.data(),
                          angle_entry_.data(), bond_fx_.data(), bond_fy_.data(), angle_f_x_.data(), angle_f_y_.data(),
                          fx.data(), fy.data());
  else
    gather_any(owned, na, vertex_slots_, bond_slots_, angle_slots_, vertex_entry_.data(), bond_entry_.data(),
               bond_entry_sign_.data(), angle_entry_.data(), bond_fx_.data(), bond_fy_.data(), angle_f_x_.data(),
               angle_f_y_.data(), fx.data(), fy.data());
  return broke;
}

void BondKernel::record_breaks() {
  for (std::size_t b = 0; b < live_.size(); ++b)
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
  for (std::size_t a = 0; a < angle_work_.size(); ++a) sum += angle_counted_[a] ? angle_work_[a] : 0.0;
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
         bytes(bond_counted_) + bytes(dx_) + bytes(dy_) + bytes(inv_r_) + bytes(dvx_) + bytes(dvy_) + bytes(bond_fx_) + bytes(bond_fy_) +
         bytes(bond_work_) + bytes(bond1_) + bytes(bond2_) + bytes(sign1_) + bytes(sign2_) +
         bytes(angle_counted_) + bytes(angle_f_x_) + bytes(angle_f_y_) + bytes(angle_work_) +
         bytes(vertex_entry_) + bytes(bond_entry_) + bytes(angle_entry_) + bytes(bond_entry_sign_) + bytes(last_breaks_);
}

}  // namespace crnfrac
