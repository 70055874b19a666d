#include "parz/sweep/camera.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include "io_util.hpp"
#include "parz/base/error.hpp"

namespace parz::sweep {
namespace {
using io::gfmt;

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 add(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Vec3 mul(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
Vec3 normalize(const Vec3& a) { return mul(a, 1.0 / std::sqrt(dot(a, a))); }

/// Right-handed rotation of v by `degrees` about `axis` (vtkTransform::RotateWXYZ).
Vec3 rotate(const Vec3& v, const Vec3& axis, double degrees) {
  const Vec3 k = normalize(axis);
  const double th = degrees * std::numbers::pi / 180.0;
  const double c = std::cos(th), s = std::sin(th);
  return add(add(mul(v, c), mul(cross(k, v), s)), mul(k, dot(k, v) * (1 - c)));
}

/// vtkPerspectiveTransform::SetupCamera's basis: right = up x n, up' = n x right.
void basis(const Vec3& eye, const Vec3& focal, const Vec3& up, Vec3& right, Vec3& up_out) {
  const Vec3 n = normalize(sub(eye, focal));
  const Vec3 r = cross(up, n);
  const double len = std::sqrt(dot(r, r));
  if (!(len > 1e-12))
    throw InputError(
        "camera.elevation: the view direction is parallel to view-up (an elevation of +/-90 degrees); use 89.9");
  right = mul(r, 1.0 / len);
  up_out = cross(n, right);
}

void check(bool ok, const std::string& what) {
  if (!ok) throw InputError("camera." + what);
}

}  // namespace

Camera::Camera(const CameraSpec& spec, const Vec3& lo, const Vec3& hi, int width, int height)
    : perspective_(spec.perspective), w_(width), h_(height) {
  check(std::isfinite(spec.azimuth) && std::isfinite(spec.elevation) && std::isfinite(spec.roll),
        "azimuth/elevation/roll: must be finite");
  check(std::isfinite(spec.zoom) && spec.zoom > 0, "zoom: must be positive, got " + gfmt(spec.zoom));
  check(std::isfinite(spec.view_angle) && spec.view_angle > 0 && spec.view_angle < 180,
        "view_angle: must be in (0, 180) degrees, got " + gfmt(spec.view_angle));
  if (width < 1 || height < 1) throw InputError("image: width and height must be >= 1");
  focal_ = mul(add(lo, hi), 0.5);
  const Vec3 diag = sub(hi, lo);
  double radius = 0.5 * std::sqrt(dot(diag, diag));
  if (!(radius > 0)) radius = 0.5;  // a single point: any positive scale
  const double half = spec.view_angle * std::numbers::pi / 360.0;
  double dist = 4 * radius;
  if (perspective_) {
    dist = spec.distance ? *spec.distance : radius / std::sin(half);
    check(std::isfinite(dist) && dist > 0, "distance: must be positive, got " + gfmt(dist));
    // Outside these bounds the eye's position swallows the volume's coordinates (or lies
    // inside them), and the basis below would report a misleading degenerate view.
    check(dist >= 1e-6 * radius && dist <= 1e6 * radius,
          "distance: " + gfmt(dist) + " must lie within 1e-6..1e6 times the volume's bounding radius " + gfmt(radius));
  }
  // vtkCamera: position on +z, view-up +y, Azimuth, Elevation, OrthogonalizeViewUp, Roll.
  Vec3 up{0, 1, 0};
  Vec3 pos = add(focal_, Vec3{0, 0, dist});
  pos = add(focal_, rotate(sub(pos, focal_), up, spec.azimuth));
  Vec3 right, ortho_up;
  basis(pos, focal_, up, right, ortho_up);
  pos = add(focal_, rotate(sub(pos, focal_), mul(right, -1.0), spec.elevation));
  basis(pos, focal_, up, right, ortho_up);  // Elevation keeps the old view-up ...
  up = ortho_up;                            // ... and OrthogonalizeViewUp replaces it
  dop_ = normalize(sub(focal_, pos));
  up = rotate(up, dop_, spec.roll);
  basis(pos, focal_, up, right_, up_);
  eye_ = pos;
  aspect_ = static_cast<double>(w_) / static_cast<double>(h_);
  if (perspective_) {
    tan_half_ = std::tan(half / spec.zoom);  // vtkCamera::Zoom narrows the view angle
    ref_ = eye_;
    // every corner must lie in front of the eye, or projections fold over
    for (int c = 0; c < 8; ++c) {
      const Vec3 p{(c & 1) ? hi[0] : lo[0], (c & 2) ? hi[1] : lo[1], (c & 4) ? hi[2] : lo[2]};
      check(depth(p) > 1e-9 * dist, "distance: " + gfmt(dist) +
                                        " puts the eye inside or in front of part of the volume; it must exceed " +
                                        gfmt(radius) + " (the bounding radius)");
    }
  } else {
    scale_ = radius / spec.zoom;
    ref_ = focal_;
  }
}

Ray Camera::ray(int x, int y) const {
  const double sx = (2.0 * (x + 0.5) / w_ - 1.0) * aspect_;
  const double sy = 1.0 - 2.0 * (y + 0.5) / h_;
  Ray r;
  if (perspective_) {
    const double u = sx * tan_half_, v = sy * tan_half_;
    r.o = eye_;
    r.d = {dop_[0] + u * right_[0] + v * up_[0], dop_[1] + u * right_[1] + v * up_[1],
           dop_[2] + u * right_[2] + v * up_[2]};
    r.d_length = std::sqrt(1.0 + u * u + v * v);
  } else {
    const double u = sx * scale_, v = sy * scale_;
    r.o = {focal_[0] + u * right_[0] + v * up_[0], focal_[1] + u * right_[1] + v * up_[1],
           focal_[2] + u * right_[2] + v * up_[2]};
    r.d = dop_;
    r.d_length = 1.0;
  }
  return r;
}

std::array<double, 2> Camera::project(const Vec3& p) const {
  const Vec3 q = sub(p, ref_);
  double u = dot(q, right_), v = dot(q, up_);
  if (perspective_) {
    const double z = dot(q, dop_);
    u /= z * tan_half_;
    v /= z * tan_half_;
  } else {
    u /= scale_;
    v /= scale_;
  }
  return {(u / aspect_ + 1.0) * 0.5 * w_, (1.0 - v) * 0.5 * h_};
}

}  // namespace parz::sweep
