// The oracle (design §3.6): an independent per-pixel 3D-DDA through the cells, every
// candidate face tested with the same hit() and composited in the strict order. Slow; it
// checks the sweep, and must give the same bits.
#include <tuple>

#include "frame_impl.hpp"

namespace parz::sweep {

SweepCounters Frame::Impl::oracle(const PixelRect& rect, Image& img) const {
  SweepCounters k;
  struct FaceRef {
    int a;
    std::int64_t ia, jb, jc;
    bool operator<(const FaceRef& o) const { return std::tie(a, ia, jb, jc) < std::tie(o.a, o.ia, o.jb, o.jc); }
    bool operator==(const FaceRef& o) const { return a == o.a && ia == o.ia && jb == o.jb && jc == o.jc; }
  };
  std::vector<FaceRef> faces;
  std::vector<Frag> frags;
  for (int y = rect.y0; y < rect.y1; ++y)
    for (int x = rect.x0; x < rect.x1; ++x) {
      PixelState st;
      const Ray r = cam.ray(x, y);
      if (cls.has_cells()) {
        // entry and exit of the bounding box (slabs)
        double t0 = -std::numeric_limits<double>::infinity(), t1 = std::numeric_limits<double>::infinity();
        bool miss = false;
        for (int a = 0; a < 3; ++a) {
          const double lo = 0, hi = static_cast<double>(nc[a]) * sp[a];
          if (r.d[a] == 0) {
            if (r.o[a] < lo || r.o[a] > hi) miss = true;
            continue;
          }
          double ta = (lo - r.o[a]) / r.d[a], tb = (hi - r.o[a]) / r.d[a];
          if (ta > tb) std::swap(ta, tb);
          t0 = std::max(t0, ta);
          t1 = std::min(t1, tb);
        }
        if (!miss && t0 <= t1) {
          // 3D-DDA through the cells, every visited cell dilated by one: candidate faces
          faces.clear();
          const double span = t1 - t0;
          const double tin = t0 - 1e-9 * (1 + std::abs(t0)) - 1e-12 * span;
          std::int64_t cell[3];
          double tmax[3], tdelta[3];
          int step[3];
          for (int a = 0; a < 3; ++a) {
            const double p = (r.o[a] + std::max(t0, tin) * r.d[a]) / sp[a];
            cell[a] = std::clamp(static_cast<std::int64_t>(std::floor(p)), std::int64_t{0}, nc[a] - 1);
            if (r.d[a] > 0) {
              step[a] = 1;
              tmax[a] = (static_cast<double>(cell[a] + 1) * sp[a] - r.o[a]) / r.d[a];
              tdelta[a] = sp[a] / r.d[a];
            } else if (r.d[a] < 0) {
              step[a] = -1;
              tmax[a] = (static_cast<double>(cell[a]) * sp[a] - r.o[a]) / r.d[a];
              tdelta[a] = -sp[a] / r.d[a];
            } else {
              step[a] = 0;
              tmax[a] = std::numeric_limits<double>::infinity();
              tdelta[a] = 0;
            }
          }
          while (true) {
            for (std::int64_t dz = -1; dz <= 1; ++dz)
              for (std::int64_t dy = -1; dy <= 1; ++dy)
                for (std::int64_t dx = -1; dx <= 1; ++dx) {
                  const std::int64_t c[3] = {cell[0] + dx, cell[1] + dy, cell[2] + dz};
                  if (c[0] < 0 || c[1] < 0 || c[2] < 0 || c[0] >= nc[0] || c[1] >= nc[1] || c[2] >= nc[2]) continue;
                  // a projected face has a live adjacent cell, and the ray passes through or
                  // beside both of a crossed face's cells: live cells' faces suffice
                  if (!cell_live(c[0], c[1], c[2])) continue;
                  for (int a = 0; a < 3; ++a) {
                    const int b = (a + 1) % 3, cc = (a + 2) % 3;
                    faces.push_back({a, c[a], c[b], c[cc]});
                    faces.push_back({a, c[a] + 1, c[b], c[cc]});
                  }
                }
            const int a = tmax[0] <= tmax[1] && tmax[0] <= tmax[2] ? 0 : (tmax[1] <= tmax[2] ? 1 : 2);
            if (tmax[a] > t1 || step[a] == 0) break;
            cell[a] += step[a];
            if (cell[a] < 0 || cell[a] >= nc[a]) break;
            tmax[a] += tdelta[a];
          }
          std::sort(faces.begin(), faces.end());
          faces.erase(std::unique(faces.begin(), faces.end()), faces.end());
          frags.clear();
          for (const auto& fr : faces) {
            if (!face_projected(fr.a, fr.ia, fr.jb, fr.jc)) continue;
            Frag out;
            if (hit(r, face_geom(fr.a, fr.ia, fr.jb, fr.jc), out)) frags.push_back(out);
          }
          std::sort(frags.begin(), frags.end(), before);
          k.fragments += frags.size();
          for (const auto& f : frags) {
            if (st.done) break;
            composite(st, f, r, k);
          }
        }
      }
      write_pixel(st, img, x, y);
    }
  return k;
}

}  // namespace parz::sweep
