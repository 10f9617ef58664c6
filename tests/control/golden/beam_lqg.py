# Run: /usr/bin/python3 tests/control/golden/beam_lqg.py   (values recorded in beam_controller_test.cpp)
# Independent (SciPy) check of the delay-aware beam LQG: spectral radii of the LQR part and of the estimator.
import numpy as np
from scipy.linalg import expm, solve_discrete_are
ct, ib, g0, J, D = 0.18, 1.0, 0.016, 0.049375 + 0.25 * 0.05**2, 0.01
ka, ks, Ts = 0.5, 500.0, 1 / 2000
A = np.array([[0, 1], [4 * ct * ib**2 / (J * g0), -D / J]])
B = np.array([[0], [-4 * ct * ib / J * ka]])
C = np.array([[ks, 0]])
M = expm(np.block([[A, B], [np.zeros((1, 3))]]) * Ts)
Phi, Gam = M[:2, :2], M[:2, 2:]
for L in (1, 3):
    nz = 2 + L + 1
    Az = np.zeros((nz, nz)); Bz = np.zeros((nz, 1))
    Az[:2, :2] = Phi; Az[:2, 2:3] = Gam
    for i in range(L - 1): Az[2 + i, 3 + i] = 1
    Bz[2 + L - 1, 0] = 1
    Az[2 + L, :2] = Ts * C; Az[2 + L, 2 + L] = 1
    Q = np.diag([1e6, 100] + [0] * L + [1 / 0.002**2]); R = np.array([[1 / 0.09]])
    S = solve_discrete_are(Az, Bz, Q, R)
    K = np.linalg.solve(R + Bz.T @ S @ Bz, Bz.T @ S @ Az)
    P = solve_discrete_are(Phi.T, C.T, Gam @ np.array([[1e-2]]) @ Gam.T, np.array([[1e-4]]))
    Mk = P @ C.T @ np.linalg.inv(C @ P @ C.T + 1e-4)
    rl = max(abs(np.linalg.eigvals(Az - Bz @ K))); re = max(abs(np.linalg.eigvals(Phi @ (np.eye(2) - Mk @ C))))
    print(L, repr(rl), repr(re), [repr(v) for v in K.ravel()], [repr(v) for v in Mk.ravel()])
