// sphdem — small vector types. Eigen is an implementation detail of the core: it never appears in
// the public C header.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products (rotation, lift)
#include <cstdint>

namespace sphdem {
using Vec3 = Eigen::Vector3d;
using Index = std::int64_t;
}  // namespace sphdem
