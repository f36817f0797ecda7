#include "lostplot/sim/trajectory.h"

#include <algorithm>
#include <cmath>

#include "lostplot/sim/random.h"

namespace lostplot::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Quintic smoothstep S(x) = 10x^3 - 15x^4 + 6x^5 and its derivatives and
// integral on [0, 1] (clamped outside).
double Smooth(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * x * (10.0 + x * (-15.0 + 6.0 * x));
}
double SmoothD(double x) {
  if (x <= 0.0 || x >= 1.0) return 0.0;
  return 30.0 * x * x * (1.0 - x) * (1.0 - x);
}
double SmoothDD(double x) {
  if (x <= 0.0 || x >= 1.0) return 0.0;
  return 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x);
}
double SmoothIntegral(double x) {
  x = std::clamp(x, 0.0, 1.0);
  const double x4 = x * x * x * x;
  return x4 * (2.5 + x * (-3.0 + x));
}

}  // namespace

// Lawnmower geometry: `lines` (even) lines of length L along x, spaced s in
// y, joined by semicircles of radius s/2, with a return leg at x = -s.
std::vector<Trajectory::Piece> Trajectory::LawnmowerPieces(double length_m,
                                                           double spacing_m,
                                                           int lines) {
  // Corners of the closed polygon, then each corner rounded with radius r.
  std::vector<Eigen::Vector2d> v;
  const int n = lines % 2 == 0 ? lines : lines + 1;
  for (int i = 0; i < n; ++i) {
    const double y = i * spacing_m;
    if (i % 2 == 0) {
      v.emplace_back(0.0, y);
      v.emplace_back(length_m, y);
    } else {
      v.emplace_back(length_m, y);
      v.emplace_back(0.0, y);
    }
  }
  v.emplace_back(-spacing_m, (n - 1) * spacing_m);
  v.emplace_back(-spacing_m, 0.0);
  // Drop corners that are not corners (collinear neighbours).
  std::vector<Eigen::Vector2d> corners;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const Eigen::Vector2d& prev = v[(i + v.size() - 1) % v.size()];
    const Eigen::Vector2d& next = v[(i + 1) % v.size()];
    const Eigen::Vector2d a = (v[i] - prev).normalized(),
                          b = (next - v[i]).normalized();
    if (std::fabs(a.x() * b.y() - a.y() * b.x()) > 1e-9)
      corners.push_back(v[i]);
  }
  v = corners;
  const double r = spacing_m / 2.0;
  const std::size_t m = v.size();
  // Tangent points: each corner is cut by r along both edges (90 degree
  // corners).
  std::vector<Piece> pieces;
  for (std::size_t i = 0; i < m; ++i) {
    const Eigen::Vector2d& p0 = v[i];
    const Eigen::Vector2d& p1 = v[(i + 1) % m];
    const Eigen::Vector2d& p2 = v[(i + 2) % m];
    const Eigen::Vector2d d01 = (p1 - p0).normalized();
    const Eigen::Vector2d d12 = (p2 - p1).normalized();
    // Straight from p0 + r d01 to p1 - r d01.
    Piece s;
    s.a = p0 + r * d01;
    s.dir = d01;
    s.length = (p1 - p0).norm() - 2.0 * r;
    if (s.length > 1e-9) pieces.push_back(s);
    // Arc at p1 from p1 - r d01 to p1 + r d12.
    const double cross = d01.x() * d12.y() - d01.y() * d12.x();
    const double sign = cross > 0.0 ? 1.0 : -1.0;
    const Eigen::Vector2d normal = sign * Eigen::Vector2d(-d01.y(), d01.x());
    const Eigen::Vector2d start = p1 - r * d01;
    const Eigen::Vector2d centre = start + r * normal;
    const Eigen::Vector2d from = start - centre;
    Piece arc;
    arc.arc = true;
    arc.a = centre;
    arc.radius = r;
    arc.angle0 = std::atan2(from.y(), from.x());
    arc.sign = sign;
    arc.length = r * kPi / 2.0;
    pieces.push_back(arc);
  }
  return pieces;
}

Trajectory::Trajectory(const TrajectoryConfig& config, double duration_s,
                       const Eigen::Vector2d& start_xy_m, std::uint64_t seed)
    : config_(config), duration_s_(duration_s) {
  pattern_start_s_ = config.takeoff_s;
  landing_start_s_ = duration_s - config.landing_s;
  pattern_length_s_ = std::max(0.0, landing_start_s_ - pattern_start_s_);
  const double speed = config.speed_mps;
  const double size = config.size_m;
  switch (config.type) {
    case TrajectoryType::kHover:
      rate_ = 0.0;
      break;
    case TrajectoryType::kCircle:
      rate_ = speed / size;
      break;
    case TrajectoryType::kFigure8: {
      // Mean |dp/dphi| over a period, for the mean speed.
      double sum = 0.0;
      const int n = 1000;
      for (int i = 0; i < n; ++i) {
        Eigen::Vector3d p, dp, ddp;
        rate_ = 1.0;
        Path(2.0 * kPi * i / n, &p, &dp, &ddp);
        sum += dp.norm();
      }
      rate_ = speed / (sum / n);
      break;
    }
    case TrajectoryType::kLawnmower: {
      pieces_ = LawnmowerPieces(size, config.spacing_m, config.lines);
      double total = 0.0;
      for (const Piece& piece : pieces_) total += piece.length;
      lawnmower_length_m_ = total;
      rate_ = speed;  // phi is arc length
      break;
    }
    case TrajectoryType::kWaypoints: {
      // Seeded points in a box of half-width size around the start; the
      // first is the start. Height varies by up to +-0.25 size, at most 1 m.
      Rng rng(DeriveSeed(seed, "waypoints"));
      points_.push_back(Eigen::Vector3d::Zero());
      const double dz = std::min(1.0, 0.25 * size);
      for (int i = 1; i < config.waypoints; ++i) {
        points_.emplace_back(rng.Uniform(-size, size), rng.Uniform(-size, size),
                             rng.Uniform(-dz, dz));
      }
      double total = 0.0;
      for (std::size_t i = 0; i < points_.size(); ++i) {
        total += (points_[(i + 1) % points_.size()] - points_[i]).norm();
      }
      rate_ = speed / std::max(1e-6, total / points_.size());
      break;
    }
  }
  // Place the path so that its start is above the vehicle.
  Eigen::Vector3d p0, dp, ddp;
  Path(0.0, &p0, &dp, &ddp);
  offset_m_ =
      Eigen::Vector3d(start_xy_m.x(), start_xy_m.y(), config.altitude_m) - p0;
  double phi_dot, phi_ddot;
  Phase(pattern_length_s_, &phi_end_, &phi_dot, &phi_ddot);
}

void Trajectory::Path(double phi, Eigen::Vector3d* p, Eigen::Vector3d* dp,
                      Eigen::Vector3d* ddp) const {
  const double size = config_.size_m;
  switch (config_.type) {
    case TrajectoryType::kHover:
      p->setZero();
      dp->setZero();
      ddp->setZero();
      return;
    case TrajectoryType::kCircle:
      *p = Eigen::Vector3d(size * std::cos(phi), size * std::sin(phi), 0.0);
      *dp = Eigen::Vector3d(-size * std::sin(phi), size * std::cos(phi), 0.0);
      *ddp = Eigen::Vector3d(-size * std::cos(phi), -size * std::sin(phi), 0.0);
      return;
    case TrajectoryType::kFigure8: {
      // Gerono lemniscate: x = A sin(phi), y = (B/2) sin(2 phi), B = A / 2.
      const double a = size, b = size / 2.0;
      *p = Eigen::Vector3d(a * std::sin(phi), 0.5 * b * std::sin(2.0 * phi),
                           0.0);
      *dp = Eigen::Vector3d(a * std::cos(phi), b * std::cos(2.0 * phi), 0.0);
      *ddp = Eigen::Vector3d(-a * std::sin(phi), -2.0 * b * std::sin(2.0 * phi),
                             0.0);
      return;
    }
    case TrajectoryType::kLawnmower: {
      // Arc length parameter, periodic.
      double s = std::fmod(phi, lawnmower_length_m_);
      if (s < 0.0) s += lawnmower_length_m_;
      for (const Piece& piece : pieces_) {
        if (s > piece.length) {
          s -= piece.length;
          continue;
        }
        if (!piece.arc) {
          const Eigen::Vector2d q = piece.a + s * piece.dir;
          *p = Eigen::Vector3d(q.x(), q.y(), 0.0);
          *dp = Eigen::Vector3d(piece.dir.x(), piece.dir.y(), 0.0);
          ddp->setZero();
        } else {
          const double angle = piece.angle0 + piece.sign * s / piece.radius;
          const double c = std::cos(angle), sn = std::sin(angle);
          *p = Eigen::Vector3d(piece.a.x() + piece.radius * c,
                               piece.a.y() + piece.radius * sn, 0.0);
          *dp = Eigen::Vector3d(-piece.sign * sn, piece.sign * c, 0.0);
          *ddp = Eigen::Vector3d(-c, -sn, 0.0) / piece.radius;
        }
        return;
      }
      p->setZero();
      dp->setZero();
      ddp->setZero();
      return;
    }
    case TrajectoryType::kWaypoints: {
      // Closed uniform Catmull-Rom spline, one unit of phi per segment.
      const int n = static_cast<int>(points_.size());
      double wrapped = std::fmod(phi, static_cast<double>(n));
      if (wrapped < 0.0) wrapped += n;
      const int i = std::min(n - 1, static_cast<int>(wrapped));
      const double u = wrapped - i;
      const Eigen::Vector3d& p0 = points_[(i + n - 1) % n];
      const Eigen::Vector3d& p1 = points_[i];
      const Eigen::Vector3d& p2 = points_[(i + 1) % n];
      const Eigen::Vector3d& p3 = points_[(i + 2) % n];
      const Eigen::Vector3d c1 = 0.5 * (p2 - p0);
      const Eigen::Vector3d c2 = 0.5 * (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3);
      const Eigen::Vector3d c3 = 0.5 * (-p0 + 3.0 * p1 - 3.0 * p2 + p3);
      *p = p1 + u * (c1 + u * (c2 + u * c3));
      *dp = c1 + u * (2.0 * c2 + 3.0 * u * c3);
      *ddp = 2.0 * c2 + 6.0 * u * c3;
      return;
    }
  }
}

void Trajectory::Phase(double tau, double* phi, double* phi_dot,
                       double* phi_ddot) const {
  // phi_dot = rate * s(tau): smoothstep up over the ramp, flat, and down.
  const double length = pattern_length_s_;
  const double ramp = std::min(config_.ramp_s, length / 2.0);
  tau = std::clamp(tau, 0.0, length);
  if (ramp <= 1e-9) {
    *phi = rate_ * tau;
    *phi_dot = rate_;
    *phi_ddot = 0.0;
    return;
  }
  if (tau < ramp) {
    const double x = tau / ramp;
    *phi = rate_ * ramp * SmoothIntegral(x);
    *phi_dot = rate_ * Smooth(x);
    *phi_ddot = rate_ * SmoothD(x) / ramp;
  } else if (tau <= length - ramp) {
    *phi = rate_ * (ramp * 0.5 + (tau - ramp));
    *phi_dot = rate_;
    *phi_ddot = 0.0;
  } else {
    const double x = (length - tau) / ramp;
    *phi = rate_ * (ramp * 0.5 + (length - 2.0 * ramp) +
                    ramp * (0.5 - SmoothIntegral(x)));
    *phi_dot = rate_ * Smooth(x);
    *phi_ddot = -rate_ * SmoothD(x) / ramp;
  }
}

ReferenceState Trajectory::At(double t_s) const {
  ReferenceState ref;
  Eigen::Vector3d p, dp, ddp;
  if (t_s < pattern_start_s_) {
    // Take-off: minimum-jerk climb to the path's start.
    Path(0.0, &p, &dp, &ddp);
    const Eigen::Vector3d top = p + offset_m_;
    const double ground = 0.0;  // the reference starts at the feet's height
    const double x = std::max(0.0, t_s) / config_.takeoff_s;
    const double h = top.z() - ground;
    ref.position_m = Eigen::Vector3d(top.x(), top.y(), ground + h * Smooth(x));
    ref.velocity_mps =
        Eigen::Vector3d(0, 0, h * SmoothD(x) / config_.takeoff_s);
    ref.acceleration_mps2 = Eigen::Vector3d(
        0, 0, h * SmoothDD(x) / (config_.takeoff_s * config_.takeoff_s));
    ref.phase = t_s <= 0.0 ? 0 : 1;
    return ref;
  }
  if (t_s < landing_start_s_) {
    double phi, phi_dot, phi_ddot;
    Phase(t_s - pattern_start_s_, &phi, &phi_dot, &phi_ddot);
    Path(phi, &p, &dp, &ddp);
    ref.position_m = p + offset_m_;
    ref.velocity_mps = dp * phi_dot;
    ref.acceleration_mps2 = ddp * phi_dot * phi_dot + dp * phi_ddot;
    ref.phase = 2;
    return ref;
  }
  // Landing: minimum-jerk descent from the path's end to the ground.
  Path(phi_end_, &p, &dp, &ddp);
  const Eigen::Vector3d top = p + offset_m_;
  const double x = (t_s - landing_start_s_) / config_.landing_s;
  const double h = top.z();
  ref.position_m = Eigen::Vector3d(top.x(), top.y(), h * (1.0 - Smooth(x)));
  ref.velocity_mps = Eigen::Vector3d(0, 0, -h * SmoothD(x) / config_.landing_s);
  ref.acceleration_mps2 = Eigen::Vector3d(
      0, 0, -h * SmoothDD(x) / (config_.landing_s * config_.landing_s));
  ref.phase = x >= 1.0 ? 4 : 3;
  return ref;
}

}  // namespace lostplot::sim
