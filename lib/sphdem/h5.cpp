#include "h5.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace sphdem {

std::mutex& h5_mutex() {
  static std::mutex m;  // HDF5 (serial build) is not thread-safe: one user at a time per process
  return m;
}

namespace {
[[noreturn]] void fail(const std::string& ctx, const std::string& what) {
  throw Error(Status::SPHDEM_ERR_IO, ctx + ": " + what);
}
}  // namespace

void h5_write_doubles(hid_t loc, const std::string& name, const double* data, std::size_t n, int ncomp, const std::string& ctx) {
  hsize_t dims[2] = {static_cast<hsize_t>(n), static_cast<hsize_t>(ncomp)};
  H5Id space(H5Screate_simple(ncomp == 1 ? 1 : 2, dims, nullptr), H5Id::Space);
  if (!space.ok()) fail(ctx, "cannot create dataspace for '" + name + "'");
  H5Id ds(H5Dcreate2(loc, name.c_str(), H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Id::Dataset);
  if (!ds.ok()) fail(ctx, "cannot create dataset '" + name + "'");
  if (n > 0 && H5Dwrite(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    fail(ctx, "cannot write dataset '" + name + "' (disk full?)");
}

void h5_write_int64(hid_t loc, const std::string& name, const std::int64_t* data, std::size_t n, const std::string& ctx) {
  hsize_t dims[1] = {static_cast<hsize_t>(n)};
  H5Id space(H5Screate_simple(1, dims, nullptr), H5Id::Space);
  if (!space.ok()) fail(ctx, "cannot create dataspace for '" + name + "'");
  H5Id ds(H5Dcreate2(loc, name.c_str(), H5T_STD_I64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Id::Dataset);
  if (!ds.ok()) fail(ctx, "cannot create dataset '" + name + "'");
  if (n > 0 && H5Dwrite(ds.get(), H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    fail(ctx, "cannot write dataset '" + name + "' (disk full?)");
}

void h5_attr_double(hid_t loc, const std::string& name, double v, const std::string& ctx) {
  H5Id space(H5Screate(H5S_SCALAR), H5Id::Space);
  H5Id at(H5Acreate2(loc, name.c_str(), H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Id::Attr);
  if (!at.ok() || H5Awrite(at.get(), H5T_NATIVE_DOUBLE, &v) < 0) fail(ctx, "cannot write attribute '" + name + "'");
}
void h5_attr_int64(hid_t loc, const std::string& name, std::int64_t v, const std::string& ctx) {
  H5Id space(H5Screate(H5S_SCALAR), H5Id::Space);
  H5Id at(H5Acreate2(loc, name.c_str(), H5T_STD_I64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Id::Attr);
  if (!at.ok() || H5Awrite(at.get(), H5T_NATIVE_INT64, &v) < 0) fail(ctx, "cannot write attribute '" + name + "'");
}
void h5_attr_string(hid_t loc, const std::string& name, const std::string& v, const std::string& ctx) {
  H5Id type(H5Tcopy(H5T_C_S1), H5Id::Type);
  H5Tset_size(type.get(), v.size() + 1);
  H5Id space(H5Screate(H5S_SCALAR), H5Id::Space);
  H5Id at(H5Acreate2(loc, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Id::Attr);
  if (!at.ok() || H5Awrite(at.get(), type.get(), v.c_str()) < 0) fail(ctx, "cannot write attribute '" + name + "'");
}

bool h5_has(hid_t loc, const std::string& name) { return H5Lexists(loc, name.c_str(), H5P_DEFAULT) > 0; }

namespace {
std::size_t read_any(hid_t loc, const std::string& name, void* buf_fn_ctx, int ncomp, const std::string& ctx,
                     hid_t memtype, std::vector<double>* dv, std::vector<std::int64_t>* iv) {
  (void)buf_fn_ctx;
  H5Id ds(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), H5Id::Dataset);
  if (!ds.ok()) fail(ctx, "missing or unreadable dataset '" + name + "'");
  H5Id space(H5Dget_space(ds.get()), H5Id::Space);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 1 || rank > 2) fail(ctx, "dataset '" + name + "' has rank " + std::to_string(rank) + ", expected 1 or 2");
  hsize_t dims[2] = {0, 1};
  H5Sget_simple_extent_dims(space.get(), dims, nullptr);
  const int nc = rank == 1 ? 1 : static_cast<int>(dims[1]);
  if (nc != ncomp)
    fail(ctx, "dataset '" + name + "' has " + std::to_string(nc) + " components per particle, expected " + std::to_string(ncomp));
  const std::size_t n = static_cast<std::size_t>(dims[0]);
  // Allocate only what the file really stores: a corrupted header may declare any size (found by
  // fuzzing: one declared 4 GB). Our datasets are contiguous and uncompressed, so the stored bytes
  // must cover every declared value.
  // the file's element type must be a plain number: a corrupted type (found by fuzzing: an element
  // of 4 GB) makes HDF5 allocate absurd conversion buffers
  H5Id ftype(H5Dget_type(ds.get()), H5Id::Type);
  const H5T_class_t cls = ftype.ok() ? H5Tget_class(ftype.get()) : H5T_NO_CLASS;
  const std::size_t esize = ftype.ok() ? H5Tget_size(ftype.get()) : 0;
  const bool want_int = memtype == H5T_NATIVE_INT64;
  if (!((cls == H5T_FLOAT && !want_int) || cls == H5T_INTEGER) || esize == 0 || esize > 8)
    fail(ctx, "dataset '" + name + "' does not hold " + (want_int ? "integers" : "real numbers") + " of at most 8 bytes (corrupted file?)");
  const hsize_t stored = H5Dget_storage_size(ds.get());
  const double declared = static_cast<double>(n) * nc * static_cast<double>(esize);
  if (n > (std::size_t(1) << 34) || static_cast<double>(stored) < declared)
    fail(ctx, "dataset '" + name + "' declares " + std::to_string(n) + " entries but the file stores " + std::to_string(stored) +
                  " bytes for it (truncated or corrupted file?)");
  herr_t st = 0;
  if (dv) { dv->resize(n * nc); if (n) st = H5Dread(ds.get(), memtype, H5S_ALL, H5S_ALL, H5P_DEFAULT, dv->data()); }
  if (iv) { iv->resize(n * nc); if (n) st = H5Dread(ds.get(), memtype, H5S_ALL, H5S_ALL, H5P_DEFAULT, iv->data()); }
  if (st < 0) fail(ctx, "cannot read dataset '" + name + "' (truncated or corrupted file?)");
  return n;
}
}  // namespace

std::size_t h5_read_doubles(hid_t loc, const std::string& name, std::vector<double>& out, int ncomp, const std::string& ctx) {
  return read_any(loc, name, nullptr, ncomp, ctx, H5T_NATIVE_DOUBLE, &out, nullptr);
}
std::size_t h5_read_int64(hid_t loc, const std::string& name, std::vector<std::int64_t>& out, const std::string& ctx) {
  return read_any(loc, name, nullptr, 1, ctx, H5T_NATIVE_INT64, nullptr, &out);
}
bool h5_read_attr_double(hid_t loc, const std::string& name, double& v) {
  if (H5Aexists(loc, name.c_str()) <= 0) return false;
  H5Id at(H5Aopen(loc, name.c_str(), H5P_DEFAULT), H5Id::Attr);
  return at.ok() && H5Aread(at.get(), H5T_NATIVE_DOUBLE, &v) >= 0;
}
bool h5_read_attr_int64(hid_t loc, const std::string& name, std::int64_t& v) {
  if (H5Aexists(loc, name.c_str()) <= 0) return false;
  H5Id at(H5Aopen(loc, name.c_str(), H5P_DEFAULT), H5Id::Attr);
  return at.ok() && H5Aread(at.get(), H5T_NATIVE_INT64, &v) >= 0;
}
std::string h5_read_attr_string(hid_t loc, const std::string& name) {
  if (H5Aexists(loc, name.c_str()) <= 0) return "";
  H5Id at(H5Aopen(loc, name.c_str(), H5P_DEFAULT), H5Id::Attr);
  if (!at.ok()) return "";
  H5Id type(H5Aget_type(at.get()), H5Id::Type);
  if (H5Tget_class(type.get()) != H5T_STRING || H5Tis_variable_str(type.get()) > 0) return "";
  const std::size_t sz = H5Tget_size(type.get());
  if (sz == 0 || sz > 4096) return "";
  std::vector<char> buf(sz + 1, 0);
  if (H5Aread(at.get(), type.get(), buf.data()) < 0) return "";
  return std::string(buf.data());
}

void write_file_bytes(const std::string& path, const void* data, std::size_t size) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw Error(Status::SPHDEM_ERR_IO, path + ": cannot create (" + std::strerror(errno) + ")");
  const char* p = static_cast<const char*>(data);
  std::size_t left = size;
  while (left > 0) {
    const ssize_t w = ::write(fd, p, left);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      const std::string e = w < 0 ? std::strerror(errno) : "no space written";
      ::close(fd);
      ::unlink(path.c_str());
      throw Error(Status::SPHDEM_ERR_IO, path + ": cannot write (" + e + ")");
    }
    p += w;
    left -= static_cast<std::size_t>(w);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const std::string e = std::strerror(errno);
    ::unlink(path.c_str());
    throw Error(Status::SPHDEM_ERR_IO, path + ": cannot write (" + e + ")");
  }
}

void fsync_path(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

void atomic_replace(const std::string& tmp, const std::string& path) {
  fsync_path(tmp);
  // (the directory's name before the rename: nothing after it allocates, so that the file in place
  // and the call's result agree)
  const auto slash = path.rfind('/');
  const std::string dir = slash == std::string::npos ? std::string(".") : path.substr(0, slash + 1);
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string e = std::strerror(errno);
    std::remove(tmp.c_str());
    throw Error(Status::SPHDEM_ERR_IO, path + ": cannot move the finished file into place: " + e);
  }
  fsync_path(dir);
}

}  // namespace sphdem
