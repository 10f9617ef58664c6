#!/usr/bin/python3
"""Independent SciPy check of the TPF closed loop on the full rotor plant (golden values of tpf_controller_test).

  ./build/bin/amb-design model --rig configs/rigs/rotor.toml --out /tmp/models
  /usr/bin/python3 tests/control/golden/tpf_rotor_rho.py /tmp/models configs/controllers/rotor_tpf_axis.mat
  /usr/bin/python3 tests/control/golden/tpf_rotor_rho.py /tmp/models configs/controllers/rotor_tpf_axis.mat full

The controller per axis: Kalman filter (input / output noise 5e-2 / 1e-5) on the ZOH axis model, the predictor
K expm(A L Ts), the L commands in flight; no notch, no integrator. Both axes identical (x: 0, 2; y: 1, 3).
Printed (2026-12-13): L=3 0.9973066968, L=8 0.9973091044, L=15 0.9985047472, L=16 1.0028080843.

With "full", the predictor also feeds back the commands in flight:
u[k] = K (Phi^L xf + sum_j Phi^(L-1-j) Gam u[k-L+j]).
Printed (2026-12-13): L=3 0.9973059526, L=16 0.9973047576, L=20 0.9973035655, L=30 0.9972996625.

  ... full smax 17: the peak of sigma_max of the output sensitivity at L = 17, from the closed loop's own
  state space (a disturbance added to the measured outputs), on a dense grid refined around its maxima.
Printed (2026-12-13): L=17 smax 2.626482 at 68.317 Hz.

  ... truncated lqr 0.01: the matched margin of the truncated predictor with a low-gain gain instead of the
  LMI one, K = dlqr(Phi, Gam, q C'C, I) (a study for the README, not a test value).
Printed (2026-12-13): q=0.01 margin 16 (rho at 17: 1.0029216679); q=1e-4 16; q=1 11.
"""
import sys
import numpy as np
import scipy.io as sio
import scipy.linalg as sl

Ts = 1 / 12000.0
models, design = sys.argv[1], sys.argv[2]
full = len(sys.argv) > 3 and sys.argv[3] == "full"
smax_L = int(sys.argv[5]) if len(sys.argv) > 5 and sys.argv[4] == "smax" else 0
lqr_q = float(sys.argv[5]) if len(sys.argv) > 5 and sys.argv[4] == "lqr" else 0.0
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
    if full:  # slot j of the delay line holds u[k-L+j]
        for j in range(L):
            Cc[:, n + j * m:n + (j + 1) * m] = K @ np.linalg.matrix_power(Phi, L - 1 - j) @ Gam
    Ac[:n, :n], Bc[:n], Ac[:n, n:n + m] = Phi @ IMC, Phi @ M, Gam
    for j in range(L - 1):
        Ac[n + j * m:n + (j + 1) * m, n + (j + 1) * m:n + (j + 2) * m] = np.eye(m)
    Ac[n + (L - 1) * m:, :], Bc[n + (L - 1) * m:] = Cc, Dc
    return Ac, Bc, Cc, Dc


f = sio.loadmat(models + "/full.mat")
Pf, Gf = c2d(f["A"], f["B"])
Cf = f["C"]


def closed_loop(L):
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
    # A disturbance on the measured outputs enters the controller like y; S is from it to the measurement.
    Bd = np.zeros((N, 4))
    Bd[npl:npl + 4], Bd[npl + nd:] = D2, B2
    Cd = np.zeros((4, N))
    Cd[:, :npl] = Cf
    return Acl, Bd, Cd


def rho(L):
    return max(abs(np.linalg.eigvals(closed_loop(L)[0])))


def smax(L):
    import scipy.optimize as so
    Acl, Bd, Cd = closed_loop(L)
    T, Z = sl.schur(Acl.astype(complex), output="complex")  # one factorisation, a triangular solve per f
    Bt, Ct = Z.conj().T @ Bd, Cd @ Z

    def sigma(f):
        z = np.exp(2j * np.pi * f * Ts)
        S = Ct @ sl.solve_triangular(z * np.eye(T.shape[0]) - T, Bt) + np.eye(4)
        return np.linalg.svd(S, compute_uv=False)[0]

    grid = np.logspace(0, np.log10(0.5 / Ts), 3000)
    vals = np.array([sigma(f) for f in grid])
    best = (vals.max(), grid[vals.argmax()])
    for i in np.argsort(vals)[-5:]:
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
        r = so.minimize_scalar(lambda f: -sigma(f), bounds=(lo, hi), method="bounded", options={"xatol": 1e-6})
        best = max(best, (-r.fun, r.x))
    return best


if lqr_q:
    Pq = sl.solve_discrete_are(Phi, Gam, lqr_q * C.T @ C + 1e-9 * np.eye(n), np.eye(m))
    K = -np.linalg.solve(np.eye(m) + Gam.T @ Pq @ Gam, Gam.T @ Pq @ Phi)
    L = 1
    while rho(L) < 1.0 and L < 60:
        L += 1
    print("q=%g margin %d (rho at %d: %.10f)" % (lqr_q, L - 1, L, rho(L)))
    sys.exit(0)

if smax_L:
    print("L=%d smax %.6f at %.3f Hz" % ((smax_L,) + smax(smax_L)))
    sys.exit(0)

for L in ((3, 16, 20, 30) if full else (3, 8, 15, 16)):
    print("L=%d %.10f" % (L, rho(L)))
