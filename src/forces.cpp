#include "crnfrac/forces.hpp"

namespace crnfrac {

namespace {

void add_virial(Virial& w, Vec2 r, Vec2 f) {
  w.xx += r.x * f.x;
  w.yy += r.y * f.y;
  w.xy += r.x * f.y;
  w.yx += r.y * f.x;
}

}  // namespace

ForceResult evaluate(const Network& net, const std::vector<Angle>& angles, const Model& model,
                     std::span<Vec2> forces, std::span<const std::uint8_t> broken) {
  const bool want_forces = !forces.empty();
  if (want_forces)
    for (auto& f : forces) f = {};
  auto is_broken = [&](std::int32_t b) { return !broken.empty() && broken[b] != 0; };

  ForceResult out;
  const double eps = model.eps();
  for (std::size_t b = 0; b < net.bond_count(); ++b) {
    const Vec2 d = net.bond_vector(b);
    const double r = norm(d);
    if (is_broken(static_cast<std::int32_t>(b)) || r > eps) {
      out.energy.bond += model.broken_bond_energy();
      continue;
    }
    const double stretch = r - model.a;
    out.energy.bond += 0.5 * model.k_r * stretch * stretch;
    const Vec2 f_on_first = (model.k_r * stretch / r) * d;  // pulls atom 0 toward atom 1
    if (want_forces) {
      forces[net.bonds[b][0]] += f_on_first;
      forces[net.bonds[b][1]] -= f_on_first;
    }
    add_virial(out.virial, d, -f_on_first);  // atom 1 sits at d relative to atom 0
  }

  for (const Angle& ang : angles) {
    if (is_broken(ang.bond1) || is_broken(ang.bond2)) continue;
    const Vec2 u = net.box.minimum_image(net.position[ang.end1] - net.position[ang.vertex]);
    const Vec2 w = net.box.minimum_image(net.position[ang.end2] - net.position[ang.vertex]);
    const double uu = dot(u, u), ww = dot(w, w);
    const double inv_uw = 1.0 / std::sqrt(uu * ww);
    const double c = dot(u, w) * inv_uw;
    const double dc = c - model.cos_theta0;
    out.energy.angle += 0.5 * model.k_theta * dc * dc;
    // dc/dr_end1 = w/(|u||w|) - c u/|u|^2, and symmetrically for end2; the vertex takes minus both.
    const Vec2 f1 = (-model.k_theta * dc) * (inv_uw * w - (c / uu) * u);
    const Vec2 f2 = (-model.k_theta * dc) * (inv_uw * u - (c / ww) * w);
    if (want_forces) {
      forces[ang.end1] += f1;
      forces[ang.end2] += f2;
      forces[ang.vertex] -= f1 + f2;
    }
    add_virial(out.virial, u, f1);
    add_virial(out.virial, w, f2);
  }
  return out;
}

}  // namespace crnfrac
