// Core-level test scenes (C++ API).
#pragma once
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "sphdem/solver.hpp"

namespace testscene {
using namespace sphdem;

// A fully periodic box of fluid with a perturbed lattice and random velocities (no walls).
inline void periodic_fluid(Solver& s, int N, double amp_v, unsigned seed, double cs = 10.0) {
  auto& p = s.params();
  p.set_vector("constant/domain/min", Vec3(0, 0, 0));
  p.set_vector("constant/domain/max", Vec3(1e-2, 1e-2, 1e-2));
  p.set_words("constant/domain/periodic", {"x", "y", "z"});
  p.set_real("constant/transportProperties/soundSpeed", cs);
  p.set_real("constant/transportProperties/nu", 1e-4);
  p.set_vector("constant/g/value", Vec3(0, 0, 0));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const double D = 1e-2 / N;
  std::vector<double> x, v, m;
  for (int k = 0; k < N; ++k)
    for (int j = 0; j < N; ++j)
      for (int i = 0; i < N; ++i) {
        x.insert(x.end(), {(i + 0.5 + 0.1 * U(rng)) * D, (j + 0.5 + 0.1 * U(rng)) * D, (k + 0.5 + 0.1 * U(rng)) * D});
        v.insert(v.end(), {amp_v * U(rng), amp_v * U(rng), amp_v * U(rng)});
        m.push_back(1000.0 * D * D * D);
      }
  s.add_fluid(m.size(), x.data(), v.data(), m.data(), nullptr);
}
// A column L x L (periodic in x and y) by H tall with a floor plane at z = 0, for grains with the
// given effects and a linear contact of stiffness 50 N/m and restitution e.
inline void grain_column(Solver& s, double L, double H, const std::vector<std::string>& effects, double e) {
  auto& p = s.params();
  p.set_vector("constant/domain/min", Vec3(0, 0, 0));
  p.set_vector("constant/domain/max", Vec3(L, L, H));
  p.set_words("constant/domain/periodic", {"x", "y"});
  p.set_words("constant/physicsProperties/effects", effects);
  p.set_real("constant/physicsProperties/contacts/stiffness", 50.0);
  p.set_real("constant/physicsProperties/contacts/restitution", e);
  p.set_vector("constant/physicsProperties/contacts/planes/floor/point", Vec3(0, 0, 0));
  p.set_vector("constant/physicsProperties/contacts/planes/floor/normal", Vec3(0, 0, 1));
}
// n grains at random in the 1 cm periodic box (some overlapping, some on the periodic faces),
// diameters 0.2 ... 0.4 mm, random velocities up to 0.025 m/s, rho_p = 2500
inline void random_grains(Solver& s, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<double> x, v, d, r;
  for (int j = 0; j < n; ++j) {
    x.insert(x.end(), {1e-2 * U(rng), 1e-2 * U(rng), 1e-2 * U(rng)});
    v.insert(v.end(), {0.05 * (U(rng) - 0.5), 0.05 * (U(rng) - 0.5), 0.05 * (U(rng) - 0.5)});
    d.push_back(2e-4 + 2e-4 * U(rng));
    r.push_back(2500);
  }
  x[0] = 1e-2 - 1e-5;  // on the periodic face
  s.add_grains(n, x.data(), v.data(), d.data(), r.data());
}
}  // namespace testscene
