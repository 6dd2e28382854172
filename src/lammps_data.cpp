#include "crnfrac/lammps_data.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "crnfrac/error.hpp"
#include "crnfrac/sample_io.hpp"

namespace crnfrac {

namespace {

// The title line of files crnfrac writes; the reader trusts the atom types and boundary it
// names only in such files.
constexpr std::string_view kTitle = "crnfrac sample (atom types: 1 free, 2 bottom grip, 3 top grip)";

// Section keywords of read_data. Only Atoms and Bonds are read; the rest are skipped.
constexpr std::string_view kSections[] = {
    "Atoms", "Velocities", "Masses", "Bonds", "Angles", "Dihedrals", "Impropers", "Ellipsoids",
    "Lines", "Triangles", "Bodies", "Pair Coeffs", "PairIJ Coeffs", "Bond Coeffs", "Angle Coeffs",
    "Dihedral Coeffs", "Improper Coeffs", "BondBond Coeffs", "BondAngle Coeffs",
    "MiddleBondTorsion Coeffs", "EndBondTorsion Coeffs", "AngleTorsion Coeffs",
    "AngleAngleTorsion Coeffs", "BondBond13 Coeffs", "AngleAngle Coeffs"};

// Header count lines other than atoms and bonds, accepted and ignored.
constexpr std::string_view kIgnoredCounts[] = {
    "angles", "dihedrals", "impropers", "atom types", "bond types", "angle types",
    "dihedral types", "improper types", "extra bond per atom", "extra angle per atom",
    "extra dihedral per atom", "extra improper per atom", "extra special per atom",
    "ellipsoids", "lines", "triangles", "bodies"};

// Where the type and x columns sit in each atom style, and how many columns it has without
// image flags.
struct AtomColumns {
  int type, x, count;
};
const std::map<std::string, AtomColumns, std::less<>> kAtomStyles = {
    {"atomic", {1, 2, 5}},    {"charge", {1, 3, 6}},    {"bond", {2, 3, 6}},
    {"angle", {2, 3, 6}},     {"molecular", {2, 3, 6}}, {"full", {2, 4, 7}}};

struct DataLine {
  int number;  // 1-based line number in the file
  std::vector<std::string_view> tokens;
};

struct Section {
  int number = 0;    // line of the keyword
  std::string hint;  // first word of the comment after the keyword, e.g. the atom style
  std::vector<DataLine> lines;
};

std::string_view trim(std::string_view s) {
  const auto begin = s.find_first_not_of(" \t\r");
  if (begin == std::string_view::npos) return {};
  return s.substr(begin, s.find_last_not_of(" \t\r") - begin + 1);
}

std::vector<std::string_view> split(std::string_view s) {
  std::vector<std::string_view> tokens;
  std::size_t pos = 0;
  while ((pos = s.find_first_not_of(" \t\r", pos)) != std::string_view::npos) {
    const auto end = std::min(s.find_first_of(" \t\r", pos), s.size());
    tokens.push_back(s.substr(pos, end - pos));
    pos = end;
  }
  return tokens;
}

// A parser position for error messages: "file:line".
struct Where {
  const std::string& path;
  int line;
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(line > 0 ? fmt::format("{}:{}: {}", path, line, what) : fmt::format("{}: {}", path, what));
  }
};

template <typename T>
T parse_number(std::string_view token, const Where& where) {
  std::string_view digits = token;
  if (!digits.empty() && digits.front() == '+') digits.remove_prefix(1);
  T value{};
  const auto [end, error] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  bool ok = error == std::errc{} && end == digits.data() + digits.size();
  if constexpr (std::is_floating_point_v<T>) ok = ok && std::isfinite(value);
  if (!ok) where.fail(fmt::format("malformed number '{}'", token));
  return value;
}

bool is_section(std::string_view keyword) {
  return std::find(std::begin(kSections), std::end(kSections), keyword) != std::end(kSections);
}

struct Header {
  std::optional<std::int64_t> atoms, bonds;
  std::optional<std::array<double, 2>> bounds[2];
};

// One header line: "N keyword..." or "lo hi xlo xhi" or "xy xz yz" tilts.
void parse_header_line(const std::vector<std::string_view>& tokens, const Where& where, Header& header) {
  const auto tail = [&](std::size_t from) {
    std::string words;
    for (std::size_t k = from; k < tokens.size(); ++k) {
      if (k > from) words += ' ';
      words += tokens[k];
    }
    return words;
  };
  if (tokens.size() == 4 && tokens[2].size() == 3 && tokens[2].substr(1) == "lo" && tokens[3].size() == 3 &&
      tokens[3].substr(1) == "hi" && tokens[2][0] == tokens[3][0]) {
    const char axis = tokens[2][0];
    if (axis != 'x' && axis != 'y' && axis != 'z') where.fail(fmt::format("unrecognised header line '{}'", tail(0)));
    const std::array<double, 2> bounds{parse_number<double>(tokens[0], where), parse_number<double>(tokens[1], where)};
    if (!(bounds[1] > bounds[0])) where.fail(fmt::format("{}hi must exceed {}lo, got {} {}", axis, axis, bounds[0], bounds[1]));
    if (axis != 'z') header.bounds[axis - 'x'] = bounds;
    return;
  }
  if (tokens.size() == 6 && tail(3) == "xy xz yz") {
    for (int k = 0; k < 3; ++k)
      if (parse_number<double>(tokens[k], where) != 0.0)
        where.fail("triclinic box (non-zero xy xz yz tilt) is not supported: crnfrac samples are orthogonal");
    return;
  }
  if (tokens.size() < 2) where.fail(fmt::format("unrecognised header line '{}'", tail(0)));
  const std::string keyword = tail(1);
  std::optional<std::int64_t>* target = keyword == "atoms" ? &header.atoms : keyword == "bonds" ? &header.bonds : nullptr;
  const bool ignored = std::find(std::begin(kIgnoredCounts), std::end(kIgnoredCounts), keyword) != std::end(kIgnoredCounts);
  if (!target && !ignored) where.fail(fmt::format("unrecognised header line '{}'", tail(0)));
  const auto count = parse_number<std::int64_t>(tokens[0], where);
  if (count < 0) where.fail(fmt::format("negative count {} of {}", count, keyword));
  if (target) *target = count;
}

AtomColumns atom_columns(const Section& atoms, std::size_t columns, const Where& where) {
  if (!atoms.hint.empty()) {
    const auto style = kAtomStyles.find(atoms.hint);
    if (style == kAtomStyles.end())
      where.fail(fmt::format("atom style '{}' is not supported (use atomic, charge, bond, angle, molecular or full)", atoms.hint));
    const AtomColumns c = style->second;
    if (columns != static_cast<std::size_t>(c.count) && columns != static_cast<std::size_t>(c.count + 3))
      where.fail(fmt::format("atom style {} needs {} or {} columns, found {}", atoms.hint, c.count, c.count + 3, columns));
    return c;
  }
  if (columns == 5 || columns == 8) return kAtomStyles.at("atomic");
  if (columns == 6 || columns == 9) return kAtomStyles.at("molecular");
  where.fail(fmt::format("cannot tell the atom style from {} columns: add a hint such as 'Atoms # angle'", columns));
}

// The boundary a crnfrac-written title names for `axis`, if any.
std::optional<bool> title_periodicity(std::string_view title, char axis) {
  const auto at = title.find(" boundary ");
  if (at == std::string_view::npos) return std::nullopt;
  const auto words = split(title.substr(at));
  for (std::size_t k = 1; k + 1 < words.size(); ++k)
    if (words[k].size() == 1 && words[k][0] == axis) return words[k + 1] == "periodic";
  return std::nullopt;
}

// Box bounds along `axis`: [0, L], widened on a free axis to enclose every atom, because
// LAMMPS drops atoms outside a non-periodic box when it reads the file.
std::array<double, 2> bounds(const Network& net, int axis) {
  const double length = axis == 0 ? net.box.length.x : net.box.length.y;
  std::array<double, 2> b{0.0, length};
  if (!net.box.periodic[axis])
    for (const Vec2& p : net.position) {
      b[0] = std::min(b[0], axis == 0 ? p.x : p.y);
      b[1] = std::max(b[1], axis == 0 ? p.x : p.y);
    }
  return b;
}

}  // namespace

Network read_lammps_data(const std::string& path, const LammpsReadOptions& options) {
  std::ifstream in(path);
  if (!in.is_open()) throw InputError(fmt::format("{}: cannot open LAMMPS data file for reading", path));
  std::vector<std::string> text;
  for (std::string line; std::getline(in, line);) text.push_back(std::move(line));
  if (in.bad() || text.empty()) throw InputError(fmt::format("{}: cannot read a LAMMPS data file from it (empty or not a file)", path));

  // Line 1 is the title; then header lines up to the first section keyword; then sections.
  const std::string_view title = trim(text[0]);
  const bool ours = title.starts_with(kTitle);
  Header header;
  std::map<std::string, Section, std::less<>> sections;
  Section* current = nullptr;
  for (std::size_t k = 1; k < text.size(); ++k) {
    const Where where{path, static_cast<int>(k + 1)};
    const std::string_view full = text[k];
    const auto hash = full.find('#');
    const std::string_view body = trim(full.substr(0, hash));
    if (body.empty()) continue;
    if (std::isalpha(static_cast<unsigned char>(body.front()))) {
      if (!is_section(body)) where.fail(fmt::format("unknown section '{}'", body));
      if (sections.contains(body)) where.fail(fmt::format("second {} section", body));
      current = &sections[std::string(body)];
      current->number = where.line;
      if (hash != std::string_view::npos) {  // "Atoms # angle": the first word is the style
        const auto words = split(full.substr(hash + 1));
        if (!words.empty()) current->hint = std::string(words.front());
      }
      continue;
    }
    const auto tokens = split(body);
    if (!current) parse_header_line(tokens, where, header);
    else current->lines.push_back({where.line, tokens});
  }

  const auto atoms_section = sections.find("Atoms");
  if (atoms_section == sections.end()) throw InputError(fmt::format("{}: no Atoms section", path));
  const Section& atoms = atoms_section->second;
  const Where atoms_where{path, atoms.number};
  if (!header.atoms) throw InputError(fmt::format("{}: the header has no 'N atoms' line", path));
  if (static_cast<std::int64_t>(atoms.lines.size()) != *header.atoms)
    atoms_where.fail(fmt::format("the header says {} atoms but the Atoms section has {} lines", *header.atoms, atoms.lines.size()));
  for (int axis = 0; axis < 2; ++axis)
    if (!header.bounds[axis]) throw InputError(fmt::format("{}: the header has no '{}lo {}hi' line", path, "xy"[axis], "xy"[axis]));

  Network net;
  const Vec2 lo{(*header.bounds[0])[0], (*header.bounds[1])[0]};
  net.box.length = {(*header.bounds[0])[1] - lo.x, (*header.bounds[1])[1] - lo.y};
  for (int axis = 0; axis < 2; ++axis) {
    const char name = "xy"[axis];
    net.box.periodic[axis] = options.periodic[axis].value_or(ours ? title_periodicity(title, name).value_or(true) : true);
  }

  // Atoms, then IDs in increasing order become indices 0..N-1.
  struct AtomRecord {
    std::int64_t id;
    std::int64_t type;
    Vec2 position;
    int line;
  };
  std::vector<AtomRecord> records;
  records.reserve(atoms.lines.size());
  for (const DataLine& line : atoms.lines) {
    const Where where{path, line.number};
    const AtomColumns c = atom_columns(atoms, line.tokens.size(), where);
    AtomRecord r{parse_number<std::int64_t>(line.tokens[0], where), parse_number<std::int64_t>(line.tokens[c.type], where),
                 {parse_number<double>(line.tokens[c.x], where), parse_number<double>(line.tokens[c.x + 1], where)},
                 line.number};
    parse_number<double>(line.tokens[c.x + 2], where);  // z: checked, unused in 2D
    if (line.tokens.size() == static_cast<std::size_t>(c.count + 3)) {
      r.position.x += static_cast<double>(parse_number<std::int64_t>(line.tokens[c.count], where)) * net.box.length.x;
      r.position.y += static_cast<double>(parse_number<std::int64_t>(line.tokens[c.count + 1], where)) * net.box.length.y;
      parse_number<std::int64_t>(line.tokens[c.count + 2], where);
    }
    r.position = r.position - lo;
    if (!(std::abs(r.position.x) <= 2 * net.box.length.x && std::abs(r.position.y) <= 2 * net.box.length.y))
      where.fail(fmt::format("atom {} at ({}, {}) lies outside the box {} x {}", r.id, r.position.x + lo.x,
                             r.position.y + lo.y, net.box.length.x, net.box.length.y));
    records.push_back(r);
  }
  std::sort(records.begin(), records.end(), [](const AtomRecord& a, const AtomRecord& b) { return a.id < b.id; });
  std::unordered_map<std::int64_t, std::int32_t> index;
  index.reserve(records.size());
  for (const AtomRecord& r : records) {
    if (!index.emplace(r.id, static_cast<std::int32_t>(index.size())).second)
      Where{path, r.line}.fail(fmt::format("atom ID {} appears twice", r.id));
    net.position.push_back(r.position);
    Grip grip = Grip::none;
    if (ours) {
      if (r.type < 1 || r.type > 3) Where{path, r.line}.fail(fmt::format("atom type {} must be 1, 2 or 3 in a crnfrac file", r.type));
      grip = r.type == 2 ? Grip::bottom : r.type == 3 ? Grip::top : Grip::none;
    }
    net.grip.push_back(grip);
  }

  const auto bonds_section = sections.find("Bonds");
  const std::int64_t bond_lines = bonds_section == sections.end() ? 0 : static_cast<std::int64_t>(bonds_section->second.lines.size());
  if (bond_lines != header.bonds.value_or(0))
    Where{path, bonds_section == sections.end() ? 0 : bonds_section->second.number}.fail(
        fmt::format("the header says {} bonds but the Bonds section has {} lines", header.bonds.value_or(0), bond_lines));
  if (bonds_section != sections.end()) {
    std::vector<int> degree(net.atom_count(), 0);
    std::map<std::pair<std::int64_t, std::int64_t>, int> bond_lines;  // atom IDs -> line
    for (const DataLine& line : bonds_section->second.lines) {
      const Where where{path, line.number};
      if (line.tokens.size() != 4) where.fail(fmt::format("a bond line needs 4 columns (id type atom1 atom2), found {}", line.tokens.size()));
      Bond bond{};
      std::int64_t ids[2];
      for (int k = 0; k < 2; ++k) {
        ids[k] = parse_number<std::int64_t>(line.tokens[2 + k], where);
        const auto found = index.find(ids[k]);
        if (found == index.end()) where.fail(fmt::format("bond {} names atom {}, which is not in the Atoms section", line.tokens[0], ids[k]));
        bond[k] = found->second;
      }
      if (ids[0] == ids[1]) where.fail(fmt::format("bond {} joins atom {} to itself", line.tokens[0], ids[0]));
      const auto [first, fresh] = bond_lines.emplace(std::minmax(ids[0], ids[1]), line.number);
      if (!fresh)
        where.fail(fmt::format("bond {} joins atoms {} and {} again (as on line {})", line.tokens[0], ids[0], ids[1], first->second));
      for (int k = 0; k < 2; ++k)
        if (++degree[bond[k]] > options.max_degree)
          where.fail(fmt::format("atom {} has more than {} bonds", ids[k], options.max_degree));
      net.bonds.push_back(bond);
      const Vec2 d = net.bond_vector(net.bond_count() - 1);
      for (int axis = 0; axis < 2; ++axis)
        if (!net.box.periodic[axis] && std::abs(axis == 0 ? d.x : d.y) > 0.5 * (axis == 0 ? net.box.length.x : net.box.length.y))
          where.fail(fmt::format("bond {} spans more than half the box along {}, which is not periodic", line.tokens[0], "xy"[axis]));
    }
  }
  validate(net, path, options.max_degree);
  return net;
}

void write_lammps_data(const std::string& path, const Network& net, double mass) {
  const std::vector<Angle> angles = derive_angles(net);
  write_text_atomically(path, [&](std::FILE* out) {
    const auto boundary = [&](int axis) { return net.box.periodic[axis] ? "periodic" : "none"; };
    fmt::print(out, "{} boundary x {} y {}\n\n", kTitle, boundary(0), boundary(1));
    fmt::print(out, "{} atoms\n{} bonds\n{} angles\n3 atom types\n1 bond types\n1 angle types\n\n", net.atom_count(),
               net.bond_count(), angles.size());
    for (int axis = 0; axis < 2; ++axis) {
      const char name = "xy"[axis];
      const auto [lo, hi] = bounds(net, axis);
      fmt::print(out, "{:.17g} {:.17g} {}lo {}hi\n", lo, hi, name, name);
    }
    fmt::print(out, "-0.5 0.5 zlo zhi\n");
    if (net.box.tilt != 0.0) fmt::print(out, "{:.17g} 0 0 xy xz yz\n", net.box.tilt);  // a sheared statics cell
    fmt::print(out, "\n");
    fmt::print(out, "Masses\n\n1 {0:.17g}\n2 {0:.17g}\n3 {0:.17g}\n\nAtoms # angle\n\n", mass);
    for (std::size_t i = 0; i < net.atom_count(); ++i) {
      const int type = net.grip.empty() ? 1 : net.grip[i] == Grip::bottom ? 2 : net.grip[i] == Grip::top ? 3 : 1;
      fmt::print(out, "{} 1 {} {:.17g} {:.17g} 0\n", i + 1, type, net.position[i].x, net.position[i].y);
    }
    fmt::print(out, "\nBonds\n\n");
    for (std::size_t b = 0; b < net.bond_count(); ++b)
      fmt::print(out, "{} 1 {} {}\n", b + 1, net.bonds[b][0] + 1, net.bonds[b][1] + 1);
    fmt::print(out, "\nAngles\n\n");
    for (std::size_t k = 0; k < angles.size(); ++k)
      fmt::print(out, "{} 1 {} {} {}\n", k + 1, angles[k].end1 + 1, angles[k].vertex + 1, angles[k].end2 + 1);
  });
}

}  // namespace crnfrac
