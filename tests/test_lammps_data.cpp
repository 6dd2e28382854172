// LAMMPS data files: exact round trips, ID remapping, periodic bonds by minimum image, atom
// styles, and an InputError naming file and line for each kind of bad file.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "crnfrac/error.hpp"
#include "crnfrac/forces.hpp"
#include "crnfrac/lammps_data.hpp"
#include "crnfrac/lattice.hpp"
#include "crnfrac/parallel.hpp"

using namespace crnfrac;

namespace {

// Each rank works on its own files: the np 2 run shares one working directory.
std::string scratch(const std::string& name) { return fmt::format("lammps_r{}_{}", mpi_rank(), name); }

std::string write_text(const std::string& name, const std::string& text) {
  const std::string path = scratch(name);
  std::ofstream(path) << text;
  return path;
}

// A non-crnfrac data file with the given header extras, Atoms body (with its style hint) and
// Bonds body; the counts in the header follow the bodies unless given.
std::string data_text(const std::string& atoms, const std::string& bonds, const std::string& hint = " # angle",
                      const std::string& extra_header = "") {
  const auto lines = [](const std::string& s) {
    std::istringstream in(s);
    int n = 0;
    for (std::string l; std::getline(in, l);) n += !l.empty();
    return n;
  };
  std::string text = fmt::format("LAMMPS test file\n\n{} atoms\n{} bonds\n2 atom types\n{}-10 10 xlo xhi\n0 20 ylo yhi\n-0.5 0.5 zlo zhi\n\n",
                                 lines(atoms), lines(bonds), extra_header);
  text += fmt::format("Masses\n\n1 1.0\n2 1.0\n\nAtoms{}\n\n{}\n\n", hint, atoms);
  if (!bonds.empty()) text += fmt::format("Bonds\n\n{}\n", bonds);
  return text;
}

// Throws InputError whose message contains `needle` (typically "file:line:").
void expect_input_error(const std::string& path, const std::string& needle, const LammpsReadOptions& options = {}) {
  try {
    read_lammps_data(path, options);
    ADD_FAILURE() << path << ": no InputError, expected one naming '" << needle << "'";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

Network perturbed_honeycomb(HoneycombSpec spec) {
  Network net = make_honeycomb(spec);
  for (std::size_t i = 0; i < net.atom_count(); ++i)  // deterministic, irrational-looking offsets
    net.position[i] += Vec2{0.3 * std::sin(1.7 * i + 0.3), 0.3 * std::cos(2.3 * i)};
  return net;
}

void expect_same_network(const Network& a, const Network& b) {
  ASSERT_EQ(a.atom_count(), b.atom_count());
  for (std::size_t i = 0; i < a.atom_count(); ++i) {
    EXPECT_EQ(a.position[i], b.position[i]) << "atom " << i;  // %.17g is exact
    EXPECT_EQ(a.grip[i], b.grip[i]) << "atom " << i;
  }
  EXPECT_EQ(a.bonds, b.bonds);
  EXPECT_EQ(a.box.length, b.box.length);
  EXPECT_EQ(a.box.periodic, b.box.periodic);
}

}  // namespace

TEST(LammpsData, StripRoundTripIsExact) {
  Network net = make_honeycomb({.width = 10, .length = 6});
  for (auto& p : net.position) p.x += 0.1 * std::sin(p.y);  // inside the box: no widening
  const std::string path = scratch("strip.data");
  write_lammps_data(path, net);
  expect_same_network(net, read_lammps_data(path));  // grips and free y come back from the title
}

TEST(LammpsData, PerturbedTorusRoundTripKeepsEnergy) {
  const Network net = perturbed_honeycomb({.width = 8, .length = 6, .periodic_y = true});
  const std::string path = scratch("torus.data");
  write_lammps_data(path, net);
  const Network back = read_lammps_data(path);
  expect_same_network(net, back);
  const Model model{.k_theta = 0.7};
  const double e = evaluate(net, derive_angles(net), model, {}).energy.total();
  EXPECT_GT(e, 0.1);
  EXPECT_EQ(evaluate(back, derive_angles(back), model, {}).energy.total(), e);
}

TEST(LammpsData, WritesAnglesVertexInTheMiddle) {
  const Network net = perturbed_honeycomb({.width = 8, .length = 4, .periodic_y = true});
  const std::string path = scratch("angles.data");
  write_lammps_data(path, net, 2.5);
  std::ifstream in(path);
  std::string line;
  std::size_t angles_header = 0, angle_lines = 0;
  bool in_angles = false, saw_mass = false, saw_style = false;
  const Adjacency adj = build_adjacency(net);
  const auto bonded = [&](int i, int j) {
    for (int p = adj.offset[i]; p < adj.offset[i + 1]; ++p)
      if (adj.neighbour[p] == j) return true;
    return false;
  };
  while (std::getline(in, line)) {
    if (line.ends_with(" angles")) angles_header = std::stoul(line);
    if (line == "1 2.5") saw_mass = true;
    if (line == "Atoms # angle") saw_style = true;
    if (line == "Angles") { in_angles = true; continue; }
    if (!in_angles || line.empty()) continue;
    int id, type, a1, a2, a3;
    ASSERT_EQ(std::sscanf(line.c_str(), "%d %d %d %d %d", &id, &type, &a1, &a2, &a3), 5) << line;
    EXPECT_TRUE(bonded(a2 - 1, a1 - 1) && bonded(a2 - 1, a3 - 1)) << "angle line '" << line << "'";
    ++angle_lines;
  }
  EXPECT_TRUE(saw_mass);
  EXPECT_TRUE(saw_style);
  EXPECT_EQ(angles_header, derive_angles(net).size());
  EXPECT_EQ(angle_lines, 3 * net.atom_count());  // torus: 3 angles per 3-coordinated atom
}

TEST(LammpsData, ShuffledGappedIdsMapInIdOrder) {
  // IDs 40, 7, 19, 3 become indices 3, 1, 2, 0; the box starts at x = -10, so x shifts by +10.
  const std::string path = write_text("ids.data", data_text("40 1 1 4 1 0\n7 1 1 1 2 0\n19 1 2 2 3 0\n3 1 1 3 4 0",
                                                             "1 1 40 7\n2 1 3 19\n3 1 19 7"));
  const Network net = read_lammps_data(path);
  ASSERT_EQ(net.atom_count(), 4u);
  EXPECT_EQ(net.position[0], (Vec2{13, 4}));
  EXPECT_EQ(net.position[1], (Vec2{11, 2}));
  EXPECT_EQ(net.position[2], (Vec2{12, 3}));
  EXPECT_EQ(net.position[3], (Vec2{14, 1}));
  EXPECT_EQ(net.bonds, (std::vector<Bond>{{3, 1}, {0, 2}, {2, 1}}));
  EXPECT_EQ(net.box.length, (Vec2{20, 20}));
  EXPECT_EQ(net.box.periodic, (std::array<bool, 2>{true, true}));  // not a crnfrac file: periodic
  for (Grip g : net.grip) EXPECT_EQ(g, Grip::none);                 // types are not grips here
}

TEST(LammpsData, BondAcrossThePeriodicBoundaryUsesTheMinimumImage) {
  // x = -9.5 and x = 7 lie 16.5 apart inside the box but 3.5 apart through the boundary.
  const std::string path = write_text("wrap.data", data_text("1 1 1 -9.5 5 0\n2 1 1 7 5 0", "1 1 1 2"));
  const Network net = read_lammps_data(path);
  EXPECT_NEAR(norm(net.bond_vector(0)), 3.5, 1e-12);
  // One bond, no angles: E = 1/2 k_r (r - a)^2 = 0.5 * 0.25.
  EXPECT_NEAR(evaluate(net, derive_angles(net), Model{}, {}).energy.total(), 0.125, 1e-14);
  // Told that x is not periodic, the same bond spans most of the box: refused, naming the line.
  LammpsReadOptions free_x;
  free_x.periodic[0] = false;
  expect_input_error(path, fmt::format("{}:22: bond 1 spans more than half the box along x", path), free_x);
}

TEST(LammpsData, ImageFlagsUnwrap) {
  const std::string path = write_text("images.data", data_text("1 1 1 9 5 0 -1 0 0\n2 1 1 -9 5 0 0 0 0", "1 1 1 2"));
  LammpsReadOptions free_x;
  free_x.periodic[0] = false;
  const Network net = read_lammps_data(path, free_x);
  EXPECT_EQ(net.position[0], (Vec2{-1, 5}));  // 9 - 20 + 10
  EXPECT_NEAR(norm(net.bond_vector(0)), 2.0, 1e-12);
}

TEST(LammpsData, AtomicStyleFromHintOrColumnCount) {
  const std::string atoms = "1 1 -9 1 0\n2 2 -7 1 0";
  for (const std::string hint : {" # atomic", ""}) {
    const Network net = read_lammps_data(write_text("atomic.data", data_text(atoms, "1 1 1 2", hint)));
    EXPECT_EQ(net.position[1], (Vec2{3, 1})) << "hint '" << hint << "'";
  }
  const Network full = read_lammps_data(write_text("full.data", data_text("1 1 1 0.5 -9 1 0", "", " # full")));
  EXPECT_EQ(full.position[0], (Vec2{1, 1}));
}

TEST(LammpsData, SkipsOtherSections) {
  std::string text = data_text("1 1 1 0 1 0\n2 1 1 4 1 0\n3 1 1 -4 1 0", "1 1 1 2\n2 1 1 3", " # angle", "1 angles\n1 bond types\n");
  text += "\nBond Coeffs # harmonic\n\n1 0.5 4\n\nVelocities\n\n1 0 0 0\n2 0 0 0\n3 0 0 0\n\nAngles\n\n1 1 2 1 3\n";
  const Network net = read_lammps_data(write_text("sections.data", text));
  EXPECT_EQ(net.bond_count(), 2u);
}

TEST(LammpsData, FreeAxisIsWidenedToEncloseAtoms) {
  Network net = make_honeycomb({.width = 6, .length = 4});
  net.position[0].y = -0.75;  // a pulled grip below the box
  const std::string path = scratch("widened.data");
  write_lammps_data(path, net);
  const Network back = read_lammps_data(path);
  EXPECT_DOUBLE_EQ(back.box.length.y, net.box.length.y + 0.75);
  EXPECT_DOUBLE_EQ(back.position[0].y, 0.0);
  EXPECT_EQ(back.box.length.x, net.box.length.x);
}

TEST(LammpsData, CallerOverridesPeriodicity) {
  const Network net = make_honeycomb({.width = 8, .length = 4, .periodic_y = true});
  const std::string path = scratch("override.data");
  write_lammps_data(path, net);
  LammpsReadOptions free_y;
  free_y.periodic[1] = false;
  // The torus's bonds across y then span the box: refused rather than silently stretched.
  expect_input_error(path, "spans more than half the box along y", free_y);
}

TEST(LammpsData, BadFilesThrowInputErrorNamingFileAndLine) {
  const std::string atoms = "1 1 1 0 1 0\n2 1 1 1 1 0\n3 1 1 2 1 0\n4 1 1 3 1 0\n5 1 1 4 1 0";
  expect_input_error(scratch("does_not_exist.data"), "does_not_exist.data: cannot open");
  expect_input_error(".", ".: cannot read");

  auto p = write_text("missing_atom.data", data_text(atoms, "1 1 1 2\n2 1 2 77"));
  expect_input_error(p, p + ":26: bond 2 names atom 77");
  p = write_text("four_bonds.data", data_text(atoms, "1 1 1 2\n2 1 1 3\n3 1 1 4\n4 1 5 1"));
  expect_input_error(p, p + ":28: atom 1 has more than 3 bonds");
  p = write_text("no_atoms.data", "title\n\n0 atoms\n0 10 xlo xhi\n0 10 ylo yhi\n");
  expect_input_error(p, p + ": no Atoms section");
  std::string text = data_text(atoms, "");
  text.replace(text.find("5 atoms"), 7, "6 atoms");
  p = write_text("atom_count.data", text);
  expect_input_error(p, p + ":15: the header says 6 atoms but the Atoms section has 5 lines");
  text = data_text(atoms, "1 1 1 2");
  text.replace(text.find("1 bonds"), 7, "2 bonds");
  p = write_text("bond_count.data", text);
  expect_input_error(p, p + ":23: the header says 2 bonds but the Bonds section has 1 lines");
  p = write_text("malformed.data", data_text("1 1 1 0 1 0\n2 1 1 1e 1 0", ""));
  expect_input_error(p, p + ":18: malformed number '1e'");
  p = write_text("malformed_id.data", data_text("1 1 1 0 1 0\n2.5 1 1 1 1 0", ""));
  expect_input_error(p, p + ":18: malformed number '2.5'");
  p = write_text("tilt.data", data_text(atoms, "", " # angle", "0.5 0 0 xy xz yz\n"));
  expect_input_error(p, p + ":6: triclinic box");
  p = write_text("duplicate.data", data_text("1 1 1 0 1 0\n1 1 1 1 1 0", ""));
  expect_input_error(p, "atom ID 1 appears twice");
  p = write_text("columns.data", data_text("1 1 1 0 1", "", " # angle"));
  expect_input_error(p, p + ":17: atom style angle needs 6 or 9 columns, found 5");
  p = write_text("section.data", data_text(atoms, "") + "\nFoo Bar\n\n1 2\n");
  expect_input_error(p, p + ":24: unknown section 'Foo Bar'");
  p = write_text("header.data", data_text(atoms, "", " # angle", "3 widgets\n"));
  expect_input_error(p, p + ":6: unrecognised header line '3 widgets'");
}
