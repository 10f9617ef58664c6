# Golden numbers of delay_margin_test (Sensitivity.PeakOfAKnownLoopMatchesADenseSciPyEvaluation): the peak of
# |S| and its frequency in Hz for P = b / (z - a), K = -k, one sample of delay, S(z) = z (z - a) / (z^2 - a z + k b),
# from a dense grid refined by a bounded scalar search.
# Run: /usr/bin/python3 tests/control/golden/sensitivity_peak.py > tests/control/golden/sensitivity_peak.txt
import sys
try:
    import numpy as np
    from scipy.optimize import minimize_scalar
except ImportError:
    sys.exit(77)
a, b, k, ts = 0.95, 0.5, 0.9, 1e-3
S = lambda f: abs((lambda z: z * (z - a) / (z * z - a * z + k * b))(np.exp(2j * np.pi * f * ts)))
f = np.linspace(0, 500, 2000001)
i = int(np.argmax(S(f)))
r = minimize_scalar(lambda x: -S(x), bounds=(f[max(i - 1, 0)], f[min(i + 1, len(f) - 1)]), method='bounded',
                    options={'xatol': 1e-10})
print(repr(-r.fun), repr(r.x))
