// Camera with VTK's vtkCamera conventions (design §3.8): focal point at the volume's centre,
// eye direction +z, then Azimuth (about view-up), Elevation (about -right), view-up
// re-orthogonalised, then Roll (about the direction of projection). Orthographic views use a
// parallel scale (half the image height in world units); perspective views a vertical view
// angle and a distance. Pixel (x, y) has its centre at (x + 0.5, y + 0.5); row 0 is the top.
//
// Rays: origin o and direction d with dot(d, dop) = 1, so the ray parameter t IS the view
// depth: depth(p) = dot(p - ref, dop) with ref = focal point (orthographic) or eye
// (perspective); depth is affine in the vertex indices. Immutable; thread-safe.
#pragma once
#include <array>
#include <optional>

namespace parz::sweep {

using Vec3 = std::array<double, 3>;

struct CameraSpec {
  bool perspective = false;
  double azimuth = 0, elevation = 0, roll = 0;  ///< degrees
  double zoom = 1;
  double view_angle = 30;          ///< degrees, vertical (perspective)
  std::optional<double> distance;  ///< eye to focal point (perspective)
};

struct Ray {
  Vec3 o;           ///< origin (depth 0)
  Vec3 d;           ///< direction, dot(d, dop) = 1
  double d_length;  ///< |d|: world length per unit of depth
};

class Camera {
 public:
  /// `lo`, `hi`: the volume's bounding box. Throws InputError for degenerate settings.
  Camera(const CameraSpec& spec, const Vec3& lo, const Vec3& hi, int width, int height);

  /// The ray through the centre of pixel (x, y). The same bits whoever asks.
  Ray ray(int x, int y) const;
  /// View depth of a world point (affine).
  double depth(const Vec3& p) const {  // inline: the sweep calls it once per vertex
    return (p[0] - ref_[0]) * dop_[0] + (p[1] - ref_[1]) * dop_[1] + (p[2] - ref_[2]) * dop_[2];
  }
  /// Continuous pixel coordinates of a world point (x right, y down; pixel centres at +0.5).
  std::array<double, 2> project(const Vec3& p) const;

  bool perspective() const { return perspective_; }
  const Vec3& dop() const { return dop_; }
  const Vec3& right() const { return right_; }
  const Vec3& up() const { return up_; }
  const Vec3& eye() const { return eye_; }
  const Vec3& focal() const { return focal_; }
  double parallel_scale() const { return scale_; }
  double tan_half_angle() const { return tan_half_; }
  int width() const { return w_; }
  int height() const { return h_; }

 private:
  bool perspective_;
  int w_, h_;
  Vec3 focal_{}, eye_{}, dop_{}, right_{}, up_{}, ref_{};
  double scale_ = 1, tan_half_ = 0, aspect_ = 1;
};

}  // namespace parz::sweep
