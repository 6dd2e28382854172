#include "crnfrac/md_kernel.hpp"

#include <algorithm>
#include <cmath>

namespace crnfrac {

BondKernel::BondKernel(const Network& reference, const std::vector<Angle>& angles, const LocalDomain& domain,
                       const KernelParams& params, std::span<const std::uint8_t> broken)
    : domain_(domain), p_(params) {
  const auto& net = reference;
  std::vector<std::int32_t> local_atom(net.atom_count(), -1), local_bond(net.bond_count(), -1);
  for (std::size_t k = 0; k < domain.global_atom.size(); ++k) local_atom[domain.global_atom[k]] = static_cast<std::int32_t>(k);
  const std::int32_t owned = domain.owned;

  const std::size_t nb = domain.global_bond.size();
  i0_.resize(nb); i1_.resize(nb); shift_x_.resize(nb); shift_y_.resize(nb);
  live_.resize(nb); broken_.resize(nb); bond_counted_.resize(nb);
  for (std::size_t b = 0; b < nb; ++b) {
    const auto g = domain.global_bond[b];
    local_bond[g] = static_cast<std::int32_t>(b);
    i0_[b] = local_atom[net.bonds[g][0]];
    i1_[b] = local_atom[net.bonds[g][1]];
    const Vec2 d = net.position[net.bonds[g][1]] - net.position[net.bonds[g][0]];
    const Vec2 shift = net.box.minimum_image(d) - d;
    shift_x_[b] = shift.x;
    shift_y_[b] = shift.y;
    broken_[b] = !broken.empty() && broken[g] != 0;
    live_[b] = broken_[b] ? 0.0 : 1.0;
    bond_counted_[b] = i0_[b] < owned;
  }
  dx_.resize(nb); dy_.resize(nb);
  if (p_.damp_angles) { dvx_.resize(nb); dvy_.resize(nb); }
  bond_fx_.assign(nb + 1, 0.0);
  bond_fy_.assign(nb + 1, 0.0);

  const std::size_t na = domain.global_angle.size();
  vertex_.resize(na); bond1_.resize(na); bond2_.resize(na); sign1_.resize(na); sign2_.resize(na); angle_counted_.resize(na);
  for (std::size_t a = 0; a < na; ++a) {
    const Angle& g = angles[domain.global_angle[a]];
    vertex_[a] = local_atom[g.vertex];
    bond1_[a] = local_bond[g.bond1];
    bond2_[a] = local_bond[g.bond2];
    sign1_[a] = net.bonds[g.bond1][0] == g.vertex ? 1.0 : -1.0;
    sign2_[a] = net.bonds[g.bond2][0] == g.vertex ? 1.0 : -1.0;
    angle_counted_[a] = vertex_[a] < owned;
  }
  angle_f_x_.assign(2 * na + 1, 0.0);
  angle_f_y_.assign(2 * na + 1, 0.0);
  vertex_fx_.assign(domain.global_atom.size(), 0.0);
  vertex_fy_.assign(domain.global_atom.size(), 0.0);

  // Slot counts are global maxima (every rank pads every atom alike, so even the sign of a zero
  // force is rank-independent).
  std::vector<int> degree(net.atom_count(), 0), end_roles(net.atom_count(), 0);
  for (const Bond& b : net.bonds) { ++degree[b[0]]; ++degree[b[1]]; }
  for (const Angle& g : angles) { ++end_roles[g.end1]; ++end_roles[g.end2]; }
  bond_slots_ = net.atom_count() ? *std::max_element(degree.begin(), degree.end()) : 0;
  angle_slots_ = net.atom_count() ? *std::max_element(end_roles.begin(), end_roles.end()) : 0;

  // Entries in ascending global term index: local bonds and angles are already in that order.
  bond_entry_.assign(static_cast<std::size_t>(bond_slots_) * owned, static_cast<std::int32_t>(nb));
  bond_entry_sign_.assign(bond_entry_.size(), 1.0);
  angle_entry_.assign(static_cast<std::size_t>(angle_slots_) * owned, static_cast<std::int32_t>(2 * na));
  std::vector<int> fill(owned, 0);
  for (std::size_t b = 0; b < nb; ++b)
    for (int end = 0; end < 2; ++end) {
      const std::int32_t i = end == 0 ? i0_[b] : i1_[b];
      if (i >= owned) continue;
      const std::size_t slot = static_cast<std::size_t>(fill[i]++) * owned + i;
      bond_entry_[slot] = static_cast<std::int32_t>(b);
      bond_entry_sign_[slot] = end == 0 ? 1.0 : -1.0;
    }
  std::fill(fill.begin(), fill.end(), 0);
  for (std::size_t a = 0; a < na; ++a) {
    const Angle& g = angles[domain.global_angle[a]];
    const std::int32_t ends[2] = {local_atom[g.end1], local_atom[g.end2]};
    for (int e = 0; e < 2; ++e)
      if (ends[e] < owned)
        angle_entry_[static_cast<std::size_t>(fill[ends[e]]++) * owned + ends[e]] = static_cast<std::int32_t>(2 * a + e);
  }
}

int BondKernel::compute(const AtomState& s, std::span<double> fx, std::span<double> fy) {
  const double* __restrict x = s.x.data();
  const double* __restrict y = s.y.data();
  const double* __restrict vx = s.vx.data();
  const double* __restrict vy = s.vy.data();
  const std::size_t nb = i0_.size(), na = vertex_.size();
  const double k_r = p_.model.k_r, a0 = p_.model.a, eta_k = p_.eta * p_.model.k_r;
  const double eps2 = p_.breaking ? p_.model.eps() * p_.model.eps() : INFINITY;
  const bool damp_angles = p_.damp_angles;

  // Bond pass: break check, spring + dashpot force on the first atom, separations for the angles.
  double lost = 0.0, power = 0.0;
  {
    const std::int32_t* __restrict i0 = i0_.data();
    const std::int32_t* __restrict i1 = i1_.data();
    const double* __restrict sx = shift_x_.data();
    const double* __restrict sy = shift_y_.data();
    double* __restrict live = live_.data();
    double* __restrict dxo = dx_.data();
    double* __restrict dyo = dy_.data();
    double* __restrict bfx = bond_fx_.data();
    double* __restrict bfy = bond_fy_.data();
    const std::uint8_t* __restrict counted = bond_counted_.data();
    for (std::size_t b = 0; b < nb; ++b) {
      const double dx = x[i1[b]] - x[i0[b]] + sx[b];
      const double dy = y[i1[b]] - y[i0[b]] + sy[b];
      const double r2 = dx * dx + dy * dy;
      const double was = live[b];
      const double now = r2 > eps2 ? 0.0 : was;
      live[b] = now;
      lost += was - now;
      const double inv_r = 1.0 / std::sqrt(r2);
      const double r = r2 * inv_r;
      const double dvx = vx[i1[b]] - vx[i0[b]];
      const double dvy = vy[i1[b]] - vy[i0[b]];
      const double rdot = (dx * dvx + dy * dvy) * inv_r;
      const double f = (k_r * (r - a0) + eta_k * rdot) * inv_r * now;
      bfx[b] = f * dx;
      bfy[b] = f * dy;
      dxo[b] = dx;
      dyo[b] = dy;
      power += (counted[b] ? now : 0.0) * eta_k * rdot * rdot;
    }
    if (damp_angles)
      for (std::size_t b = 0; b < nb; ++b) {
        dvx_[b] = vx[i1[b]] - vx[i0[b]];
        dvy_[b] = vy[i1[b]] - vy[i0[b]];
      }
  }
  const int broke = lost > 0.0 ? static_cast<int>(std::lround(lost)) : 0;
  last_breaks_.clear();
  if (broke) record_breaks(s);

  // Angle pass: k_theta (c - c0) dc/dr on both ends; the vertex takes minus their sum.
  {
    const double k_t = p_.model.k_theta, c0 = p_.model.cos_theta0, eta = p_.eta;
    const std::int32_t* __restrict b1 = bond1_.data();
    const std::int32_t* __restrict b2 = bond2_.data();
    const double* __restrict s1 = sign1_.data();
    const double* __restrict s2 = sign2_.data();
    const double* __restrict dx = dx_.data();
    const double* __restrict dy = dy_.data();
    const double* __restrict live = live_.data();
    double* __restrict afx = angle_f_x_.data();
    double* __restrict afy = angle_f_y_.data();
    for (std::size_t a = 0; a < na; ++a) {
      const double ux = s1[a] * dx[b1[a]], uy = s1[a] * dy[b1[a]];
      const double wx = s2[a] * dx[b2[a]], wy = s2[a] * dy[b2[a]];
      const double uu = ux * ux + uy * uy, ww = wx * wx + wy * wy;
      const double inv_uw = 1.0 / std::sqrt(uu * ww);
      const double c = (ux * wx + uy * wy) * inv_uw;
      const double cu = c / uu, cw = c / ww;
      const double g1x = inv_uw * wx - cu * ux, g1y = inv_uw * wy - cu * uy;
      const double g2x = inv_uw * ux - cw * wx, g2y = inv_uw * uy - cw * wy;
      double strain = c - c0;
      if (damp_angles) {
        const double cdot = s1[a] * (g1x * dvx_[b1[a]] + g1y * dvy_[b1[a]]) + s2[a] * (g2x * dvx_[b2[a]] + g2y * dvy_[b2[a]]);
        strain += eta * cdot;
        power += (angle_counted_[a] ? live[b1[a]] * live[b2[a]] : 0.0) * k_t * eta * cdot * cdot;
      }
      const double coef = -k_t * strain * live[b1[a]] * live[b2[a]];
      afx[2 * a] = coef * g1x;
      afy[2 * a] = coef * g1y;
      afx[2 * a + 1] = coef * g2x;
      afy[2 * a + 1] = coef * g2y;
    }
    std::fill(vertex_fx_.begin(), vertex_fx_.end(), 0.0);
    std::fill(vertex_fy_.begin(), vertex_fy_.end(), 0.0);
    for (std::size_t a = 0; a < na; ++a) {
      vertex_fx_[vertex_[a]] -= afx[2 * a] + afx[2 * a + 1];
      vertex_fy_[vertex_[a]] -= afy[2 * a] + afy[2 * a + 1];
    }
  }
  dissipated_per_dt_ += power;
  last_power_ = power;

  // Gather: every owned atom sums its own vertex term, then its bonds, then its angle ends.
  {
    const std::size_t owned = static_cast<std::size_t>(domain_.owned);
    double* __restrict fxo = fx.data();
    double* __restrict fyo = fy.data();
    const double* __restrict bfx = bond_fx_.data();
    const double* __restrict bfy = bond_fy_.data();
    const double* __restrict afx = angle_f_x_.data();
    const double* __restrict afy = angle_f_y_.data();
    std::copy_n(vertex_fx_.data(), owned, fxo);
    std::copy_n(vertex_fy_.data(), owned, fyo);
    for (int k = 0; k < bond_slots_; ++k) {
      const std::int32_t* __restrict e = bond_entry_.data() + k * owned;
      const double* __restrict sg = bond_entry_sign_.data() + k * owned;
      for (std::size_t i = 0; i < owned; ++i) {
        fxo[i] += sg[i] * bfx[e[i]];
        fyo[i] += sg[i] * bfy[e[i]];
      }
    }
    for (int k = 0; k < angle_slots_; ++k) {
      const std::int32_t* __restrict e = angle_entry_.data() + k * owned;
      for (std::size_t i = 0; i < owned; ++i) {
        fxo[i] += afx[e[i]];
        fyo[i] += afy[e[i]];
      }
    }
  }
  return broke;
}

void BondKernel::record_breaks(const AtomState& s) {
  (void)s;
  for (std::size_t b = 0; b < live_.size(); ++b)
    if (live_[b] == 0.0 && broken_[b] == 0) {
      broken_[b] = 2;  // broken in this call, until the angle energies are booked
      last_breaks_.push_back(static_cast<std::int32_t>(b));
    }
  // The angles that die now held energy that leaves the potential: book it (counted angles).
  const double k_t = p_.model.k_theta, c0 = p_.model.cos_theta0;
  for (std::size_t a = 0; a < vertex_.size(); ++a) {
    const auto f1 = broken_[bond1_[a]], f2 = broken_[bond2_[a]];
    if (!angle_counted_[a] || f1 == 1 || f2 == 1 || (f1 == 0 && f2 == 0)) continue;
    const Vec2 u{dx_[bond1_[a]], dy_[bond1_[a]]}, w{dx_[bond2_[a]], dy_[bond2_[a]]};
    const double c = sign1_[a] * sign2_[a] * dot(u, w) / std::sqrt(dot(u, u) * dot(w, w));
    removed_ += 0.5 * k_t * (c - c0) * (c - c0);
  }
  for (auto b : last_breaks_) broken_[b] = 1;
}

LocalEnergy BondKernel::energy(const AtomState& s) const {
  LocalEnergy e;
  const Model& m = p_.model;
  std::vector<Vec2> d(i0_.size());
  for (std::size_t b = 0; b < i0_.size(); ++b)
    d[b] = {s.x[i1_[b]] - s.x[i0_[b]] + shift_x_[b], s.y[i1_[b]] - s.y[i0_[b]] + shift_y_[b]};
  for (std::size_t b = 0; b < i0_.size(); ++b) {
    if (!bond_counted_[b]) continue;
    const double r = norm(d[b]);
    e.bond += broken_[b] || r > m.eps() ? m.broken_bond_energy() : 0.5 * m.k_r * (r - m.a) * (r - m.a);
  }
  for (std::size_t a = 0; a < vertex_.size(); ++a) {
    if (!angle_counted_[a] || broken_[bond1_[a]] || broken_[bond2_[a]]) continue;
    const Vec2 u = sign1_[a] * d[bond1_[a]], w = sign2_[a] * d[bond2_[a]];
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

std::size_t BondKernel::memory_bytes() const {
  auto bytes = [](const auto& v) { return v.capacity() * sizeof(v[0]); };
  return bytes(i0_) + bytes(i1_) + bytes(shift_x_) + bytes(shift_y_) + bytes(live_) + bytes(broken_) +
         bytes(bond_counted_) + bytes(dx_) + bytes(dy_) + bytes(dvx_) + bytes(dvy_) + bytes(bond_fx_) + bytes(bond_fy_) +
         bytes(vertex_) + bytes(bond1_) + bytes(bond2_) + bytes(sign1_) + bytes(sign2_) + bytes(angle_counted_) +
         bytes(angle_f_x_) + bytes(angle_f_y_) + bytes(vertex_fx_) + bytes(vertex_fy_) + bytes(bond_entry_) +
         bytes(angle_entry_) + bytes(bond_entry_sign_) + bytes(last_breaks_);
}

}  // namespace crnfrac
