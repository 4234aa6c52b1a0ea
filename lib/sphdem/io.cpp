// sphdem — particle files: results, checkpoints and the seeder's initial data share one HDF5
// layout (/fluid, /walls, /grains groups, one dataset per field, particles in memory order with
// their persistent ids). Every write goes to a temporary name and is renamed into place, so a kill
// at any moment leaves the previous file intact. An XDMF file beside it lets ParaView open it.
#include <algorithm>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <functional>
#include <fstream>
#include <set>
#include <sstream>
#include <unordered_map>

#include "h5.hpp"
#include "solver.hpp"

namespace sphdem {

namespace {
std::vector<double> flat(const std::vector<Vec3>& v) {
  std::vector<double> o(3 * v.size());
  for (std::size_t i = 0; i < v.size(); ++i)
    for (int c = 0; c < 3; ++c) o[3 * i + c] = v[i][c];
  return o;
}
std::vector<Vec3> unflat(const std::vector<double>& d) {
  std::vector<Vec3> o(d.size() / 3);
  for (std::size_t i = 0; i < o.size(); ++i) o[i] = Vec3(d[3 * i], d[3 * i + 1], d[3 * i + 2]);
  return o;
}
std::string stem_of(const std::string& path) {
  const auto dot = path.rfind('.');
  const auto slash = path.rfind('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return path;
  return path.substr(0, dot);
}
std::string base_of(const std::string& path) {
  const auto slash = path.rfind('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

// The XDMF file's text for the HDF5 file h5path (written beside it, stem_of(h5path) + ".xdmf").
std::string xdmf_text(const std::string& h5path, double t, std::size_t nf, std::size_t nw, std::size_t ng,
                      bool has_eps, bool grains_cpl) {
  const std::string h5 = base_of(h5path);
  std::ostringstream o;
  o.precision(17);
  o << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n<Domain>\n";
  auto grid = [&](const char* name, const char* grp, std::size_t n, std::vector<std::pair<std::string, int>> fields) {
    if (n == 0) return;
    o << " <Grid Name=\"" << name << "\" GridType=\"Uniform\">\n  <Time Value=\"" << t << "\"/>\n"
      << "  <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n << "\" NodesPerElement=\"1\"/>\n"
      << "  <Geometry GeometryType=\"XYZ\"><DataItem Dimensions=\"" << n << " 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">"
      << h5 << ":/" << grp << "/position</DataItem></Geometry>\n";
    for (auto& f : fields) {
      o << "  <Attribute Name=\"" << f.first << "\" AttributeType=\"" << (f.second == 3 ? "Vector" : "Scalar")
        << "\" Center=\"Node\"><DataItem Dimensions=\"" << n << (f.second == 3 ? " 3" : "")
        << "\" NumberType=\"" << (f.first == "id" ? "Int" : "Float") << "\" Precision=\"8\" Format=\"HDF\">" << h5 << ":/" << grp << "/"
        << f.first << "</DataItem></Attribute>\n";
    }
    o << " </Grid>\n";
  };
  std::vector<std::pair<std::string, int>> ff = {{"id", 1}, {"velocity", 3}, {"density", 1}, {"pressure", 1}, {"mass", 1}, {"smoothingLength", 1}};
  if (has_eps) ff.push_back({"porosity", 1});
  grid("fluid", "fluid", nf, ff);
  grid("walls", "walls", nw, {{"id", 1}, {"pressure", 1}, {"density", 1}});
  std::vector<std::pair<std::string, int>> gf = {{"id", 1}, {"velocity", 3}, {"diameter", 1}, {"contactForce", 3}, {"fluidForce", 3}};
  if (grains_cpl) gf.push_back({"porosity", 1});
  grid("grains", "grains", ng, gf);
  o << "</Domain>\n</Xdmf>\n";
  return o.str();
}
}  // namespace

void Solver::write(const std::string& path) const {
  const std::string tmp = path + ".tmp";
  const_cast<Solver*>(this)->springs_to_hist();  // where the contact list holds the springs
  ++fluid_gen_;  // the next step rebuilds the fluid's neighbour structure, as a restart from this file does
  // The file is built in memory (HDF5's core driver without a backing store) and its bytes are
  // written by us: HDF5 never meets a full or read-only disk (its close of a file whose writes
  // failed leaves a broken entry that crashes the process at exit), and every disk error is
  // reported with the system's reason.
  std::vector<char> image;
  {
    std::lock_guard<std::mutex> lock(h5_mutex());
    H5Quiet quiet;
    {
      const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
      H5Pset_fapl_core(fapl, 1 << 20, 0);
      H5Id f(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl), H5Id::File);
      H5Pclose(fapl);
      if (!f.ok()) throw Error(Status::SPHDEM_ERR_IO, path + ": cannot create the file image");
      const std::string ctx = path;
      try {
        h5_attr_string(f.get(), "format", "sphdem-particles", ctx);
        h5_attr_int64(f.get(), "version", 1, ctx);
        h5_attr_double(f.get(), "time", t_, ctx);
        h5_attr_int64(f.get(), "step", nstep_, ctx);
        h5_attr_double(f.get(), "dtFirst", dt_first_, ctx);
        h5_attr_int64(f.get(), "checkpoint", state_ == State::Created ? 0 : 1, ctx);
        h5_attr_int64(f.get(), "nextIdFluid", next_id_[0], ctx);
        h5_attr_int64(f.get(), "nextIdGrain", next_id_[1], ctx);
        h5_attr_int64(f.get(), "nextIdWall", next_id_[2], ctx);
        h5_attr_int64(f.get(), "lostFluid", lost_[0], ctx);
        h5_attr_int64(f.get(), "lostGrain", lost_[1], ctx);
        if (!fl_.id.empty()) {
          H5Id g(H5Gcreate2(f.get(), "fluid", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Id::Group);
          const std::size_t n = fl_.size();
          h5_write_int64(g.get(), "id", fl_.id.data(), n, ctx);
          h5_write_doubles(g.get(), "position", flat(fl_.x).data(), n, 3, ctx);
          h5_write_doubles(g.get(), "velocity", flat(fl_.v).data(), n, 3, ctx);
          h5_write_doubles(g.get(), "acceleration", flat(fl_.a).data(), n, 3, ctx);
          h5_write_doubles(g.get(), "mass", fl_.m.data(), n, 1, ctx);
          h5_write_doubles(g.get(), "density", fl_.rho.data(), n, 1, ctx);
          h5_write_doubles(g.get(), "densityRate", fl_.drho.data(), n, 1, ctx);
          h5_write_doubles(g.get(), "smoothingLength", fl_.h.data(), n, 1, ctx);
          {
            std::vector<double> P(n);  // (the equation of state's, from rho and eps: not held)
            for (std::size_t i = 0; i < n; ++i) P[i] = fluid_pressure(i);
            h5_write_doubles(g.get(), "pressure", P.data(), n, 1, ctx);
          }
          if (!fl_.eps.empty()) h5_write_doubles(g.get(), "porosity", fl_.eps.data(), n, 1, ctx);
          if (!fl_.f_ext.empty()) h5_write_doubles(g.get(), "externalForce", flat(fl_.f_ext).data(), n, 3, ctx);
        }
        if (!wl_.id.empty()) {
          H5Id g(H5Gcreate2(f.get(), "walls", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Id::Group);
          const std::size_t n = wl_.size();
          h5_write_int64(g.get(), "id", wl_.id.data(), n, ctx);
          h5_write_doubles(g.get(), "position", flat(wl_.x).data(), n, 3, ctx);
          h5_write_doubles(g.get(), "velocity", wl_.u.empty() ? std::vector<double>(3 * n, 0.0).data() : flat(wl_.u).data(), n, 3, ctx);
          h5_write_doubles(g.get(), "mass", wl_.m.data(), n, 1, ctx);
          h5_write_doubles(g.get(), "pressure", wl_.P.data(), n, 1, ctx);
          h5_write_doubles(g.get(), "density", wl_.rho.data(), n, 1, ctx);
        }
        if (!gr_.id.empty()) {
          H5Id g(H5Gcreate2(f.get(), "grains", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Id::Group);
          const std::size_t n = gr_.size();
          h5_write_int64(g.get(), "id", gr_.id.data(), n, ctx);
          h5_write_doubles(g.get(), "position", flat(gr_.x).data(), n, 3, ctx);
          h5_write_doubles(g.get(), "velocity", flat(gr_.v).data(), n, 3, ctx);
          h5_write_doubles(g.get(), "acceleration", flat(gr_.a).data(), n, 3, ctx);
          h5_write_doubles(g.get(), "diameter", gr_.d.data(), n, 1, ctx);
          h5_write_doubles(g.get(), "density", gr_.rho_p.data(), n, 1, ctx);
          h5_write_doubles(g.get(), "contactForce", flat(gr_.f_contact).data(), n, 3, ctx);
          h5_write_doubles(g.get(), "fluidForce", flat(gr_.f_fluid).data(), n, 3, ctx);
          h5_write_doubles(g.get(), "dragForce", flat(gr_.f_drag).data(), n, 3, ctx);
          if (!gr_.eps.empty()) {
            h5_write_doubles(g.get(), "porosity", gr_.eps.data(), n, 1, ctx);
            h5_write_doubles(g.get(), "fluidVelocity", flat(gr_.uf).data(), n, 3, ctx);
            h5_write_doubles(g.get(), "shepard", gr_.shepard.data(), n, 1, ctx);
          }
          if (!gr_.t_drag.empty()) h5_write_doubles(g.get(), "dragTime", gr_.t_drag.data(), n, 1, ctx);
          if (!gr_.f_ext.empty()) h5_write_doubles(g.get(), "externalForce", flat(gr_.f_ext).data(), n, 3, ctx);
          if (!gr_.f_am.empty()) h5_write_doubles(g.get(), "addedMassForce", flat(gr_.f_am).data(), n, 3, ctx);
          if (!gr_.f_lift.empty()) h5_write_doubles(g.get(), "liftForce", flat(gr_.f_lift).data(), n, 3, ctx);
          if (!gr_.w.empty()) {
            h5_write_doubles(g.get(), "angularVelocity", flat(gr_.w).data(), n, 3, ctx);
            h5_write_doubles(g.get(), "angularAcceleration", flat(gr_.alpha).data(), n, 3, ctx);
            h5_write_doubles(g.get(), "torque", flat(gr_.torque).data(), n, 3, ctx);
          }
          if (!gr_.hist.empty()) {
            // tangential springs: per grain its number of contacts, then (partner id, spring) flat,
            // every contact from both sides as in every version of the format: the grain that
            // evaluates a pair keeps the spring (its own contacts first, in its order), the partner
            // gets the negative copy after its own (a reader drops that copy at its first step)
            std::unordered_map<Index, std::size_t> at;
            at.reserve(n);
            for (std::size_t j = 0; j < n; ++j) at.emplace(gr_.id[j], j);
            std::vector<std::vector<ContactHistory>> other(n);
            for (std::size_t j = 0; j < n; ++j)
              for (const auto& c : gr_.hist[j]) {
                if (c.partner < 0) continue;  // a wall plane
                const auto it = at.find(c.partner);
                if (it != at.end()) other[it->second].push_back(ContactHistory{gr_.id[j], -c.xi});
              }
            std::vector<std::int64_t> count(n), partner;
            std::vector<Vec3> spring;
            for (std::size_t j = 0; j < n; ++j) {
              count[j] = static_cast<std::int64_t>(gr_.hist[j].size() + other[j].size());
              const std::vector<ContactHistory>* lists[2] = {&gr_.hist[j], &other[j]};
              for (const auto* list : lists)
                for (const auto& c : *list) {
                  partner.push_back(c.partner);
                  spring.push_back(c.xi);
                }
            }
            h5_write_int64(g.get(), "contactCount", count.data(), n, ctx);
            if (!partner.empty()) {
              h5_write_int64(g.get(), "contactPartner", partner.data(), partner.size(), ctx);
              h5_write_doubles(g.get(), "contactSpring", flat(spring).data(), spring.size(), 3, ctx);
            }
          }
        }
        if (H5Fflush(f.get(), H5F_SCOPE_GLOBAL) < 0) throw Error(Status::SPHDEM_ERR_IO, path + ": cannot finish the file image");
        const ssize_t n = H5Fget_file_image(f.get(), nullptr, 0);
        if (n <= 0) throw Error(Status::SPHDEM_ERR_IO, path + ": cannot finish the file image");
        image.resize(static_cast<std::size_t>(n));
        if (H5Fget_file_image(f.get(), image.data(), image.size()) != n) throw Error(Status::SPHDEM_ERR_IO, path + ": cannot copy the file image");
      } catch (...) {
        f.close();
        throw;
      }
      f.close();
    }
  }
  // both files to their temporary names first, then renamed into place: a failure before the
  // renames (memory, disk) leaves the earlier pair as it was
  const std::string text = xdmf_text(path, t_, fl_.size(), wl_.size(), gr_.size(), !fl_.eps.empty(), !gr_.eps.empty());
  const std::string xpath = stem_of(path) + ".xdmf", xtmp = xpath + ".tmp";
  write_file_bytes(tmp, image.data(), image.size());
  try {
    write_file_bytes(xtmp, text.data(), text.size());
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  try {
    atomic_replace(tmp, path);
  } catch (...) {
    std::remove(xtmp.c_str());
    throw;
  }
  atomic_replace(xtmp, xpath);
}

namespace {
void check_ids(const std::vector<std::int64_t>& id, const std::string& ctx) {
  std::set<std::int64_t> seen;
  for (auto i : id) {
    if (i < 0) throw Error(Status::SPHDEM_ERR_INPUT, ctx + "/id: negative id " + std::to_string(i));
    if (!seen.insert(i).second) throw Error(Status::SPHDEM_ERR_INPUT, ctx + "/id: duplicate id " + std::to_string(i));
  }
}
void check_n(std::size_t n, std::size_t expect, const std::string& ctx, const std::string& name) {
  if (n != expect)
    throw Error(Status::SPHDEM_ERR_INPUT, ctx + "/" + name + ": " + std::to_string(n) + " entries, but position has " + std::to_string(expect));
}
}  // namespace

namespace {
// libhdf5 1.10.8 can read out of bounds on some corrupted object headers (fuzzing found a heap
// overflow inside H5Aexists). So that a corrupted file can never crash the host process, the file
// is first read in a child process; only if that child survives is it read here. Called with the
// HDF5 mutex held, so the child (a copy of this thread alone) finds HDF5 idle.
bool probe_survives(const std::function<void()>& read_all) {
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) return true;  // no probe possible: read directly
  if (pid == 0) {
    try {
      read_all();
    } catch (...) {
    }
    ::_exit(0);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  // a crash is a signal, or (under a sanitizer, which reports and exits) a non-zero exit status
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}
}  // namespace

void Solver::read(const std::string& path) {
  if (state_ != State::Created) throw Error(Status::SPHDEM_ERR_STATE, "read: particles can only be loaded before initialize");
  if (!fl_.id.empty() || !gr_.id.empty() || !wl_.id.empty())
    throw Error(Status::SPHDEM_ERR_STATE, "read: the solver already holds particles");
  std::lock_guard<std::mutex> lock(h5_mutex());
  const bool safe = probe_survives([&] {
    Solver probe;
    probe.params_ = params_;
    probe.read_locked(path);
  });
  if (!safe)
    throw Error(Status::SPHDEM_ERR_INPUT, path + ": corrupted HDF5 file (reading it crashed the HDF5 library in a probe process)");
  read_locked(path);
}

void Solver::read_locked(const std::string& path) {
  H5Quiet quiet;
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw Error(Status::SPHDEM_ERR_IO, path + ": cannot open (missing or unreadable)");
  }
  if (H5Fis_hdf5(path.c_str()) <= 0) throw Error(Status::SPHDEM_ERR_INPUT, path + ": not an HDF5 file (truncated or corrupted?)");
  // H5F_CLOSE_STRONG: closing the file closes every object HDF5 still holds in it, including
  // those a failed open of a corrupted dataset leaves behind (found by fuzzing: without it each
  // rejected file leaked ~5 kB)
  const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_fclose_degree(fapl, H5F_CLOSE_STRONG);
  H5Id f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl), H5Id::File);
  H5Pclose(fapl);
  if (!f.ok()) throw Error(Status::SPHDEM_ERR_INPUT, path + ": cannot open as HDF5 (truncated or corrupted?)");
  const std::string fmt = h5_read_attr_string(f.get(), "format");
  if (fmt != "sphdem-particles") throw Error(Status::SPHDEM_ERR_INPUT, path + ": not a sphdem particle file (attribute 'format' is '" + fmt + "')");
  std::int64_t ck = 0;
  h5_read_attr_int64(f.get(), "checkpoint", ck);
  double t = 0;
  h5_read_attr_double(f.get(), "time", t);
  if (!std::isfinite(t)) throw Error(Status::SPHDEM_ERR_INPUT, path + ": attribute 'time' is not finite");
  // staged into locals; the solver is changed only when everything read and validated
  FluidSet fl;
  WallSet wl;
  GrainSet gr;
  std::vector<double> buf;
  auto vec_field = [&](hid_t g, const std::string& ctx, const std::string& name, std::size_t n, std::vector<Vec3>& out, bool required) {
    if (!h5_has(g, name)) {
      if (required) throw Error(Status::SPHDEM_ERR_INPUT, ctx + ": missing dataset '" + name + "'");
      out.assign(n, Vec3::Zero());
      return false;
    }
    check_n(h5_read_doubles(g, name, buf, 3, ctx), n, ctx, name);
    for (double x : buf)
      if (!std::isfinite(x)) throw Error(Status::SPHDEM_ERR_INPUT, ctx + "/" + name + ": non-finite value");
    out = unflat(buf);
    return true;
  };
  auto sc_field = [&](hid_t g, const std::string& ctx, const std::string& name, std::size_t n, std::vector<double>& out, bool required, double dflt, bool positive) {
    if (!h5_has(g, name)) {
      if (required) throw Error(Status::SPHDEM_ERR_INPUT, ctx + ": missing dataset '" + name + "'");
      out.assign(n, dflt);
      return false;
    }
    check_n(h5_read_doubles(g, name, out, 1, ctx), n, ctx, name);
    for (std::size_t i = 0; i < n; ++i) {
      if (!std::isfinite(out[i])) throw Error(Status::SPHDEM_ERR_INPUT, ctx + "/" + name + ": entry " + std::to_string(i) + " is not finite");
      if (positive && !(out[i] > 0))
        throw Error(Status::SPHDEM_ERR_INPUT, ctx + "/" + name + ": entry " + std::to_string(i) + " is " + std::to_string(out[i]) + ", must be positive");
    }
    return true;
  };
  auto ids = [&](hid_t g, const std::string& ctx, std::size_t n, std::vector<Index>& out) {
    if (!h5_has(g, "id")) {
      out.resize(n);
      for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<Index>(i);
      return;
    }
    check_n(h5_read_int64(g, "id", out, ctx), n, ctx, "id");
    check_ids(out, ctx);
  };
  bool checkpoint = ck != 0;
  if (h5_has(f.get(), "fluid")) {
    H5Id g(H5Gopen2(f.get(), "fluid", H5P_DEFAULT), H5Id::Group);
    const std::string ctx = path + ":/fluid";
    if (!g.ok()) throw Error(Status::SPHDEM_ERR_INPUT, ctx + ": cannot open group");
    const std::size_t n = h5_read_doubles(g.get(), "position", buf, 3, ctx);
    for (double x : buf) if (!std::isfinite(x)) throw Error(Status::SPHDEM_ERR_INPUT, ctx + "/position: non-finite value");
    fl.x = unflat(buf);
    ids(g.get(), ctx, n, fl.id);
    vec_field(g.get(), ctx, "velocity", n, fl.v, false);
    sc_field(g.get(), ctx, "mass", n, fl.m, true, 0, true);
    const double rho0 = params_.real("constant/transportProperties/rho");
    sc_field(g.get(), ctx, "density", n, fl.rho, false, rho0, true);
    if (checkpoint) {
      vec_field(g.get(), ctx, "acceleration", n, fl.a, true);
      sc_field(g.get(), ctx, "densityRate", n, fl.drho, true, 0, false);
      sc_field(g.get(), ctx, "smoothingLength", n, fl.h, true, 0, true);
      // (pressure: written for the reader, not read back: the equation of state gives it from rho and eps)
      if (h5_has(g.get(), "porosity")) sc_field(g.get(), ctx, "porosity", n, fl.eps, true, 1, true);
    } else {
      fl.a.assign(n, Vec3::Zero());
      fl.drho.assign(n, 0.0);
      fl.h.assign(n, 0.0);
    }
    if (h5_has(g.get(), "externalForce")) vec_field(g.get(), ctx, "externalForce", n, fl.f_ext, true);
    fl.omega.assign(n, 1.0);
  }
  if (h5_has(f.get(), "walls")) {
    H5Id g(H5Gopen2(f.get(), "walls", H5P_DEFAULT), H5Id::Group);
    const std::string ctx = path + ":/walls";
    if (!g.ok()) throw Error(Status::SPHDEM_ERR_INPUT, ctx + ": cannot open group");
    const std::size_t n = h5_read_doubles(g.get(), "position", buf, 3, ctx);
    for (double x : buf) if (!std::isfinite(x)) throw Error(Status::SPHDEM_ERR_INPUT, ctx + "/position: non-finite value");
    wl.x = unflat(buf);
    ids(g.get(), ctx, n, wl.id);
    vec_field(g.get(), ctx, "velocity", n, wl.u, false);
    // (all at rest: held as no velocities, as the solver holds them)
    if (std::all_of(wl.u.begin(), wl.u.end(), [](const Vec3& u) { return u[0] == 0.0 && u[1] == 0.0 && u[2] == 0.0; })) release(wl.u);
    sc_field(g.get(), ctx, "mass", n, wl.m, true, 0, true);
    wl.h.assign(n, 0.0);
    wl.P.assign(n, 0.0);
    wl.rho.assign(n, 0.0);
  }
  if (h5_has(f.get(), "grains")) {
    H5Id g(H5Gopen2(f.get(), "grains", H5P_DEFAULT), H5Id::Group);
    const std::string ctx = path + ":/grains";
    if (!g.ok()) throw Error(Status::SPHDEM_ERR_INPUT, ctx + ": cannot open group");
    const std::size_t n = h5_read_doubles(g.get(), "position", buf, 3, ctx);
    for (double x : buf) if (!std::isfinite(x)) throw Error(Status::SPHDEM_ERR_INPUT, ctx + "/position: non-finite value");
    gr.x = unflat(buf);
    ids(g.get(), ctx, n, gr.id);
    vec_field(g.get(), ctx, "velocity", n, gr.v, false);
    const bool hasd = sc_field(g.get(), ctx, "diameter", n, gr.d, false, 0, true);
    if (!hasd) {
      const double d0 = params_.real("constant/grainProperties/diameter");
      gr.d.assign(n, d0);
    }
    const bool hasr = sc_field(g.get(), ctx, "density", n, gr.rho_p, false, 0, true);
    if (!hasr) gr.rho_p.assign(n, params_.real("constant/grainProperties/rho"));
    gr.m.resize(n);
    for (std::size_t j = 0; j < n; ++j) gr.m[j] = gr.rho_p[j] * kPi * gr.d[j] * gr.d[j] * gr.d[j] / 6.0;
    if (checkpoint) {
      vec_field(g.get(), ctx, "acceleration", n, gr.a, true);
      vec_field(g.get(), ctx, "contactForce", n, gr.f_contact, true);
      vec_field(g.get(), ctx, "fluidForce", n, gr.f_fluid, true);
      vec_field(g.get(), ctx, "dragForce", n, gr.f_drag, true);
      if (h5_has(g.get(), "porosity")) {
        sc_field(g.get(), ctx, "porosity", n, gr.eps, true, 1, true);
        vec_field(g.get(), ctx, "fluidVelocity", n, gr.uf, true);
        sc_field(g.get(), ctx, "shepard", n, gr.shepard, true, 0, false);
      }
      if (h5_has(g.get(), "dragTime")) sc_field(g.get(), ctx, "dragTime", n, gr.t_drag, true, 1e300, true);
    } else {
      gr.a.assign(n, Vec3::Zero());
      gr.f_contact.assign(n, Vec3::Zero());
      gr.f_fluid.assign(n, Vec3::Zero());
      gr.f_drag.assign(n, Vec3::Zero());
    }
    if (h5_has(g.get(), "externalForce")) vec_field(g.get(), ctx, "externalForce", n, gr.f_ext, true);
    if (h5_has(g.get(), "angularVelocity")) {
      vec_field(g.get(), ctx, "angularVelocity", n, gr.w, true);
      if (checkpoint) {
        vec_field(g.get(), ctx, "angularAcceleration", n, gr.alpha, true);
        vec_field(g.get(), ctx, "torque", n, gr.torque, true);
      }
    }
    if (checkpoint && h5_has(g.get(), "contactCount")) {
      std::vector<std::int64_t> count, partner;
      if (h5_read_int64(g.get(), "contactCount", count, ctx + "/contactCount") != n)
        throw Error(Status::SPHDEM_ERR_INPUT, ctx + "/contactCount: expected one entry per grain");
      const std::size_t np = h5_has(g.get(), "contactPartner") ? h5_read_int64(g.get(), "contactPartner", partner, ctx + "/contactPartner") : 0;
      std::vector<double> sp;
      const std::size_t ns = h5_has(g.get(), "contactSpring") ? h5_read_doubles(g.get(), "contactSpring", sp, 3, ctx + "/contactSpring") : 0;
      std::int64_t total = 0;
      for (auto c : count) {
        if (c < 0) throw Error(Status::SPHDEM_ERR_INPUT, ctx + "/contactCount: negative count");
        total += c;
      }
      if (static_cast<std::size_t>(total) != np || np != ns)
        throw Error(Status::SPHDEM_ERR_INPUT, ctx + "/contactPartner, contactSpring: their lengths do not match contactCount");
      gr.hist.assign(n, {});
      std::size_t q = 0;
      for (std::size_t j = 0; j < n; ++j)
        for (std::int64_t c = 0; c < count[j]; ++c, ++q) {
          ContactHistory h;
          h.partner = partner[q];
          h.xi = Vec3(sp[3 * q], sp[3 * q + 1], sp[3 * q + 2]);
          if (!h.xi.allFinite()) throw Error(Status::SPHDEM_ERR_INPUT, ctx + "/contactSpring: non-finite value");
          gr.hist[j].push_back(h);
        }
    }
  }
  if (fl.id.empty() && gr.id.empty() && wl.id.empty()) throw Error(Status::SPHDEM_ERR_INPUT, path + ": the file holds no particles");
  // commit
  fl_ = std::move(fl);
  wl_ = std::move(wl);
  gr_ = std::move(gr);
  springs_hot_ = false;  // the file's springs are the only ones
  hist_mirrored_ = false;
  ++grain_gen_;
  ++fluid_gen_;
  auto next = [](const std::vector<Index>& id) { Index m = -1; for (auto i : id) m = std::max(m, i); return m + 1; };
  next_id_[0] = next(fl_.id);
  next_id_[1] = next(gr_.id);
  next_id_[2] = next(wl_.id);
  std::int64_t v = 0;
  if (h5_read_attr_int64(f.get(), "nextIdFluid", v)) next_id_[0] = std::max(next_id_[0], v);
  if (h5_read_attr_int64(f.get(), "nextIdGrain", v)) next_id_[1] = std::max(next_id_[1], v);
  if (h5_read_attr_int64(f.get(), "nextIdWall", v)) next_id_[2] = std::max(next_id_[2], v);
  h5_read_attr_int64(f.get(), "lostFluid", lost_[0]);
  h5_read_attr_int64(f.get(), "lostGrain", lost_[1]);
  t_ = t;
  if (checkpoint) {
    std::int64_t st = 0;
    h5_read_attr_int64(f.get(), "step", st);
    nstep_ = st;
    h5_read_attr_double(f.get(), "dtFirst", dt_first_);
    restart_loaded_ = true;
  }
}

}  // namespace sphdem
