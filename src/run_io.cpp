#include "crnfrac/run_io.hpp"

#include <fmt/format.h>

#include <cstdio>
#include <filesystem>
#include <limits>
#include <optional>
#include <utility>
#include <stdexcept>
#include <type_traits>

#include "crnfrac/error.hpp"
#include "crnfrac/parallel.hpp"

namespace crnfrac {

namespace {

constexpr const char* kPosition = "/particles/network/position";
constexpr const char* kBroken = "/connectivity/broken";
constexpr const char* kIntactBonds = "/connectivity/intact_bonds";
constexpr const char* kReference = "/particles/reference";
constexpr const char* kBreakTime = "/connectivity/break_time";
constexpr const char* kSeed = "/connectivity/seed";

// Every rank makes the same calls on the run file, inside the RunFile's h5::CollectiveScope: a
// failure on one rank (a full disk) raises InputError on all, before the next collective call.
void check(herr_t status, const std::string& what) { h5::agree(status >= 0, what); }

h5::Handle check(hid_t id, const std::string& what, herr_t (*close)(hid_t)) {
  h5::agree(id >= 0, what);
  return {id, close};
}

// An extendible dataset [0][rest...] chunked one frame at a time.
void create_series(hid_t file, const std::string& name, hid_t type, std::vector<hsize_t> rest) {
  std::vector<hsize_t> dims{0}, maxdims{H5S_UNLIMITED}, chunk{rest.empty() ? hsize_t{256} : hsize_t{1}};
  for (auto r : rest) {
    dims.push_back(r);
    maxdims.push_back(r);
    chunk.push_back(std::max<hsize_t>(1, std::min<hsize_t>(r, 1 << 16)));
  }
  auto space = check(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), maxdims.data()), "dataspace", H5Sclose);
  auto dcpl = check(H5Pcreate(H5P_DATASET_CREATE), "property list", H5Pclose);
  H5Pset_chunk(dcpl, static_cast<int>(chunk.size()), chunk.data());
  H5Pset_fill_time(dcpl, H5D_FILL_TIME_NEVER);  // every row is written: filling first only costs I/O
  auto lcpl = check(H5Pcreate(H5P_LINK_CREATE), "property list", H5Pclose);
  H5Pset_create_intermediate_group(lcpl, 1);
  check(H5Dcreate2(file, name.c_str(), type, space, lcpl, dcpl, H5P_DEFAULT), "create " + name, H5Dclose);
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
template <typename T>
void write_rows(hid_t set, hid_t mem_type, hsize_t frame, const std::vector<std::int32_t>& rows, const T* data,
                hsize_t cols) {
  auto space = check(H5Dget_space(set), "dataspace", H5Sclose);
  H5Sselect_none(space);
  for (std::size_t k = 0; k < rows.size();) {
    std::size_t e = k + 1;
    while (e < rows.size() && rows[e] == rows[e - 1] + 1) ++e;
    const hsize_t start[3] = {frame, static_cast<hsize_t>(rows[k]), 0};
    const hsize_t count[3] = {1, e - k, cols};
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

void write_xdmf(const std::string& path, std::size_t atoms, std::size_t bonds, const std::vector<double>& times) {
  const std::string h5 = std::filesystem::path(path).filename().string();
  const std::size_t frames = times.size();
  std::string xml = "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n"
                    "  <Grid Name=\"fracture\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  auto slab = [&](const std::string& dataset, std::size_t f, std::size_t rows, std::size_t cols, const char* type,
                  int precision) {
    const std::string dims = cols ? fmt::format("{} {}", rows, cols) : fmt::format("{}", rows);
    const std::string all = cols ? fmt::format("{} {} {}", frames, rows, cols) : fmt::format("{} {}", frames, rows);
    const std::string sel = cols ? fmt::format("{} 0 0 1 1 1 1 {} {}", f, rows, cols) : fmt::format("{} 0 1 1 1 {}", f, rows);
    return fmt::format(
        "      <DataItem ItemType=\"HyperSlab\" Dimensions=\"{}\">\n"
        "       <DataItem Dimensions=\"3 {}\" Format=\"XML\">{}</DataItem>\n"
        "       <DataItem Dimensions=\"{}\" NumberType=\"{}\" Precision=\"{}\" Format=\"HDF\">{}:{}</DataItem>\n"
        "      </DataItem>\n",
        dims, cols ? 3 : 2, sel, all, type, precision, h5, dataset);
  };
  for (std::size_t f = 0; f < frames; ++f) {
    const std::string geometry = "     <Geometry GeometryType=\"XY\">\n" +
                                 slab(std::string(kPosition) + "/value", f, atoms, 2, "Float", 8) + "     </Geometry>\n";
    xml += fmt::format("   <Grid Name=\"frame {}\" GridType=\"Collection\" CollectionType=\"Spatial\">\n"
                       "    <Time Value=\"{:.17g}\"/>\n", f, times[f]);
    xml += fmt::format("    <Grid Name=\"atoms\" GridType=\"Uniform\">\n"
                       "     <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"{}\"/>\n{}    </Grid>\n",
                       atoms, geometry);
    xml += fmt::format("    <Grid Name=\"intact bonds\" GridType=\"Uniform\">\n"
                       "     <Topology TopologyType=\"Polyline\" NodesPerElement=\"2\" NumberOfElements=\"{}\">\n{}"
                       "     </Topology>\n{}"
                       "     <Attribute Name=\"broken\" Center=\"Cell\" AttributeType=\"Scalar\">\n{}     </Attribute>\n"
                       "    </Grid>\n   </Grid>\n",
                       bonds, slab(std::string(kIntactBonds) + "/value", f, bonds, 2, "Int", 4), geometry,
                       slab(std::string(kBroken) + "/value", f, bonds, 0, "Int", 1));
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

RunFile::RunFile(const std::string& path, MPI_Comm comm, const Network& net, const Parameters& parameters,
                 bool restart, hsize_t frames)
    : path_(path), comm_(comm), bonds_(net.bonds), atoms_(net.atom_count()) {
  h5::quiet_errors();
  const std::string partial = partial_name(path);
  h5::CollectiveScope scope(comm, partial);
  h5::reserve_space(frame_bytes(), restart ? "reopen the run file" : "create the run file");
  auto fapl = check(H5Pcreate(H5P_FILE_ACCESS), "property list", H5Pclose);
  H5Pset_fapl_mpio(fapl, comm, MPI_INFO_NULL);
  H5Pset_libver_bounds(fapl, H5F_LIBVER_V18, H5F_LIBVER_LATEST);
  if (restart) {
    std::optional<std::string> error;
    if (is_root(comm) && !std::filesystem::exists(partial)) {
      if (std::filesystem::exists(path))
        std::filesystem::rename(path, partial);  // continue a finished run
      else
        error = fmt::format("{}: --restart needs the run file of the interrupted run ({} or {})", path, partial, path);
    }
    raise_if_any(comm, error);
    file_ = H5Fopen(partial.c_str(), H5F_ACC_RDWR, fapl);
    int bad = file_ < 0 || !h5::exists(file_, std::string(kPosition) + "/value");
    MPI_Allreduce(MPI_IN_PLACE, &bad, 1, MPI_INT, MPI_MAX, comm);
    if (bad) throw InputError(fmt::format("{}: cannot reopen the interrupted run file for --restart", partial));
    frames_ = frames;
    // A finished run being continued: its observables are rewritten from the checkpoint's series.
    // So are its break history and reference network.
    for (const char* old : {"/observables", kReference, kBreakTime, kSeed})
      if (h5::exists(file_, old)) check(H5Ldelete(file_, old, H5P_DEFAULT), std::string("drop the old ") + old);
    auto steps = h5::read_integers(file_, std::string(kPosition) + "/step", partial);
    auto times = h5::read_doubles(file_, std::string(kPosition) + "/time", partial);
    if (steps.size() < frames)
      throw InputError(fmt::format("{}: holds {} frames, the checkpoint expects {}", partial, steps.size(), frames));
    frame_step_.assign(steps.begin(), steps.begin() + frames);
    frame_time_.assign(times.begin(), times.begin() + frames);
    for (const std::string& name : {std::string(kPosition) + "/value", std::string(kPosition) + "/step",
                                   std::string(kPosition) + "/time", std::string(kBroken) + "/value",
                                   std::string(kIntactBonds) + "/value"})
      extend(file_, name, frames);
    write_parameters(file_, parameters);  // this run's keys (steps, intervals), not the interrupted run's
    return;
  }
  file_ = H5Fcreate(partial.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  int bad = file_ < 0;
  MPI_Allreduce(MPI_IN_PLACE, &bad, 1, MPI_INT, MPI_MAX, comm);
  if (bad) throw InputError(fmt::format("{}: cannot create the run file", partial));
  write_h5md_header(file_);
  {
    h5::Handle group = h5::create_group(file_, "/particles/network");
    write_box(group, net.box);
    h5::write(group, "grip", {net.atom_count()}, reinterpret_cast<const std::int8_t*>(net.grip.data()));
  }
  create_series(file_, std::string(kPosition) + "/value", H5T_IEEE_F64LE, {net.atom_count(), 2});
  create_series(file_, std::string(kPosition) + "/step", H5T_STD_I64LE, {});
  create_series(file_, std::string(kPosition) + "/time", H5T_IEEE_F64LE, {});
  write_bonds(file_, net);
  create_series(file_, std::string(kBroken) + "/value", H5T_STD_I8LE, {net.bond_count()});
  create_series(file_, std::string(kIntactBonds) + "/value", H5T_STD_I32LE, {net.bond_count(), 2});
  for (const char* group : {kBroken, kIntactBonds})
    for (const char* t : {"step", "time"})
      check(H5Lcreate_hard(file_, fmt::format("{}/{}", kPosition, t).c_str(), file_, fmt::format("{}/{}", group, t).c_str(),
                           H5P_DEFAULT, H5P_DEFAULT), "link step/time");
  for (const char* group : {kBroken, kIntactBonds}) {
    h5::Handle g = h5::open_group(file_, group, partial);
    h5::write_reference_attribute(g, "particles_group", file_, "/particles/network");
  }
  write_parameters(file_, parameters);
}

RunFile::~RunFile() {
  if (file_ >= 0) H5Fclose(file_);  // an unfinished run keeps only its .partial file
}

void RunFile::write_frame(const Dynamics& dyn) {
  h5::CollectiveScope scope(comm_, partial_name(path_));
  h5::reserve_space(frame_bytes(), fmt::format("write frame {}", frames_));
  const hsize_t f = frames_;
  const bool root = is_root(comm_);
  std::vector<std::int32_t> rows;
  std::vector<double> xy;
  dyn.owned_positions(rows, xy);
  write_rows(extend(file_, std::string(kPosition) + "/value", f + 1), H5T_NATIVE_DOUBLE, f, rows, xy.data(), 2);
  write_element(extend(file_, std::string(kPosition) + "/step", f + 1), H5T_NATIVE_INT64, f, dyn.step_count(), root);
  write_element(extend(file_, std::string(kPosition) + "/time", f + 1), H5T_NATIVE_DOUBLE, f, dyn.time(), root);
  std::vector<std::int8_t> flags;
  dyn.counted_broken(rows, flags);
  write_rows(extend(file_, std::string(kBroken) + "/value", f + 1), H5T_NATIVE_INT8, f, rows, flags.data(), 1);
  // Broken bonds become degenerate segments (both ends on the first atom): invisible in ParaView.
  std::vector<std::int32_t> ends(2 * rows.size());
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const Bond& b = bonds_[rows[k]];
    ends[2 * k] = b[0];
    ends[2 * k + 1] = flags[k] ? b[0] : b[1];
  }
  write_rows(extend(file_, std::string(kIntactBonds) + "/value", f + 1), H5T_NATIVE_INT32, f, rows, ends.data(), 2);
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
  h5::reserve_space(frame_bytes() + 8 * (bonds_.size() + 16 * s.size()), "write the observables and break history");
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
  check(H5Fclose(std::exchange(file_, H5I_INVALID_HID)), "write the run file (closing it failed)");
  scope.reset();
  std::optional<std::string> error;
  if (is_root(comm_)) {
    try {
      commit_temporary(partial_name(path_), path_);
      write_xdmf(path_, atoms_, bonds_.size(), frame_time_);
    } catch (const InputError& e) {
      error = e.what();
    }
  }
  raise_if_any(comm_, error);
}

std::string checkpoint_name(const std::string& run_path, int which) { return fmt::format("{}.ckpt{}", run_path, which); }

void write_checkpoint(const std::string& path, const Checkpoint& c) {
  write_atomically(path, [&](hid_t file) {
    const hsize_t n = c.state.position.size(), m = c.state.broken.size(), k = c.series.size();
    h5::Handle g = h5::create_group(file, "/checkpoint");
    h5::write_attribute(g, "step", c.state.step);
    h5::write_attribute(g, "frames", static_cast<std::int64_t>(c.frames));
    h5::write_attribute(g, "dissipation_sum", c.state.dissipated_per_dt);
    h5::write_attribute(g, "removed", c.state.removed);
    h5::write_attribute(g, "fingerprint", c.fingerprint);
    h5::write(g, "position", {n, 2}, &c.state.position.data()->x);
    h5::write(g, "velocity", {n, 2}, &c.state.velocity.data()->x);
    h5::write(g, "reference", {n, 2}, &c.reference.data()->x);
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
  });
}

Checkpoint read_checkpoint(const std::string& path) {
  h5::Handle file = h5::open_file(path);
  h5::Handle g = h5::open_group(file, "/checkpoint", path);
  Checkpoint c;
  for (const auto& [key, v] : h5::read_attributes(g)) {
    if (key == "step") c.state.step = v.integer;
    if (key == "frames") c.frames = static_cast<hsize_t>(v.integer);
    if (key == "dissipation_sum") c.state.dissipated_per_dt = v.real;
    if (key == "removed") c.state.removed = v.real;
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
  r.reference = read_network(file, path, "/particles/reference");
  r.parameters = read_parameters(file, path);
  r.break_time = h5::read_doubles(file, "/connectivity/break_time", path);
  for (auto s : h5::read_integers(file, "/connectivity/seed", path)) r.seed.push_back(static_cast<std::uint8_t>(s != 0));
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


}  // namespace crnfrac
