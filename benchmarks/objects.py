"""The lock-step streams as rclpy message objects, for the benchmarks that measure what
objects cost against the CDR bytes the nodes send (skeleton, ring): the alternative the
package does not use (frictionga_ros.cdr says why)."""
from __future__ import annotations

from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from frictionga_ros.nodes import messages as msg


def joint_state(k: int, dt: float, q, qd, effort) -> JointState:
    m = JointState(name=msg.JOINTS, position=[float(x) for x in q],
                   velocity=[float(x) for x in qd], effort=[float(x) for x in effort])
    m.header.stamp = msg.stamp(k, dt)
    return m


def joint_command(k: int, dt: float, tau1: float, tau2: float) -> JointState:
    m = JointState(name=msg.JOINTS, effort=[float(tau1), float(tau2)])
    m.header.stamp = msg.stamp(k, dt)
    return m


def wrench(k: int, dt: float, fx: float, fy: float) -> WrenchStamped:
    m = WrenchStamped()
    m.header.stamp = msg.stamp(k, dt)
    m.header.frame_id = msg.SURFACE_FRAME
    m.wrench.force.x, m.wrench.force.y = float(fx), float(fy)
    return m


def clock(k: int, dt: float) -> Clock:
    return Clock(clock=msg.stamp(k, dt))


def candidate(k: int, dt: float, mu_e: float, sigma_e: float, fitness: float) -> Vector3Stamped:
    m = Vector3Stamped()
    m.header.stamp = msg.stamp(k, dt)
    m.vector.x, m.vector.y, m.vector.z = float(mu_e), float(sigma_e), float(fitness)
    return m
