"""Beyond two links: n-joint robots (pinocchio models), their compiled dynamics, LPV-MPC and CTC.

:mod:`~tsompc.robots.model` (:class:`Robot`, :func:`two_link`, :func:`ur5`, the pinocchio dynamics),
:mod:`~tsompc.robots.fast` (the compiled fast path, checked against pinocchio).
"""

from .model import (GRAVITY, ROBOTS, UR5_START, Robot, coriolis_matrix, example_robot_data_path,
                    forward_dynamics, gravity_vector, mass_matrix, robot_by_name, two_link, ur5)

__all__ = ["Robot", "two_link", "ur5", "robot_by_name", "ROBOTS", "mass_matrix", "coriolis_matrix",
           "gravity_vector", "forward_dynamics", "example_robot_data_path", "UR5_START", "GRAVITY"]
