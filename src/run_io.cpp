#include "crnfrac/run_io.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <optional>
#include <utility>
#include <stdexcept>
#include <type_traits>

#include "crnfrac/error.hpp"
#include "crnfrac/forces.hpp"
#include "crnfrac/parallel.hpp"

namespace crnfrac {

namespace {

constexpr const char* kNetwork = "/particles/network";
constexpr const char* kPosition = "/particles/network/position";
constexpr const char* kBroken = "/connectivity/broken";
constexpr const char* kBonds = "/connectivity/bonds";
constexpr const char* kReference = "/particles/reference";
constexpr const char* kBreakTime = "/connectivity/break_time";
constexpr const char* kSeed = "/connectivity/seed";

// The per-frame elements besides the position: where they live and their columns per atom.
std::string field_group(FrameField field) { return std::string(kNetwork) + "/" + frame_field_names()[static_cast<int>(field)]; }
hsize_t field_columns(FrameField field) {
  switch (field) {
    case FrameField::velocity: return 2;
    case FrameField::stress: return 3;
    case FrameField::kinetic_energy: return 1;
  }
  return 1;
}
constexpr FrameField kAllFields[] = {FrameField::velocity, FrameField::stress, FrameField::kinetic_energy};

// Every rank makes the same calls on the run file, inside the RunFile's h5::CollectiveScope: a
// failure on one rank (a full disk) raises InputError on all, before the next collective call.
void check(herr_t status, const std::string& what) { h5::agree(status >= 0, what); }

h5::Handle check(hid_t id, const std::string& what, herr_t (*close)(hid_t)) {
  h5::agree(id >= 0, what);
  return {id, close};
}

// An extendible dataset [0][rest...] chunked one frame at a time (1D series: 256 values), the
// frame chunks shuffled and deflated at level `compression` if it is > 0.
void create_series(hid_t file, const std::string& name, hid_t type, std::vector<hsize_t> rest, int compression = 0) {
  std::vector<hsize_t> dims{0}, maxdims{H5S_UNLIMITED}, chunk{rest.empty() ? hsize_t{256} : hsize_t{1}};
  for (auto r : rest) {
    dims.push_back(r);
    maxdims.push_back(r);
    chunk.push_back(std::max<hsize_t>(1, std::min<hsize_t>(r, 1 << 16)));
  }
  auto space = check(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), maxdims.data()), "dataspace", H5Sclose);
  auto dcpl = check(H5Pcreate(H5P_DATASET_CREATE), "property list", H5Pclose);
  H5Pset_chunk(dcpl, static_cast<int>(chunk.size()), chunk.data());
  if (compression > 0 && !rest.empty()) {
    check(H5Pset_shuffle(dcpl), "set the shuffle filter");
    check(H5Pset_deflate(dcpl, static_cast<unsigned>(compression)), "set the deflate filter");
  }
  H5Pset_fill_time(dcpl, H5D_FILL_TIME_NEVER);  // every row is written: filling first only costs I/O
  auto lcpl = check(H5Pcreate(H5P_LINK_CREATE), "property list", H5Pclose);
  H5Pset_create_intermediate_group(lcpl, 1);
  check(H5Dcreate2(file, name.c_str(), type, space, lcpl, dcpl, H5P_DEFAULT), "create " + name, H5Dclose);
}

// A time-dependent element <group>/{value, step, time} whose step and time are hard links to the
// position's, and whose particles_group attribute names /particles/network.
void create_element(hid_t file, const std::string& group, hid_t type, std::vector<hsize_t> rest, int compression) {
  create_series(file, group + "/value", type, std::move(rest), compression);
  for (const char* t : {"step", "time"})
    check(H5Lcreate_hard(file, fmt::format("{}/{}", kPosition, t).c_str(), file, fmt::format("{}/{}", group, t).c_str(),
                         H5P_DEFAULT, H5P_DEFAULT), "link step/time");
}

h5::Handle collective_transfer() {
  auto dxpl = check(H5Pcreate(H5P_DATASET_XFER), "property list", H5Pclose);
  H5Pset_dxpl_mpio(dxpl, H5FD_MPIO_COLLECTIVE);
  return dxpl;
}

// Grows the leading dimension of `name` to `frames`.
h5::Handle extend(hid_t file, const std::string& name, hsize_t frames) {
  auto set = check(H5Dopen2(file, name.c_str(), H5P_DEFAULT), "open " + name, H5Dclose);
  auto space = check(H5Dget_space(set), "dataspace", H5Sclose);
  std::vector<hsize_t> dims(static_cast<std::size_t>(H5Sget_simple_extent_ndims(space)));
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  dims[0] = frames;
  check(H5Dset_extent(set, dims.data()), "extend " + name);
  return set;
}

// Collective write of the rows `rows` (ascending) of frame `frame` of a [frames][R][cols] series.
// The memory type is the file's (HDF5 1.10 gives up collective I/O, which a compressed dataset
// needs, when it converts types).
template <typename T>
void write_rows(hid_t set, hsize_t frame, const std::vector<std::int32_t>& rows, const T* data, hsize_t cols) {
  const hid_t mem_type = std::is_same_v<T, double> ? H5T_NATIVE_DOUBLE : std::is_same_v<T, float> ? H5T_NATIVE_FLOAT : H5T_NATIVE_INT8;
  auto space = check(H5Dget_space(set), "dataspace", H5Sclose);
  H5Sselect_none(space);
  for (std::size_t k = 0; k < rows.size();) {
    std::size_t e = k + 1;
    while (e < rows.size() && rows[e] == rows[e - 1] + 1) ++e;
    const hsize_t start[3] = {frame, static_cast<hsize_t>(rows[k]), 0};
    const hsize_t count[3] = {1, e - k, cols};  // a [frames][R] series reads only the first two
    if (H5Sselect_hyperslab(space, H5S_SELECT_OR, start, nullptr, count, nullptr) < 0)  // local: counts differ by rank
      throw std::runtime_error("HDF5: cannot select rows");
    k = e;
  }
  const hsize_t n = std::max<hsize_t>(1, rows.size() * cols);
  auto mem = check(H5Screate_simple(1, &n, nullptr), "dataspace", H5Sclose);
  if (rows.empty()) H5Sselect_none(mem);
  auto dxpl = collective_transfer();
  check(H5Dwrite(set, mem_type, mem, space, dxpl, data), "write frame rows");
}

// Collective write of element `index` of a 1D series, the value given by rank 0.
template <typename T>
void write_element(hid_t set, hid_t mem_type, hsize_t index, T value, bool root) {
  auto space = check(H5Dget_space(set), "dataspace", H5Sclose);
  const hsize_t one = 1;
  if (root)
    H5Sselect_hyperslab(space, H5S_SELECT_SET, &index, nullptr, &one, nullptr);
  else
    H5Sselect_none(space);
  auto mem = check(H5Screate_simple(1, &one, nullptr), "dataspace", H5Sclose);
  if (!root) H5Sselect_none(mem);
  auto dxpl = collective_transfer();
  check(H5Dwrite(set, mem_type, mem, space, dxpl, &value), "write series element");
}

// /observables/<name>/{step,time,value}, the same arrays on every rank (H5S_ALL writes).
template <typename T>
void write_observable(hid_t file, const std::string& name, const std::vector<std::int64_t>& step,
                      const std::vector<double>& time, const std::vector<T>& value) {
  const hsize_t n = step.size();
  h5::Handle g = h5::create_group(file, "/observables/" + name);
  auto put_int = [&](const char* dataset, const std::vector<std::int64_t>& v) {
    auto space = check(H5Screate_simple(1, &n, nullptr), "dataspace", H5Sclose);
    auto set = check(H5Dcreate2(g, dataset, H5T_STD_I64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "create", H5Dclose);
    check(H5Dwrite(set, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), "write observable");
  };
  put_int("step", step);
  h5::write(g, "time", {n}, time.data());
  if constexpr (std::is_same_v<T, double>)
    h5::write(g, "value", {n}, value.data());
  else
    put_int("value", value);
}

std::string xdmf_name(const std::string& path) {
  std::filesystem::path p(path);
  return (p.parent_path() / p.stem()).string() + ".xmf";
}

// What the XDMF companion describes of the frames.
struct XdmfLayout {
  std::size_t atoms = 0, bonds = 0;
  int precision = 4;  // bytes per float of the position and the fields
  std::vector<FrameField> fields;
};

// One frame's slab of a [frames][rows][cols] (cols 0: [frames][rows]) dataset, or of its column
// `column` (a [rows] slab) if column >= 0.
std::string frame_slab(const std::string& h5, const std::string& dataset, std::size_t frames, std::size_t f,
                       std::size_t rows, std::size_t cols, int column, const char* type, int precision) {
  const std::string all = cols ? fmt::format("{} {} {}", frames, rows, cols) : fmt::format("{} {}", frames, rows);
  std::string dims, select;
  if (cols == 0) {
    dims = fmt::format("{}", rows);
    select = fmt::format("{} 0 1 1 1 {}", f, rows);
  } else if (column < 0) {
    dims = fmt::format("{} {}", rows, cols);
    select = fmt::format("{} 0 0 1 1 1 1 {} {}", f, rows, cols);
  } else {
    dims = fmt::format("{}", rows);
    select = fmt::format("{} 0 {} 1 1 1 1 {} 1", f, column, rows);
  }
  return fmt::format(
      "      <DataItem ItemType=\"HyperSlab\" Dimensions=\"{}\">\n"
      "       <DataItem Dimensions=\"{} {}\" Format=\"XML\">{}</DataItem>\n"
      "       <DataItem Dimensions=\"{}\" NumberType=\"{}\" Precision=\"{}\" Format=\"HDF\">{}:{}</DataItem>\n"
      "      </DataItem>\n",
      dims, 3, cols ? 3 : 2, select, all, type, precision, h5, dataset);
}

// The point data of one frame: velocity (vector), kinetic_energy, stress_xx, stress_yy, stress_xy.
std::string xdmf_fields(const std::string& h5, const XdmfLayout& layout, std::size_t frames, std::size_t f) {
  std::string xml;
  auto attribute = [&](const std::string& name, const char* kind, const std::string& slab) {
    xml += fmt::format("     <Attribute Name=\"{}\" Center=\"Node\" AttributeType=\"{}\">\n{}     </Attribute>\n", name,
                       kind, slab);
  };
  for (FrameField field : layout.fields) {
    const std::string dataset = field_group(field) + "/value";
    const std::size_t cols = field == FrameField::kinetic_energy ? 0 : field_columns(field);
    if (field == FrameField::stress) {
      for (int c = 0; c < 3; ++c)
        attribute(fmt::format("stress_{}", std::array{"xx", "yy", "xy"}[c]), "Scalar",
                  frame_slab(h5, dataset, frames, f, layout.atoms, cols, c, "Float", layout.precision));
    } else {
      attribute(frame_field_names()[static_cast<int>(field)], cols ? "Vector" : "Scalar",
                frame_slab(h5, dataset, frames, f, layout.atoms, cols, -1, "Float", layout.precision));
    }
  }
  return xml;
}

// Each frame: the atoms (polyvertex, with the fields as point data) and the bonds (one fixed
// polyline topology over the frame's positions, with the frame's `broken` flags as cell data).
void write_xdmf(const std::string& path, const XdmfLayout& layout, const std::vector<double>& times) {
  const std::string h5 = std::filesystem::path(path).filename().string();
  const std::size_t frames = times.size();
  std::string xml = "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n"
                    "  <Grid Name=\"fracture\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  // The whole bond list as a hyperslab: a plain DataItem makes ParaView's XDMF reader try (and
  // fail, with an error line) to cache the grid as static.
  const std::string bonds = fmt::format(
      "      <DataItem ItemType=\"HyperSlab\" Dimensions=\"{0} 2\">\n"
      "       <DataItem Dimensions=\"3 2\" Format=\"XML\">0 0 1 1 {0} 2</DataItem>\n"
      "       <DataItem Dimensions=\"{0} 2\" NumberType=\"Int\" Precision=\"4\" Format=\"HDF\">{1}:{2}</DataItem>\n"
      "      </DataItem>\n", layout.bonds, h5, kBonds);
  for (std::size_t f = 0; f < frames; ++f) {
    const std::string geometry =
        "     <Geometry GeometryType=\"XY\">\n" +
        frame_slab(h5, std::string(kPosition) + "/value", frames, f, layout.atoms, 2, -1, "Float", layout.precision) +
        "     </Geometry>\n";
    xml += fmt::format("   <Grid Name=\"frame {}\" GridType=\"Collection\" CollectionType=\"Spatial\">\n"
                       "    <Time Value=\"{:.17g}\"/>\n", f, times[f]);
    xml += fmt::format("    <Grid Name=\"atoms\" GridType=\"Uniform\">\n"
                       "     <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"{}\"/>\n{}{}    </Grid>\n",
                       layout.atoms, geometry, xdmf_fields(h5, layout, frames, f));
    xml += fmt::format("    <Grid Name=\"bonds\" GridType=\"Uniform\">\n"
                       "     <Topology TopologyType=\"Polyline\" NodesPerElement=\"2\" NumberOfElements=\"{}\">\n{}"
                       "     </Topology>\n{}"
                       "     <Attribute Name=\"broken\" Center=\"Cell\" AttributeType=\"Scalar\">\n{}     </Attribute>\n"
                       "    </Grid>\n   </Grid>\n",
                       layout.bonds, bonds, geometry,
                       frame_slab(h5, std::string(kBroken) + "/value", frames, f, layout.bonds, 0, -1, "Int", 1));
  }
  xml += "  </Grid>\n </Domain>\n</Xdmf>\n";
  write_text_atomically(xdmf_name(path), [&](std::FILE* file) { fmt::print(file, "{}", xml); });
}

}  // namespace

void ObservableSeries::add(const Observables& o) {
  step.push_back(o.step);
  time.push_back(o.time);
  kinetic.push_back(o.kinetic);
  potential.push_back(o.potential);
  dissipated.push_back(o.dissipated);
  removed_at_breaks.push_back(o.removed_at_breaks);
  total.push_back(o.total());
  broken_bonds.push_back(o.broken_bonds);
  tip_x.push_back(o.tip_x);
}

void ObservableSeries::truncate(std::size_t n) {
  for (auto* v : {&step, &broken_bonds}) v->resize(std::min(v->size(), n));
  for (auto* v : {&time, &kinetic, &potential, &dissipated, &removed_at_breaks, &total, &tip_x}) v->resize(std::min(v->size(), n));
}

namespace {

// Why a restart with `wanted` cannot continue the frames of `path` (a restart keeps the fields of
// the run it continues), if it cannot. Serial, read-only.
std::optional<std::string> frame_fields_mismatch(const std::string& path, const std::vector<FrameField>& wanted) {
  h5::Handle file = h5::open_file(path);
  for (FrameField field : kAllFields) {
    const bool stored = h5::exists(file, field_group(field) + "/value");
    if (stored != (std::find(wanted.begin(), wanted.end(), field) != wanted.end()))
      return fmt::format("frame_fields: the interrupted run {} {} '{}'; a restart keeps its frame fields", path,
                         stored ? "stores" : "does not store", frame_field_names()[static_cast<int>(field)]);
  }
  return std::nullopt;
}

}  // namespace

const std::vector<std::string>& frame_field_names() {
  static const std::vector<std::string> names{"velocity", "stress", "kinetic_energy"};
  return names;
}

RunFile::RunFile(const std::string& path, MPI_Comm comm, const Network& net, const Parameters& parameters,
                 bool restart, hsize_t frames, const FrameOptions& options)
    : path_(path), comm_(comm), net_(net), options_(options) {
  h5::quiet_errors();
  const std::string partial = partial_name(path);
  h5::CollectiveScope scope(comm, partial);
  h5::reserve_space(frame_bytes(), restart ? "reopen the run file" : "create the run file");
  auto fapl = check(H5Pcreate(H5P_FILE_ACCESS), "property list", H5Pclose);
  H5Pset_fapl_mpio(fapl, comm, MPI_INFO_NULL);
  H5Pset_libver_bounds(fapl, H5F_LIBVER_V18, H5F_LIBVER_LATEST);
  if (std::find(options.fields.begin(), options.fields.end(), FrameField::stress) != options.fields.end())
    angles_ = derive_angles(net);
  if (restart) {
    std::optional<std::string> error;
    if (is_root(comm)) {
      const bool finished = !std::filesystem::exists(partial) && std::filesystem::exists(path);
      if (!finished && !std::filesystem::exists(partial))
        error = fmt::format("{}: --restart needs the run file of the interrupted run ({} or {})", path, partial, path);
      else
        error = frame_fields_mismatch(finished ? path : partial, options.fields);
      if (finished && !error) std::filesystem::rename(path, partial);  // continue a finished run
    }
    raise_if_any(comm, error);
    file_ = H5Fopen(partial.c_str(), H5F_ACC_RDWR, fapl);
    int bad = file_ < 0 || !h5::exists(file_, std::string(kPosition) + "/value");
    MPI_Allreduce(MPI_IN_PLACE, &bad, 1, MPI_INT, MPI_MAX, comm);
    if (bad) throw InputError(fmt::format("{}: cannot reopen the interrupted run file for --restart", partial));
    frames_ = frames;
    // A finished run being continued: its observables are rewritten from the checkpoint's series.
    // So are its break history and reference network (and a moving window's history).
    for (const char* old : {"/observables", kReference, kBreakTime, kSeed, "/window"})
      if (h5::exists(file_, old)) check(H5Ldelete(file_, old, H5P_DEFAULT), std::string("drop the old ") + old);
    auto steps = h5::read_integers(file_, std::string(kPosition) + "/step", partial);
    auto times = h5::read_doubles(file_, std::string(kPosition) + "/time", partial);
    if (steps.size() < frames)
      throw InputError(fmt::format("{}: holds {} frames, the checkpoint expects {}", partial, steps.size(), frames));
    frame_step_.assign(steps.begin(), steps.begin() + frames);
    frame_time_.assign(times.begin(), times.begin() + frames);
    std::vector<std::string> series{std::string(kPosition) + "/value", std::string(kPosition) + "/step",
                                    std::string(kPosition) + "/time", std::string(kBroken) + "/value"};
    for (FrameField field : options.fields) series.push_back(field_group(field) + "/value");
    for (const std::string& name : series) extend(file_, name, frames);
    auto set = check(H5Dopen2(file_, (std::string(kPosition) + "/value").c_str(), H5P_DEFAULT), "open the positions", H5Dclose);
    auto type = check(H5Dget_type(set), "datatype", H5Tclose);
    options_.double_precision = H5Tget_size(type) == 8;
    write_parameters(file_, parameters);  // this run's keys (steps, intervals), not the interrupted run's
    return;
  }
  file_ = H5Fcreate(partial.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  int bad = file_ < 0;
  MPI_Allreduce(MPI_IN_PLACE, &bad, 1, MPI_INT, MPI_MAX, comm);
  if (bad) throw InputError(fmt::format("{}: cannot create the run file", partial));
  write_h5md_header(file_);
  {
    h5::Handle group = h5::create_group(file_, kNetwork);
    write_box(group, net.box);
    h5::write(group, "grip", {net.atom_count()}, reinterpret_cast<const std::int8_t*>(net.grip.data()));
  }
  const hid_t real = options.double_precision ? H5T_IEEE_F64LE : H5T_IEEE_F32LE;
  create_series(file_, std::string(kPosition) + "/value", real, {net.atom_count(), 2}, options.compression);
  create_series(file_, std::string(kPosition) + "/step", H5T_STD_I64LE, {});
  create_series(file_, std::string(kPosition) + "/time", H5T_IEEE_F64LE, {});
  write_bonds(file_, net);
  create_element(file_, kBroken, H5T_STD_I8LE, {net.bond_count()}, options.compression);
  {
    h5::Handle g = h5::open_group(file_, kBroken, partial);
    h5::write_reference_attribute(g, "particles_group", file_, kNetwork);
  }
  for (FrameField field : options.fields) {
    const hsize_t cols = field_columns(field);
    std::vector<hsize_t> rest{net.atom_count()};
    if (cols > 1) rest.push_back(cols);
    create_element(file_, field_group(field), real, rest, options.compression);
    if (field == FrameField::stress) {
      h5::Handle g = h5::open_group(file_, field_group(field), partial);
      h5::write_attribute(g, "components", std::vector<std::string>{"xx", "yy", "xy"});
      h5::write_attribute(g, "atomic_area", atomic_area(net));
    }
  }
  write_parameters(file_, parameters);
}

RunFile::~RunFile() {
  if (file_ >= 0) H5Fclose(file_);  // an unfinished run keeps only its .partial file
}

void RunFile::write_values(const std::string& group, const std::vector<std::int32_t>& rows,
                           const std::vector<double>& values, hsize_t cols) {
  auto set = extend(file_, group + "/value", frames_ + 1);
  if (options_.double_precision) {
    write_rows(set, frames_, rows, values.data(), cols);
  } else {
    const std::vector<float> single(values.begin(), values.end());
    write_rows(set, frames_, rows, single.data(), cols);
  }
}

// The fields come from the gathered state: a frame is rare next to the steps between frames, so
// the MD loop and its kernel stay as they are.
void RunFile::write_fields(const Dynamics& dyn, const std::vector<std::int32_t>& rows) {
  const GlobalState state = dyn.gather_state();
  std::vector<std::array<double, 3>> sigma;
  if (std::find(options_.fields.begin(), options_.fields.end(), FrameField::stress) != options_.fields.end()) {
    net_.position = state.position;
    sigma = atom_stresses(net_, angles_, options_.model, state.broken);
  }
  for (FrameField field : options_.fields) {
    std::vector<double> values;
    for (const std::int32_t i : rows) {
      const Vec2 v = state.velocity[i];
      switch (field) {
        case FrameField::velocity: values.insert(values.end(), {v.x, v.y}); break;
        case FrameField::kinetic_energy: values.push_back(0.5 * options_.model.mass * dot(v, v)); break;
        case FrameField::stress: values.insert(values.end(), sigma[i].begin(), sigma[i].end()); break;
      }
    }
    write_values(field_group(field), rows, values, field_columns(field));
  }
}

std::uintmax_t RunFile::frame_bytes() const {
  const std::uintmax_t value = options_.double_precision ? 8 : 4;
  std::uintmax_t columns = 2;
  for (FrameField field : options_.fields) columns += field_columns(field);
  return value * columns * net_.atom_count() + net_.bond_count() + 16;
}

void RunFile::write_frame(const Dynamics& dyn) {
  h5::CollectiveScope scope(comm_, partial_name(path_));
  h5::reserve_space(frame_bytes(), fmt::format("write frame {}", frames_));
  const hsize_t f = frames_;
  const bool root = is_root(comm_);
  std::vector<std::int32_t> rows;
  std::vector<double> xy;
  dyn.owned_positions(rows, xy);
  write_values(kPosition, rows, xy, 2);
  write_element(extend(file_, std::string(kPosition) + "/step", f + 1), H5T_NATIVE_INT64, f, dyn.step_count(), root);
  write_element(extend(file_, std::string(kPosition) + "/time", f + 1), H5T_NATIVE_DOUBLE, f, dyn.time(), root);
  if (!options_.fields.empty()) write_fields(dyn, rows);
  std::vector<std::int32_t> bonds;
  std::vector<std::int8_t> flags;
  dyn.counted_broken(bonds, flags);
  write_rows(extend(file_, std::string(kBroken) + "/value", f + 1), f, bonds, flags.data(), 1);
  frame_step_.push_back(dyn.step_count());
  frame_time_.push_back(dyn.time());
  frames_ = f + 1;
}

void RunFile::flush() {
  h5::CollectiveScope scope(comm_, partial_name(path_));
  h5::reserve_space(0, "flush the run file");
  check(H5Fflush(file_, H5F_SCOPE_GLOBAL), "write the run file (flushing it failed)");
}

std::vector<double> break_times(const std::vector<std::int64_t>& break_step, double dt) {
  std::vector<double> t(break_step.size());
  for (std::size_t b = 0; b < t.size(); ++b)
    t[b] = break_step[b] < 0 ? std::numeric_limits<double>::infinity() : static_cast<double>(break_step[b]) * dt;
  return t;
}

void RunFile::finish(const ObservableSeries& s, const BreakHistory& breaks) {
  std::optional<h5::CollectiveScope> scope(std::in_place, comm_, partial_name(path_));
  h5::reserve_space(frame_bytes() + 8 * (net_.bond_count() + 16 * s.size()), "write the observables and break history");
  write_observable(file_, "total_energy", s.step, s.time, s.total);
  write_observable(file_, "kinetic_energy", s.step, s.time, s.kinetic);
  write_observable(file_, "potential_energy", s.step, s.time, s.potential);
  write_observable(file_, "dissipated_energy", s.step, s.time, s.dissipated);
  write_observable(file_, "removed_at_breaks_energy", s.step, s.time, s.removed_at_breaks);
  write_observable(file_, "broken_bonds", s.step, s.time, s.broken_bonds);
  write_observable(file_, "crack_tip_x", s.step, s.time, s.tip_x);
  if (const CrackReport* c = breaks.crack) {
    std::vector<std::int64_t> step;
    std::vector<double> time, x, y;
    for (const TipPoint& p : c->tip) {
      step.push_back(std::llround(p.t / breaks.dt));
      time.push_back(p.t), x.push_back(p.x), y.push_back(p.y);
    }
    write_observable(file_, "main_crack_tip_x", step, time, x);
    write_observable(file_, "main_crack_tip_y", step, time, y);
    step.clear();
    for (double t : c->time) step.push_back(std::llround(t / breaks.dt));
    write_observable(file_, "fracture_length", step, c->time, c->length);
    write_observable(file_, "fracture_length_rate", step, c->time, c->length_rate);
    h5::Handle g = h5::open_group(file_, "/observables/fracture_length_rate", path_);
    h5::write_attribute(g, "smoothing_time", c->smoothing_time);
  }
  if (const ResistanceHistory* r = breaks.resistance) {
    std::vector<std::int64_t> step;
    for (double t : r->time) step.push_back(std::llround(t / breaks.dt));
    write_observable(file_, "resistance", step, r->time, r->resistance);
    h5::Handle g = h5::open_group(file_, "/observables/resistance", path_);
    h5::write_attribute(g, "intact_resistance", r->intact_resistance);
    h5::write_attribute(g, "grid_nx", std::int64_t{r->grid.nx});
    h5::write_attribute(g, "grid_ny", std::int64_t{r->grid.ny});
    h5::write_attribute(g, "grid_spacing", r->grid.spacing);
  }
  // (every rank passes the same arrays, as for the observables)
  write_particles(file_, breaks.reference, kReference);
  {
    h5::Handle conn = h5::open_group(file_, "/connectivity", path_);
    h5::write(conn, "break_time", {breaks.break_time.size()}, breaks.break_time.data());
    h5::write(conn, "seed", {breaks.seed.size()}, reinterpret_cast<const std::int8_t*>(breaks.seed.data()));
  }
  if (const UnrolledHistory* w = breaks.window) {
    h5::Handle group = h5::create_group(file_, "/window");
    write_particles(file_, w->reference, "/window/reference");
    h5::write(group, "bonds", {w->reference.bond_count(), 2}, w->reference.bonds.data()->data());
    h5::write(group, "break_time", {w->break_time.size()}, w->break_time.data());
    h5::write(group, "seed", {w->seed.size()}, reinterpret_cast<const std::int8_t*>(w->seed.data()));
  }
  check(H5Fclose(std::exchange(file_, H5I_INVALID_HID)), "write the run file (closing it failed)");
  scope.reset();
  std::optional<std::string> error;
  if (is_root(comm_)) {
    try {
      commit_temporary(partial_name(path_), path_);
      write_xdmf(path_, {net_.atom_count(), net_.bond_count(), options_.double_precision ? 8 : 4, options_.fields},
                 frame_time_);
    } catch (const InputError& e) {
      error = e.what();
    }
  }
  raise_if_any(comm_, error);
}

std::string checkpoint_name(const std::string& run_path, int which) { return fmt::format("{}.ckpt{}", run_path, which); }

namespace {

// /checkpoint/window: the shift count, the exchanged energy and momentum, the retired bonds
// (bond, generation, break step per row; doubles, exact below 2^53).
void write_window_state(hid_t checkpoint, const WindowState& w) {
  h5::Handle g = h5::create_group(checkpoint, "window");
  h5::write_attribute(g, "shifts", w.shifts);
  const double exchanged[3] = {w.exchanged_energy, w.exchanged_momentum_x, w.exchanged_momentum_y};
  h5::write(g, "exchanged", {3}, exchanged);
  std::vector<double> rows;
  for (const RetiredBond& r : w.retired)
    rows.insert(rows.end(), {double(r.bond), double(r.generation), double(r.break_step)});
  h5::write(g, "retired", {w.retired.size(), 3}, rows.data());
}

WindowState read_window_state(hid_t checkpoint, const std::string& path) {
  WindowState w;
  if (!h5::exists(checkpoint, "window")) return w;
  h5::Handle g = h5::open_group(checkpoint, "window", path);
  for (const auto& [key, v] : h5::read_attributes(g))
    if (key == "shifts") w.shifts = v.integer;
  const auto exchanged = h5::read_doubles(g, "exchanged", path);
  const auto rows = h5::read_doubles(g, "retired", path);
  if (exchanged.size() != 3 || rows.size() % 3 != 0)
    throw InputError(fmt::format("{}: /checkpoint/window needs 3 exchanged values and rows of 3 retired values", path));
  w.exchanged_energy = exchanged[0], w.exchanged_momentum_x = exchanged[1], w.exchanged_momentum_y = exchanged[2];
  for (std::size_t k = 0; k < rows.size(); k += 3)
    w.retired.push_back({static_cast<std::int32_t>(rows[k]), static_cast<std::int32_t>(rows[k + 1]),
                         static_cast<std::int64_t>(rows[k + 2])});
  return w;
}

}  // namespace

void write_checkpoint(const std::string& path, const Checkpoint& c) {
  write_atomically(path, [&](hid_t file) {
    const hsize_t n = c.state.position.size(), m = c.state.broken.size(), k = c.series.size();
    h5::Handle g = h5::create_group(file, "/checkpoint");
    h5::write_attribute(g, "step", c.state.step);
    h5::write_attribute(g, "frames", static_cast<std::int64_t>(c.frames));
    h5::write_attribute(g, "work_includes_step", static_cast<std::int64_t>(c.state.work_includes_step));
    h5::write_attribute(g, "fingerprint", c.fingerprint);
    h5::write(g, "position", {n, 2}, &c.state.position.data()->x);
    h5::write(g, "velocity", {n, 2}, &c.state.velocity.data()->x);
    h5::write(g, "reference", {n, 2}, &c.reference.data()->x);
    h5::write(g, "dashpot_work", {n}, c.state.dashpot_work.data());
    h5::write(g, "removed_energy", {n}, c.state.removed_energy.data());
    const auto before = c.state.work_before_step.digits();
    h5::write(g, "work_before_step", {before.size()}, before.data());
    h5::write(g, "broken", {m}, reinterpret_cast<const std::int8_t*>(c.state.broken.data()));
    const std::vector<double> break_step(c.state.break_step.begin(), c.state.break_step.end());  // exact below 2^53
    h5::write(g, "break_step", {m}, break_step.data());
    h5::Handle s = h5::create_group(g, "series");
    std::vector<double> step(c.series.step.begin(), c.series.step.end()), broken(c.series.broken_bonds.begin(), c.series.broken_bonds.end());
    h5::write(s, "step", {k}, step.data());
    h5::write(s, "broken_bonds", {k}, broken.data());
    h5::write(s, "time", {k}, c.series.time.data());
    h5::write(s, "kinetic", {k}, c.series.kinetic.data());
    h5::write(s, "potential", {k}, c.series.potential.data());
    h5::write(s, "dissipated", {k}, c.series.dissipated.data());
    h5::write(s, "removed_at_breaks", {k}, c.series.removed_at_breaks.data());
    h5::write(s, "total", {k}, c.series.total.data());
    h5::write(s, "tip_x", {k}, c.series.tip_x.data());
    write_window_state(g, c.window);
  });
}

Checkpoint read_checkpoint(const std::string& path) {
  h5::Handle file = h5::open_file(path);
  h5::Handle g = h5::open_group(file, "/checkpoint", path);
  Checkpoint c;
  for (const auto& [key, v] : h5::read_attributes(g)) {
    if (key == "step") c.state.step = v.integer;
    if (key == "frames") c.frames = static_cast<hsize_t>(v.integer);
    if (key == "work_includes_step") c.state.work_includes_step = v.integer != 0;
    if (key == "fingerprint") c.fingerprint = v.text;
  }
  auto vecs = [&](const char* name) {
    const auto flat = h5::read_doubles(g, name, path);
    std::vector<Vec2> out(flat.size() / 2);
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = {flat[2 * i], flat[2 * i + 1]};
    return out;
  };
  c.state.position = vecs("position");
  c.state.velocity = vecs("velocity");
  c.reference = vecs("reference");
  c.state.dashpot_work = h5::read_doubles(g, "dashpot_work", path);
  c.state.removed_energy = h5::read_doubles(g, "removed_energy", path);
  const auto before = h5::read_doubles(g, "work_before_step", path);
  if (before.size() != ExactSum::kDigits)
    throw InputError(fmt::format("{}: /checkpoint/work_before_step needs {} values", path, ExactSum::kDigits));
  c.state.work_before_step = ExactSum::from_digits(before);
  if (c.state.dashpot_work.size() != c.state.position.size() || c.state.removed_energy.size() != c.state.position.size())
    throw InputError(fmt::format("{}: /checkpoint/dashpot_work and removed_energy need one value per atom", path));
  for (auto b : h5::read_integers(g, "broken", path)) c.state.broken.push_back(static_cast<std::uint8_t>(b));
  for (auto s : h5::read_doubles(g, "break_step", path)) c.state.break_step.push_back(static_cast<std::int64_t>(s));
  if (c.state.break_step.size() != c.state.broken.size())
    throw InputError(fmt::format("{}: /checkpoint/break_step does not match /checkpoint/broken", path));
  h5::Handle s = h5::open_group(g, "series", path);
  for (auto v : h5::read_doubles(s, "step", path)) c.series.step.push_back(static_cast<std::int64_t>(v));
  for (auto v : h5::read_doubles(s, "broken_bonds", path)) c.series.broken_bonds.push_back(static_cast<std::int64_t>(v));
  c.series.time = h5::read_doubles(s, "time", path);
  c.series.kinetic = h5::read_doubles(s, "kinetic", path);
  c.series.potential = h5::read_doubles(s, "potential", path);
  c.series.dissipated = h5::read_doubles(s, "dissipated", path);
  c.series.removed_at_breaks = h5::read_doubles(s, "removed_at_breaks", path);
  c.series.total = h5::read_doubles(s, "total", path);
  c.series.tip_x = h5::read_doubles(s, "tip_x", path);
  c.window = read_window_state(g, path);
  return c;
}

Checkpoint read_latest_checkpoint(const std::string& run_path) {
  std::optional<Checkpoint> best;
  for (int which = 0; which < 2; ++which) {
    const std::string name = checkpoint_name(run_path, which);
    if (!std::filesystem::exists(name)) continue;
    try {
      Checkpoint c = read_checkpoint(name);
      if (!best || c.state.step > best->state.step) best = std::move(c);
    } catch (const InputError&) {
      // a damaged checkpoint: the other one may still serve
    }
  }
  if (!best)
    throw InputError(fmt::format("{}: --restart found no readable checkpoint ({} or {})", run_path,
                                 checkpoint_name(run_path, 0), checkpoint_name(run_path, 1)));
  return std::move(*best);
}

RunRecord read_run_record(const std::string& path) {
  h5::Handle file = h5::open_file(path);
  for (const char* needed : {"/particles/reference/position", "/connectivity/break_time", "/connectivity/seed",
                             "/particles/network/position/time", "/parameters"})
    if (!h5::exists(file, needed))
      throw InputError(fmt::format("{}: no {}: not the run file of a finished crnfrac fracture run", path, needed));
  RunRecord r;
  const bool window = h5::exists(file, "/window/break_time");
  const std::string history = window ? "/window" : "/connectivity";
  r.reference = window ? read_network(file, path, "/window/reference", "/window/bonds")
                       : read_network(file, path, "/particles/reference");
  r.parameters = read_parameters(file, path);
  r.break_time = h5::read_doubles(file, history + "/break_time", path);
  for (auto s : h5::read_integers(file, history + "/seed", path)) r.seed.push_back(static_cast<std::uint8_t>(s != 0));
  if (r.break_time.size() != r.reference.bond_count() || r.seed.size() != r.reference.bond_count())
    throw InputError(fmt::format("{}: {} break times and {} seed flags for {} bonds", path, r.break_time.size(),
                                 r.seed.size(), r.reference.bond_count()));
  const auto times = h5::read_doubles(file, "/particles/network/position/time", path);
  if (times.empty()) throw InputError(fmt::format("{}: no frames", path));
  r.t_end = times.back();
  if (h5::exists(file, "/observables/resistance")) {
    r.resistance_time = h5::read_doubles(file, "/observables/resistance/time", path);
    r.resistance = h5::read_doubles(file, "/observables/resistance/value", path);
    h5::Handle g = h5::open_group(file, "/observables/resistance", path);
    double spacing = NAN, nx = NAN;
    for (const auto& [name, value] : h5::read_attributes(g)) {
      const double number = value.kind == h5::AttributeValue::Kind::integer ? static_cast<double>(value.integer) : value.real;
      if (name == "intact_resistance") r.intact_resistance = number;
      if (name == "grid_spacing") spacing = number;
      if (name == "grid_nx") nx = number;
    }
    r.layer_width = spacing * (nx - 1);
    if (!(r.intact_resistance > 0) || !(r.layer_width > 0) || r.resistance.size() != r.resistance_time.size())
      throw InputError(fmt::format("{}: /observables/resistance lacks its grid attributes or has mismatched series", path));
  }
  return r;
}

bool is_run_file(const std::string& path) { return is_run_file(h5::open_file(path).get()); }

namespace {

// Frame `frame` of the [frames][rows][cols] (or [frames][rows]) dataset `name`, as doubles.
std::vector<double> read_frame_rows(hid_t file, const std::string& name, hsize_t frame, const std::string& path) {
  auto set = h5::Handle(H5Dopen2(file, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (set.get() < 0) throw InputError(fmt::format("{}: cannot read {}", path, name));
  auto space = check(H5Dget_space(set), "dataspace", H5Sclose);
  std::vector<hsize_t> dims(static_cast<std::size_t>(H5Sget_simple_extent_ndims(space)));
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  if (dims.size() < 2 || frame >= dims[0]) throw InputError(fmt::format("{}: {} has no frame {}", path, name, frame));
  std::vector<hsize_t> start(dims.size(), 0), count = dims;
  start[0] = frame;
  count[0] = 1;
  check(H5Sselect_hyperslab(space, H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr), "select a frame");
  hsize_t n = 1;
  for (std::size_t k = 1; k < dims.size(); ++k) n *= dims[k];
  auto mem = check(H5Screate_simple(1, &n, nullptr), "dataspace", H5Sclose);
  std::vector<double> out(n);
  if (H5Dread(set, H5T_NATIVE_DOUBLE, mem, space, H5P_DEFAULT, out.data()) < 0)
    throw InputError(fmt::format("{}: cannot read frame {} of {}", path, frame, name));
  return out;
}

std::vector<Vec2> as_vectors(const std::vector<double>& flat) {
  std::vector<Vec2> out(flat.size() / 2);
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = {flat[2 * i], flat[2 * i + 1]};
  return out;
}

}  // namespace

hsize_t run_frame_count(const std::string& path) {
  h5::Handle file = h5::open_file(path);
  if (!h5::exists(file, std::string(kPosition) + "/time"))
    throw InputError(fmt::format("{}: no {}/time: not a crnfrac run file", path, kPosition));
  return h5::read_doubles(file, std::string(kPosition) + "/time", path).size();
}

RunFrame read_run_frame(const std::string& path, hsize_t frame) {
  const hsize_t frames = run_frame_count(path);
  if (frame >= frames) throw InputError(fmt::format("--frame {}: {} holds frames 0..{}", frame, path, frames - 1));
  h5::Handle file = h5::open_file(path);
  RunFrame r;
  r.step = h5::read_integers(file, std::string(kPosition) + "/step", path).at(frame);
  r.time = h5::read_doubles(file, std::string(kPosition) + "/time", path).at(frame);
  const Network strip = read_network(file, path, kReference);  // the strip's box, grips and bonds
  r.box = strip.box;
  r.grip = strip.grip;
  r.position = as_vectors(read_frame_rows(file, std::string(kPosition) + "/value", frame, path));
  for (double b : read_frame_rows(file, std::string(kBroken) + "/value", frame, path)) r.broken.push_back(b != 0);
  if (r.position.size() != strip.atom_count() || r.broken.size() != strip.bond_count())
    throw InputError(fmt::format("{}: frame {} has {} atoms and {} bonds, the strip {} and {}", path, frame,
                                 r.position.size(), r.broken.size(), strip.atom_count(), strip.bond_count()));
  auto field = [&](FrameField f) {
    const std::string name = field_group(f) + "/value";
    return h5::exists(file, name) ? read_frame_rows(file, name, frame, path) : std::vector<double>{};
  };
  r.velocity = as_vectors(field(FrameField::velocity));
  r.kinetic_energy = field(FrameField::kinetic_energy);
  const auto sigma = field(FrameField::stress);
  for (std::size_t i = 0; i + 2 < sigma.size(); i += 3) r.stress.push_back({sigma[i], sigma[i + 1], sigma[i + 2]});
  return r;
}

}  // namespace crnfrac
