#include "core/geometry/p3p.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <numbers>

namespace dub4 {
namespace {

// The depths lambda_i along the bearings satisfy, for each pair, |lambda_i y_i - lambda_j y_j|^2 = a_ij,
// i.e. L^T M_ij L = a_ij with M_ij built from b_ij = y_i . y_j.
struct DepthEquations {
  double a12, a13, a23, b12, b13, b23;

  Eigen::Vector3d residual(const Eigen::Vector3d& L) const {
    return {L[0] * L[0] + L[1] * L[1] - 2 * b12 * L[0] * L[1] - a12,
            L[0] * L[0] + L[2] * L[2] - 2 * b13 * L[0] * L[2] - a13,
            L[1] * L[1] + L[2] * L[2] - 2 * b23 * L[1] * L[2] - a23};
  }
  Eigen::Matrix3d jacobian(const Eigen::Vector3d& L) const {
    Eigen::Matrix3d J;
    J << 2 * (L[0] - b12 * L[1]), 2 * (L[1] - b12 * L[0]), 0,  //
        2 * (L[0] - b13 * L[2]), 0, 2 * (L[2] - b13 * L[0]),   //
        0, 2 * (L[1] - b23 * L[2]), 2 * (L[2] - b23 * L[1]);
    return J;
  }
};

Eigen::Matrix3d pair_form(int i, int j, double b) {
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  M(i, i) = M(j, j) = 1;
  M(i, j) = M(j, i) = -b;
  return M;
}

// adj(A) with A * adj(A) = det(A) I: its columns are cross products of A's rows.
Eigen::Matrix3d adjugate(const Eigen::Matrix3d& A) {
  Eigen::Matrix3d adj;
  adj.col(0) = A.row(1).transpose().cross(A.row(2).transpose());
  adj.col(1) = A.row(2).transpose().cross(A.row(0).transpose());
  adj.col(2) = A.row(0).transpose().cross(A.row(1).transpose());
  return adj;
}

double cubic_value(const double c[4], double x) { return ((c[3] * x + c[2]) * x + c[1]) * x + c[0]; }

// Newton steps on the original polynomial undo the cancellation of the closed-form roots.
double polish_root(const double c[4], double x) {
  for (int it = 0; it < 3; ++it) {
    const double f = cubic_value(c, x);
    const double df = (3 * c[3] * x + 2 * c[2]) * x + c[1];
    if (f == 0 || df == 0) break;
    const double next = x - f / df;
    if (!(std::abs(cubic_value(c, next)) < std::abs(f))) break;
    x = next;
  }
  return x;
}

// Real roots of c[3] x^3 + c[2] x^2 + c[1] x + c[0] (lower degree when leading terms vanish).
int real_polynomial_roots(const double c[4], double roots[3]) {
  const double scale = std::abs(c[0]) + std::abs(c[1]) + std::abs(c[2]) + std::abs(c[3]);
  if (!(scale > 0)) return 0;
  const double tiny = 1e-14 * scale;
  int n = 0;
  if (std::abs(c[3]) > tiny) {
    const double a = c[2] / c[3], b = c[1] / c[3], k = c[0] / c[3];
    const double p = b - a * a / 3, q = 2 * a * a * a / 27 - a * b / 3 + k;  // depressed: t^3 + p t + q
    const double disc = q * q / 4 + p * p * p / 27;
    if (disc > 0) {
      const double u = std::cbrt(-q / 2 - std::copysign(std::sqrt(disc), q));  // larger-magnitude cube root
      roots[n++] = u - p / (3 * u) - a / 3;
    } else if (p == 0) {
      roots[n++] = -a / 3;
    } else {
      const double r = 2 * std::sqrt(-p / 3);
      const double cos_arg = std::fmax(-1.0, std::fmin(1.0, 3 * q / (p * r)));
      const double phi = std::acos(cos_arg) / 3;
      for (int k2 = 0; k2 < 3; ++k2) roots[n++] = r * std::cos(phi - 2 * std::numbers::pi * k2 / 3) - a / 3;
    }
  } else if (std::abs(c[2]) > tiny) {
    const double disc = c[1] * c[1] - 4 * c[2] * c[0];
    if (disc < 0) return 0;
    const double q = -0.5 * (c[1] + std::copysign(std::sqrt(disc), c[1]));
    roots[n++] = q / c[2];
    if (q != 0) roots[n++] = c[0] / q;
  } else if (std::abs(c[1]) > tiny) {
    roots[n++] = -c[0] / c[1];
  }
  for (int i = 0; i < n; ++i) roots[i] = polish_root(c, roots[i]);
  return n;
}

// Among the degenerate members of the pencil, pick the best-conditioned pair of real planes:
// eigenvalues (negative, ~0, positive). Returns false when none is a real plane pair.
bool best_plane_pair(const Eigen::Matrix3d& D1, const Eigen::Matrix3d& D2, Eigen::Matrix3d& eigenvectors,
                     Eigen::Vector3d& eigenvalues) {
  // det(D1 + g D2) = det D1 + g tr(adj(D1) D2) + g^2 tr(adj(D2) D1) + g^3 det D2. Solve in g or in
  // 1/g, whichever has the larger leading coefficient, so neither end of the pencil is lost.
  const double c_g[4] = {D1.determinant(), (adjugate(D1) * D2).trace(), (adjugate(D2) * D1).trace(), D2.determinant()};
  const bool inverted = std::abs(c_g[0]) > std::abs(c_g[3]);
  const double c[4] = {inverted ? c_g[3] : c_g[0], inverted ? c_g[2] : c_g[1], inverted ? c_g[1] : c_g[2],
                       inverted ? c_g[0] : c_g[3]};
  const Eigen::Matrix3d& A = inverted ? D2 : D1;  // member = A + root * B
  const Eigen::Matrix3d& B = inverted ? D1 : D2;

  Eigen::Matrix3d members[4];
  int count = 0;
  double roots[3];
  const int nr = real_polynomial_roots(c, roots);
  for (int i = 0; i < nr; ++i) members[count++] = (A + roots[i] * B) / (1 + std::abs(roots[i]));
  const double scale = std::abs(c[0]) + std::abs(c[1]) + std::abs(c[2]) + std::abs(c[3]);
  if (std::abs(c[3]) <= 1e-14 * scale) members[count++] = B;  // the root at infinity

  double best_quality = -1;
  for (int i = 0; i < count; ++i) {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(members[i]);
    if (es.info() != Eigen::Success) continue;
    const Eigen::Vector3d ev = es.eigenvalues();  // ascending
    if (!(ev[0] < 0 && ev[2] > 0 && std::abs(ev[1]) < std::fmin(-ev[0], ev[2]))) continue;
    const double quality = std::fmin(-ev[0], ev[2]) / std::fmax(-ev[0], ev[2]);
    if (quality > best_quality) {
      best_quality = quality;
      eigenvectors = es.eigenvectors();
      eigenvalues = ev;
    }
  }
  return best_quality >= 0;
}

// Directions L = alpha*u + beta*v in the plane with L^T D1 L = L^T D2 L = 0: up to two. On the plane the
// two restricted forms are proportional (their pencil member vanishes there), but one of them may be
// identically zero (when the member is D1 or D2 itself), so use the larger.
int directions_in_plane(const Eigen::Matrix3d& D1, const Eigen::Matrix3d& D2, const Eigen::Vector3d& u,
                        const Eigen::Vector3d& v, Eigen::Vector3d out[2]) {
  const Eigen::Vector3d f1(u.dot(D1 * u), u.dot(D1 * v), v.dot(D1 * v));
  const Eigen::Vector3d f2(u.dot(D2 * u), u.dot(D2 * v), v.dot(D2 * v));
  const Eigen::Vector3d& f = f1.squaredNorm() >= f2.squaredNorm() ? f1 : f2;
  const double A = f[0], B = f[1], C = f[2];  // A a^2 + 2B ab + C b^2 = 0
  double disc = B * B - A * C;
  const double tol = 1e-12 * (B * B + std::abs(A * C));
  if (disc < -tol) return 0;
  disc = std::fmax(disc, 0.0);  // a tangency lost to round-off is still a solution; it is verified later
  const bool alpha_first = std::abs(A) >= std::abs(C);  // solve for the ratio whose leading term is larger
  const double lead = alpha_first ? A : C, last = alpha_first ? C : A;
  if (lead == 0) {  // then A = C = 0: 2B ab = 0 holds on the two basis directions (or the whole plane)
    if (B == 0) return 0;
    out[0] = u;
    out[1] = v;
    return 2;
  }
  const double q = -(B + std::copysign(std::sqrt(disc), B));
  double ratios[2];
  int n = 0;
  if (q == 0) {
    ratios[n++] = 0;
  } else {
    ratios[n++] = q / lead;
    ratios[n++] = last / q;
  }
  for (int i = 0; i < n; ++i)
    out[i] = alpha_first ? Eigen::Vector3d(ratios[i] * u + v) : Eigen::Vector3d(u + ratios[i] * v);
  return n;
}

// Gauss-Newton on the three distance equations; stops once it no longer improves.
Eigen::Vector3d refine_depths(const DepthEquations& eq, Eigen::Vector3d L) {
  Eigen::Vector3d F = eq.residual(L);
  for (int it = 0; it < 6; ++it) {
    const Eigen::Matrix3d J = eq.jacobian(L);
    const double det = J.determinant();
    if (det == 0 || !std::isfinite(det)) break;
    const Eigen::Vector3d next = L - J.inverse() * F;
    const Eigen::Vector3d F_next = eq.residual(next);
    if (!(F_next.squaredNorm() < F.squaredNorm())) break;
    L = next;
    F = F_next;
  }
  return L;
}

}  // namespace

int solve_p3p(const Eigen::Vector3d bearings[3], const Eigen::Vector3d points[3], Eigen::Matrix3d R[kMaxP3PSolutions],
              Eigen::Vector3d t[kMaxP3PSolutions]) {
  Eigen::Vector3d y[3];
  for (int i = 0; i < 3; ++i) {
    const double norm = bearings[i].norm();
    if (!(norm > 0) || !std::isfinite(norm) || !points[i].allFinite()) return 0;
    y[i] = bearings[i] / norm;
  }
  const Eigen::Vector3d d12 = points[0] - points[1], d13 = points[0] - points[2], d23 = points[1] - points[2];
  const Eigen::Vector3d normal = d12.cross(d13);
  if (!(normal.norm() > 1e-10 * d12.norm() * d13.norm())) return 0;  // collinear or coincident points

  const DepthEquations eq{d12.squaredNorm(), d13.squaredNorm(), d23.squaredNorm(),
                          y[0].dot(y[1]),    y[0].dot(y[2]),    y[1].dot(y[2])};
  const Eigen::Matrix3d M12 = pair_form(0, 1, eq.b12), M13 = pair_form(0, 2, eq.b13), M23 = pair_form(1, 2, eq.b23);
  // Two homogeneous conics through the same solutions (the a_ij cancel).
  const Eigen::Matrix3d D1 = eq.a23 * M12 - eq.a12 * M23;
  const Eigen::Matrix3d D2 = eq.a23 * M13 - eq.a13 * M23;

  Eigen::Matrix3d E;
  Eigen::Vector3d sigma;
  if (!best_plane_pair(D1, D2, E, sigma)) return 0;
  // sigma0 (e0.L)^2 + sigma2 (e2.L)^2 = 0 splits into the planes sqrt(-sigma0) e0.L = -/+ sqrt(sigma2) e2.L,
  // which share the null direction e1.
  const double s0 = std::sqrt(-sigma[0]), s2 = std::sqrt(sigma[2]);
  const Eigen::Vector3d null_dir = E.col(1);
  const Eigen::Matrix3d S = M12 + M13 + M23;  // positive semi-definite: sets the scale of L
  const double a_sum = eq.a12 + eq.a13 + eq.a23, a_max = std::fmax(eq.a12, std::fmax(eq.a13, eq.a23));

  Eigen::Matrix3d X;
  X << d12, d13, normal;
  const Eigen::Matrix3d X_inv = X.inverse();
  const Eigen::Vector3d x_mean = (points[0] + points[1] + points[2]) / 3;

  Eigen::Vector3d found[kMaxP3PSolutions];
  int n = 0;
  for (int sign = -1; sign <= 1; sign += 2) {
    const Eigen::Vector3d plane_normal = s0 * E.col(0) + sign * s2 * E.col(2);
    const Eigen::Vector3d in_plane = plane_normal.cross(null_dir).normalized();
    Eigen::Vector3d dirs[2];
    const int nd = directions_in_plane(D1, D2, null_dir, in_plane, dirs);
    for (int k = 0; k < nd && n < kMaxP3PSolutions; ++k) {
      const double q = dirs[k].dot(S * dirs[k]);
      if (!(q > 0)) continue;
      Eigen::Vector3d L = dirs[k] * std::sqrt(a_sum / q);
      if (L.sum() < 0) L = -L;
      if (!(L.minCoeff() > 0)) continue;
      L = refine_depths(eq, L);
      // Keep only true solutions in front of the camera, once each.
      if (!(L.minCoeff() > 0) || !(eq.residual(L).cwiseAbs().maxCoeff() <= 1e-8 * a_max)) continue;
      // A double root (camera on the danger cylinder) arrives twice, each copy only sqrt(eps)-accurate.
      bool duplicate = false;
      for (int j = 0; j < n; ++j) duplicate = duplicate || (found[j] - L).norm() <= 1e-7 * L.norm();
      if (duplicate) continue;
      found[n] = L;

      const Eigen::Vector3d p0 = L[0] * y[0], p1 = L[1] * y[1], p2 = L[2] * y[2];
      Eigen::Matrix3d Y;
      Y << p0 - p1, p0 - p2, (p0 - p1).cross(p0 - p2);
      Eigen::Matrix3d Rk = Y * X_inv;              // maps the world triangle onto the camera one
      Rk = 0.5 * (Rk + Rk.inverse().transpose());  // one polar-decomposition step: nearest rotation
      R[n] = Rk;
      t[n] = (p0 + p1 + p2) / 3 - Rk * x_mean;
      ++n;
    }
  }
  return n;
}

}  // namespace dub4
