# Independent (SciPy) check of the rotor LQG baseline (core/design/rotor_design.hpp), run by
# tests/control/rotor_baselines_test.cpp:  /usr/bin/python3 tests/control/golden/rotor_lqg.py in.mat
# in.mat (written by the test): the continuous axis design model (A, B, C), Ts, the weights (qy, r, qn, rn)
# and the sampled full model (Pf, Gf, Cf). Prints three lines: the LQR gain [Kx Kb] and the Kalman gain M of
# one axis (flattened, row-major), then the spectral radius of the full-model loop at delay 1 and at delay
# `d_check`. Its output is committed as rotor_lqg.txt; regenerate it with
#   AMB_GOLDEN_UPDATE=1 ctest --test-dir build -R RotorLqgBaseline.MatchesScipy
import sys
try:
    import numpy as np
    import scipy.io as sio
    import scipy.linalg as sl
except ImportError:
    sys.exit(77)
m = sio.loadmat(sys.argv[1])
A, B, C = m['A'], m['B'], m['C']
Ts, qy, r, qn, rn = (float(m[k][0, 0]) for k in ('Ts', 'qy', 'r', 'qn', 'rn'))
Pf, Gf, Cf = m['Pf'], m['Gf'], m['Cf']
d_check = int(m['d_check'][0, 0])
n, nu, p = A.shape[0], B.shape[1], C.shape[0]
E = sl.expm(np.block([[A, B], [np.zeros((nu, n + nu))]]) * Ts)
Phi, Gam = E[:n, :n], E[:n, n:]
# LQR on z = [x; u[k-1]] (one computation sample), Q = qy C'C, R = r I.
Az = np.block([[Phi, Gam], [np.zeros((nu, n + nu))]])
Bz = np.vstack([np.zeros((n, nu)), np.eye(nu)])
Q = np.zeros((n + nu, n + nu)); Q[:n, :n] = qy * C.T @ C
S = sl.solve_discrete_are(Az, Bz, Q, r * np.eye(nu))
K = np.linalg.solve(r * np.eye(nu) + Bz.T @ S @ Bz, Bz.T @ S @ Az)
# Kalman filter gain (measurement update form), process noise qn I with the input, sensor noise rn I.
P = sl.solve_discrete_are(Phi.T, C.T, qn * Gam @ Gam.T, rn * np.eye(p))
M = P @ C.T @ np.linalg.inv(C @ P @ C.T + rn * np.eye(p))
# The controller y -> u, states [xp; b], and its copy on the channels x = {0, 2}, y = {1, 3}.
Kx, Kb = K[:, :n], K[:, n:]
IMC = np.eye(n) - M @ C
Ac = np.block([[Phi @ IMC, Gam], [-Kx @ IMC, -Kb]])
Bc = np.vstack([Phi @ M, -Kx @ M])
Cc = np.hstack([-Kx @ IMC, -Kb]); Dc = -Kx @ M
N = Ac.shape[0]
A2 = sl.block_diag(Ac, Ac); B2 = np.zeros((2 * N, 4)); C2 = np.zeros((4, 2 * N)); D2 = np.zeros((4, 4))
for a, ch in enumerate([[0, 2], [1, 3]]):
    B2[a * N:(a + 1) * N, ch] = Bc; C2[ch, a * N:(a + 1) * N] = Cc; D2[np.ix_(ch, ch)] = Dc
def radius(L):
    npl, mm, nc = Pf.shape[0], Gf.shape[1], A2.shape[0]
    nd = L * mm; T = np.zeros((npl + nd + nc, npl + nd + nc))
    T[:npl, :npl] = Pf; T[:npl, npl + (L - 1) * mm:npl + nd] = Gf   # x' = Pf x + Gf u[k-L]
    T[npl:npl + mm, :npl] = D2 @ Cf; T[npl:npl + mm, npl + nd:] = C2  # newest command
    for j in range(1, L):
        T[npl + j * mm:npl + (j + 1) * mm, npl + (j - 1) * mm:npl + j * mm] = np.eye(mm)
    T[npl + nd:, :npl] = B2 @ Cf; T[npl + nd:, npl + nd:] = A2
    return max(abs(np.linalg.eigvals(T)))
print(' '.join(repr(v) for v in K.ravel()))
print(' '.join(repr(v) for v in M.ravel()))
print('%r %r' % (radius(1), radius(d_check)))
