#include "tools/sim/rasterizer.h"

#include <algorithm>
#include <cmath>

namespace dub4::sim {

void VisibilityBuffer::reset(int w, int h) {
  width = w;
  height = h;
  inv_depth.assign(std::size_t(w) * h, 0.0f);
  triangle.assign(std::size_t(w) * h, kNoTriangle);
}

void raster_triangle(const double sx[3], const double sy[3], const double d[3], int W, int H, float* dbuf,
                     std::uint32_t* ids, std::uint32_t id) {
  double area = (sx[1] - sx[0]) * (sy[2] - sy[0]) - (sy[1] - sy[0]) * (sx[2] - sx[0]);
  if (std::fabs(area) < 1e-12) return;
  const int x0 = std::max(0, int(std::ceil(std::min({sx[0], sx[1], sx[2]}))));
  const int x1 = std::min(W - 1, int(std::floor(std::max({sx[0], sx[1], sx[2]}))));
  const int y0 = std::max(0, int(std::ceil(std::min({sy[0], sy[1], sy[2]}))));
  const int y1 = std::min(H - 1, int(std::floor(std::max({sy[0], sy[1], sy[2]}))));
  if (x0 > x1 || y0 > y1) return;
  // Edge functions e_i(x, y) = A_i x + B_i y + C_i, positive inside for either winding.
  const double sgn = area > 0 ? 1.0 : -1.0;
  double A[3], B[3], C[3];
  for (int i = 0; i < 3; ++i) {
    const int j = (i + 1) % 3;
    A[i] = sgn * (sy[i] - sy[j]);
    B[i] = sgn * (sx[j] - sx[i]);
    C[i] = sgn * (sx[i] * sy[j] - sx[j] * sy[i]);
  }
  // Depth plane d(x, y) = a x + b y + c.
  const double inv_area = 1.0 / area;
  const double da = ((d[1] - d[0]) * (sy[2] - sy[0]) - (d[2] - d[0]) * (sy[1] - sy[0])) * inv_area;
  const double db = ((d[2] - d[0]) * (sx[1] - sx[0]) - (d[1] - d[0]) * (sx[2] - sx[0])) * inv_area;
  const double dc = d[0] - da * sx[0] - db * sy[0];
  const double dmin = std::min({d[0], d[1], d[2]});
  for (int y = y0; y <= y1; ++y) {
    // Narrow the span to where all three edges are non-negative on this row.
    double lo = x0, hi = x1;
    for (int i = 0; i < 3; ++i) {
      const double rest = B[i] * y + C[i];
      if (A[i] > 0) lo = std::max(lo, -rest / A[i]);
      else if (A[i] < 0) hi = std::min(hi, -rest / A[i]);
      else if (rest < 0) { lo = 1; hi = 0; }
    }
    const int xa = int(std::ceil(lo - 1e-9)), xb = int(std::floor(hi + 1e-9));
    if (xa > xb) continue;
    float* drow = dbuf + std::size_t(y) * W;
    std::uint32_t* irow = ids ? ids + std::size_t(y) * W : nullptr;
    const float step = float(da);
    float dv = float(da * xa + db * y + dc);
    for (int x = xa; x <= xb; ++x, dv += step) {
      const float v = std::max(dv, float(dmin));  // never nearer than the triangle allows
      if (v > drow[x]) {
        drow[x] = v;
        if (irow) irow[x] = id;
      }
    }
  }
}

namespace {

bool chunk_visible(const Chunk& ch, const PinholeCamera& cam, float max_dist) {
  const Eigen::Vector3f c = cam.centre_w();
  const Eigen::Vector3f nearest = c.cwiseMax(ch.lo).cwiseMin(ch.hi);
  if ((nearest - c).norm() > max_dist) return false;
  // Outside one frustum plane with all eight corners: invisible.
  const float tx = (cam.width * 0.5f + 2) / cam.fx, ty = (cam.height * 0.5f + 2) / cam.fy;
  int out[5] = {0, 0, 0, 0, 0};
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3f p((k & 1) ? ch.hi.x() : ch.lo.x(), (k & 2) ? ch.hi.y() : ch.lo.y(),
                            (k & 4) ? ch.hi.z() : ch.lo.z());
    const Eigen::Vector3f q = cam.R_cw * p + cam.t_cw;
    out[0] += q.z() < 0.1f;
    out[1] += q.x() > tx * q.z();
    out[2] += q.x() < -tx * q.z();
    out[3] += q.y() > ty * q.z();
    out[4] += q.y() < -ty * q.z();
  }
  for (int i = 0; i < 5; ++i)
    if (out[i] == 8) return false;
  return true;
}

struct MovingTriangles {
  const std::vector<Triangle>& v;
  std::uint32_t base;
  const Triangle& operator[](std::uint32_t id) const { return v[id - base]; }
};

// `tris[t]` is triangle t (the world's, or the moving ones at their ids). One instance per source, so
// the world's drawing compiles as it did before there was traffic (logs of the loop stay byte-identical).
template <typename Triangles>
void draw(const Triangles& tris, const PinholeCamera& cam, std::uint32_t t, VisibilityBuffer& out) {
  constexpr double kNear = 0.1;
  const Triangle& tri = tris[t];
  Eigen::Vector3d q[3];
  for (int i = 0; i < 3; ++i) q[i] = (cam.R_cw * tri.v[i] + cam.t_cw).cast<double>();
  // Clip against the near plane: the polygon has at most four vertices.
  Eigen::Vector3d poly[4];
  int n = 0;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d& a = q[i];
    const Eigen::Vector3d& b = q[(i + 1) % 3];
    if (a.z() >= kNear) poly[n++] = a;
    if ((a.z() >= kNear) != (b.z() >= kNear)) {
      const double s = (kNear - a.z()) / (b.z() - a.z());
      poly[n++] = a + s * (b - a);
    }
  }
  if (n < 3) return;
  double sx[4], sy[4], iz[4];
  for (int i = 0; i < n; ++i) {
    iz[i] = 1.0 / poly[i].z();
    sx[i] = cam.fx * poly[i].x() * iz[i] + cam.cx;
    sy[i] = cam.fy * poly[i].y() * iz[i] + cam.cy;
  }
  for (int k = 1; k + 1 < n; ++k) {
    const double X[3] = {sx[0], sx[k], sx[k + 1]}, Y[3] = {sy[0], sy[k], sy[k + 1]}, D[3] = {iz[0], iz[k], iz[k + 1]};
    raster_triangle(X, Y, D, out.width, out.height, out.inv_depth.data(), out.triangle.data(), t);
  }
}

}  // namespace

void rasterize(const World& world, const PinholeCamera& cam, std::uint8_t hidden_flags, VisibilityBuffer& out,
               const std::vector<Triangle>* moving) {
  out.reset(cam.width, cam.height);
  for (std::uint32_t t : world.always)
    if (!(world.triangles[t].flags & hidden_flags)) draw(world.triangles, cam, t, out);
  for (const Chunk& ch : world.chunks) {
    if (!chunk_visible(ch, cam, 450.0f)) continue;
    for (std::uint32_t t : ch.triangles)
      if (!(world.triangles[t].flags & hidden_flags)) draw(world.triangles, cam, t, out);
  }
  if (moving) {
    const MovingTriangles m{*moving, std::uint32_t(world.triangles.size())};
    for (std::size_t k = 0; k < moving->size(); ++k) draw(m, cam, m.base + std::uint32_t(k), out);
  }
}

}  // namespace dub4::sim
