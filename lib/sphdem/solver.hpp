// sphdem — the solver: one independent simulation (no global state; several live side by side).
//
// Lifecycle: construct -> set parameters / add particles -> initialize() -> step()... The solver
// owns the time loop: advance(dt_host) sub-cycles under the stability limits.
//
// Step (one force evaluation): kick-drift-kick for positions and velocities, with the density
// drifted like a position (Stormer-Verlet for the acoustic rho-v pair):
//   v += dt/2 a;  x += dt v;
//   rho += dt Drho(x, v)           (continuity with the half-step velocity, in the first pass);
//   a = a(x, rho, v + dt/2 a_old)  (velocity-dependent terms use the predicted velocity);
//   v += dt/2 a.
// densityIntegration trapezoidal (smoothingLength constant, with artificial viscosity): the
// density is predicted, rho += dt Drho_old, with the drift; the force pass computes Drho from the
// same pairs as a (v + dt/2 a_old, as the other velocity terms) and corrects the prediction to
// rho_old + dt/2 (Drho_old + Drho): one pair pass a step instead of two.
// The force evaluation runs only the stages of the active effects (see build_stages()).
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "grid.hpp"
#include "kernel.hpp"
#include "parallel.hpp"
#include "params.hpp"
#include "profile.hpp"
#include "filter.hpp"
#include "state.hpp"

namespace sphdem {

// Damping ratio of a linear spring-dashpot contact with restitution coefficient e:
// zeta = -ln e / sqrt(pi^2 + ln^2 e) (the dashpot is beta = 2 zeta sqrt(k m_red)).
inline double restitution_damping_ratio(double e) {
  const double le = std::log(e);
  return -le / std::sqrt(kPi * kPi + le * le);
}

enum class Phase { Fluid = 0, Grain = 1, Wall = 2 };
struct CopyBatch;  // (solver.cpp: the backup's copies, in one parallel region)

struct Effects {
  bool fluid = false, viscosity = false, artificialViscosity = false, gravity = false;
  bool walls = false, grains = false, contacts = false, coupling = false, drag = false;
  bool twoWay = false, damping = false;
  bool addedMass = false, lift = false, friction = false, rollingResistance = false;
  bool rotation() const { return friction || rollingResistance; }
  std::vector<std::string> names() const;
};

enum class ViscModel { Morris, Monaghan };
enum class DragModel { Stokes, DiFelice, SchillerNaumann, ErgunWenYu, Beetstra };
enum class ContactModel { Linear, Hertz };

// Everything the hot loops need, resolved once at initialize().
struct Model {
  KernelType kernel = KernelType::WendlandC2;
  double rho0 = 1000, nu = 1e-6, mu = 1e-3, cs = 10, gamma = 7, B = 0;
  double hfac = 1.5, eta = 0.01;
  // smoothingLength constant: every fluid and wall particle has h = h_uniform for the whole run
  // (Omega = 1); the pair loops take it as a scalar and the pack holds no per-slot h, 1/h, 4h^2, 1/Omega
  bool h_const = false;
  double h_uniform = 0;
  // densityIntegration trapezoidal (h_const only): the step predicts rho^n + dt Drho^n for the
  // pressure, and the momentum pass, which computes Drho^{n+1} from the same pairs, corrects it to
  // rho^n + dt/2 (Drho^n + Drho^{n+1}): one pair pass per step instead of two
  bool rho_trap = false;
  static constexpr double kTrapezoidalMinAlpha = 0.1;  // (the artificial viscosity it needs: see resolve_model)
  ViscModel visc = ViscModel::Morris;
  double alpha_art = 0.0;
  Vec3 g = Vec3(0, 0, -9.81);
  // grains
  ContactModel contact = ContactModel::Linear;
  double kn = 0, damping = 0, restitution = -1;  // restitution < 0: use damping
  double E_eff = 0;                               // Hertz: E* = E / (2 (1 - nu^2)) of a like pair
  double mu_fric = 0, kt_ratio = 2.0 / 7.0;       // friction: Coulomb coefficient, k_t / k_n
  double mu_roll = 0;                             // rollingResistance coefficient
  int substeps = 1;                               // DEM sub-steps per fluid step
  bool rigid = false;
  double release_time = -1e300;
  struct Plane { std::string name; Vec3 p, n; };
  std::vector<Plane> planes;
  // coupling
  bool hc_constant = true;
  double hc = 0;
  double eps_min = 0.37, shepard_min = 0.5, min_resolution = 1.0;
  DragModel drag = DragModel::Stokes;
  bool drag_implicit = false;
  double c_added = 0.5;                           // addedMass coefficient
  bool lift_mei = true;                           // lift: Mei (1992) correction of Saffman
  // numerics
  double maxCo = 0.3, k_visc = 0.125, k_force = 0.25, k_contact = 0.02, k_drag = 0.2;
  double safety = 1.0, max_dt = 1e300;
  double damp_tau = 0, damp_end = -1e300;
  bool adjust_dt = true;
  double fixed_dt = 0;
  double rho_ratio_min = 0.7, rho_ratio_max = 1.4, dt_collapse = 1e-3;
  bool backup = true;
  int threads = 0, sort_interval = 20;
  double grain_sort_spread = 0.1;  // parallel/grainSortSpread
  bool learned_shares = true;  // system/sphSchemes/parallel/threadShares measured
  double fluid_skin = 0.05;                       // neighbourSkin: a fraction of the support 2 h_max
  double contact_skin = 0.1;                      // contact list skin, a fraction of the largest diameter
  bool remove_lost = false;
};

struct StepInfo {
  double dt = 0;
  std::string limiter;      // name of the constraint that set dt
  double mean_neighbours = 0;
};

class Solver {
 public:
  enum class State { Created, Initialized, Failed };

  Solver();
  ~Solver();
  Solver(const Solver&) = delete;
  Solver& operator=(const Solver&) = delete;

  ParamStore& params() { return params_; }
  const ParamStore& params() const { return params_; }
  State state() const { return state_; }

  // Particles (allowed before and after initialize). Return the first new id.
  Index add_fluid(std::size_t n, const double* x, const double* v, const double* m,
                  const double* rho);
  Index add_walls(std::size_t n, const double* x, const double* m, const double* u);
  Index add_grains(std::size_t n, const double* x, const double* v, const double* d,
                   const double* rho_p);
  std::size_t remove(Phase ph, std::size_t n, const Index* ids);

  void initialize();
  // One leapfrog step with the given dt (<= 0: the stable dt). Returns the dt taken.
  double step_once(double dt = 0.0);
  // Advance by dt_host, sub-cycling under the stability limits (the last sub-step is shortened to
  // land exactly on t + dt_host). Returns the number of sub-steps.
  long long advance(double dt_host);
  double stable_dt(std::string* limiter = nullptr) const;

  double time() const { return t_; }
  long long step_count() const { return nstep_; }
  long long contact_list_builds() const { return cl_.builds; }  // how often the contact list was rebuilt
  long long grain_resorts() const { return grain_resorts_; }  // how often the grains were re-sorted
  // how many steps kept the contact list although a grain had crossed a periodic face since its build
  long long contact_list_crossed_reuses() const { return cl_.crossed_reuses; }
  long long fluid_pack_builds() const { return fp_.builds; }     // how often the fluid's neighbour structure was built
  const StepInfo& last_step() const { return info_; }
  const Effects& effects() const { return eff_; }
  const Model& model() const { return mdl_; }
  const Box& box() const { return box_; }
  Profile& profile() { return prof_; }

  const FluidSet& fluid() const { return fl_; }
  // (the springs are copied into gr_.hist first where the contact list holds them)
  const GrainSet& grains() const {
    const_cast<Solver*>(this)->springs_to_hist();
    return gr_;
  }
  const WallSet& walls() const { return wl_; }
  FluidSet& fluid_mut() { return fl_; }
  GrainSet& grains_mut() { return gr_; }  // (its springs, gr_.hist, may be stale: see grains())

  // Field access by name in persistent-id order (for the C ABI).
  std::size_t count(Phase ph) const;
  int field_components(Phase ph, const std::string& name) const;  // 0: unknown
  void field_copy(Phase ph, const std::string& name, double* out) const;
  void field_set(Phase ph, const std::string& name, const double* in);
  void ids_copy(Phase ph, Index* out) const;
  static std::vector<std::string> field_names(Phase ph);

  // Diagnostics
  double kinetic_energy(Phase ph) const;
  Vec3 momentum(Phase ph) const;
  std::string failure() const { return failure_; }

  // Checkpoint / results (HDF5). write() is atomic (temporary file + rename).
  void write(const std::string& path) const;
  void read(const std::string& path);  // before initialize: load the state of a write()
  void read_locked(const std::string& path);  // the reader itself (HDF5 mutex held)

  void set_time(double t) { t_ = t; }
  std::int64_t lost(Phase ph) const { return ph == Phase::Fluid ? lost_[0] : lost_[1]; }

 private:
  friend struct SolverAccess;  // tests
  void resolve_model();
  void resolve_effects();
  void build_stages();
  void compute_forces();
  void check_state();  // blow-up guard; throws NumericError
  void build_fluid_pack();
  std::size_t compact_fluid_pack(std::size_t nc0, int nt);
 public:
  // The Tait pressure of a fluid particle from its superficial density and porosity (the step's
  // equation of state, evaluated where it is needed: no per-particle array holds it).
  static double tait_pressure(double rho, double eps, double rho0, double B, double gamma) {
    const double ratio = rho / (eps * rho0);
    if (gamma == 7.0) {
      const double x2 = ratio * ratio, x4 = x2 * x2;
      return B * (x4 * x2 * ratio - 1.0);
    }
    return B * (std::pow(ratio, gamma) - 1.0);
  }
  double fluid_pressure(std::size_t i) const {
    return tait_pressure(fl_.rho[i], fl_.eps.empty() ? 1.0 : fl_.eps[i], mdl_.rho0, mdl_.B, mdl_.gamma);
  }
 private:
  void set_constant_h();
  double hfac_of(double mass) const;
  void check_constant_h(double h, const std::string& who) const;
  // grain_kick: the step's kick writes the grains' new positions and velocities (and angular
  // velocities) into the backup's arrays and swaps them in (the old ones are then the backup: no
  // copy), and their contact forces (angular accelerations, torques), which the step's force
  // evaluation rewrites for every grain, are swapped out after the kick (see step_once)
  void save_backup(bool grain_kick);
  // a grid spans at most the domain and a box length beyond each face (CellGrid::clip_lo)
  void clip_grid(CellGrid& g) const {
    const Vec3 L = box_.length();
    g.clip_lo = box_.lo - L;
    g.clip_hi = box_.hi + L;
  }
  void restore_backup();
  void sort_particles();
  void wrap_periodic(bool grains = true);  // grains: false where the step's kick wrapped them
  // half > 0: stage_body_forces also gives the grains the step's second half-kick (v += half a,
  // w += half alpha) and tests their state for the guard (checked; bad, out: the lowest index of a
  // grain with a non-finite x, v or a, and of one outside the domain; n: none), which check_state
  // then takes instead of its own pass over them
  struct FusedKick {
    double half = 0;
    bool checked = false;
    std::int64_t bad = 0, out = 0;
  } fused_;
  std::string diagnose_fluid(std::size_t a) const;

  // stages
  void stage_grain_pack();
  void stage_fluid_h();            // smoothing length from the estimated new density
  void stage_fluid_porosity();     // eps at fluid particles (coupling)
  void stage_fluid_pack();         // neighbour structure: owned + periodic images + walls
  void stage_walls_velocity();     // no-slip partner velocity for the continuity pass
  void stage_fluid_continuity();   // Omega, Drho/Dt, rho^{n+1}
  void stage_fluid_eos();          // pressure; packed fields for the momentum pass
  void stage_walls_pressure();     // wall pressure and viscous partner velocity
  void stage_walls_both();         // both in one pass (densityIntegration trapezoidal)
  void stage_fluid_forces();       // momentum: pressure, viscosity, artificial viscosity
  void wall_extrapolate(bool with_pressure, bool sole = false);
  void stage_contacts();
  void dem_substeps(double dt);    // grain-only sub-cycles inside a fluid step (substeps > 1)
  void stage_coupling();
  void stage_reaction();
  void stage_body_forces();

  ParamStore params_;
  State state_ = State::Created;
  Effects eff_;
  Model mdl_;
  Box box_;
  Profile prof_;
  FluidSet fl_;
  WallSet wl_;
  GrainSet gr_;
  Index next_id_[3] = {0, 0, 0};
  double t_ = 0;
  long long nstep_ = 0;
  long long grain_resorts_ = 0;  // re-sorts of the grains that permuted them
  double dt_first_ = 0;
  double dt_pending_ = 0;  // dt of the step under way (predictors)
 public:
  double dt_pending_public() const { return dt_pending_; }
  // half the step for the grains' velocity predictor (0 once sub-steps have completed the grains'
  // step); the time over which contact springs accumulate in the next contact evaluation
  double grain_half() const { return grains_done_ ? 0.0 : 0.5 * dt_pending_; }
  double contact_dt_ = 0.0;
  bool grains_done_ = false;
  double max_overlap_ = 0.0;
  std::vector<Vec3> a_hold_;  // sub-steps: the grains' non-contact acceleration  // largest relative overlap delta/R* of the last contact evaluation (Hertz dt)
  template <class Law, bool Fric, bool Roll> void contacts_loop();

 private:
  StepInfo info_;
  std::string failure_;
  bool restart_loaded_ = false;
  std::int64_t lost_[2] = {0, 0};
  struct Stage { std::string name; void (Solver::*fn)(); };
  std::vector<Stage> stages_;

 public:
  // Neighbour structures (internal, public for the module implementations).
  struct FluidPacked {
    std::vector<double> x, y, z, vx, vy, vz, m, rho, h, ih, irho, P, pterm, iomega, eps;
    // +inf for fluid slots, -1 for walls: the coupling's kind test (held with coupling only)
    std::vector<double> fcut;
    std::vector<double> apx, apy, apz;  // pressure + viscous acceleration (coupling)
    // per owned particle: its neighbours in the last continuity pass (capped at 65535), the pair
    // loops' estimate of its work for their split between threads (results do not depend on it)
    std::vector<std::uint16_t> ncnt;
    big_vector<std::int32_t> src;  // owned index or -1 - wall index
    std::vector<std::int32_t> owned_slot;  // packed slot of each owned particle
    std::vector<std::int32_t> wall_slots;    // packed slots of the walls near the fluid (not images)
    std::vector<std::int32_t> wall_images;   // packed slots of the walls' periodic images
    big_vector<std::int32_t> wall_primary;  // per wall: its own packed slot (held where the pack has wall images)
    // per slot: its periodic image (shift_code) and its cell at the build (slot_cell); cand and
    // order (the candidates and their cell order) and the grid's per-candidate cells exist only
    // during a build (and a re-sort), in the room the masks free
    big_vector<std::uint8_t> shift;
    big_vector<std::int32_t> slot_cell;
    big_vector<PackSource> cand;
    big_vector<std::int32_t> order;
    CellGrid grid;
    double hmax = 0;
    // smoothingLength constant with every slot's mass the same, bit for bit (set at each build; 0
    // otherwise): the pair loops take m_b out of their sums instead of loading it per neighbour
    double m_uniform = 0;
    // Reuse across steps (neighbourSkin): the candidates, slots, grid and masks built at generation
    // built_gen with cut-offs 2h + skin serve while the solver's fluid_gen_ is unchanged and
    // 2 (drift + dh) < skin; a step that reuses them ('reused') refreshes the slots' fields only,
    // and its passes replay the masks from the slots' cells at the build (slot_cell).
    double skin = 0;
    std::uint64_t built_gen = ~std::uint64_t{0};
    bool reused = false;
    // A fluid particle that crosses a periodic face keeps its slots: per owned particle, the box
    // lengths (a shift code, 13: none) to add to its wrapped position to get the position the
    // slots follow since the build, continuous (held in periodic boxes that reuse the structure;
    // 'wrapped': some particle has crossed since the build).
    big_vector<std::uint8_t> unwrap;
    bool wrapped = false;
    long long builds = 0;
    bool has_irho = true;  // irho is held (Morris viscosity, coupling)
    bool has_rho = true;   // rho is held (artificial or Monaghan viscosity)
    bool has_P = true;     // P is held (coupling)
    bool has_fcut = true;  // fcut is held (coupling)
    std::int32_t cell_of_slot(std::int32_t s) const { return slot_cell[s]; }
    // the image shift of slot s: (sx + 1) + 3 (sy + 1) + 9 (sz + 1), sx, sy, sz in {-1, 0, 1}
    static std::uint8_t shift_code(int sx, int sy, int sz) {
      return static_cast<std::uint8_t>((sx + 1) + 3 * (sy + 1) + 9 * (sz + 1));
    }
    static std::uint8_t shift_code(const PackSource& c) { return shift_code(c.shift[0], c.shift[1], c.shift[2]); }
    // the shift on axis ax of code k
    static int shift_axis(int k, int ax) { return ax == 0 ? k % 3 - 1 : ax == 1 ? (k / 3) % 3 - 1 : k / 9 - 1; }
    PackSource source(std::int32_t s) const {
      const int k = shift.empty() ? 13 : shift[s];  // (empty: no periodic images in the pack)
      return {src[s], {static_cast<std::int8_t>(shift_axis(k, 0)), static_cast<std::int8_t>(shift_axis(k, 1)),
                       static_cast<std::int8_t>(shift_axis(k, 2))}};
    }
    // frees the masks (before a build or a re-sort allocates its scratch in their room)
    void free_masks() {
      release(cmask);
      release(wmask);
    }
    // The filters' masks (filter.hpp, MaskWriter) of each owned particle's gather, recorded by the
    // continuity pass and replayed by the momentum pass, from byte cmask_at[a]; of each wall slot's
    // (wall_slots[q]), recorded by the velocity pass and replayed by the pressure pass, from
    // wmask_at[q]. The pack sizes them exactly (the counts of the cell ranges each query visits).
    // Valid while *_epoch equals epoch, which each pack advances.
    big_vector<std::uint8_t> cmask, wmask;
    std::vector<std::int64_t> cmask_at, wmask_at;
    std::uint64_t epoch = 0, cmask_epoch = 0, wmask_epoch = 0;
  } fp_;
  // The learned shares of the pair loops' contiguous splits between threads (parallel.hpp)
  struct Balance {
    SplitShares continuity, momentum, wall_velocity, wall_pressure, contacts;
  } balance_;
  struct GrainPacked {
    std::vector<double> x, y, z, vx, vy, vz, d, m, V;
    std::vector<double> fsx, fsy, fsz;  // f_j / S_j of the source grain (twoWay)
    std::vector<std::int32_t> src;
    std::vector<std::int32_t> owned_slot;
    big_vector<PackSource> cand;
    big_vector<std::int32_t> order;
    CellGrid grid;
    // natural: the slots are the candidates in their own order (owned grain i is slot i, then the
    // images), and bx/by/bz hold the positions in the grid's order for the search; otherwise the
    // slots are in the grid's order
    bool natural = false;
    std::vector<double> bx, by, bz, br;
    std::vector<std::int64_t> bk;  // (keys, radii: the contact list's build)
    // natural packing (the contacts): everything the contact loop reads of a slot, in two cache
    // lines (the loop is bound by memory, and a partner read from nine arrays cost nine lines)
    struct alignas(64) Slot {
      double x, y, z, r;     // position (image shifted), radius
      double vx, vy, vz, m;  // velocity predicted to the end of the step (normal dashpot), mass
      double wx, wy, wz, I;  // angular velocity, moment of inertia 0.1 m d^2 (rotation)
      double ux, uy, uz;     // mid-step velocity (the tangential slip; friction)
      double pad;
      // the part that changes only with the grain itself (not each step)
      void set_grain(double d, double mass) {
        r = 0.5 * d;
        m = mass;
        I = sphere_inertia(mass, d);
      }
    };
    std::vector<Slot> cs;
  };
  GrainPacked gpc_;  // for contacts (cell ~ d + skin)
  GrainPacked gpk_;  // for coupling (cell ~ 2 h_c)
  void pack_grains(GrainPacked& g, double range, bool natural);
  // positions and velocities of the packed slots from gr_; wrap (natural packing): the face
  // crossings per grain since the packing (ContactList::wrap), or none
  // list (natural packing, the list standing): fill only the images it names, each on the thread
  // that holds its grain
  void fill_grain_slots(GrainPacked& g, const std::int8_t* wrap = nullptr, bool list = false);
  void split_contact_images(int team);  // ContactList::img_* for a team of that many threads
  // Verlet list of the contacts, a half list: per grain (CSR over gr_ order), the packed slots of
  // gpc_ closer than r_i + r_j + skin when it was built whose key (partner id, periodic image) is
  // above the grain's own, so that each pair is evaluated once, by one of its two grains; reused
  // while the two grains that moved most since then have moved by less than the skin together and
  // the grains were not added, removed or resized (grain_gen_); a re-sort carries it over.
  // in_start: per grain, the range of the entries of the other grains that name it (its other side
  // of those pairs) in the canonical order of their owners' keys, and in_pos, per entry, its place
  // there; pf: in that order (at in_pos of the entry), the force on the owner and (with rotation,
  // the next element) the torque on the partner of the last evaluation, so that the pass that sums
  // them per partner reads them in sequence (scattered writes in the pair pass instead of scattered
  // reads); spr/son: per entry, the tangential spring (see springs_from_hist in dem.cpp).
  struct ContactList {
    std::vector<std::int32_t> start, slot;
    std::vector<std::int32_t> in_start, in_pos;
    std::vector<std::int32_t> own;  // per entry, the grain whose row holds it (AVX-512 builds)
    std::vector<std::int64_t> key;  // per packed slot: partner id * 27 + image code
    static std::int64_t make_key(Index id, int image) { return static_cast<std::int64_t>(id) * 27 + image; }
    static int image_code(const std::int8_t shift[3]) { return (shift[0] + 1) * 9 + (shift[1] + 1) * 3 + (shift[2] + 1); }
    static Index key_id(std::int64_t k) { return static_cast<Index>(k / 27); }
    static int key_image(std::int64_t k) { return static_cast<int>(k % 27); }
    std::vector<Vec3> pf;
    std::vector<Vec3> spr, pspr;         // springs per entry, per grain and plane (friction)
    std::vector<std::uint8_t> son, pon;  // whether that contact holds a spring
    std::vector<Vec3> x_ref;
    // the common displacement taken off in the reuse test (the centre of the displacements' box at
    // the step before; zero at a build): any vector keeps the test exact (see update_contact_pack)
    double u_shift[3] = {0, 0, 0};
    // the smallest distance, less the radius, from a plane of the grains that lay farther than their
    // radius and the skin from every plane at the build (infinite without planes)
    double plane_clear = 0;
    // per grain, 1 where it lay within its radius and the skin of a wall plane at the build: a
    // grain more than that from every plane has moved by less than its clearance (plane_clear)
    // while the list stands (the reuse test) and cannot touch one, so the contact pass skips its
    // planes' test
    std::vector<std::uint8_t> near_plane;
    // per grain and periodic axis, the box lengths k by which it moved across the periodic faces
    // since the build (x - x_ref = k L + a displacement within the skin), while any grain has: the
    // slots then hold the positions continued across the faces, and a grain that crossed reads
    // its partners as a new search would find them (see contacts_loop)
    std::vector<std::int8_t> wrap;
    bool wrapped = false;
    long long crossed_reuses = 0;  // steps that kept the list with such a crossing
    // the image slots that the list names, by the thread whose part of the grains' static split
    // holds the image's grain (img_at: per thread, its range of img_slot), for team img_team and
    // list epoch img_epoch: the slot fill then reads only its own grains (a 10k bed on two threads
    // measured 1.70 s with a static split of all images, 1.75 s filling each where the contact pass
    // reads it, 1.685 s so); the images that no entry names are not filled while the list stands
    std::vector<std::int32_t> img_at, img_slot, img_pos, img_list;  // (img_pos, img_list: scratch)
    int img_team = 0;
    std::uint64_t img_epoch = ~std::uint64_t{0};
    // scratch of a build (the old list's rows, partner ids and springs, carried over), of the
    // other side (where_o: the fill cursors; in_sort) and of a re-sort (where_t: the inverse
    // permutation; the r_* arrays), kept between them: no allocation once they have grown
    std::vector<std::int32_t> old_start, where_t, where_o;
    std::vector<Index> old_pid;
    std::vector<Vec3> old_spr;
    std::vector<std::uint8_t> old_son;
    std::vector<std::int32_t> r_slot;
    std::vector<Vec3> r_v3, r_v3b;
    std::vector<std::uint8_t> r_u8, r_npl;
    std::vector<std::pair<std::int64_t, std::int32_t>> in_sort;
    double dmax = 0;  // the largest diameter at the build (the skin is a fixed fraction of it)
    std::uint64_t gen = 0;
    bool valid = false;
    long long builds = 0;
    std::uint64_t epoch = 0;  // bumped at every build and re-sort (the entries' meaning changes)
  } cl_;
  // bumped whenever the fluid or wall particles, their order or their positions change other than
  // by the step's drift (the fluid pack is then rebuilt); fluid_drift_, fluid_dh_: bounds on how far
  // any fluid or wall particle has moved and how much any h has grown since the pack was built
  // (mutable: a write bumps it, so that the step after a write builds the structure as a run
  // restarted from that file does, and the two continue bit for bit)
  mutable std::uint64_t fluid_gen_ = 0;
  double fluid_drift_ = 0, fluid_dh_ = 0;
  std::uint64_t grain_gen_ = 0;  // bumped whenever the grains' indices or sizes change
  void update_contact_pack(double dmax);
  void remap_contact_list(const std::vector<std::int32_t>& order);  // the grains are re-sorted
  void build_incoming();  // in_start/in_pos from start/slot
  bool springs_hot_ = false;     // the springs live in cl_ (else in gr_.hist)
  bool hist_mirrored_ = false;   // gr_.hist holds a current copy of the springs in cl_
  void springs_from_hist();
  void springs_to_hist();
  void springs_to_cold();
  void springs_flat(std::vector<std::int32_t>& st, std::vector<ContactHistory>& flat) const;
  template <class F> void each_hot_spring(std::int64_t i, F&& f) const;
  void backup_springs_to_flat();  // before the list's entries change meaning mid-step
  void backup_rows_to_flat();     // Backup::rows into the flat form (at a restore)
  void list_rows(std::vector<std::int32_t>& st, std::vector<Index>& pid) const;  // the list's rows, partner ids
  bool backup_takes_rows();       // before the list changes: the backup takes its rows (Backup::rows) or goes flat
  void springs_unpend();  // the list's springs back from the backup (Backup::springs_pending)
  void backup_constant_fields(CopyBatch& c);
  void backup_coupling_fields(CopyBatch& c);
  void complete_backup(bool fluid_ids);  // before a re-sort or a removal changes what a partial backup left out
  struct Backup {
    double t = 0;
    long long nstep = 0;
    std::int64_t lost[2] = {0, 0};
    FluidSet fl;
    GrainSet gr;  // every field but hist, which is kept flat (one copy, no per-grain vectors):
    std::vector<std::int32_t> hist_start;  // per grain, CSR over hist_flat
    std::vector<ContactHistory> hist_flat;
    // or, where the contact list held the springs: a copy of its spring arrays, valid while the
    // list keeps the structure it had ('epoch'); a re-sort or a rebuild during the step first turns
    // it into the flat form above (hot = false)
    bool hot = false;
    std::uint64_t epoch = 0;
    // or, where a rebuild of the list replaced that structure: the old list's rows (old_start) and
    // its entries' partner ids (old_pid), which the rebuild computes to carry the springs over,
    // taken over with spr ... pon as they were ('rows'); written per grain only at a restore
    bool rows = false;
    std::vector<std::int32_t> old_start;
    std::vector<Index> old_pid;
    bool partial = false;   // the grains' ids, masses, sizes, densities and host forces were not copied
    // The fluid's ids and masses change only by a re-sort (a permutation: its order is kept, 4 bytes
    // a particle, not a copy of both, 16) or a removal (then copied, fl_ids; after the step's re-sort
    // if fl_ids_sorted)
    bool fl_ids = false, fl_ids_sorted = false, fl_sorted = false;
    std::vector<std::int32_t> fl_order;
    bool coupling = false;  // the grains' coupling fields were copied
    // the grains' x, v (w) are written by the step's kick into gr (and swapped), their f_contact
    // (alpha, torque) swapped after it: the backup is valid only from then on
    bool grain_kick = false;
    // with grain_kick and the springs in the list: its spring arrays were swapped into spr ... pon
    // (no copy) and the list's hold nothing until the step's contact pass reads these and writes
    // the list's (or springs_unpend() copies them back first)
    bool springs_pending = false;
    std::vector<Vec3> spr, pspr;
    std::vector<std::uint8_t> son, pon;
    bool valid = false;
  } backup_;
  double neighbour_sum_ = 0;
  std::vector<NeighbourScratch> scratch_;  // one per thread
  NeighbourScratch& scratch(int thread) { return scratch_[thread]; }
  // every thread's scratch sized for the queries of a grid just built (before the loops that use it)
  void reserve_scratch(const CellGrid& grid);
  void* ctx_ = nullptr;
};

}  // namespace sphdem
