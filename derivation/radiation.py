"""The buoy's radiation memory (issue 27, beyond the paper): the plant option ``hydro = "bem"``.

Cummins' equation replaces (19)'s radiation damping b_ii by a memory. Mode i's radiation force is
-A_ii(inf) x_i_dd - int K_ii(t - s) nu_i(s) ds; the first term is the added mass a_ii = A_ii(inf) (a
parameter, as today), the second is realized by the fitted state space of ``tethered_uav.hydro.radiation``,
  xi_i_dot = A_i xi_i + W B_i nu_i,   F_i = -W C_i xi_i,
for the plant's modes surge, sway, heave (body axes 1-3) and yaw (body axis 6), with W the hull's
wetting (``immersion``: no water, no memory force and no input; the states decay freely in the air).
nu is the velocity that (19)'s b terms act on: the body-frame velocity relative to the water
R_1,b^T (r_b_dot - U_water) of (36), and the body-frame yaw rate. The forces enter the reduced model
as generalized forces by virtual work on the buoy's position and yaw, Q = J_b^T R_1,b F_1-3 +
R_2,b^T (0, 0, F_6), in the rows of the runtime coordinates with (67) imposed.
Each mode's state is padded to ``ORDER`` (the fit's largest order, ``radiation.MAX_ORDER``), the
fits' matrices are an input (``rad``), so one generated function serves every system's table.
"""
from __future__ import annotations

import sympy as sp

from . import symbols as S
from .immersion import W
from .model import build
from .rotations import R1, R2
from .terms import RED, on_surface

MODES = (0, 1, 2, 5)     # body axes of the plant's modes: surge, sway, heave, yaw (tethered_uav.model.radiation_memory.MODES)
ORDER = 12               # each mode's state size (hydro.radiation.MAX_ORDER; smaller fits padded with zeros)
F_r = sp.Matrix(sp.symbols("F_r1 F_r2 F_r3 F_r6", real=True))     # the memory forces on the buoy, B_b


def velocity() -> sp.Matrix:
    """nu of the plant's modes on the runtime coordinates: R_1,b^T (r_b_dot - U_water) (36) and the
    body-frame yaw rate, with (67) (roll and pitch on the surface, their rates zero)."""
    m = build(True)
    nu = sp.Matrix([*m.aux["nu_rel"], m.aux["omega_b"][2]])
    return on_surface(nu.xreplace({S.phi_b_d: 0, S.theta_b_d: 0}))


def generalized_force(slack: bool) -> sp.Matrix:
    """Q of the forces W F_r in the rows RED (+ r when slack; + the taut model's tension row, where it
    is 0: the buoy's coordinates do not hold r), (67) imposed."""
    R1b, R2b = R1(S.phi_b, S.theta_b, S.psi_b), R2(S.phi_b, S.theta_b)
    force = R1b * (W * F_r[:3, 0])                      # J_b = d r_b / d (x_b, y_b, z_b) = I
    yaw = (R2b.T * sp.Matrix([0, 0, W * F_r[3]]))[2]     # the moment's generalized force on psi_b
    rows = {"x_b": force[0], "y_b": force[1], "z_b": force[2], "psi_b": yaw}
    Q = sp.Matrix([rows.get(n, 0) for n in RED] + [0])  # the last row: r (slack) or the tension row (taut)
    return on_surface(Q)


N_XI = len(MODES) * ORDER                           # the memory's states xi, mode after mode
N_RAD = len(MODES) * (ORDER ** 2 + 2 * ORDER)        # rad: per mode vec(A_i) (column-major), B_i, C_i
XI = sp.Matrix(sp.symbols(f"xi0:{N_XI}", real=True))
RAD = sp.Matrix(sp.symbols(f"rad0:{N_RAD}", real=True))


def memory(nu: sp.Matrix) -> tuple[sp.Matrix, sp.Matrix]:
    """F_r = -W C_i xi_i and xi_dot = A_i xi_i + W B_i nu_i of every mode i, the fits' matrices read
    from RAD."""
    F, xi_dot, k = [], [], 0
    for j in range(len(MODES)):
        A = sp.Matrix(ORDER, ORDER, lambda r, c: RAD[k + c * ORDER + r])
        B = RAD[k + ORDER ** 2:k + ORDER ** 2 + ORDER, 0]
        C = RAD[k + ORDER ** 2 + ORDER:k + ORDER ** 2 + 2 * ORDER, 0]
        k += ORDER ** 2 + 2 * ORDER
        xi = XI[j * ORDER:(j + 1) * ORDER, 0]
        F.append(-W * C.dot(xi))
        xi_dot.extend(A * xi + W * nu[j] * B)
    return sp.Matrix(F), sp.Matrix(xi_dot)
