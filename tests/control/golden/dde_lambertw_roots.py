# Golden numbers of delay_margin_test (DdeRoots.ScalarRightmostRootMatchesLambertW): the rightmost root
# s = a + W_0(b tau e^{-a tau}) / tau of x' = a x + b x(t - tau), as Re s and |Im s|, for three (a, b, tau).
# Run: /usr/bin/python3 tests/control/golden/dde_lambertw_roots.py > tests/control/golden/dde_lambertw_roots.txt
import sys
try:
    import numpy as np
    from scipy.special import lambertw
except ImportError:
    sys.exit(77)
for a, b, t in [(-1.0, -2.0, 1.0), (0.5, -0.2, 0.5), (200.0, -900.0, 2e-3)]:
    s = a + lambertw(b * t * np.exp(-a * t), 0) / t
    print(repr(s.real), repr(abs(s.imag)))
