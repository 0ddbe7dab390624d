#include "dem/periodic_cell.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace pulvis::dem {

PeriodicCell::PeriodicCell(const Mat3& H) : H_(H) {
  if (!H.allFinite() || !(H.determinant() > 0))
    throw std::invalid_argument("PeriodicCell: H must be finite with det(H) > 0 (right-handed)");
  update_inverse();
}

PeriodicCell PeriodicCell::box(double lx_m, double ly_m, double lz_m) {
  if (!(lx_m > 0 && ly_m > 0 && lz_m > 0))
    throw std::invalid_argument("PeriodicCell::box: edge lengths must be > 0");
  return PeriodicCell(Vec3(lx_m, ly_m, lz_m).asDiagonal().toDenseMatrix());
}

void PeriodicCell::update_inverse() {
  H_inv_ = H_.inverse();
}

double PeriodicCell::volume_m3() const {
  return H_.determinant();
}

Vec3 PeriodicCell::perpendicular_widths_m() const {
  const double V = volume_m3();
  Vec3 w;
  for (int a = 0; a < 3; ++a) {
    const Vec3 b = H_.col((a + 1) % 3), c = H_.col((a + 2) % 3);
    w[a] = V / b.cross(c).norm();
  }
  return w;
}

Vec3i PeriodicCell::wrap_offset(const Vec3& x) const {
  const Vec3 s = H_inv_ * x;
  return Vec3i(int(std::floor(s[0])), int(std::floor(s[1])), int(std::floor(s[2])));
}

void PeriodicCell::check_sphere_fits(double radius_m) const {
  const double w = perpendicular_widths_m().minCoeff();
  if (2.0 * radius_m > 0.5 * w) {
    std::ostringstream s;
    s << "periodic cell too small: a sphere of diameter " << 2.0 * radius_m
      << " m spans more than half the cell (smallest width " << w << " m, limit " << 0.5 * w
      << " m)";
    throw std::invalid_argument(s.str());
  }
}

void PeriodicCell::deform(double dt_s) {
  const Mat3 step = Mat3::Identity() + L_ * dt_s;
  H_ = step * H_;
  F_ = step * F_;
  update_inverse();
}

Mat3i PeriodicCell::reduce() {
  Mat3i u_inv = Mat3i::Identity();
  bool changed = true;
  for (int sweep = 0; sweep < 20 && changed; ++sweep) {
    changed = false;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        if (i == j) continue;
        const double mu = H_.col(i).dot(H_.col(j)) / H_.col(j).squaredNorm();
        const long q = std::lround(mu);
        if (q == 0 || std::abs(mu) <= 0.5) continue;  // a_i - q·a_j is then strictly shorter
        H_.col(i) -= double(q) * H_.col(j);
        u_inv.row(j) += int(q) * u_inv.row(i);  // k'_j = k_j + q·k_i
        changed = true;
      }
  }
  update_inverse();
  return u_inv;
}

}  // namespace pulvis::dem
