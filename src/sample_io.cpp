#include "crnfrac/sample_io.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <system_error>

#include "crnfrac/error.hpp"
#include "crnfrac/version.hpp"

namespace crnfrac {

namespace {
constexpr const char* kParticles = "/particles/network";
}

std::string temporary_name(const std::string& path) { return fmt::format("{}.tmp{}", path, getpid()); }

void commit_temporary(const std::string& temporary, const std::string& path) {
  // The data reach the disk before the name does: after a crash the final name holds the whole
  // file or the previous one.
  const int fd = ::open(temporary.c_str(), O_RDONLY);
  if (fd < 0 || ::fsync(fd) != 0) {
    const int errnum = errno;
    if (fd >= 0) ::close(fd);
    throw InputError(fmt::format("{}: cannot write: {}", path, system_reason(errnum)));
  }
  ::close(fd);
  if (std::rename(temporary.c_str(), path.c_str()) != 0)
    throw InputError(fmt::format("{}: cannot write (rename from {} failed: {})", path, temporary, system_reason(errno)));
}

void abandon_temporary(const std::string& temporary, const std::string& path) {
  std::remove(temporary.c_str());
  try {
    throw;
  } catch (const InputError& e) {
    std::string message = e.what();
    for (auto at = message.find(temporary); at != std::string::npos; at = message.find(temporary, at + path.size()))
      message.replace(at, temporary.size(), path);
    throw InputError(message);
  } catch (const std::system_error& e) {  // fmt::print on a full disk
    throw InputError(fmt::format("{}: cannot write: {}", path, system_reason(e.code().value())));
  }
}

std::FILE* open_temporary(const std::string& temporary, const std::string& path) {
  std::FILE* file = std::fopen(temporary.c_str(), "w");
  if (!file) throw InputError(fmt::format("{}: cannot create file: {}", path, system_reason(errno)));
  return file;
}

void close_temporary(std::FILE* file, const std::string& path) {
  errno = 0;
  const bool flushed = std::fflush(file) == 0 && !std::ferror(file);
  const int errnum = errno;
  if (std::fclose(file) != 0 || !flushed)
    throw InputError(fmt::format("{}: cannot write: {}", path, system_reason(errnum ? errnum : errno)));
}

void write_h5md_header(hid_t file) {
  h5::Handle h5md = h5::create_group(file, "/h5md");
  h5::write_attribute(h5md, "version", std::vector<std::int32_t>{1, 1});
  h5::Handle author = h5::create_group(h5md, "author");
  h5::write_attribute(author, "name", std::string(getenv("USER") ? getenv("USER") : "crnfrac user"));
  h5::Handle creator = h5::create_group(h5md, "creator");
  h5::write_attribute(creator, "name", std::string("crnfrac"));
  h5::write_attribute(creator, "version", std::string(kVersion));
}

void write_parameters(hid_t file, const Parameters& parameters) {
  h5::Handle group = h5::exists(file, "/parameters") ? h5::open_group(file, "/parameters", "")
                                                     : h5::create_group(file, "/parameters");
  for (const auto& [key, value] : parameters)
    std::visit([&](const auto& v) { h5::write_attribute(group, key, v); }, value);
}

void write_box(hid_t particles, const Box& box) {
  h5::Handle group = h5::create_group(particles, "box");
  h5::write_attribute(group, "dimension", std::int64_t{2});
  h5::write_attribute(group, "boundary", std::vector<std::string>{box.periodic[0] ? "periodic" : "none",
                                                                   box.periodic[1] ? "periodic" : "none"});
  const double edges[2] = {box.length.x, box.length.y};
  h5::write(group, "edges", {2}, edges);
}

void write_particles(hid_t file, const Network& net, const std::string& group_name) {
  h5::Handle group = h5::create_group(file, group_name);
  write_box(group, net.box);
  const hsize_t n = net.atom_count();
  h5::write(group, "position", {n, 2}, &net.position.data()->x);
  if (!net.grip.empty())
    h5::write(group, "grip", {n}, reinterpret_cast<const std::int8_t*>(net.grip.data()));
}

void write_bonds(hid_t file, const Network& net) {
  h5::Handle conn = h5::create_group(file, "/connectivity");
  h5::write(conn, "bonds", {net.bond_count(), 2}, net.bonds.data()->data());
  h5::Handle set{H5Dopen2(conn, "bonds", H5P_DEFAULT), H5Dclose};
  h5::write_reference_attribute(set, "particles_group", file, kParticles);
}

void write_sample(const std::string& path, const Network& net, const Parameters& parameters) {
  write_atomically(path, [&](hid_t file) {
    write_h5md_header(file);
    write_particles(file, net);
    write_bonds(file, net);
    write_parameters(file, parameters);
  });
}

Network read_network(hid_t file, const std::string& path, const std::string& particles, const std::string& bonds_path) {
  Network net;

  const auto pos_shape = h5::shape(file, particles + "/position", path);
  if (pos_shape.size() != 2 || pos_shape[1] != 2)
    throw InputError(fmt::format("{}: {}/position must be an N x 2 dataset", path, particles));
  const auto pos = h5::read_doubles(file, particles + "/position", path);
  net.position.resize(pos_shape[0]);
  for (std::size_t i = 0; i < net.position.size(); ++i) net.position[i] = {pos[2 * i], pos[2 * i + 1]};

  const auto edges = h5::read_doubles(file, particles + "/box/edges", path);
  if (edges.size() != 2) throw InputError(fmt::format("{}: {}/box/edges must hold 2 lengths", path, particles));
  net.box.length = {edges[0], edges[1]};
  h5::Handle box = h5::open_group(file, particles + "/box", path);
  const auto boundary = h5::read_string_list_attribute(box, "boundary", path + ":" + particles + "/box");
  if (boundary.size() != 2) throw InputError(fmt::format("{}: box boundary must name 2 axes", path));
  for (int axis = 0; axis < 2; ++axis) {
    if (boundary[axis] != "periodic" && boundary[axis] != "none")
      throw InputError(fmt::format("{}: box boundary '{}' must be 'periodic' or 'none'", path, boundary[axis]));
    net.box.periodic[axis] = boundary[axis] == "periodic";
  }

  net.grip.assign(net.atom_count(), Grip::none);
  if (h5::exists(file, particles + "/grip")) {
    const auto grip = h5::read_integers(file, particles + "/grip", path);
    if (grip.size() != net.atom_count())
      throw InputError(fmt::format("{}: {}/grip has {} entries for {} atoms", path, particles, grip.size(), net.atom_count()));
    for (std::size_t i = 0; i < grip.size(); ++i) {
      if (grip[i] < -1 || grip[i] > 1) throw InputError(fmt::format("{}: grip label {} of atom {} must be -1, 0 or 1", path, grip[i], i));
      net.grip[i] = static_cast<Grip>(grip[i]);
    }
  }

  const auto bond_shape = h5::shape(file, bonds_path, path);
  if (bond_shape.size() != 2 || bond_shape[1] != 2)
    throw InputError(fmt::format("{}: {} must be an M x 2 dataset", path, bonds_path));
  if (bond_shape[0] == 0) throw InputError(fmt::format("{}: the sample has no bonds", path));
  const auto bonds = h5::read_integers(file, bonds_path, path);
  net.bonds.resize(bond_shape[0]);
  for (std::size_t b = 0; b < net.bonds.size(); ++b) {
    for (int k = 0; k < 2; ++k) {
      const std::int64_t v = bonds[2 * b + k];
      if (v < 0 || v >= static_cast<std::int64_t>(net.atom_count()))
        throw InputError(fmt::format("{}: bond {} names atom {}, but atom indices run 0..{}", path, b, v, net.atom_count() - 1));
      net.bonds[b][k] = static_cast<std::int32_t>(v);
    }
  }
  validate(net, path);
  return net;
}

Parameters read_parameters(hid_t file, const std::string& path) {
  Parameters parameters;
  if (h5::exists(file, "/parameters")) {
    h5::Handle params = h5::open_group(file, "/parameters", path);
    for (auto& [key, v] : h5::read_attributes(params)) {
      switch (v.kind) {
        case h5::AttributeValue::Kind::real: parameters[key] = v.real; break;
        case h5::AttributeValue::Kind::integer: parameters[key] = v.integer; break;
        case h5::AttributeValue::Kind::text: parameters[key] = v.text; break;
      }
    }
  }
  return parameters;
}

bool is_run_file(hid_t file) { return h5::is_group(file, std::string(kParticles) + "/position"); }

Sample read_sample(const std::string& path) {
  h5::Handle file = h5::open_file(path);
  if (!h5::exists(file, "/h5md")) throw InputError(fmt::format("{}: no /h5md group: not an H5MD file", path));
  if (is_run_file(file))
    throw InputError(fmt::format("{}: is a run file of crnfrac fracture (time-dependent positions), not a sample file", path));
  Sample s;
  s.network = read_network(file, path, kParticles);
  s.parameters = read_parameters(file, path);
  return s;
}

}  // namespace crnfrac
