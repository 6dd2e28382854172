#include "crnfrac/h5.hpp"

#include <fmt/format.h>

#include <stdexcept>

#include "crnfrac/error.hpp"

namespace crnfrac::h5 {

namespace {

hid_t check(hid_t id, const std::string& what) {
  if (id < 0) throw std::runtime_error("HDF5: cannot " + what);
  return id;
}

void check(herr_t status, const std::string& what) {
  if (status < 0) throw std::runtime_error("HDF5: cannot " + what);
}

Handle dataspace(const std::vector<hsize_t>& dims) {
  return {check(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), "create dataspace"), H5Sclose};
}

void write_dataset(hid_t parent, const std::string& name, const std::vector<hsize_t>& dims,
                   hid_t file_type, hid_t mem_type, const void* data) {
  Handle space = dataspace(dims);
  Handle dcpl{H5Pcreate(H5P_DATASET_CREATE), H5Pclose};
  H5Pset_obj_track_times(dcpl, 0);  // no timestamps: same content, same bytes
  Handle set{check(H5Dcreate2(parent, name.c_str(), file_type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT),
                   "create dataset " + name), H5Dclose};
  check(H5Dwrite(set, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "write dataset " + name);
}

Handle open_dataset(hid_t parent, const std::string& name, const std::string& file) {
  if (!exists(parent, name))
    throw InputError(fmt::format("{}: missing dataset {} (not a crnfrac H5MD file?)", file, name));
  return {H5Dopen2(parent, name.c_str(), H5P_DEFAULT), H5Dclose};
}

template <typename T>
std::vector<T> read_all(hid_t parent, const std::string& name, const std::string& file, hid_t mem_type) {
  Handle set = open_dataset(parent, name, file);
  Handle space{H5Dget_space(set), H5Sclose};
  std::vector<T> out(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
  if (H5Dread(set, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
    throw InputError(fmt::format("{}: cannot read dataset {} as numbers", file, name));
  return out;
}

Handle scalar_attribute(hid_t object, const std::string& name, hid_t type, hid_t space) {
  if (H5Aexists(object, name.c_str()) > 0) H5Adelete(object, name.c_str());
  return {check(H5Acreate2(object, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT), "create attribute " + name), H5Aclose};
}

Handle string_type(std::size_t length) {
  Handle type{H5Tcopy(H5T_C_S1), H5Tclose};
  H5Tset_size(type, length == 0 ? 1 : length);
  H5Tset_strpad(type, H5T_STR_NULLTERM);
  H5Tset_cset(type, H5T_CSET_UTF8);
  return type;
}

}  // namespace

void quiet_errors() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

Handle create_file(const std::string& path, const std::string& shown_as) {
  quiet_errors();
  Handle fapl{H5Pcreate(H5P_FILE_ACCESS), H5Pclose};
  H5Pset_libver_bounds(fapl, H5F_LIBVER_V18, H5F_LIBVER_LATEST);
  Handle fcpl{H5Pcreate(H5P_FILE_CREATE), H5Pclose};
  H5Pset_obj_track_times(fcpl, 0);  // root group without timestamps
  hid_t id = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, fcpl, fapl);
  if (id < 0)
    throw InputError(fmt::format("{}: cannot create file (does its directory exist and is it writable?)",
                                 shown_as.empty() ? path : shown_as));
  return {id, H5Fclose};
}

Handle open_file(const std::string& path) {
  quiet_errors();
  if (H5Fis_hdf5(path.c_str()) <= 0)
    throw InputError(fmt::format("{}: cannot open: missing, unreadable or not an HDF5 file", path));
  hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) throw InputError(fmt::format("{}: cannot open as HDF5", path));
  return {id, H5Fclose};
}

Handle create_group(hid_t parent, const std::string& name) {
  // Missing parents are created one by one so that they, too, carry no timestamps.
  for (std::size_t slash = name.find('/', 1); slash != std::string::npos; slash = name.find('/', slash + 1))
    if (!exists(parent, name.substr(0, slash))) create_group(parent, name.substr(0, slash));
  Handle gcpl{H5Pcreate(H5P_GROUP_CREATE), H5Pclose};
  H5Pset_obj_track_times(gcpl, 0);  // no timestamps: same content, same bytes
  return {check(H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, gcpl, H5P_DEFAULT), "create group " + name), H5Gclose};
}

Handle open_group(hid_t parent, const std::string& name, const std::string& file) {
  if (!exists(parent, name))
    throw InputError(fmt::format("{}: missing group {} (not a crnfrac H5MD file?)", file, name));
  return {H5Gopen2(parent, name.c_str(), H5P_DEFAULT), H5Gclose};
}

bool exists(hid_t parent, const std::string& path) {
  // Walk the path so a missing intermediate group is "absent", not an error.
  std::size_t pos = 0;
  while (true) {
    pos = path.find('/', pos + 1);
    const std::string prefix = path.substr(0, pos);
    if (!prefix.empty() && prefix != "/" && H5Lexists(parent, prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    if (pos == std::string::npos) return true;
  }
}

void write(hid_t parent, const std::string& name, const std::vector<hsize_t>& dims, const double* data) {
  write_dataset(parent, name, dims, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, data);
}
void write(hid_t parent, const std::string& name, const std::vector<hsize_t>& dims, const std::int32_t* data) {
  write_dataset(parent, name, dims, H5T_STD_I32LE, H5T_NATIVE_INT32, data);
}
void write(hid_t parent, const std::string& name, const std::vector<hsize_t>& dims, const std::int8_t* data) {
  write_dataset(parent, name, dims, H5T_STD_I8LE, H5T_NATIVE_INT8, data);
}

std::vector<hsize_t> shape(hid_t parent, const std::string& name, const std::string& file) {
  Handle set = open_dataset(parent, name, file);
  Handle space{H5Dget_space(set), H5Sclose};
  std::vector<hsize_t> dims(static_cast<std::size_t>(H5Sget_simple_extent_ndims(space)));
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  return dims;
}

std::vector<double> read_doubles(hid_t parent, const std::string& name, const std::string& file) {
  return read_all<double>(parent, name, file, H5T_NATIVE_DOUBLE);
}

std::vector<std::int64_t> read_integers(hid_t parent, const std::string& name, const std::string& file) {
  return read_all<std::int64_t>(parent, name, file, H5T_NATIVE_INT64);
}

void write_attribute(hid_t object, const std::string& name, double value) {
  Handle space{H5Screate(H5S_SCALAR), H5Sclose};
  Handle attr = scalar_attribute(object, name, H5T_IEEE_F64LE, space);
  check(H5Awrite(attr, H5T_NATIVE_DOUBLE, &value), "write attribute " + name);
}

void write_attribute(hid_t object, const std::string& name, std::int64_t value) {
  Handle space{H5Screate(H5S_SCALAR), H5Sclose};
  Handle attr = scalar_attribute(object, name, H5T_STD_I64LE, space);
  check(H5Awrite(attr, H5T_NATIVE_INT64, &value), "write attribute " + name);
}

void write_attribute(hid_t object, const std::string& name, const std::string& value) {
  Handle space{H5Screate(H5S_SCALAR), H5Sclose};
  Handle type = string_type(value.size());
  Handle attr = scalar_attribute(object, name, type, space);
  check(H5Awrite(attr, type, value.c_str()), "write attribute " + name);
}

void write_attribute(hid_t object, const std::string& name, const std::vector<std::int32_t>& value) {
  Handle space = dataspace({value.size()});
  Handle attr = scalar_attribute(object, name, H5T_STD_I32LE, space);
  check(H5Awrite(attr, H5T_NATIVE_INT32, value.data()), "write attribute " + name);
}

void write_attribute(hid_t object, const std::string& name, const std::vector<std::string>& value) {
  std::size_t width = 1;
  for (const auto& v : value) width = std::max(width, v.size() + 1);
  std::string packed(width * value.size(), '\0');
  for (std::size_t i = 0; i < value.size(); ++i) packed.replace(i * width, value[i].size(), value[i]);
  Handle space = dataspace({value.size()});
  Handle type = string_type(width);
  Handle attr = scalar_attribute(object, name, type, space);
  check(H5Awrite(attr, type, packed.data()), "write attribute " + name);
}

void write_reference_attribute(hid_t object, const std::string& name, hid_t file, const std::string& target) {
  hobj_ref_t ref;
  check(H5Rcreate(&ref, file, target.c_str(), H5R_OBJECT, -1), "reference " + target);
  Handle space{H5Screate(H5S_SCALAR), H5Sclose};
  Handle attr = scalar_attribute(object, name, H5T_STD_REF_OBJ, space);
  check(H5Awrite(attr, H5T_STD_REF_OBJ, &ref), "write attribute " + name);
}

std::vector<std::string> read_string_list_attribute(hid_t object, const std::string& name, const std::string& where) {
  if (H5Aexists(object, name.c_str()) <= 0) throw InputError(fmt::format("{}: missing attribute {}", where, name));
  Handle attr{H5Aopen(object, name.c_str(), H5P_DEFAULT), H5Aclose};
  Handle type{H5Aget_type(attr), H5Tclose};
  Handle space{H5Aget_space(attr), H5Sclose};
  if (H5Tget_class(type) != H5T_STRING || H5Tis_variable_str(type) > 0)
    throw InputError(fmt::format("{}: attribute {} must be fixed-length strings", where, name));
  const std::size_t width = H5Tget_size(type);
  const auto count = static_cast<std::size_t>(H5Sget_simple_extent_npoints(space));
  std::string packed(width * count, '\0');
  if (H5Aread(attr, type, packed.data()) < 0) throw InputError(fmt::format("{}: cannot read attribute {}", where, name));
  std::vector<std::string> out;
  for (std::size_t i = 0; i < count; ++i) out.emplace_back(packed.c_str() + i * width, strnlen(packed.c_str() + i * width, width));
  return out;
}

std::vector<std::pair<std::string, AttributeValue>> read_attributes(hid_t object) {
  std::vector<std::pair<std::string, AttributeValue>> out;
  const int n = H5Aget_num_attrs(object);
  for (int k = 0; k < n; ++k) {
    Handle attr{H5Aopen_by_idx(object, ".", H5_INDEX_CRT_ORDER, H5_ITER_INC, static_cast<hsize_t>(k), H5P_DEFAULT, H5P_DEFAULT), H5Aclose};
    if (attr.get() < 0) attr = Handle{H5Aopen_by_idx(object, ".", H5_INDEX_NAME, H5_ITER_INC, static_cast<hsize_t>(k), H5P_DEFAULT, H5P_DEFAULT), H5Aclose};
    char name[256];
    H5Aget_name(attr, sizeof name, name);
    Handle type{H5Aget_type(attr), H5Tclose};
    Handle space{H5Aget_space(attr), H5Sclose};
    if (H5Sget_simple_extent_npoints(space) != 1) continue;  // arrays are not parameters
    AttributeValue v{AttributeValue::Kind::text, 0.0, 0, {}};
    switch (H5Tget_class(type)) {
      case H5T_FLOAT: v.kind = AttributeValue::Kind::real; H5Aread(attr, H5T_NATIVE_DOUBLE, &v.real); break;
      case H5T_INTEGER: v.kind = AttributeValue::Kind::integer; H5Aread(attr, H5T_NATIVE_INT64, &v.integer); break;
      case H5T_STRING: {
        if (H5Tis_variable_str(type) > 0) continue;
        std::string s(H5Tget_size(type), '\0');
        H5Aread(attr, type, s.data());
        v.text = s.c_str();
        break;
      }
      default: continue;
    }
    out.emplace_back(name, v);
  }
  return out;
}

}  // namespace crnfrac::h5
