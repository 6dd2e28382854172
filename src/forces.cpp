#include "crnfrac/forces.hpp"

namespace crnfrac {

namespace {

void add_virial(Virial& w, Vec2 r, Vec2 f, double share = 1.0) {
  w.xx += share * r.x * f.x;
  w.yy += share * r.y * f.y;
  w.xy += share * r.x * f.y;
  w.yx += share * r.y * f.x;
}

// Visits every term of eq. (1) that carries a force: on_bond(b, d, f_on_first) for each intact
// bond (d from its first atom to its second), on_angle(angle, u, w, f1, f2) for each angle of two
// intact bonds (u, w from the vertex to end1, end2; f1, f2 the forces on the ends). Returns the
// energy, including the plateau of the broken bonds.
template <typename OnBond, typename OnAngle>
Energy for_each_term(const Network& net, const std::vector<Angle>& angles, const Model& model,
                     std::span<const std::uint8_t> broken, OnBond&& on_bond, OnAngle&& on_angle) {
  auto is_broken = [&](std::int32_t b) { return !broken.empty() && broken[b] != 0; };
  Energy energy;
  const double eps = model.eps();
  for (std::size_t b = 0; b < net.bond_count(); ++b) {
    const Vec2 d = net.bond_vector(b);
    const double r = norm(d);
    if (is_broken(static_cast<std::int32_t>(b)) || r > eps) {
      energy.bond += model.broken_bond_energy();
      continue;
    }
    const double stretch = r - model.a;
    energy.bond += 0.5 * model.k_r * stretch * stretch;
    on_bond(b, d, (model.k_r * stretch / r) * d);  // pulls atom 0 toward atom 1
  }

  for (const Angle& ang : angles) {
    if (is_broken(ang.bond1) || is_broken(ang.bond2)) continue;
    const Vec2 u = net.box.minimum_image(net.position[ang.end1] - net.position[ang.vertex]);
    const Vec2 w = net.box.minimum_image(net.position[ang.end2] - net.position[ang.vertex]);
    const double uu = dot(u, u), ww = dot(w, w);
    const double inv_uw = 1.0 / std::sqrt(uu * ww);
    const double c = dot(u, w) * inv_uw;
    const double dc = c - model.cos_theta0;
    energy.angle += 0.5 * model.k_theta * dc * dc;
    // dc/dr_end1 = w/(|u||w|) - c u/|u|^2, and symmetrically for end2; the vertex takes minus both.
    const Vec2 f1 = (-model.k_theta * dc) * (inv_uw * w - (c / uu) * u);
    const Vec2 f2 = (-model.k_theta * dc) * (inv_uw * u - (c / ww) * w);
    on_angle(ang, u, w, f1, f2);
  }
  return energy;
}

}  // namespace

ForceResult evaluate(const Network& net, const std::vector<Angle>& angles, const Model& model,
                     std::span<Vec2> forces, std::span<const std::uint8_t> broken) {
  const bool want_forces = !forces.empty();
  if (want_forces)
    for (auto& f : forces) f = {};
  ForceResult out;
  out.energy = for_each_term(
      net, angles, model, broken,
      [&](std::size_t b, Vec2 d, Vec2 f_on_first) {
        if (want_forces) {
          forces[net.bonds[b][0]] += f_on_first;
          forces[net.bonds[b][1]] -= f_on_first;
        }
        add_virial(out.virial, d, -f_on_first);  // atom 1 sits at d relative to atom 0
      },
      [&](const Angle& ang, Vec2 u, Vec2 w, Vec2 f1, Vec2 f2) {
        if (want_forces) {
          forces[ang.end1] += f1;
          forces[ang.end2] += f2;
          forces[ang.vertex] -= f1 + f2;
        }
        add_virial(out.virial, u, f1);
        add_virial(out.virial, w, f2);
      });
  return out;
}

std::vector<Virial> atom_virials(const Network& net, const std::vector<Angle>& angles, const Model& model,
                                 std::span<const std::uint8_t> broken) {
  std::vector<Virial> per_atom(net.atom_count());
  for_each_term(
      net, angles, model, broken,
      [&](std::size_t b, Vec2 d, Vec2 f_on_first) {
        for (const std::int32_t atom : net.bonds[b]) add_virial(per_atom[atom], d, -f_on_first, 0.5);
      },
      [&](const Angle& ang, Vec2 u, Vec2 w, Vec2 f1, Vec2 f2) {
        for (const std::int32_t atom : {ang.vertex, ang.end1, ang.end2}) {
          add_virial(per_atom[atom], u, f1, 1.0 / 3.0);
          add_virial(per_atom[atom], w, f2, 1.0 / 3.0);
        }
      });
  return per_atom;
}

double atomic_area(const Network& net) { return net.box.area() / static_cast<double>(net.atom_count()); }

std::vector<std::array<double, 3>> atom_stresses(const Network& net, const std::vector<Angle>& angles,
                                                 const Model& model, std::span<const std::uint8_t> broken) {
  const double area = atomic_area(net);
  std::vector<std::array<double, 3>> sigma;
  sigma.reserve(net.atom_count());
  for (const Virial& w : atom_virials(net, angles, model, broken))
    sigma.push_back({-w.xx / area, -w.yy / area, -0.5 * (w.xy + w.yx) / area});
  return sigma;
}

}  // namespace crnfrac
