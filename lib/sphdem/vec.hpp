// sphdem — small vector types. Eigen is an implementation detail of the core: it never appears in
// the public C header.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products (rotation, lift)
#include <cstdint>
#include <vector>

namespace sphdem {
using Vec3 = Eigen::Vector3d;
using Index = std::int64_t;

// The components of a vector of Vec3 as one array of 3 n doubles (Eigen's fixed-size vectors hold
// their three coefficients and nothing else); the loops over raw arrays vectorise, those through
// the vectors reloaded their data pointers at every element.
static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 must be three packed doubles");
inline double* vec_data(std::vector<Vec3>& v) { return v.empty() ? nullptr : v.data()->data(); }
inline const double* vec_data(const std::vector<Vec3>& v) { return v.empty() ? nullptr : v.data()->data(); }
}  // namespace sphdem
