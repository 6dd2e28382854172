#include "crnfrac/h5.hpp"

#include <fmt/format.h>
#include <fcntl.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <memory>
#include <string_view>
#include <new>
#include <cstdlib>
#include <optional>
#include <stdexcept>

#include "crnfrac/error.hpp"
#include "crnfrac/parallel.hpp"

namespace crnfrac::h5 {

namespace {

// The communicator and file of the innermost CollectiveScope (one at a time: scopes do not nest).
thread_local MPI_Comm g_collective = MPI_COMM_NULL;
thread_local std::string g_collective_file;

// Local calls (dataspaces, property lists) fail only on a bug, never because of the file.
hid_t check(hid_t id, const std::string& what) {
  if (id < 0) throw std::runtime_error("HDF5: cannot " + what);
  return id;
}

// The errno that HDF5's file drivers record in their error messages ("errno = 28"), if any.
herr_t find_errno(unsigned, const H5E_error2_t* entry, void* found) {
  const std::string text = entry->desc ? entry->desc : "";
  const auto at = text.find("errno = ");
  if (at != std::string::npos && *static_cast<int*>(found) == 0) *static_cast<int*>(found) = std::atoi(text.c_str() + at + 8);
  return 0;
}

// Why the last HDF5 call on `file` failed, as the end of a message ("" if unknown).
std::string failure_reason(const std::string& file) {
  int errnum = 0;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, find_errno, &errnum);
  H5Eclear2(H5E_DEFAULT);
  if (errnum != 0) return ": " + system_reason(errnum);
  // The MPI-IO driver reports MPI error classes instead: a full file system still shows.
  struct statvfs fs{};
  const std::filesystem::path dir = std::filesystem::absolute(file).parent_path();
  if (statvfs(dir.c_str(), &fs) == 0 && fs.f_bavail == 0) return ": " + system_reason(ENOSPC);
  return "";
}

// The memory of create_file's in-memory files, through HDF5's file image callbacks: the buffer
// of a file being closed is kept for close_file, which writes it to disk.
thread_local void* g_closed_image = nullptr;
void* image_malloc(std::size_t size, H5FD_file_image_op_t, void*) { return std::malloc(size); }
void* image_memcpy(void* to, const void* from, std::size_t size, H5FD_file_image_op_t, void*) { return std::memcpy(to, from, size); }
void* image_realloc(void* buffer, std::size_t size, H5FD_file_image_op_t, void*) { return std::realloc(buffer, size); }
herr_t image_free(void* buffer, H5FD_file_image_op_t op, void*) {
  if (op == H5FD_FILE_IMAGE_OP_FILE_CLOSE) std::swap(buffer, g_closed_image);
  std::free(buffer);
  return 0;
}
void* image_udata_copy(void* udata) { return udata; }
herr_t image_udata_free(void*) { return 0; }

Handle dataspace(const std::vector<hsize_t>& dims) {
  return {check(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), "create dataspace"), H5Sclose};
}

void write_dataset(hid_t parent, const std::string& name, const std::vector<hsize_t>& dims,
                   hid_t file_type, hid_t mem_type, const void* data) {
  Handle space = dataspace(dims);
  Handle dcpl{H5Pcreate(H5P_DATASET_CREATE), H5Pclose};
  H5Pset_obj_track_times(dcpl, 0);  // no timestamps: same content, same bytes
  Handle set{H5Dcreate2(parent, name.c_str(), file_type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT), H5Dclose};
  require(set.get() >= 0, parent, "create dataset " + name);
  require(H5Dwrite(set, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) >= 0, parent, "write dataset " + name);
}

Handle open_dataset(hid_t parent, const std::string& name, const std::string& file) {
  if (!exists(parent, name))
    throw InputError(fmt::format("{}: missing dataset {} (not a crnfrac H5MD file?)", file, name));
  Handle set{H5Dopen2(parent, name.c_str(), H5P_DEFAULT), H5Dclose};
  if (set.get() < 0) throw InputError(fmt::format("{}: {} is not a readable dataset", file, name));
  return set;
}

template <typename T>
std::vector<T> read_all(hid_t parent, const std::string& name, const std::string& file, hid_t mem_type) {
  Handle set = open_dataset(parent, name, file);
  Handle space{H5Dget_space(set), H5Sclose};
  const hssize_t count = H5Sget_simple_extent_npoints(space);
  if (count < 0) throw InputError(fmt::format("{}: dataset {} has no readable shape", file, name));
  std::vector<T> out;
  try {
    out.resize(static_cast<std::size_t>(count));
  } catch (const std::bad_alloc&) {
    throw InputError(fmt::format("{}: dataset {} holds {} values: out of memory reading it", file, name, count));
  } catch (const std::length_error&) {
    throw InputError(fmt::format("{}: dataset {} holds {} values: too many to read", file, name, count));
  }
  if (H5Dread(set, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
    throw InputError(fmt::format("{}: cannot read dataset {} as numbers", file, name));
  return out;
}

Handle scalar_attribute(hid_t object, const std::string& name, hid_t type, hid_t space) {
  if (H5Aexists(object, name.c_str()) > 0) H5Adelete(object, name.c_str());
  Handle attribute{H5Acreate2(object, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose};
  require(attribute.get() >= 0, object, "create attribute " + name);
  return attribute;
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

CollectiveScope::CollectiveScope(MPI_Comm comm, std::string file) {
  g_collective = comm;
  g_collective_file = std::move(file);
}
CollectiveScope::~CollectiveScope() { g_collective = MPI_COMM_NULL; }

std::string file_name(hid_t object) {
  const ssize_t length = H5Fget_name(object, nullptr, 0);
  if (length <= 0) return "HDF5 file";
  std::string name(static_cast<std::size_t>(length) + 1, '\0');
  H5Fget_name(object, name.data(), name.size());
  name.resize(static_cast<std::size_t>(length));
  return name;
}

namespace {
void require_named(bool ok, const std::string& file, const std::string& what) {
  std::optional<std::string> error;
  if (!ok) error = fmt::format("{}: cannot {}{}", file, what, failure_reason(file));
  if (g_collective != MPI_COMM_NULL)
    raise_if_any(g_collective, error);
  else if (error)
    throw InputError(*error);
}
}  // namespace

void agree(bool ok, const std::string& what) { require_named(ok, g_collective_file, what); }

void reserve_space(std::uintmax_t bytes, const std::string& what) {
  constexpr std::uintmax_t kMetadata = 64 << 10;  // HDF5's headers, B-trees and free-space records
  std::optional<std::string> error;
  if (is_root(g_collective)) {
    std::error_code ec;
    const auto space = std::filesystem::space(std::filesystem::absolute(g_collective_file).parent_path(), ec);
    if (!ec && space.available < bytes + kMetadata)
      error = fmt::format("{}: cannot {}: disk full ({} kB free, {} kB needed)", g_collective_file, what,
                          space.available >> 10, (bytes + kMetadata + 1023) >> 10);
  }
  raise_if_any(g_collective, error);
}

void require(bool ok, hid_t object, const std::string& what) { require_named(ok, ok ? std::string() : file_name(object), what); }

void close_file(Handle& file) {
  const std::string path = file_name(file);
  require_named(H5Fflush(file, H5F_SCOPE_GLOBAL) >= 0, path, "write the file (flushing it failed)");
  const ssize_t size = H5Fget_file_image(file, nullptr, 0);  // the file's length (its image is not used:
  // HDF5 1.10 gives it a stale superblock checksum; the buffer at close is right)
  require_named(size > 0 && file.close() >= 0 && g_closed_image, path, "write the file");
  const std::unique_ptr<char, decltype(&std::free)> owned(static_cast<char*>(std::exchange(g_closed_image, nullptr)), std::free);
  const std::string_view image(owned.get(), static_cast<std::size_t>(size));
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0666);
  if (fd < 0) throw InputError(fmt::format("{}: cannot create file: {}", path, system_reason(errno)));
  for (std::size_t done = 0; done < image.size();) {
    const ssize_t n = ::write(fd, image.data() + done, image.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int errnum = n < 0 ? errno : ENOSPC;
      ::close(fd);
      throw InputError(fmt::format("{}: cannot write: {}", path, system_reason(errnum)));
    }
    done += static_cast<std::size_t>(n);
  }
  if (::close(fd) != 0) throw InputError(fmt::format("{}: cannot write: {}", path, system_reason(errno)));
}

Handle create_file(const std::string& path) {
  quiet_errors();
  Handle fapl{H5Pcreate(H5P_FILE_ACCESS), H5Pclose};
  H5Pset_libver_bounds(fapl, H5F_LIBVER_V18, H5F_LIBVER_LATEST);
  // In memory (no backing store): HDF5 never meets the disk, so a full disk cannot leave it in a
  // half-closed state; close_file writes the finished image with checked system calls.
  H5Pset_fapl_core(fapl, 1 << 16, 0);
  H5FD_file_image_callbacks_t keep_at_close{image_malloc, image_memcpy, image_realloc, image_free,
                                            image_udata_copy, image_udata_free, nullptr};
  check(H5Pset_file_image_callbacks(fapl, &keep_at_close), "set file image callbacks");
  Handle fcpl{H5Pcreate(H5P_FILE_CREATE), H5Pclose};
  H5Pset_obj_track_times(fcpl, 0);  // root group without timestamps
  return {check(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, fcpl, fapl), "create file " + path), H5Fclose};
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
  Handle group{H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, gcpl, H5P_DEFAULT), H5Gclose};
  require(group.get() >= 0, parent, "create group " + name);
  return group;
}

Handle open_group(hid_t parent, const std::string& name, const std::string& file) {
  if (!exists(parent, name))
    throw InputError(fmt::format("{}: missing group {} (not a crnfrac H5MD file?)", file, name));
  Handle group{H5Gopen2(parent, name.c_str(), H5P_DEFAULT), H5Gclose};
  if (group.get() < 0) throw InputError(fmt::format("{}: {} is not a group", file, name));
  return group;
}

bool is_group(hid_t parent, const std::string& path) {
  if (!exists(parent, path)) return false;
  H5O_info_t info{};
  return H5Oget_info_by_name(parent, path.c_str(), &info, H5P_DEFAULT) >= 0 && info.type == H5O_TYPE_GROUP;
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
  const int rank = H5Sget_simple_extent_ndims(space);
  if (rank < 0) throw InputError(fmt::format("{}: dataset {} has no readable shape", file, name));
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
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
  require(H5Awrite(attr, H5T_NATIVE_DOUBLE, &value) >= 0, object, "write attribute " + name);
}

void write_attribute(hid_t object, const std::string& name, std::int64_t value) {
  Handle space{H5Screate(H5S_SCALAR), H5Sclose};
  Handle attr = scalar_attribute(object, name, H5T_STD_I64LE, space);
  require(H5Awrite(attr, H5T_NATIVE_INT64, &value) >= 0, object, "write attribute " + name);
}

void write_attribute(hid_t object, const std::string& name, const std::string& value) {
  Handle space{H5Screate(H5S_SCALAR), H5Sclose};
  Handle type = string_type(value.size());
  Handle attr = scalar_attribute(object, name, type, space);
  require(H5Awrite(attr, type, value.c_str()) >= 0, object, "write attribute " + name);
}

void write_attribute(hid_t object, const std::string& name, const std::vector<std::int32_t>& value) {
  Handle space = dataspace({value.size()});
  Handle attr = scalar_attribute(object, name, H5T_STD_I32LE, space);
  require(H5Awrite(attr, H5T_NATIVE_INT32, value.data()) >= 0, object, "write attribute " + name);
}

void write_attribute(hid_t object, const std::string& name, const std::vector<std::string>& value) {
  std::size_t width = 1;
  for (const auto& v : value) width = std::max(width, v.size() + 1);
  std::string packed(width * value.size(), '\0');
  for (std::size_t i = 0; i < value.size(); ++i) packed.replace(i * width, value[i].size(), value[i]);
  Handle space = dataspace({value.size()});
  Handle type = string_type(width);
  Handle attr = scalar_attribute(object, name, type, space);
  require(H5Awrite(attr, type, packed.data()) >= 0, object, "write attribute " + name);
}

void write_reference_attribute(hid_t object, const std::string& name, hid_t file, const std::string& target) {
  hobj_ref_t ref;
  require(H5Rcreate(&ref, file, target.c_str(), H5R_OBJECT, -1) >= 0, object, "reference " + target);
  Handle space{H5Screate(H5S_SCALAR), H5Sclose};
  Handle attr = scalar_attribute(object, name, H5T_STD_REF_OBJ, space);
  require(H5Awrite(attr, H5T_STD_REF_OBJ, &ref) >= 0, object, "write attribute " + name);
}

std::vector<std::string> read_string_list_attribute(hid_t object, const std::string& name, const std::string& where) {
  if (H5Aexists(object, name.c_str()) <= 0) throw InputError(fmt::format("{}: missing attribute {}", where, name));
  Handle attr{H5Aopen(object, name.c_str(), H5P_DEFAULT), H5Aclose};
  Handle type{H5Aget_type(attr), H5Tclose};
  Handle space{H5Aget_space(attr), H5Sclose};
  if (H5Tget_class(type) != H5T_STRING || H5Tis_variable_str(type) > 0)
    throw InputError(fmt::format("{}: attribute {} must be fixed-length strings", where, name));
  const std::size_t width = H5Tget_size(type);
  const hssize_t count = H5Sget_simple_extent_npoints(space);
  if (width == 0 || count < 0 || count > 1024)
    throw InputError(fmt::format("{}: attribute {} must be a short list of strings", where, name));
  std::string packed(width * static_cast<std::size_t>(count), '\0');
  if (H5Aread(attr, type, packed.data()) < 0) throw InputError(fmt::format("{}: cannot read attribute {}", where, name));
  std::vector<std::string> out;
  for (std::size_t i = 0; i < static_cast<std::size_t>(count); ++i) out.emplace_back(packed.c_str() + i * width, strnlen(packed.c_str() + i * width, width));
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
