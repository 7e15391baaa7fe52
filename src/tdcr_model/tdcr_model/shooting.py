"""Shooting residual of the forward statics, eqs. (3)-(6), with its exact Jacobian.

Unknowns (the paper's x, eq. (6)): ``x = [x_0, ..., x_{n-1}]`` with
``x_i = [u(s_i^+), n_x(s_i^+), n_y(s_i^+)]`` in the base frame. Subsegment i+1 (from s_i to
s_{i+1}) starts from theta, p continuous with the previous subsegment and from u, n = x_i.

Disk loads (derived with the conventions of :mod:`tdcr_model.design`; the point-load balance of
an infinitesimal piece around s_i gives n(s_i^-) = n(s_i^+) + F_i and m(s_i^-) = m(s_i^+) + M_i):

* holes ``A_{j,i} = p(s_i) + sigma_j r_d x_b(s_i)``, ``sigma_1 = +1``, ``sigma_2 = -1``; base
  holes fixed at ``(+-r_d, 0)``; chord ``a_{j,i} = unit(A_{j,i} - A_{j,i-1})``;
* tensions ``T_{j,1} = T_j``, friction eq. (4):
  ``T_{j,i+1} = T_{j,i} (1 + mu' a_{j,i}.x_{b,i}) / (1 + mu' a_{j,i+1}.x_{b,i})``, mu' = +-mu
  (tendon pulled / released);
* eq. (3): ``F_{j,i} = -T_{j,i} a_{j,i} + T_{j,i+1} a_{j,i+1}`` (i < n),
  ``F_{j,n} = -T_{j,n} a_{j,n}``,
  ``M_i = sum_j sigma_j r_d (x_{b,i} x F_{j,i})``;
* eq. (5): ``u(s_i^+) = u(s_i^-) - M_i/EI``, ``n(s_i^+) = n(s_i^-) - sum_j F_{j,i}``; at the tip
  ``u(L^-) = M_n/EI``, ``n(L^-) = sum_j F_{j,n} + f_e``.

Residual rows for disk i (1-based) are ``3(i-1) + [0, 1, 2]`` in units [1/m, N, N].

Derivatives: the segment flow maps are differentiated exactly by their variational equations
(:func:`tdcr_model.rod.flow_sensitivity`) and chained along the backbone; the cheap algebraic disk
assembly is differentiated by the complex step (one generic implementation, exact to rounding).
Parameter columns are, in order, ``PARAMS``.
"""

from __future__ import annotations

import numpy as np

from .jit import njit
from .rod import flow, flow_sensitivity, steps_for

#: Order of the parameter columns of the Jacobian returned by :func:`residual_jacobian`.
PARAMS = ("tension_1", "tension_2", "tip_force_x", "tip_force_y", "hole_distance", "friction")
N_PARAMS = len(PARAMS)
_H = 1e-30  # complex-step size


@njit
def assemble(th, px, py, um, xu, xnx, xny, t1, t2, fx, fy, rd, mu, sg1, sg2, ei, res, tens,
             chord):
    """Disk loads and the 3n boundary conditions, eqs. (3)-(5).

    ``th, px, py, um`` are theta, p and u(s_i^-) at disks i = 1..n (index i - 1); ``xu, xnx,
    xny`` are the unknowns x_0..x_{n-1}; the internal force at s_i^- is x_{i-1}'s force since
    n is constant along a subsegment. Generic in dtype (float64 or complex128). Writes the
    residual into ``res`` (3n), the tendon tension per subsegment into ``tens`` (2, n) and the
    chord lengths into ``chord`` (2, n).
    """
    n = th.shape[0]
    zero = th[0] * 0.0
    sig = (1.0, -1.0)
    # hole positions of disks 0..n, chord unit vectors 1..n
    ax = np.empty((2, n), dtype=th.dtype)
    ay = np.empty((2, n), dtype=th.dtype)
    cth = np.cos(th)
    sth = np.sin(th)
    for j in range(2):
        prev_x = sig[j] * rd + zero
        prev_y = zero
        for i in range(n):
            hx = px[i] + sig[j] * rd * cth[i]
            hy = py[i] + sig[j] * rd * sth[i]
            dx = hx - prev_x
            dy = hy - prev_y
            ln = np.sqrt(dx * dx + dy * dy)
            chord[j, i] = ln
            ax[j, i] = dx / ln
            ay[j, i] = dy / ln
            prev_x = hx
            prev_y = hy
    # tensions along subsegments, eq. (4); mu' = sign_j mu (pulled +1, released -1)
    for j in range(2):
        tens[j, 0] = t1 if j == 0 else t2
        muj = mu * (sg1 if j == 0 else sg2)
        for i in range(n - 1):
            xbx = cth[i]
            xby = sth[i]
            num = 1.0 + muj * (ax[j, i] * xbx + ay[j, i] * xby)
            den = 1.0 + muj * (ax[j, i + 1] * xbx + ay[j, i + 1] * xby)
            tens[j, i + 1] = tens[j, i] * num / den
    # boundary conditions, eqs. (3), (5)
    for i in range(n):
        fsx = zero
        fsy = zero
        msum = zero
        for j in range(2):
            fjx = -tens[j, i] * ax[j, i]
            fjy = -tens[j, i] * ay[j, i]
            if i < n - 1:
                fjx += tens[j, i + 1] * ax[j, i + 1]
                fjy += tens[j, i + 1] * ay[j, i + 1]
            fsx += fjx
            fsy += fjy
            msum += sig[j] * rd * (cth[i] * fjy - sth[i] * fjx)
        r = 3 * i
        if i < n - 1:
            res[r] = xu[i + 1] - (um[i] - msum / ei)
            res[r + 1] = xnx[i + 1] - (xnx[i] - fsx)
            res[r + 2] = xny[i + 1] - (xny[i] - fsy)
        else:
            res[r] = um[i] - msum / ei
            res[r + 1] = xnx[i] - fsx - fx
            res[r + 2] = xny[i] - fsy - fy


@njit
def residual_jacobian(x, first, s0, th0, px0, py0, fix_th, fix_px, fix_py, fix_um,
                      n, seg_len, ei, t1, t2, fx, fy, rd, mu, sg1, sg2, want_jac):
    """Residual of the (partial) shooting problem and its exact Jacobian.

    The unknowns ``x`` (length 3(n - first)) are the states of subsegments first..n-1; the
    first of them starts at arc length ``first*seg_len + s0`` from the pose (th0, px0, py0)
    (``first = 0, s0 = 0`` and the base pose give the full forward problem of eq. (6)). Disk
    data of disks 1..first (``fix_*``, index i - 1) are held fixed. This is the structure the
    stability criterion, eqs. (10)-(11), needs.

    Returns ``res`` (3n), ``jac`` (3n, 3(n-first) + N_PARAMS), ``tip`` = [theta, x, y](L),
    ``dtip`` (3, columns as ``jac``), ``tens`` (2, n), ``chord`` (2, n). The columns of ``jac``
    are the unknowns followed by the parameters PARAMS. Rows of disks <= first are meaningless
    for first > 0. Without ``want_jac`` only ``res``, ``tip``, ``tens``, ``chord`` are filled.
    """
    m = n - first
    nun = 3 * m
    ncol = nun + 6
    th = np.zeros(n)
    px = np.zeros(n)
    py = np.zeros(n)
    um = np.zeros(n)
    dth = np.zeros((n, ncol))
    dpx = np.zeros((n, ncol))
    dpy = np.zeros((n, ncol))
    dum = np.zeros((n, ncol))
    for i in range(first):
        th[i] = fix_th[i]
        px[i] = fix_px[i]
        py[i] = fix_py[i]
        um[i] = fix_um[i]
    xu = np.zeros(n)
    xnx = np.zeros(n)
    xny = np.zeros(n)
    for k in range(m):
        xu[first + k] = x[3 * k]
        xnx[first + k] = x[3 * k + 1]
        xny[first + k] = x[3 * k + 2]
    # subsegment integrations, chained
    cth = th0
    cpx = px0
    cpy = py0
    dcth = np.zeros(ncol)
    dcpx = np.zeros(ncol)
    dcpy = np.zeros(ncol)
    for k in range(m):
        i = first + k
        length = seg_len - s0 if k == 0 else seg_len
        u0 = xu[i]
        nxi = xnx[i]
        nyi = xny[i]
        ns = steps_for(u0, nxi, nyi, length, ei)
        if want_jac:
            z, sens = flow_sensitivity(cth, cpx, cpy, u0, nxi, nyi, length, ei, ns)
            for q in range(ncol):
                dt0 = dcth[q]
                dth[i, q] = sens[0, 0] * dt0
                dpx[i, q] = sens[1, 0] * dt0 + dcpx[q]
                dpy[i, q] = sens[2, 0] * dt0 + dcpy[q]
                dum[i, q] = sens[3, 0] * dt0
            for r in range(3):
                col = 3 * k + r
                dth[i, col] += sens[0, r + 1]
                dpx[i, col] += sens[1, r + 1]
                dpy[i, col] += sens[2, r + 1]
                dum[i, col] += sens[3, r + 1]
            dcth = dth[i].copy()
            dcpx = dpx[i].copy()
            dcpy = dpy[i].copy()
        else:
            z = flow(cth, cpx, cpy, u0, nxi, nyi, length, ei, ns)
        th[i] = z[0]
        px[i] = z[1]
        py[i] = z[2]
        um[i] = z[3]
        cth = z[0]
        cpx = z[1]
        cpy = z[2]
    res = np.zeros(3 * n)
    tens = np.zeros((2, n))
    chord = np.zeros((2, n))
    assemble(th, px, py, um, xu, xnx, xny, t1, t2, fx, fy, rd, mu, sg1, sg2, ei, res, tens,
             chord)
    tip = np.array([th[n - 1], px[n - 1], py[n - 1]])
    jac = np.zeros((3 * n, ncol))
    dtip = np.zeros((3, ncol))
    if want_jac:
        for q in range(ncol):
            dtip[0, q] = dth[n - 1, q]
            dtip[1, q] = dpx[n - 1, q]
            dtip[2, q] = dpy[n - 1, q]
        cres = np.zeros(3 * n, dtype=np.complex128)
        ctens = np.zeros((2, n), dtype=np.complex128)
        cchord = np.zeros((2, n), dtype=np.complex128)
        cxu = np.zeros(n, dtype=np.complex128)
        cxnx = np.zeros(n, dtype=np.complex128)
        cxny = np.zeros(n, dtype=np.complex128)
        cth_a = np.zeros(n, dtype=np.complex128)
        cpx_a = np.zeros(n, dtype=np.complex128)
        cpy_a = np.zeros(n, dtype=np.complex128)
        cum_a = np.zeros(n, dtype=np.complex128)
        for q in range(ncol):
            for i in range(n):
                cth_a[i] = th[i] + 1j * _H * dth[i, q]
                cpx_a[i] = px[i] + 1j * _H * dpx[i, q]
                cpy_a[i] = py[i] + 1j * _H * dpy[i, q]
                cum_a[i] = um[i] + 1j * _H * dum[i, q]
                cxu[i] = xu[i]
                cxnx[i] = xnx[i]
                cxny[i] = xny[i]
            p = np.zeros(6, dtype=np.complex128)
            p[0] = t1
            p[1] = t2
            p[2] = fx
            p[3] = fy
            p[4] = rd
            p[5] = mu
            if q < nun:
                k = q // 3
                r = q % 3
                if r == 0:
                    cxu[first + k] += 1j * _H
                elif r == 1:
                    cxnx[first + k] += 1j * _H
                else:
                    cxny[first + k] += 1j * _H
            else:
                p[q - nun] += 1j * _H
            assemble(cth_a, cpx_a, cpy_a, cum_a, cxu, cxnx, cxny, p[0], p[1], p[2], p[3],
                     p[4], p[5], sg1, sg2, ei, cres, ctens, cchord)
            for r in range(3 * n):
                jac[r, q] = cres[r].imag / _H
    return res, jac, tip, dtip, tens, chord


_compiled = False


def ensure_compiled() -> None:
    """Compile (or load from numba's cache) the kernels once, outside any timed solve."""
    global _compiled
    if _compiled:
        return
    fix = np.zeros(1)
    residual_jacobian(np.array([0.0, 0.0, -1.0]), 0, 0.0, 0.0, 0.0, 0.0, fix, fix, fix, fix,
                      1, 0.1, 1.0, 0.5, 0.5, 0.0, 0.0, 0.01, 0.0, 1.0, 1.0, True)
    _compiled = True
