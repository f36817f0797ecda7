// Rotation of a vector by a unit quaternion, shared by the IMU consistency
// channel (imu_consistency.h) and the log readers (world-frame velocity into
// the body frame).
#pragma once

namespace lostplot {

// Writes v_body = R(world_q_body)^T v_world, with R(q) the rotation matrix
// of the unit quaternion q = (w, x, y, z) that rotates body-frame vectors
// into the world frame. `world_q_body` must already be normalised (the
// formula assumes |q| = 1). `v_body` must not alias `v_world`. Allocates
// nothing, throws nothing.
inline void RotateWorldToBody(const double world_q_body[4],
                              const double v_world[3],
                              double v_body[3]) noexcept {
  const double w = world_q_body[0], x = world_q_body[1], y = world_q_body[2],
               z = world_q_body[3];
  // R(q) rows; R^T v = columns dotted with v.
  const double r00 = 1 - 2 * (y * y + z * z), r01 = 2 * (x * y - w * z),
               r02 = 2 * (x * z + w * y);
  const double r10 = 2 * (x * y + w * z), r11 = 1 - 2 * (x * x + z * z),
               r12 = 2 * (y * z - w * x);
  const double r20 = 2 * (x * z - w * y), r21 = 2 * (y * z + w * x),
               r22 = 1 - 2 * (x * x + y * y);
  v_body[0] = r00 * v_world[0] + r10 * v_world[1] + r20 * v_world[2];
  v_body[1] = r01 * v_world[0] + r11 * v_world[1] + r21 * v_world[2];
  v_body[2] = r02 * v_world[0] + r12 * v_world[1] + r22 * v_world[2];
}

}  // namespace lostplot
