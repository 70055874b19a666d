// The converged reference (design §3.6): the trilinear field sampled finely in double with
// the midpoint rule. It defines "image error"; it shares no code path with the sweep.
#include "frame_impl.hpp"

namespace parz::sweep {

void render_reference(const Classification& cls, const Camera& cam, const PixelRect& rect, Image& img, double step) {
  check_rect(rect, img, cam);
  const Volume& v = cls.volume();
  const TransferFunction& tf = cls.transfer_function();
  const auto nc = cls.cells();
  const double smin = std::min({v.spacing[0], v.spacing[1], v.spacing[2]});
  for (int y = rect.y0; y < rect.y1; ++y)
    for (int x = rect.x0; x < rect.x1; ++x) {
      double C[3] = {0, 0, 0}, T = 1;
      const Ray r = cam.ray(x, y);
      double t0 = -std::numeric_limits<double>::infinity(), t1 = std::numeric_limits<double>::infinity();
      bool miss = !cls.has_cells();
      for (int a = 0; a < 3 && !miss; ++a) {
        const double hi = static_cast<double>(nc[a]) * v.spacing[a];
        if (r.d[a] == 0) {
          miss = r.o[a] < 0 || r.o[a] > hi;
          continue;
        }
        double ta = -r.o[a] / r.d[a], tb = (hi - r.o[a]) / r.d[a];
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
      }
      if (!miss && t0 < t1) {
        const double hdepth = step * smin / r.d_length;
        const auto ns = static_cast<std::int64_t>(std::ceil((t1 - t0) / hdepth));
        const double dt = (t1 - t0) / static_cast<double>(ns);
        const double dl = dt * r.d_length;
        for (std::int64_t s = 0; s < ns; ++s) {
          const double t = t0 + (static_cast<double>(s) + 0.5) * dt;
          std::int64_t c[3];
          double f[3];
          for (int a = 0; a < 3; ++a) {
            const double u = (r.o[a] + t * r.d[a]) / v.spacing[a];
            c[a] = std::clamp(static_cast<std::int64_t>(std::floor(u)), std::int64_t{0}, nc[a] - 1);
            f[a] = std::clamp(u - static_cast<double>(c[a]), 0.0, 1.0);
          }
          if (!cls.active(c[0], c[1], c[2])) continue;  // no opacity anywhere in the cell
          double val = 0;
          for (int q = 0; q < 8; ++q) {
            const double wq = ((q & 1) ? f[0] : 1 - f[0]) * ((q & 2) ? f[1] : 1 - f[1]) * ((q & 4) ? f[2] : 1 - f[2]);
            val += wq * v.at(c[0] + (q & 1), c[1] + ((q >> 1) & 1), c[2] + ((q >> 2) & 1));
          }
          const double a = tf.tau(val) * dl;
          if (a <= 0) continue;
          const double e = std::exp(-a);
          const auto rgb = tf.rgb(val);
          for (int ch = 0; ch < 3; ++ch) C[ch] += T * rgb[ch] * -std::expm1(-a);
          T *= e;
        }
      }
      float* o = img.pixel(x, y);
      o[0] = static_cast<float>(C[0]);
      o[1] = static_cast<float>(C[1]);
      o[2] = static_cast<float>(C[2]);
      o[3] = static_cast<float>(1 - T);
    }
}

}  // namespace parz::sweep
