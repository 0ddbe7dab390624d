#pragma once
// Small fixed-size linear algebra used throughout the DEM layer (Eigen fixed-size types inline
// completely at -O3; no heap, no alignment requirement for 3-vectors).
#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products

namespace pulvis::dem {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Vec3i = Eigen::Vector3i;
using Mat3i = Eigen::Matrix3i;

}  // namespace pulvis::dem
