# Independent (SciPy) check of a TPF design file, run by tests/tpf/tpf_design_test.cpp
# (TpfDesignBeam.WritesEveryVariableWithItsShape):
#   /usr/bin/python3 tests/tpf/golden/tpf_conditions_check.py tpf.mat ACCEPTED
# scipy.io reads the file the test wrote (the beam design); each variable must have its shape (exit 1 if
# not). With numpy's own eigenvalues it prints the margins of the conditions (4.9):
#   min eig W,  min eig (alpha W - B B') / max |B B'|,  max eig ((A - omega/2 I) W + W (A - omega/2 I)'),
#   max eig (W (A + c I)' + (A + c I) W - B B'),  max |K + B' W^-1| / max |K|
# and exits 2 if (4.9) is not met. Its output is committed as tpf_conditions_check.txt; regenerate it with
#   AMB_GOLDEN_UPDATE=1 ctest --test-dir build -R TpfDesignBeam.WritesEveryVariableWithItsShape
import sys
try:
    import numpy as np, scipy.io
except ImportError:
    sys.exit(77)
m = scipy.io.loadmat(sys.argv[1])
shapes = {'W': (2, 2), 'K': (1, 2), 'alpha': (1, 1), 'omega': (1, 1), 'Dbar': (1, 1), 'A': (2, 2),
          'B': (2, 1), 'path': (int(sys.argv[2]), 3)}
for k, s in shapes.items():
    if m[k].shape != s:
        print(k, m[k].shape, 'expected', s); sys.exit(1)
A, B, W, K = m['A'], m['B'], m['W'], m['K']
a, w, D = (float(m[k][0, 0]) for k in ('alpha', 'omega', 'Dbar'))
c = a**3 * D / (2 * w) * np.exp(w * D) * (np.exp(w * D) - 1)
I = np.eye(2); BB = B @ B.T
q = [np.linalg.eigvalsh(W).min(),
     np.linalg.eigvalsh(a * W - BB).min() / np.abs(BB).max(),
     np.linalg.eigvalsh((A - w / 2 * I) @ W + W @ (A - w / 2 * I).T).max(),
     np.linalg.eigvalsh(W @ (A + c * I).T + (A + c * I) @ W - BB).max(),
     np.abs(K + B.T @ np.linalg.inv(W)).max() / np.abs(K).max()]
print(' '.join(repr(float(v)) for v in q))
sys.exit(0 if q[0] > 0 and q[1] > -1e-9 and q[2] < 0 and q[3] < 0 and q[4] < 1e-9 else 2)
