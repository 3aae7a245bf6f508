"""The motion the stand-in IMU drivers publish (imu_pub.py on Cyclone DDS, rclpy_peer.py
on rclpy): a body tilted 20 deg roll and -10 deg pitch, turning about the vertical at
20 deg/s, sampled at 200 Hz; quaternions as (w, x, y, z)."""
import math

RATE, ROLL, PITCH, W = 200.0, math.radians(20), math.radians(-10), math.radians(20)


def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def axis(ax, angle):
    s = math.sin(angle / 2)
    return (math.cos(angle / 2), *(s * c for c in ax))


def truth(t):
    """Body to ENU: yaw(t) * pitch * roll (fixed axes)."""
    return qmul(axis((0, 0, 1), 0.3 + W * t), qmul(axis((0, 1, 0), PITCH), axis((1, 0, 0), ROLL)))


def rotate_inv(q, v):
    """v (world) in body coordinates: q^-1 v q."""
    w, x, y, z = q
    return qmul(qmul((w, -x, -y, -z), (0.0, *v)), q)[1:]
