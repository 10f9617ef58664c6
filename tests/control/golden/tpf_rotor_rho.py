#!/usr/bin/python3
"""Independent SciPy check of the TPF closed loop on the full rotor plant (golden values of tpf_controller_test).

  ./build/bin/amb-design model --rig configs/rigs/rotor.toml --out /tmp/models
  /usr/bin/python3 tests/control/golden/tpf_rotor_rho.py /tmp/models configs/controllers/rotor_tpf_axis.mat

The controller per axis: Kalman filter (input / output noise 5e-2 / 1e-5) on the ZOH axis model, the predictor
K expm(A L Ts), the L commands in flight; no notch, no integrator. Both axes identical (x: 0, 2; y: 1, 3).
Printed (2026-12-13): L=3 0.9973066968, L=8 0.9973091044, L=15 0.9985047472, L=16 1.0028080843.
"""
import sys
import numpy as np
import scipy.io as sio
import scipy.linalg as sl

Ts = 1 / 12000.0
models, design = sys.argv[1], sys.argv[2]
t = sio.loadmat(design)
A, B, K = t["A"], t["B"], t["K"]
C = sio.loadmat(models + "/axis_design.mat")["C"]
n, m, p = A.shape[0], B.shape[1], C.shape[0]


def c2d(A, B):
    M = np.zeros((A.shape[0] + B.shape[1],) * 2)
    M[: A.shape[0], : A.shape[0]] = A * Ts
    M[: A.shape[0], A.shape[0]:] = B * Ts
    E = sl.expm(M)
    return E[: A.shape[0], : A.shape[0]], E[: A.shape[0], A.shape[0]:]


Phi, Gam = c2d(A, B)
P = sl.solve_discrete_are(Phi.T, C.T, Gam @ Gam.T * 5e-2, np.eye(p) * 1e-5)
M = P @ C.T @ np.linalg.inv(C @ P @ C.T + np.eye(p) * 1e-5)


def axis_controller(L):
    KP = K @ sl.expm(A * L * Ts)
    N = n + L * m
    Ac, Bc, Cc, Dc = np.zeros((N, N)), np.zeros((N, p)), np.zeros((m, N)), KP @ M
    IMC = np.eye(n) - M @ C
    Cc[:, :n] = KP @ IMC
    Ac[:n, :n], Bc[:n], Ac[:n, n:n + m] = Phi @ IMC, Phi @ M, Gam
    for j in range(L - 1):
        Ac[n + j * m:n + (j + 1) * m, n + (j + 1) * m:n + (j + 2) * m] = np.eye(m)
    Ac[n + (L - 1) * m:, :], Bc[n + (L - 1) * m:] = Cc, Dc
    return Ac, Bc, Cc, Dc


f = sio.loadmat(models + "/full.mat")
Pf, Gf = c2d(f["A"], f["B"])
Cf = f["C"]


def rho(L):
    Ac, Bc, Cc, Dc = axis_controller(L)
    Nc = Ac.shape[0]
    A2 = sl.block_diag(Ac, Ac)
    B2, C2, D2 = np.zeros((2 * Nc, 4)), np.zeros((4, 2 * Nc)), np.zeros((4, 4))
    for a, ch in enumerate([[0, 2], [1, 3]]):
        B2[a * Nc:(a + 1) * Nc, ch], C2[ch, a * Nc:(a + 1) * Nc] = Bc, Cc
        D2[np.ix_(ch, ch)] = Dc
    npl, nc, nd = Pf.shape[0], A2.shape[0], L * 4
    N = npl + nd + nc
    Acl = np.zeros((N, N))
    Acl[:npl, :npl], Acl[:npl, npl + nd - 4:npl + nd] = Pf, Gf
    Acl[npl:npl + 4, :npl], Acl[npl:npl + 4, npl + nd:] = D2 @ Cf, C2
    for j in range(1, L):
        Acl[npl + j * 4:npl + (j + 1) * 4, npl + (j - 1) * 4:npl + j * 4] = np.eye(4)
    Acl[npl + nd:, :npl], Acl[npl + nd:, npl + nd:] = B2 @ Cf, A2
    return max(abs(np.linalg.eigvals(Acl)))


for L in (3, 8, 15, 16):
    print("L=%d %.10f" % (L, rho(L)))
