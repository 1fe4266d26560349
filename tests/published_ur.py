"""Universal Robots' published kinematics and data-sheet speeds, written out for the tests.

An independent reference: the figures as UR publish them and a standard-DH forward
kinematics, nothing taken from cobotplan.
"""

from __future__ import annotations

import numpy as np

#: UR's DH table, "DH Parameters for calculations of kinematics and dynamics"
#: (universal-robots.com): d1, a2, a3, d4, d5, d6 [m]; a1 = d2 = d3 = a4 = a5 = a6 = 0.
PUBLISHED_DH = {
    "ur3e": (0.15185, -0.24355, -0.2132, 0.13105, 0.08535, 0.0921),
    "ur5e": (0.1625, -0.425, -0.3922, 0.1333, 0.0997, 0.0996),
    "ur10e": (0.1807, -0.6127, -0.57155, 0.17415, 0.11985, 0.11655),
    "ur16e": (0.1807, -0.4784, -0.36, 0.17415, 0.11985, 0.11655),
    "ur20": (0.2363, -0.862, -0.7287, 0.201, 0.1593, 0.1543),
    "ur30": (0.2363, -0.637, -0.5037, 0.201, 0.1593, 0.1543),
}
#: DH twist angles [rad] of every UR arm.
ALPHA = (np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0)

#: Joint speeds [deg/s] of the data sheets: base, shoulder, elbow, wrist 1, 2, 3 (the CB-series: the
#: user manuals UR3/CB3, UR5/CB3 and UR10/CB3, version 3.13, "Technical specifications").
DATA_SHEET_SPEED = {
    "ur3": (180, 180, 180, 360, 360, 360),
    "ur5": (180, 180, 180, 180, 180, 180),
    "ur10": (120, 120, 180, 180, 180, 180),
    "ur3e": (180, 180, 180, 360, 360, 360),
    "ur5e": (180, 180, 180, 180, 180, 180),
    "ur10e": (120, 120, 180, 180, 180, 180),
    "ur16e": (120, 120, 180, 180, 180, 180),
    "ur20": (120, 120, 150, 210, 210, 210),
    "ur30": (120, 120, 150, 210, 210, 210),
}


def dh_forward(dh, q) -> np.ndarray:
    """Standard DH forward kinematics: flange in the DH base, 4x4, from the published table."""
    d1, a2, a3, d4, d5, d6 = dh
    a = (0.0, a2, a3, 0.0, 0.0, 0.0)
    d = (d1, 0.0, 0.0, d4, d5, d6)
    T = np.eye(4)
    for i in range(6):
        ct, st = np.cos(q[i]), np.sin(q[i])
        ca, sa = np.cos(ALPHA[i]), np.sin(ALPHA[i])
        rz = np.array([[ct, -st, 0, 0], [st, ct, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
        tz = np.eye(4)
        tz[2, 3] = d[i]
        tx = np.eye(4)
        tx[0, 3] = a[i]
        rx = np.array([[1, 0, 0, 0], [0, ca, -sa, 0], [0, sa, ca, 0], [0, 0, 0, 1]])
        T = T @ rz @ tz @ tx @ rx
    return T
