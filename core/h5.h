// A small RAII layer over the HDF5 C API for the project's two file kinds (prepared datasets,
// model files). Errors throw InputError naming the file and the object; HDF5's own error stack
// printing is silenced.
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <string>
#include <vector>

namespace posemend::h5 {

// An owned hid_t closed by the matching H5*close.
class Handle {
 public:
  Handle() = default;
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  Handle(Handle&& o) noexcept : id_(o.id_), close_(o.close_) { o.id_ = -1; }
  Handle& operator=(Handle&& o) noexcept;
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  // Closes quietly (a failure is ignored): read-only objects and the error path.
  ~Handle();
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }
  // Closes now and returns the close function's status (negative on failure, e.g. a dataset
  // whose cached chunks cannot be written); the handle is empty afterwards either way.
  herr_t release();
  // Gives up ownership without closing.
  hid_t take() {
    const hid_t id = id_;
    id_ = -1;
    return id;
  }

 private:
  hid_t id_ = -1;
  herr_t (*close_)(hid_t) = nullptr;
};

class File {
 public:
  // Creates (truncating) or opens read-only. Throws InputError on failure.
  static File create(const std::string& path);
  static File open_read(const std::string& path);
  File(File&&) noexcept = default;
  File& operator=(File&& o) noexcept;
  // Closes quietly when close() was not called: a read-only file, or a written one being
  // discarded on the error path. Never leaves the file open in the HDF5 library (see discard).
  ~File();
  const std::string& path() const { return path_; }
  hid_t id() const { return file_.get(); }

  // Flushes and closes a written file. Throws InputError naming the file (and the system's
  // reason, e.g. "No space left on device") when HDF5 reports a failure: a full disk often
  // shows only here, since HDF5 keeps data and metadata in its caches until the flush. Every
  // writer calls it before renaming the file into place (a file that failed to close is garbage).
  void close();

  void create_group(const std::string& name);
  bool exists(const std::string& name) const;

  // Datasets of rank 1 or 2 (dims = {rows} or {rows, cols}); chunked and deflated when
  // `compress` (level 1 + shuffle, which halves float feature files at little cost).
  void write(const std::string& name, const std::vector<float>& v, std::vector<hsize_t> dims, bool compress = false);
  void write(const std::string& name, const std::vector<double>& v, std::vector<hsize_t> dims, bool compress = false);
  void write(const std::string& name, const std::vector<std::int32_t>& v, std::vector<hsize_t> dims, bool compress = false);
  void write(const std::string& name, const std::vector<std::int64_t>& v, std::vector<hsize_t> dims, bool compress = false);
  void write(const std::string& name, const std::vector<std::uint8_t>& v, std::vector<hsize_t> dims, bool compress = false);
  void write(const std::string& name, const std::vector<std::uint16_t>& v, std::vector<hsize_t> dims, bool compress = false);
  void write_strings(const std::string& name, const std::vector<std::string>& v);

  // Reads a whole dataset, converting to the requested type; `dims` receives its shape.
  std::vector<float> read_float(const std::string& name, std::vector<hsize_t>* dims = nullptr) const;
  std::vector<double> read_double(const std::string& name, std::vector<hsize_t>* dims = nullptr) const;
  std::vector<std::int32_t> read_int32(const std::string& name, std::vector<hsize_t>* dims = nullptr) const;
  std::vector<std::int64_t> read_int64(const std::string& name, std::vector<hsize_t>* dims = nullptr) const;
  std::vector<std::uint8_t> read_uint8(const std::string& name, std::vector<hsize_t>* dims = nullptr) const;
  std::vector<std::uint16_t> read_uint16(const std::string& name, std::vector<hsize_t>* dims = nullptr) const;
  std::vector<std::string> read_strings(const std::string& name) const;
  // Reads rows [first, first + count) of a 2-D float dataset.
  std::vector<float> read_float_rows(const std::string& name, hsize_t first, hsize_t count) const;

  // Attributes on an object ("/" for the file).
  void set_attribute(const std::string& object, const std::string& name, const std::string& value);
  void set_attribute(const std::string& object, const std::string& name, std::int64_t value);
  void set_attribute(const std::string& object, const std::string& name, double value);
  bool has_attribute(const std::string& object, const std::string& name) const;
  std::string string_attribute(const std::string& object, const std::string& name) const;
  std::int64_t int_attribute(const std::string& object, const std::string& name) const;
  double double_attribute(const std::string& object, const std::string& name) const;

 private:
  File(Handle h, std::string path) : file_(std::move(h)), path_(std::move(path)) {}
  [[noreturn]] void fail(const std::string& object, const std::string& what) const;
  // fail() with the system's reason for the last failed write appended, when there is one.
  [[noreturn]] void fail_io(const std::string& object, const std::string& what, int saved_errno) const;
  void close_quietly() noexcept;
  // Closes the file, also when its writes fail, which HDF5 alone cannot (see h5.cpp); false
  // (and errno's value at the failure in *saved_errno) when writing failed.
  bool close_file(int* saved_errno) noexcept;
  template <typename T>
  void write_impl(const std::string& name, const std::vector<T>& v, std::vector<hsize_t> dims, hid_t type, bool compress);
  template <typename T>
  std::vector<T> read_impl(const std::string& name, hid_t type, std::vector<hsize_t>* dims) const;

  Handle file_;
  std::string path_;
};

}  // namespace posemend::h5
