#include "core/h5.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "core/error.h"

namespace posemend::h5 {

namespace {
struct Silence {
  Silence() {
    // No library shutdown at exit: HDF5 1.10 keeps a dangling id for a file whose close failed
    // (a full disk; see File::close_file) and its shutdown crashes on it (H5F__close_cb). Every
    // file is closed explicitly, so the shutdown has nothing else to do.
    H5dont_atexit();
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
};
const Silence kSilence;
}  // namespace

Handle& Handle::operator=(Handle&& o) noexcept {
  if (this != &o) {
    if (id_ >= 0 && close_ != nullptr) close_(id_);
    id_ = o.id_;
    close_ = o.close_;
    o.id_ = -1;
  }
  return *this;
}

Handle::~Handle() {
  if (id_ >= 0 && close_ != nullptr) close_(id_);
}

herr_t Handle::release() {
  herr_t status = 0;
  if (id_ >= 0 && close_ != nullptr) status = close_(id_);
  id_ = -1;
  return status;
}

void File::fail(const std::string& object, const std::string& what) const {
  throw InputError({path_, 0, 0}, object.empty() ? what : "object '" + object + "': " + what);
}

void File::fail_io(const std::string& object, const std::string& what, int saved_errno) const {
  fail(object, saved_errno != 0 ? what + ": " + std::strerror(saved_errno) : what);
}

File& File::operator=(File&& o) noexcept {
  if (this != &o) {
    close_quietly();
    file_ = std::move(o.file_);
    path_ = std::move(o.path_);
  }
  return *this;
}

File::~File() { close_quietly(); }

void File::close() {
  if (!file_.valid()) return;
  int saved_errno = 0;
  if (!close_file(&saved_errno)) fail_io("", "writing the file failed", saved_errno);
}

void File::close_quietly() noexcept {
  if (!file_.valid()) return;
  int ignored = 0;
  close_file(&ignored);
}

bool File::close_file(int* saved_errno) noexcept {
  // HDF5 cannot close a file whose writes fail: H5Fclose retries the writes, fails, and
  // leaves a dangling id. So the file is flushed first, while it is whole; if that (or the
  // close) fails, the file is garbage: its descriptor is pointed at /dev/null, where every
  // write succeeds, so that HDF5's close releases the descriptor and the memory.
  const hid_t file = file_.take();
  int fd = -1;
  void* handle = nullptr;
  if (H5Fget_vfd_handle(file, H5P_DEFAULT, &handle) >= 0 && handle != nullptr) fd = *static_cast<int*>(handle);
  unsigned intent = 0;
  const bool writable = H5Fget_intent(file, &intent) >= 0 && (intent & H5F_ACC_RDWR) != 0;
  errno = 0;
  bool ok = !writable || H5Fflush(file, H5F_SCOPE_LOCAL) >= 0;
  auto write_nowhere = [&] {
    const int null_fd = fd < 0 ? -1 : ::open("/dev/null", O_RDWR | O_CLOEXEC);
    if (null_fd >= 0) {
      ::dup2(null_fd, fd);
      ::close(null_fd);
    }
  };
  if (!ok) {
    *saved_errno = errno;
    write_nowhere();
    H5Fclose(file);
    return false;
  }
  if (H5Fclose(file) >= 0) return true;
  *saved_errno = errno;
  write_nowhere();
  H5Fclose(file);
  return false;
}

File File::create(const std::string& path) {
  Handle fcpl(H5Pcreate(H5P_FILE_CREATE), H5Pclose);
  H5Pset_obj_track_times(fcpl.get(), false);  // the root group too: same content, same bytes
  const hid_t id = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, fcpl.get(), H5P_DEFAULT);
  if (id < 0) throw InputError({path, 0, 0}, "cannot create HDF5 file");
  return File(Handle(id, H5Fclose), path);
}

File File::open_read(const std::string& path) {
  if (H5Fis_hdf5(path.c_str()) <= 0) throw InputError({path, 0, 0}, "not an HDF5 file (or unreadable)");
  const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) throw InputError({path, 0, 0}, "cannot open HDF5 file");
  return File(Handle(id, H5Fclose), path);
}

void File::create_group(const std::string& name) {
  // No modification times in object headers, so the same content gives the same bytes.
  Handle gcpl(H5Pcreate(H5P_GROUP_CREATE), H5Pclose);
  H5Pset_obj_track_times(gcpl.get(), false);
  Handle g(H5Gcreate2(id(), name.c_str(), H5P_DEFAULT, gcpl.get(), H5P_DEFAULT), H5Gclose);
  if (!g.valid()) fail(name, "cannot create group");
}

bool File::exists(const std::string& name) const {
  // Check every prefix: H5Lexists fails on a path whose parent is missing.
  std::size_t pos = 0;
  while (true) {
    pos = name.find('/', pos + 1);
    const std::string prefix = name.substr(0, pos);
    if (!prefix.empty() && prefix != "/" && H5Lexists(id(), prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    if (pos == std::string::npos) return true;
  }
}

template <typename T>
void File::write_impl(const std::string& name, const std::vector<T>& v, std::vector<hsize_t> dims, hid_t type, bool compress) {
  hsize_t total = 1;
  for (hsize_t d : dims) total *= d;
  if (total != v.size()) fail(name, "internal: " + std::to_string(v.size()) + " values for the shape given");
  Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
  Handle plist(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  H5Pset_obj_track_times(plist.get(), false);  // same content, same bytes
  if (compress && total > 0) {
    std::vector<hsize_t> chunk = dims;
    chunk[0] = std::min<hsize_t>(dims[0], std::max<hsize_t>(1, (1u << 20) / (sizeof(T) * (dims.size() > 1 ? dims[1] : 1))));
    H5Pset_chunk(plist.get(), static_cast<int>(chunk.size()), chunk.data());
    H5Pset_shuffle(plist.get());
    H5Pset_deflate(plist.get(), 1);
  }
  Handle ds(H5Dcreate2(id(), name.c_str(), type, space.get(), H5P_DEFAULT, plist.get(), H5P_DEFAULT), H5Dclose);
  if (!ds.valid()) fail(name, "cannot create dataset");
  errno = 0;
  if (total > 0 && H5Dwrite(ds.get(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0) fail_io(name, "write failed", errno);
  // Closing a chunked dataset writes its cached chunks: a full disk can show here first.
  if (ds.release() < 0) fail_io(name, "write failed", errno);
}

void File::write(const std::string& n, const std::vector<float>& v, std::vector<hsize_t> d, bool c) { write_impl(n, v, std::move(d), H5T_NATIVE_FLOAT, c); }
void File::write(const std::string& n, const std::vector<double>& v, std::vector<hsize_t> d, bool c) { write_impl(n, v, std::move(d), H5T_NATIVE_DOUBLE, c); }
void File::write(const std::string& n, const std::vector<std::int32_t>& v, std::vector<hsize_t> d, bool c) { write_impl(n, v, std::move(d), H5T_NATIVE_INT32, c); }
void File::write(const std::string& n, const std::vector<std::int64_t>& v, std::vector<hsize_t> d, bool c) { write_impl(n, v, std::move(d), H5T_NATIVE_INT64, c); }
void File::write(const std::string& n, const std::vector<std::uint8_t>& v, std::vector<hsize_t> d, bool c) { write_impl(n, v, std::move(d), H5T_NATIVE_UINT8, c); }
void File::write(const std::string& n, const std::vector<std::uint16_t>& v, std::vector<hsize_t> d, bool c) { write_impl(n, v, std::move(d), H5T_NATIVE_UINT16, c); }

namespace {
Handle string_type() {
  Handle t(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(t.get(), H5T_VARIABLE);
  H5Tset_cset(t.get(), H5T_CSET_UTF8);
  return t;
}
}  // namespace

void File::write_strings(const std::string& name, const std::vector<std::string>& v) {
  std::vector<const char*> ptrs;
  for (const auto& s : v) ptrs.push_back(s.c_str());
  const hsize_t n = v.size();
  Handle space(H5Screate_simple(1, &n, nullptr), H5Sclose);
  Handle type = string_type();
  Handle plist(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  H5Pset_obj_track_times(plist.get(), false);
  Handle ds(H5Dcreate2(id(), name.c_str(), type.get(), space.get(), H5P_DEFAULT, plist.get(), H5P_DEFAULT), H5Dclose);
  if (!ds.valid()) fail(name, "cannot create dataset");
  errno = 0;
  if (n > 0 && H5Dwrite(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data()) < 0) fail_io(name, "write failed", errno);
  if (ds.release() < 0) fail_io(name, "write failed", errno);
}

template <typename T>
std::vector<T> File::read_impl(const std::string& name, hid_t type, std::vector<hsize_t>* dims) const {
  if (!exists(name)) fail(name, "missing dataset");
  Handle ds(H5Dopen2(id(), name.c_str(), H5P_DEFAULT), H5Dclose);
  if (!ds.valid()) fail(name, "cannot open dataset");
  Handle space(H5Dget_space(ds.get()), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0 || rank > 4) fail(name, "unsupported rank");
  std::vector<hsize_t> d(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(space.get(), d.data(), nullptr);
  hsize_t total = 1;
  for (hsize_t x : d) total *= x;
  std::vector<T> out(total);
  if (total > 0 && H5Dread(ds.get(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0) fail(name, "read failed (wrong type?)");
  if (dims != nullptr) *dims = d;
  return out;
}

std::vector<float> File::read_float(const std::string& n, std::vector<hsize_t>* d) const { return read_impl<float>(n, H5T_NATIVE_FLOAT, d); }
std::vector<double> File::read_double(const std::string& n, std::vector<hsize_t>* d) const { return read_impl<double>(n, H5T_NATIVE_DOUBLE, d); }
std::vector<std::int32_t> File::read_int32(const std::string& n, std::vector<hsize_t>* d) const { return read_impl<std::int32_t>(n, H5T_NATIVE_INT32, d); }
std::vector<std::int64_t> File::read_int64(const std::string& n, std::vector<hsize_t>* d) const { return read_impl<std::int64_t>(n, H5T_NATIVE_INT64, d); }
std::vector<std::uint8_t> File::read_uint8(const std::string& n, std::vector<hsize_t>* d) const { return read_impl<std::uint8_t>(n, H5T_NATIVE_UINT8, d); }
std::vector<std::uint16_t> File::read_uint16(const std::string& n, std::vector<hsize_t>* d) const { return read_impl<std::uint16_t>(n, H5T_NATIVE_UINT16, d); }

std::vector<std::string> File::read_strings(const std::string& name) const {
  if (!exists(name)) fail(name, "missing dataset");
  Handle ds(H5Dopen2(id(), name.c_str(), H5P_DEFAULT), H5Dclose);
  Handle space(H5Dget_space(ds.get()), H5Sclose);
  const hssize_t n = H5Sget_simple_extent_npoints(space.get());
  std::vector<char*> ptrs(static_cast<std::size_t>(n), nullptr);
  Handle type = string_type();
  if (n > 0 && H5Dread(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data()) < 0) fail(name, "read failed (not strings?)");
  std::vector<std::string> out;
  for (char* p : ptrs) out.emplace_back(p == nullptr ? "" : p);
  if (n > 0) H5Dvlen_reclaim(type.get(), space.get(), H5P_DEFAULT, ptrs.data());
  return out;
}

std::vector<float> File::read_float_rows(const std::string& name, hsize_t first, hsize_t count) const {
  if (!exists(name)) fail(name, "missing dataset");
  Handle ds(H5Dopen2(id(), name.c_str(), H5P_DEFAULT), H5Dclose);
  Handle space(H5Dget_space(ds.get()), H5Sclose);
  hsize_t d[2] = {0, 0};
  if (H5Sget_simple_extent_ndims(space.get()) != 2) fail(name, "expected a 2-D dataset");
  H5Sget_simple_extent_dims(space.get(), d, nullptr);
  if (first + count > d[0]) fail(name, "rows " + std::to_string(first) + ".." + std::to_string(first + count) + " out of " + std::to_string(d[0]));
  const hsize_t start[2] = {first, 0}, cnt[2] = {count, d[1]};
  H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start, nullptr, cnt, nullptr);
  Handle mem(H5Screate_simple(2, cnt, nullptr), H5Sclose);
  std::vector<float> out(count * d[1]);
  if (count > 0 && H5Dread(ds.get(), H5T_NATIVE_FLOAT, mem.get(), space.get(), H5P_DEFAULT, out.data()) < 0) fail(name, "read failed");
  return out;
}

void File::set_attribute(const std::string& object, const std::string& name, const std::string& value) {
  Handle type = string_type();
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(H5Acreate_by_name(id(), object.c_str(), name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!attr.valid()) fail(object, "cannot create attribute '" + name + "'");
  const char* p = value.c_str();
  if (H5Awrite(attr.get(), type.get(), &p) < 0) fail(object, "cannot write attribute '" + name + "'");
}

void File::set_attribute(const std::string& object, const std::string& name, std::int64_t value) {
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(H5Acreate_by_name(id(), object.c_str(), name.c_str(), H5T_NATIVE_INT64, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!attr.valid() || H5Awrite(attr.get(), H5T_NATIVE_INT64, &value) < 0) fail(object, "cannot write attribute '" + name + "'");
}

void File::set_attribute(const std::string& object, const std::string& name, double value) {
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(H5Acreate_by_name(id(), object.c_str(), name.c_str(), H5T_NATIVE_DOUBLE, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!attr.valid() || H5Awrite(attr.get(), H5T_NATIVE_DOUBLE, &value) < 0) fail(object, "cannot write attribute '" + name + "'");
}

bool File::has_attribute(const std::string& object, const std::string& name) const {
  return H5Aexists_by_name(id(), object.c_str(), name.c_str(), H5P_DEFAULT) > 0;
}

std::string File::string_attribute(const std::string& object, const std::string& name) const {
  if (!has_attribute(object, name)) fail(object, "missing attribute '" + name + "'");
  Handle attr(H5Aopen_by_name(id(), object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  Handle type = string_type();
  char* p = nullptr;
  if (H5Aread(attr.get(), type.get(), &p) < 0) fail(object, "attribute '" + name + "' is not a string");
  std::string s = p == nullptr ? "" : p;
  H5free_memory(p);
  return s;
}

std::int64_t File::int_attribute(const std::string& object, const std::string& name) const {
  if (!has_attribute(object, name)) fail(object, "missing attribute '" + name + "'");
  Handle attr(H5Aopen_by_name(id(), object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  std::int64_t v = 0;
  if (H5Aread(attr.get(), H5T_NATIVE_INT64, &v) < 0) fail(object, "attribute '" + name + "' is not an integer");
  return v;
}

double File::double_attribute(const std::string& object, const std::string& name) const {
  if (!has_attribute(object, name)) fail(object, "missing attribute '" + name + "'");
  Handle attr(H5Aopen_by_name(id(), object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  double v = 0;
  if (H5Aread(attr.get(), H5T_NATIVE_DOUBLE, &v) < 0) fail(object, "attribute '" + name + "' is not a number");
  return v;
}

}  // namespace posemend::h5
