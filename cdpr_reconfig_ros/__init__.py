"""Topological in-operation reconfiguration of cable-driven parallel robots.

Pure library modules (numpy/scipy/trimesh, no ROS): :mod:`.robot`, :mod:`.configuration`,
:mod:`.kinematics`, :mod:`.solvability`, :mod:`.forces`, :mod:`.stiffness`, :mod:`.criterion`.
Equation numbers refer to Trautwein, Dietrich, Pott, Verl, "Strategy for Topological
Reconfiguration of Cable-Driven Parallel Robots", ASME J. Mechanisms Robotics (2024).
"""

__version__ = "0.1.0"
