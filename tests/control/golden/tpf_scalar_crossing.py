# Golden numbers of delay_margin_test (DdeScan.TpfScalarCrossingMatchesSciPy): the delay D (s) and the
# frequency w (rad/s) at which x' = a x + b k e^{aD} x(t - D), a = 50, b k = -120, has a root s = j w. The
# modulus condition gives w(D) = sqrt((b k e^{aD})^2 - a^2); brentq solves the phase condition for D.
# Run: /usr/bin/python3 tests/control/golden/tpf_scalar_crossing.py > tests/control/golden/tpf_scalar_crossing.txt
import sys
try:
    import numpy as np
    from scipy.optimize import brentq
except ImportError:
    sys.exit(77)
a, g = 50.0, -120.0
w = lambda D: np.sqrt((g * np.exp(a * D)) ** 2 - a * a)
def phase(D):
    e = (1j * w(D) - a) / (g * np.exp(a * D)) * np.exp(1j * w(D) * D)
    return np.angle(e)
D = brentq(phase, 1e-6, 1.2e-2, xtol=1e-15)
print(repr(D), repr(w(D)))
