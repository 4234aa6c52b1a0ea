// sphdem — the parameter declarations and the store. See params.hpp.
#include "params.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <utility>

namespace sphdem {

const char* param_type_name(ParamType t) {
  switch (t) {
    case ParamType::Real: return "real";
    case ParamType::Integer: return "integer";
    case ParamType::Bool: return "bool";
    case ParamType::Word: return "word";
    case ParamType::WordList: return "word list";
    case ParamType::Vector: return "vector";
    case ParamType::String: return "string";
    case ParamType::Dimensions: return "dimensions";
  }
  return "?";
}

std::string dims_string(const Dims& d) {
  std::ostringstream o;
  o << '[';
  for (int i = 0; i < 7; ++i) o << (i ? " " : "") << d[i];
  o << ']';
  return o.str();
}

namespace {

constexpr Dims D0{0, 0, 0, 0, 0, 0, 0};
constexpr Dims DLen{0, 1, 0, 0, 0, 0, 0};
constexpr Dims DTime{0, 0, 1, 0, 0, 0, 0};
constexpr Dims DVel{0, 1, -1, 0, 0, 0, 0};
constexpr Dims DAcc{0, 1, -2, 0, 0, 0, 0};
constexpr Dims DDens{1, -3, 0, 0, 0, 0, 0};
constexpr Dims DKinVisc{0, 2, -1, 0, 0, 0, 0};
constexpr Dims DStiff{1, 0, -2, 0, 0, 0, 0};   // N/m
constexpr Dims DDamp{1, 0, -1, 0, 0, 0, 0};    // N s/m
constexpr Dims DPress{1, -1, -2, 0, 0, 0, 0};  // Pa

constexpr double kInf = 1e308;

ParamSpec R(const std::string& path, Dims d, const char* unit, const char* def, double mn, double mx,
            const char* effect, const char* desc, bool excl = false, bool required = false) {
  ParamSpec s;
  s.path = path;
  s.type = ParamType::Real;
  s.dims = d;
  s.unit = unit;
  s.default_value = def;
  s.required = required;
  s.min = mn;
  s.max = mx;
  s.min_exclusive = excl;
  s.effect = effect;
  s.description = desc;
  return s;
}
ParamSpec I(const std::string& path, const char* def, double mn, double mx, const char* effect,
            const char* desc) {
  ParamSpec s;
  s.path = path;
  s.type = ParamType::Integer;
  s.dims = D0;
  s.unit = "-";
  s.default_value = def;
  s.min = mn;
  s.max = mx;
  s.effect = effect;
  s.description = desc;
  return s;
}
ParamSpec B(const std::string& path, const char* def, const char* effect, const char* desc) {
  ParamSpec s;
  s.path = path;
  s.type = ParamType::Bool;
  s.dims = D0;
  s.unit = "-";
  s.default_value = def;
  s.effect = effect;
  s.description = desc;
  return s;
}
ParamSpec W(const std::string& path, const char* def, std::vector<std::string> choices,
            const char* effect, const char* desc) {
  ParamSpec s;
  s.path = path;
  s.type = ParamType::Word;
  s.dims = D0;
  s.unit = "-";
  s.default_value = def;
  s.choices = std::move(choices);
  s.effect = effect;
  s.description = desc;
  return s;
}
ParamSpec WL(const std::string& path, const char* def, std::vector<std::string> choices,
             const char* effect, const char* desc) {
  ParamSpec s = W(path, def, std::move(choices), effect, desc);
  s.type = ParamType::WordList;
  return s;
}
ParamSpec V(const std::string& path, Dims d, const char* unit, const char* def, const char* effect,
            const char* desc, bool required = false) {
  ParamSpec s;
  s.path = path;
  s.type = ParamType::Vector;
  s.dims = d;
  s.unit = unit;
  s.default_value = def;
  s.required = required;
  s.effect = effect;
  s.description = desc;
  return s;
}
ParamSpec S(const std::string& path, const char* def, const char* effect, const char* desc) {
  ParamSpec s;
  s.path = path;
  s.type = ParamType::String;
  s.dims = D0;
  s.unit = "-";
  s.default_value = def;
  s.effect = effect;
  s.description = desc;
  return s;
}

std::vector<ParamSpec> build_specs() {
  const std::vector<std::string> effects = {
      "auto",    "fluid",   "viscosity", "artificialViscosity", "gravity",
      "walls",   "grains",  "contacts",  "coupling",            "drag",
      "twoWay",  "damping", "addedMass", "lift", "friction", "rollingResistance"};
  std::vector<ParamSpec> v;
  // ---- constant/transportProperties: the fluid --------------------------------------------
  v.push_back(R("constant/transportProperties/rho", DDens, "kg/m^3", "1000", 0, kInf, "fluid",
                "intrinsic fluid density rho_f; also the reference density rho_0 of the Tait "
                "equation of state",
                true));
  v.push_back(R("constant/transportProperties/nu", DKinVisc, "m^2/s", "1e-6", 0, kInf,
                "viscosity", "kinematic viscosity nu = mu/rho_f"));
  v.push_back(R("constant/transportProperties/soundSpeed", DVel, "m/s", "", 0, kInf, "fluid",
                "artificial speed of sound c_s of the weakly compressible fluid; choose >= 10x "
                "the largest speed and so that rho_0 g H / B < 1 %",
                true, true));
  v.push_back(R("constant/transportProperties/gamma", D0, "-", "7", 0, kInf, "fluid",
                "exponent of the Tait equation of state P = B[(rho/(eps rho_0))^gamma - 1]",
                true));
  // ---- constant/g ---------------------------------------------------------------------------
  v.push_back(V("constant/g/value", DAcc, "m/s^2", "(0 0 -9.81)", "gravity",
                "gravitational acceleration acting on fluid and grains"));
  {
    ParamSpec s;
    s.path = "constant/g/dimensions";
    s.type = ParamType::Dimensions;
    s.dims = DAcc;
    s.unit = "-";
    s.default_value = "[0 1 -2 0 0 0 0]";
    s.effect = "gravity";
    s.description = "dimensions of 'value' (OpenFOAM compatibility; must be [0 1 -2 0 0 0 0])";
    v.push_back(s);
  }
  // ---- constant/domain ----------------------------------------------------------------------
  v.push_back(V("constant/domain/min", DLen, "m", "", "core",
                "lower corner of the domain box (periodic images and the lost-particle check use "
                "it)",
                true));
  v.push_back(V("constant/domain/max", DLen, "m", "", "core", "upper corner of the domain box",
                true));
  v.push_back(WL("constant/domain/periodic", "()", {"x", "y", "z"}, "core",
                 "axes along which the domain is periodic"));
  v.push_back(W("constant/domain/lostParticles", "error", {"error", "remove"}, "core",
                "what happens to a particle leaving the box along a non-periodic axis: stop the "
                "run with a diagnosis, or remove it and count it"));
  // ---- constant/physicsProperties: the active effects and their parameters -------------------
  v.push_back(WL("constant/physicsProperties/effects", "(auto)", effects, "core",
                 "the active effects; 'auto' derives them from the particles present (fluid: "
                 "fluid viscosity gravity [walls]; grains: grains contacts gravity; both: also "
                 "coupling drag twoWay)"));
  v.push_back(W("constant/physicsProperties/viscosity/model", "morris", {"morris", "monaghan"},
                "viscosity",
                "physical viscosity operator: Morris et al. (1997), or the paper's Monaghan form "
                "with alpha = 10 mu/(rho h c_s)"));
  v.push_back(R("constant/physicsProperties/artificialViscosity/alpha", D0, "-", "0.1", 0, kInf,
                "artificialViscosity",
                "Monaghan artificial viscosity coefficient alpha_art on approaching pairs"));
  v.push_back(R("constant/physicsProperties/damping/timeScale", DTime, "s", "", 0, kInf, "damping",
                "relaxation: fluid accelerations get -v/timeScale while t < endTime (to bring "
                "a column to hydrostatic rest before measuring)",
                true, true));
  v.push_back(R("constant/physicsProperties/damping/endTime", DTime, "s", "", -kInf, kInf,
                "damping", "the relaxation damping acts while t < endTime", false, true));
  v.push_back(W("constant/physicsProperties/contacts/model", "linear", {"linear", "hertz"}, "contacts",
                "normal contact law between grains and against planes: linear spring-dashpot, or "
                "Hertz (f = 4/3 E* sqrt(R*) delta^(3/2)) with the Tsuji-type damping "
                "2 sqrt(5/6) zeta sqrt(2 E* sqrt(R* delta) m*) from the restitution coefficient"));
  v.push_back(R("constant/physicsProperties/contacts/youngModulus", DPress, "Pa", "", 0, kInf,
                "contacts", "Young's modulus E of the grains and planes (model hertz)", true, true));
  v.push_back(R("constant/physicsProperties/contacts/poissonRatio", D0, "-", "0.3", -1, 0.5,
                "contacts", "Poisson's ratio nu of the grains and planes (model hertz): E* = E/(2(1 - nu^2)) "
                "for a grain pair, E/(1 - nu^2) against a plane"));
  v.push_back(R("constant/physicsProperties/contacts/friction/coefficient", D0, "-", "", 0, kInf,
                "friction", "Coulomb friction coefficient mu: |f_t| <= mu |f_n|", false, true));
  v.push_back(R("constant/physicsProperties/contacts/friction/stiffnessRatio", D0, "-", "0.2857142857142857",
                0, kInf, "friction",
                "tangential spring stiffness k_t as a fraction of the normal stiffness (of k_n, or "
                "of the Hertz contact's current tangent stiffness); 2/7 matches the normal and "
                "tangential oscillation periods",
                true));
  v.push_back(R("constant/physicsProperties/contacts/rollingResistance/coefficient", D0, "-", "",
                0, kInf, "rollingResistance",
                "rolling friction coefficient mu_r: a torque mu_r R* |f_n| against the relative "
                "rolling (constant-torque model)",
                false, true));
  v.push_back(R("constant/physicsProperties/contacts/stiffness", DStiff, "N/m", "", 0, kInf,
                "contacts", "normal spring stiffness k of the linear spring-dashpot", true,
                true));
  v.push_back(R("constant/physicsProperties/contacts/damping", DDamp, "kg/s", "0", 0, kInf,
                "contacts", "normal dashpot coefficient beta (use either damping or restitution)"));
  v.push_back(R("constant/physicsProperties/contacts/restitution", D0, "-", "", 0, 1, "contacts",
                "normal restitution coefficient e; beta is derived per pair from e, k and the "
                "reduced mass (use either damping or restitution)",
                true));
  v.push_back(V("constant/physicsProperties/contacts/planes/*/point", DLen, "m", "", "contacts",
                "a point on a wall plane that grains contact", true));
  v.push_back(V("constant/physicsProperties/contacts/planes/*/normal", D0, "-", "", "contacts",
                "normal of the wall plane, pointing into the domain", true));
  v.push_back(W("constant/physicsProperties/coupling/lengthModel", "constant",
                {"constant", "fluid"}, "coupling",
                "coupling kernel length h_c: a per-case constant, or each fluid particle's own h"));
  v.push_back(R("constant/physicsProperties/coupling/length", DLen, "m", "", 0, kInf, "coupling",
                "h_c for lengthModel constant; default: the fluid h at eps = 1 times "
                "nominalPorosity^(-1/3)",
                true));
  v.push_back(R("constant/physicsProperties/coupling/nominalPorosity", D0, "-", "1", 0, 1,
                "coupling", "porosity eps_nom of the packing used for the default h_c", true));
  v.push_back(R("constant/physicsProperties/coupling/porosityMin", D0, "-", "0.37", 0, 1,
                "coupling", "lower clamp of the porosity at fluid particles", true));
  v.push_back(R("constant/physicsProperties/coupling/shepardMin", D0, "-", "0.5", 0, 1,
                "coupling", "a grain whose Shepard sum is below this is out of the fluid"));
  v.push_back(B("constant/physicsProperties/coupling/scaleInitialDensity", "false", "coupling",
                "at initialize, multiply each fluid particle's density and mass by the porosity there: the "
                "densities given are intrinsic (rho_f), the solver makes them superficial (eps rho_f)"));
  v.push_back(R("constant/physicsProperties/coupling/minResolution", D0, "-", "1", 0, kInf,
                "coupling",
                "smallest allowed h/d: a grain larger than the fluid resolution allows is an "
                "input error (the model is unresolved)"));
  v.push_back(W("constant/physicsProperties/drag/model", "stokes",
                {"stokes", "diFelice", "schillerNaumann", "ergunWenYu", "beetstra"}, "drag",
                "drag closure f_d(eps, u_s): Stokes; Di Felice (1994); Schiller-Naumann (a single "
                "sphere); Ergun below eps = 0.8 and Wen-Yu above (Gidaspow 1994); Beetstra, van der "
                "Hoef & Kuipers (2007)"));
  v.push_back(R("constant/physicsProperties/addedMass/coefficient", D0, "-", "0.5", 0, kInf,
                "addedMass",
                "added-mass coefficient C_a: the grain is accelerated with C_a rho_f V (Du_f/Dt - "
                "dv/dt) (0.5 for a sphere)"));
  v.push_back(B("constant/physicsProperties/lift/meiCorrection", "true", "lift",
                "apply the finite-Reynolds correction of Mei (1992) to the Saffman (1965) lift"));
  v.push_back(B("constant/physicsProperties/drag/implicit", "false", "drag",
                "semi-implicit drag: the velocity update is implicit in the drag (Crank-Nicolson over a step), so dt "
                "is not held to the drag relaxation limit"));
  // ---- constant/grainProperties -------------------------------------------------------------
  v.push_back(R("constant/grainProperties/rho", DDens, "kg/m^3", "2500", 0, kInf, "grains",
                "grain material density rho_p (for grains added without one)", true));
  v.push_back(R("constant/grainProperties/diameter", DLen, "m", "", 0, kInf, "grains",
                "grain diameter d (for grains added without one)", true));
  v.push_back(R("constant/grainProperties/releaseTime", DTime, "s", "-1e300", -kInf, kInf,
                "grains",
                "grains are held fixed while t < releaseTime, so that the fluid relaxes around "
                "them"));
  v.push_back(W("constant/grainProperties/motion", "free", {"free", "rigid"}, "grains",
                "free grains, or a rigid block: every grain moves with the mean acceleration"));
  // ---- system/sphSchemes: numerical choices --------------------------------------------------
  v.push_back(W("system/sphSchemes/kernel", "wendlandC2", {"wendlandC2", "cubicSpline"}, "fluid",
                "SPH smoothing kernel (support 2h)"));
  v.push_back(R("system/sphSchemes/hFactor", D0, "-", "1.5", 0, kInf, "fluid",
                "smoothing length h = hFactor (m/rho)^(1/3)", true));
  v.push_back(W("system/sphSchemes/smoothingLength", "variable", {"variable", "constant"}, "fluid",
                "variable: h = hFactor (m/rho)^(1/3) from each step's density, with the grad-h term Omega "
                "(physics.md); constant: one h = hFactor (m/rho_0)^(1/3) for every fluid and wall particle, "
                "fixed for the run, Omega = 1 (the constant h of LIGGGHTS's SPH; particles of one mass; not "
                "with coupling, whose h grows where eps < 1)"));
  v.push_back(W("system/sphSchemes/densityIntegration", "endOfStep", {"endOfStep", "trapezoidal"}, "fluid",
                "endOfStep: the density is advanced over each step with its rate at the step's new positions "
                "and mid-step velocities, in a pair pass of its own before the pressure (as LIGGGHTS's "
                "sph/density/continuity); trapezoidal: the pressure is taken from the density predicted with "
                "the step's starting rate, rho + dt Drho/Dt, and the rate the force pass computes from the "
                "same pairs corrects it to rho + dt/2 (old rate + new rate), one pair pass per step "
                "(smoothingLength constant only, and artificialViscosity with alpha >= 0.1: the predictor lets "
                "acoustic modes grow slowly where nothing damps them)"));
  v.push_back(R("system/sphSchemes/viscosityEta", D0, "-", "0.01", 0, kInf, "viscosity",
                "regularisation eta^2 = viscosityEta h^2 in the viscous operators", true));
  v.push_back(R("system/sphSchemes/timeStep/viscous", D0, "-", "0.125", 0, kInf, "viscosity",
                "viscous limit dt <= viscous h^2/nu", true));
  v.push_back(R("system/sphSchemes/timeStep/force", D0, "-", "0.25", 0, kInf, "fluid",
                "acceleration limit dt <= force sqrt(h/|a|)", true));
  v.push_back(R("system/sphSchemes/timeStep/contact", D0, "-", "0.02", 0, kInf, "contacts",
                "contact limit dt <= contact t_c (t_c/50)", true));
  v.push_back(R("system/sphSchemes/timeStep/drag", D0, "-", "0.2", 0, kInf, "drag",
                "drag relaxation limit dt <= drag t_d, t_d = rho_p d^2/(18 mu)", true));
  v.push_back(I("system/sphSchemes/timeStep/demSubSteps", "1", 1, 100000, "contacts",
                "DEM sub-steps per fluid step: the grains are advanced this many times under their "
                "contact forces (fluid forces held) inside each fluid step, so that stiff contacts "
                "do not hold the fluid to the contact time limit"));
  v.push_back(R("system/sphSchemes/timeStep/safety", D0, "-", "1", 0, kInf, "core",
                "multiplies every stability limit", true));
  v.push_back(R("system/sphSchemes/guard/densityRatioMin", D0, "-", "0.7", 0, kInf, "core",
                "blow-up guard: smallest allowed rho/(eps rho_0)", true));
  v.push_back(R("system/sphSchemes/guard/densityRatioMax", D0, "-", "1.4", 0, kInf, "core",
                "blow-up guard: largest allowed rho/(eps rho_0)", true));
  v.push_back(R("system/sphSchemes/guard/dtCollapse", D0, "-", "1e-3", 0, 1, "core",
                "blow-up guard: stop when dt falls below this fraction of the first step's dt"));
  v.push_back(B("system/sphSchemes/guard/backup", "true", "core",
                "keep the last good state in memory so that a blow-up can write it"));
  v.push_back(I("system/sphSchemes/parallel/threads", "0", 0, 4096, "core",
                "OpenMP threads for this solver (0: the OpenMP default)"));
  v.push_back(W("system/sphSchemes/parallel/threadShares", "measured", {"measured", "equal"}, "core",
                "how the pair loops split their particles between threads: in shares learned from each "
                "thread's time in the loop before (a slower or busier core gets less), or in equal shares "
                "of the estimated work (results are the same either way)"));
  v.push_back(R("system/sphSchemes/parallel/contactSkin", D0, "-", "0.1", 0, 10, "contacts",
                "the grains' contact list holds the pairs closer than r_i + r_j + contactSkin d_max and is "
                "rebuilt once the two grains that moved most, relative to the displacement they all share, have "
                "moved by that skin together (a packing moving or compacting as a whole keeps its list), or a "
                "grain has moved by its clearance from the wall planes at the build (0: searched every step)"));
  v.push_back(R("system/sphSchemes/parallel/neighbourSkin", D0, "-", "0.05", 0, 1, "fluid",
                "the fluid's neighbour structure holds the pairs closer than 2 h_max (1 + neighbourSkin) and "
                "is reused until the particles may have moved, or h grown, by half that skin (a bound from "
                "the largest speed and h growth of each step; rebuilt after a re-sort, a write or a change of "
                "the particles, not when a particle crosses a periodic face; 0: searched every step)"));
  v.push_back(I("system/sphSchemes/parallel/sortInterval", "20", 1, 1e9, "core",
                "re-sort particles in cell order every this many steps (memory locality)"));
  v.push_back(R("system/sphSchemes/parallel/grainSortSpread", D0, "-", "0.1", 0, 1, "grains",
                "at the re-sort steps (sortInterval) the grains are permuted only where at least 2 % of "
                "them are out of the cells' order and at least this fraction lies more than three cells "
                "from the grain before them in memory (a bed that falls or settles keeps its neighbours "
                "near in memory; 0: whenever 2 % are out of order)"));
  // ---- system/controlDict: the run ------------------------------------------------------------
  v.push_back(S("system/controlDict/application", "sphdemRun", "runner",
                "the solver application (informative)"));
  v.push_back(W("system/controlDict/startFrom", "startTime",
                {"startTime", "firstTime", "latestTime"}, "runner",
                "where the run starts: startTime, the earliest or the latest time directory"));
  v.push_back(R("system/controlDict/startTime", DTime, "s", "0", -kInf, kInf, "runner",
                "start time for startFrom startTime"));
  v.push_back(W("system/controlDict/stopAt", "endTime",
                {"endTime", "writeNow", "noWriteNow", "nextWrite"}, "runner",
                "when the run stops"));
  v.push_back(R("system/controlDict/endTime", DTime, "s", "", -kInf, kInf, "runner",
                "end time of the run", false, true));
  v.push_back(R("system/controlDict/deltaT", DTime, "s", "0", 0, kInf, "runner",
                "fixed time step when adjustTimeStep is off (must respect the stability "
                "limits); otherwise unused"));
  v.push_back(B("system/controlDict/adjustTimeStep", "true", "runner",
                "adapt dt every step to the stability limits"));
  v.push_back(R("system/controlDict/maxCo", D0, "-", "0.3", 0, kInf, "fluid",
                "acoustic Courant number: dt <= maxCo h/c_s", true));
  v.push_back(R("system/controlDict/maxDeltaT", DTime, "s", "1e300", 0, kInf, "runner",
                "upper bound on the adaptive time step", true));
  v.push_back(W("system/controlDict/writeControl", "runTime",
                {"timeStep", "runTime", "adjustableRunTime", "clockTime"}, "runner",
                "what writeInterval counts: steps, simulated seconds (adjustableRunTime hits "
                "write times exactly), or wall-clock seconds"));
  v.push_back(R("system/controlDict/writeInterval", D0, "-", "", 0, kInf, "runner",
                "interval between result writes, in the unit of writeControl", true, true));
  v.push_back(I("system/controlDict/purgeWrite", "0", 0, 1e9, "runner",
                "keep only this many latest time directories (0: keep all)"));
  v.push_back(I("system/controlDict/timePrecision", "6", 1, 17, "runner",
                "significant digits of time directory names"));
  v.push_back(W("system/controlDict/writeFormat", "binary", {"binary", "ascii"}, "runner",
                "accepted for OpenFOAM compatibility; results are always HDF5"));
  v.push_back(W("system/controlDict/timeFormat", "general", {"general", "fixed", "scientific"},
                "runner", "format of time directory names"));
  v.push_back(W("system/controlDict/functions/*/type", "",
                {"grainVelocity", "lowestGrain", "grainSetMean", "probes",
                 "fluidKineticEnergy", "sedimentation", "porousBlock", "rayleighTaylor",
                 "interfaceMode", "hydrostatic", "damBreakFront"},
                "postProcess", "function object type (evaluated by sphdemPost over the time "
                               "directories)"));
  v.push_back(WL("system/controlDict/functions/*/ids", "()", {}, "postProcess",
                 "grain ids (grainVelocity, grainSetMean); empty: all grains"));
  v.push_back(V("system/controlDict/functions/*/probeLocation", DLen, "m", "(0 0 0)",
                "postProcess", "probe point (probes)"));
  v.push_back(WL("system/controlDict/functions/*/fields", "(pressure velocity)", {},
                 "postProcess", "fluid fields sampled by probes"));
  v.push_back(W("system/controlDict/functions/*/drag", "stokes", {"stokes", "diFelice"},
                "postProcess", "drag law of the theory compared with (sedimentation)"));
  v.push_back(R("system/controlDict/functions/*/tolerance", D0, "-", "0.01", 0, kInf,
                "postProcess", "relative error (of the theory's scale) accepted by comparisons"));
  v.push_back(R("system/controlDict/functions/*/porosity", D0, "-", "1", 0, 1, "postProcess",
                "porosity of the grain block (porousBlock) or of the suspension at release "
                "(rayleighTaylor, interfaceMode: the dense end of the two-fluid band)",
                true));
  v.push_back(R("system/controlDict/functions/*/bandPorosity", D0, "-", "0.93", 0, 1,
                "postProcess",
                "porosity of the loose end of the two-fluid growth-rate band (rayleighTaylor, "
                "interfaceMode)",
                true));
  v.push_back(R("system/controlDict/functions/*/windowStart", DTime, "s", "", -kInf, kInf,
                "postProcess",
                "start of the time window evaluated (porousBlock: averaging, default the last "
                "quarter of the run; rayleighTaylor: exponential fit, default releaseTime; "
                "interfaceMode: fit of ln B, default the second half after releaseTime)"));
  v.push_back(R("system/controlDict/functions/*/windowEnd", DTime, "s", "", -kInf, kInf,
                "postProcess", "end of the time window evaluated (default: the last time)"));
  v.push_back(R("system/controlDict/functions/*/columnWidth", DLen, "m", "", 0, kInf,
                "postProcess", "width a of the initial fluid column (damBreakFront)", true));
  v.push_back(V("system/controlDict/functions/*/origin", DLen, "m", "(0 0 0)", "postProcess",
                "a point on the back wall of the column: the front is measured from it along x "
                "(damBreakFront)"));
  // ---- system/seedDict: the seeder (sphdemSeed) ------------------------------------------------
  const char* SD = "system/seedDict";
  auto sd = [&](const std::string& rest) { return std::string(SD) + "/" + rest; };
  v.push_back(R(sd("fluid/spacing"), DLen, "m", "", 0, kInf, "seeder", "fluid lattice spacing Delta (h = hFactor Delta at eps = 1)", true, true));
  v.push_back(W(sd("fluid/lattice"), "cubic", {"cubic", "fcc"}, "seeder",
                "the fluid's lattice: simple cubic of spacing Delta, or face-centred cubic with the same volume "
                "Delta^3 per particle (cell edge Delta 4^(1/3), fitted to each region like the cubic one)"));
  v.push_back(R(sd("fluid/jitter"), D0, "-", "0", 0, 0.45, "seeder",
                "random displacement of the fluid particles from their lattice points: each coordinate moved by a uniform "
                "amount within +-jitter x the lattice spacing along it (each point stays in its region's box; m/rho stays the "
                "cell's volume, the hydrostatic density that of the moved point); 0 keeps the regular lattice, whose kernel sums alias "
                "(cases/rayleighTaylor/reference/README.md)"));
  v.push_back(I(sd("fluid/seed"), "1", 0, 4294967295.0, "seeder", "random seed of fluid/jitter"));
  v.push_back(W(sd("fluid/density"), "hydrostatic", {"hydrostatic", "uniform"}, "seeder",
                "initial density: hydrostatic (rho_0 g (H - z) through the equation of state) or uniform rho_0"));
  v.push_back(R(sd("fluid/freeSurface"), DLen, "m", "", -kInf, kInf, "seeder",
                "height H of the free surface for the hydrostatic density (default: the top of the fluid regions)"));
  v.push_back(W(sd("fluid/regions/*/type"), "box", {"box", "cylinder", "sphere"}, "seeder", "shape of a fluid region"));
  v.push_back(V(sd("fluid/regions/*/min"), DLen, "m", "", "seeder", "lower corner (box)", true));
  v.push_back(V(sd("fluid/regions/*/max"), DLen, "m", "", "seeder", "upper corner (box)", true));
  v.push_back(V(sd("fluid/regions/*/centre"), DLen, "m", "", "seeder", "centre (sphere)", true));
  v.push_back(V(sd("fluid/regions/*/point1"), DLen, "m", "", "seeder", "start of the axis (cylinder)", true));
  v.push_back(V(sd("fluid/regions/*/point2"), DLen, "m", "", "seeder", "end of the axis (cylinder)", true));
  v.push_back(R(sd("fluid/regions/*/radius"), DLen, "m", "", 0, kInf, "seeder", "radius (sphere, cylinder)", true, true));
  v.push_back(R(sd("fluid/regions/*/porosity"), D0, "-", "1", 0, 1, "seeder",
                "porosity eps of the region: the lattice spacing is Delta eps^(-1/3) and the density eps rho", true));
  v.push_back(V(sd("fluid/regions/*/velocity"), DVel, "m/s", "(0 0 0)", "seeder", "initial velocity"));
  v.push_back(R(sd("walls/spacing"), DLen, "m", "", 0, kInf, "seeder", "wall particle spacing (default: the fluid spacing)", true));
  v.push_back(I(sd("walls/layers"), "4", 1, 100, "seeder", "layers of wall particles behind each wall plane"));
  v.push_back(W(sd("walls/regions/*/type"), "plane", {"plane", "box"}, "seeder",
                "a wall plane backed by 'layers' of particles across the domain, or a box filled with wall particles"));
  v.push_back(W(sd("walls/regions/*/face"), "zMin", {"xMin", "xMax", "yMin", "yMax", "zMin", "zMax"}, "seeder",
                "plane: the side the fluid is on is away from this face (zMin: a floor)"));
  v.push_back(R(sd("walls/regions/*/position"), DLen, "m", "", -kInf, kInf, "seeder",
                "plane: coordinate of the wall surface along the face's axis", false, true));
  v.push_back(V(sd("walls/regions/*/min"), DLen, "m", "", "seeder", "lower corner (box)", true));
  v.push_back(V(sd("walls/regions/*/max"), DLen, "m", "", "seeder", "upper corner (box)", true));
  v.push_back(V(sd("walls/regions/*/velocity"), DVel, "m/s", "(0 0 0)", "seeder", "prescribed wall velocity"));
  v.push_back(R(sd("grains/diameter"), DLen, "m", "", 0, kInf, "seeder", "grain diameter d (default: constant/grainProperties/diameter)", true));
  v.push_back(R(sd("grains/density"), DDens, "kg/m^3", "", 0, kInf, "seeder", "grain density (default: constant/grainProperties/rho)", true));
  v.push_back(W(sd("grains/regions/*/type"), "box", {"point", "box", "cylinder", "sphere"}, "seeder", "shape of a grain region"));
  v.push_back(V(sd("grains/regions/*/position"), DLen, "m", "", "seeder", "position of the grain (point)", true));
  v.push_back(V(sd("grains/regions/*/min"), DLen, "m", "", "seeder", "lower corner (box)", true));
  v.push_back(V(sd("grains/regions/*/max"), DLen, "m", "", "seeder", "upper corner (box)", true));
  v.push_back(V(sd("grains/regions/*/centre"), DLen, "m", "", "seeder", "centre (sphere)", true));
  v.push_back(V(sd("grains/regions/*/point1"), DLen, "m", "", "seeder", "start of the axis (cylinder)", true));
  v.push_back(V(sd("grains/regions/*/point2"), DLen, "m", "", "seeder", "end of the axis (cylinder)", true));
  v.push_back(R(sd("grains/regions/*/radius"), DLen, "m", "", 0, kInf, "seeder", "radius (sphere, cylinder)", true, true));
  v.push_back(W(sd("grains/regions/*/fill"), "lattice", {"lattice", "random"}, "seeder",
                "simple cubic lattice at the porosity (spacing (V/(1-eps))^(1/3), fitted to the region), or random positions without overlap"));
  v.push_back(R(sd("grains/regions/*/porosity"), D0, "-", "", 0, 1, "seeder", "porosity of the packing (lattice, random)", true));
  v.push_back(I(sd("grains/regions/*/number"), "0", 0, 1e9, "seeder", "number of grains (random; instead of porosity)"));
  v.push_back(I(sd("grains/regions/*/seed"), "1", 0, 4294967295.0, "seeder", "random seed (random)"));
  v.push_back(V(sd("grains/regions/*/velocity"), DVel, "m/s", "(0 0 0)", "seeder", "initial velocity"));
  v.push_back(S(sd("grains/perturbation/x"), "", "seeder", "expression for the new x of every grain (variables x y z d r pi and 'variables')"));
  v.push_back(S(sd("grains/perturbation/y"), "", "seeder", "expression for the new y of every grain"));
  v.push_back(S(sd("grains/perturbation/z"), "", "seeder", "expression for the new z of every grain"));
  v.push_back(R(sd("grains/variables/*"), D0, "-", "", -kInf, kInf, "seeder", "a named constant usable in the perturbation expressions", false, true));
  return v;
}

bool wildcard_match(const std::string& pattern, const std::string& path) {
  // segment-wise match; '*' matches exactly one segment
  std::size_t i = 0, j = 0;
  while (i <= pattern.size() && j <= path.size()) {
    std::size_t pi = pattern.find('/', i), pj = path.find('/', j);
    if (pi == std::string::npos) pi = pattern.size();
    if (pj == std::string::npos) pj = path.size();
    const std::string ps = pattern.substr(i, pi - i), qs = path.substr(j, pj - j);
    if (ps != "*" && ps != qs) return false;
    if (ps == "*" && qs.empty()) return false;
    i = pi + 1;
    j = pj + 1;
    if ((i > pattern.size()) != (j > path.size())) return false;
    if (i > pattern.size()) return true;
  }
  return false;
}

std::string parent_of(const std::string& p) {
  auto k = p.rfind('/');
  return k == std::string::npos ? std::string() : p.substr(0, k);
}
std::string leaf_of(const std::string& p) {
  auto k = p.rfind('/');
  return k == std::string::npos ? p : p.substr(k + 1);
}

}  // namespace

const std::vector<ParamSpec>& param_specs() {
  static const std::vector<ParamSpec> specs = build_specs();  // immutable table
  return specs;
}

const ParamSpec* find_param_spec(const std::string& path) {
  for (const auto& s : param_specs())
    if (s.path == path) return &s;
  for (const auto& s : param_specs())
    if (s.path.find('*') != std::string::npos && wildcard_match(s.path, path)) return &s;
  return nullptr;
}

bool is_param_dict(const std::string& path) {
  for (const auto& s : param_specs()) {
    // compare segment-wise against the first segments of the spec path
    std::size_t i = 0, j = 0;
    bool ok = true;
    while (j < path.size()) {
      const std::size_t pi = s.path.find('/', i), pj = path.find('/', j);
      if (pi == std::string::npos) { ok = false; break; }
      const std::string ps = s.path.substr(i, pi - i);
      const std::string qs = path.substr(j, (pj == std::string::npos ? path.size() : pj) - j);
      if (ps != "*" && ps != qs) { ok = false; break; }
      i = pi + 1;
      if (pj == std::string::npos) break;
      j = pj + 1;
    }
    if (ok) return true;
  }
  return false;
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t sub = prev[j - 1] + (std::tolower(a[i - 1]) == std::tolower(b[j - 1]) ? 0 : 1);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string suggest_param(const std::string& path) {
  const std::string par = parent_of(path), leaf = leaf_of(path);
  std::string best;
  std::size_t best_d = 1000;
  for (const auto& s : param_specs()) {
    const std::string sp = parent_of(s.path);
    if (!(sp == par || (sp.find('*') != std::string::npos && wildcard_match(sp, par)))) continue;
    const std::size_t d = edit_distance(leaf, leaf_of(s.path));
    if (d < best_d) {
      best_d = d;
      best = leaf_of(s.path);
    }
  }
  // also sub-dictionary names under the parent (e.g. 'timeStep')
  for (const auto& s : param_specs()) {
    if (s.path.size() <= par.size() + 1 || s.path.compare(0, par.size() + 1, par + "/") != 0)
      continue;
    const std::string rest = s.path.substr(par.size() + 1);
    const std::string seg = rest.substr(0, rest.find('/'));
    const std::size_t d = edit_distance(leaf, seg);
    if (d < best_d) {
      best_d = d;
      best = seg;
    }
  }
  if (best.empty() || best_d > std::max<std::size_t>(2, leaf.size() / 3)) return "";
  return best;
}

ParamValue parse_default(const ParamSpec& spec) {
  ParamValue v;
  v.type = spec.type;
  v.origin = "default";
  const std::string& t = spec.default_value;
  switch (spec.type) {
    case ParamType::Real: v.real = std::strtod(t.c_str(), nullptr); break;
    case ParamType::Integer: v.integer = std::strtoll(t.c_str(), nullptr, 10); break;
    case ParamType::Bool: v.boolean = (t == "true" || t == "yes" || t == "on"); break;
    case ParamType::Word:
    case ParamType::String: v.word = t; break;
    case ParamType::WordList: {
      std::string s = t;
      for (char& c : s)
        if (c == '(' || c == ')') c = ' ';
      std::istringstream in(s);
      std::string w;
      while (in >> w) v.words.push_back(w);
      break;
    }
    case ParamType::Vector: {
      std::string s = t;
      for (char& c : s)
        if (c == '(' || c == ')') c = ' ';
      std::istringstream in(s);
      in >> v.vec[0] >> v.vec[1] >> v.vec[2];
      break;
    }
    case ParamType::Dimensions: {
      std::string s = t;
      for (char& c : s)
        if (c == '[' || c == ']') c = ' ';
      std::istringstream in(s);
      for (int i = 0; i < 7; ++i) in >> v.dims[i];
      break;
    }
  }
  return v;
}

// ---- ParamStore ----------------------------------------------------------------------------

namespace {
std::string where(const ParamValue& v) { return v.origin.empty() ? std::string() : v.origin + ": "; }
// "constant/transportProperties/rho" -> ("constant/transportProperties", "rho")
std::pair<std::string, std::string> split_file(const std::string& path) {
  const auto k1 = path.find('/');
  const auto k2 = k1 == std::string::npos ? k1 : path.find('/', k1 + 1);
  if (k2 == std::string::npos) return {"", path};
  return {path.substr(0, k2), path.substr(k2 + 1)};
}
// how a keyword is named in a message: relative to its file when the value came from a file
std::string kw(const ParamValue& v, const std::string& path) {
  const bool from_file = !v.origin.empty() && v.origin != "api" && v.origin != "default";
  return from_file ? split_file(path).second : path;
}
}  // namespace

void ParamStore::set(const std::string& path, ParamValue v) {
  const ParamSpec* spec = find_param_spec(path);
  if (!spec) {
    const std::string sug = suggest_param(path);
    throw Error(Status::SPHDEM_ERR_UNKNOWN_KEY,
                where(v) + "keyword '" + leaf_of(path) + "' unknown in '" + parent_of(path) +
                    "'" + (sug.empty() ? std::string() : " (did you mean '" + sug + "'?)"));
  }
  // integers are acceptable reals
  if (spec->type == ParamType::Real && v.type == ParamType::Integer) {
    v.real = static_cast<double>(v.integer);
    v.type = ParamType::Real;
  }
  if (spec->type == ParamType::String && v.type == ParamType::Word) v.type = ParamType::String;
  if (spec->type == ParamType::Word && v.type == ParamType::String) v.type = ParamType::Word;
  if (v.type != spec->type)
    throw Error(Status::SPHDEM_ERR_TYPE, where(v) + "keyword '" + kw(v, path) + "': expected a " +
                                             param_type_name(spec->type) + ", got a " +
                                             param_type_name(v.type));
  auto range_msg = [&](const std::string& got) {
    std::ostringstream o;
    o << where(v) << "keyword '" << kw(v, path) << "': value " << got << " outside the allowed range "
      << (spec->min_exclusive ? "(" : "[") << spec->min << ", " << spec->max << "]";
    return o.str();
  };
  if (spec->type == ParamType::Real) {
    if (!std::isfinite(v.real) || v.real < spec->min || v.real > spec->max ||
        (spec->min_exclusive && v.real <= spec->min)) {
      std::ostringstream g;
      g << v.real;
      throw Error(Status::SPHDEM_ERR_RANGE, range_msg(g.str()));
    }
  }
  if (spec->type == ParamType::Integer) {
    if (static_cast<double>(v.integer) < spec->min || static_cast<double>(v.integer) > spec->max)
      throw Error(Status::SPHDEM_ERR_RANGE, range_msg(std::to_string(v.integer)));
  }
  if (spec->type == ParamType::Vector) {
    if (!v.vec.allFinite())
      throw Error(Status::SPHDEM_ERR_RANGE, where(v) + "keyword '" + kw(v, path) + "': non-finite vector");
  }
  auto check_choice = [&](const std::string& w) {
    if (spec->choices.empty()) return;
    if (std::find(spec->choices.begin(), spec->choices.end(), w) != spec->choices.end()) return;
    std::string list, best;
    std::size_t bd = 1000;
    for (const auto& c : spec->choices) {
      list += (list.empty() ? "" : ", ") + c;
      const std::size_t d = edit_distance(w, c);
      if (d < bd) {
        bd = d;
        best = c;
      }
    }
    throw Error(Status::SPHDEM_ERR_RANGE,
                where(v) + "keyword '" + kw(v, path) + "': '" + w + "' is not one of (" + list + ")" +
                    (bd <= 2 ? " (did you mean '" + best + "'?)" : std::string()));
  };
  if (spec->type == ParamType::Word) check_choice(v.word);
  if (spec->type == ParamType::WordList)
    for (const auto& w : v.words) check_choice(w);
  if (spec->type == ParamType::Dimensions && v.dims != spec->dims)
    throw Error(Status::SPHDEM_ERR_INPUT, where(v) + "keyword '" + kw(v, path) + "': dimensions " +
                                              dims_string(v.dims) + " where " +
                                              dims_string(spec->dims) + " are expected");
  values_[path] = std::move(v);
}

namespace {
ParamValue mk(ParamType t, const std::string& origin) {
  ParamValue v;
  v.type = t;
  v.origin = origin;
  return v;
}
}  // namespace

void ParamStore::set_real(const std::string& p, double x, const std::string& o) {
  ParamValue v = mk(ParamType::Real, o);
  v.real = x;
  set(p, v);
}
void ParamStore::set_integer(const std::string& p, std::int64_t x, const std::string& o) {
  ParamValue v = mk(ParamType::Integer, o);
  v.integer = x;
  set(p, v);
}
void ParamStore::set_bool(const std::string& p, bool x, const std::string& o) {
  ParamValue v = mk(ParamType::Bool, o);
  v.boolean = x;
  set(p, v);
}
void ParamStore::set_word(const std::string& p, const std::string& x, const std::string& o) {
  ParamValue v = mk(ParamType::Word, o);
  v.word = x;
  set(p, v);
}
void ParamStore::set_string(const std::string& p, const std::string& x, const std::string& o) {
  ParamValue v = mk(ParamType::String, o);
  v.word = x;
  set(p, v);
}
void ParamStore::set_words(const std::string& p, const std::vector<std::string>& x,
                           const std::string& o) {
  ParamValue v = mk(ParamType::WordList, o);
  v.words = x;
  set(p, v);
}
void ParamStore::set_vector(const std::string& p, const Vec3& x, const std::string& o) {
  ParamValue v = mk(ParamType::Vector, o);
  v.vec = x;
  set(p, v);
}

const ParamValue& ParamStore::get(const std::string& path) const {
  auto it = values_.find(path);
  if (it != values_.end()) return it->second;
  const ParamSpec* spec = find_param_spec(path);
  if (!spec) throw Error(Status::SPHDEM_ERR_UNKNOWN_KEY, "keyword '" + path + "' unknown");
  if (spec->default_value.empty() && spec->type != ParamType::WordList)
    throw Error(Status::SPHDEM_ERR_INPUT, split_file(path).first + ": keyword '" + split_file(path).second + "' is required (" +
                                              spec->description + ") but not set");
  auto d = defaults_.find(path);
  if (d == defaults_.end()) d = defaults_.emplace(path, parse_default(*spec)).first;
  return d->second;
}

double ParamStore::real(const std::string& p) const { return get(p).real; }
std::int64_t ParamStore::integer(const std::string& p) const { return get(p).integer; }
bool ParamStore::boolean(const std::string& p) const { return get(p).boolean; }
const std::string& ParamStore::word(const std::string& p) const { return get(p).word; }
const std::vector<std::string>& ParamStore::words(const std::string& p) const {
  return get(p).words;
}
Vec3 ParamStore::vector(const std::string& p) const { return get(p).vec; }

std::vector<std::string> ParamStore::names_under(const std::string& prefix) const {
  std::vector<std::string> out;
  const std::string pre = prefix + "/";
  for (const auto& kv : values_) {
    if (kv.first.compare(0, pre.size(), pre) != 0) continue;
    const std::string rest = kv.first.substr(pre.size());
    const std::string name = rest.substr(0, rest.find('/'));
    if (std::find(out.begin(), out.end(), name) == out.end()) out.push_back(name);
  }
  return out;
}

}  // namespace sphdem
